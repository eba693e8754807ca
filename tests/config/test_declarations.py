"""What the schema's fields declare: a role each (a field without one is refused by name), one
declaration per key across presets, and ranges checked in one place for configs and settings."""

from __future__ import annotations

import dataclasses

import pytest

from gandi.config.declarations import UndeclaredRole, declarations
from gandi.config.inputs import check_numbers
from gandi.config.schema import PRESET_SCHEMAS, GandiConfig
from gandi.core.declare import Range, Role, metadata
from gandi.core.errors import ConfigError
from gandi.learn.options import OptimSettings, RatioSettings
from gandi.plan.search import Budget


def _with_field(schema: type, name: str, **meta) -> type:
    """A copy of ``schema`` with one more int field, declared by ``meta``."""
    extra = (name, int, dataclasses.field(default=0, metadata=metadata(**meta)))
    return dataclasses.make_dataclass(f"{schema.__name__}Copy", [extra], bases=(schema,))


def test_every_schema_field_has_a_role():
    declared = declarations()
    assert all(d.role is not None for d in declared.values() if not d.group)
    assert {"domain.ik", "model.importance.node_cap", "planner.budget.max_checks", "diagnose.instances"} <= set(
        declared
    )


def test_a_field_without_a_role_is_refused_by_name():
    with pytest.raises(UndeclaredRole, match=r"^lr_decay: the schema field GandiConfigCopy.lr_decay declares no role"):
        declarations(_with_field(GandiConfig, "lr_decay"))
    presets = {
        **PRESET_SCHEMAS,
        "domain": {"reconfiguration": _with_field(PRESET_SCHEMAS["domain"]["reconfiguration"], "n_shelves")},
    }
    with pytest.raises(UndeclaredRole, match=r"^domain.n_shelves: "):
        declarations(GandiConfig, presets)
    assert "n_shelves" in {
        k.split(".")[-1]
        for k in declarations(
            GandiConfig,
            {
                **presets,
                "domain": {
                    "r": _with_field(PRESET_SCHEMAS["domain"]["reconfiguration"], "n_shelves", role=Role.PROBLEM)
                },
            },
        )
    }


def test_two_presets_declaring_one_key_differently_are_refused():
    presets = {
        **PRESET_SCHEMAS,
        "domain": {
            "a": _with_field(PRESET_SCHEMAS["domain"]["reconfiguration"], "n_shelves", role=Role.PROBLEM),
            "b": _with_field(PRESET_SCHEMAS["domain"]["reconfiguration"], "n_shelves", role=Role.SAMPLER),
        },
    }
    with pytest.raises(UndeclaredRole, match=r"^domain.n_shelves: declared as"):
        declarations(GandiConfig, presets)


def test_stows_crowding_keys_read_as_the_papers_when_absent():
    from gandi_tasks.stow import PAPER_CROWDING

    declared = declarations()
    absent = {key: declared[f"domain.{key}"].added.absent for key in vars(PAPER_CROWDING)}  # type: ignore[union-attr]
    assert absent == vars(PAPER_CROWDING)


def test_a_declared_range_is_checked_for_a_config_and_for_settings_built_by_hand(compose_cfg):
    from omegaconf import OmegaConf

    plain = OmegaConf.to_container(compose_cfg("model=sir", "model.target_ess=1.5"), resolve=True)
    with pytest.raises(
        ConfigError, match=r"^model.target_ess: must be a finite number in \(0, 1\] or null \(got 1.5\)$"
    ):
        check_numbers(plain)
    with pytest.raises(ConfigError, match=r"^optim.betas\[1\]: must be a finite number in \[0, 1\) \(got 1.0\)$"):
        OptimSettings("adam", 1e-3, 1e-3, (0.5, 1.0), None)
    with pytest.raises(ConfigError, match=r"^planner.budget.max_checks: must be an integer > 0 or null \(got 0\)$"):
        Budget(max_checks=0)
    with pytest.raises(
        ConfigError, match=r"^model.importance.node_cap: must be a finite number > 0 or null \(got nan\)$"
    ):
        RatioSettings(normalise="node", node_cap=float("nan"))
    assert str(Range(0.0, low_open=True, high=1.0)) == "in (0, 1]" and Range(1).holds(1) and not Range(1).holds(0)
