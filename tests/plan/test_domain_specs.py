"""The domains as gandi sees them: one spec each, registered by the domain's own module
(gandi_tasks.spec), read by gandi, which names none of them."""

from __future__ import annotations

import re

import pytest
import yaml
from conftest import CONF, ROOT

from gandi.config.schema import PRESET_SCHEMAS
from gandi.core.errors import ConfigError
from gandi.plan.domains import build_domain, domain_spec, is_planned, make_planning_domain
from gandi_tasks.corridor import CorridorDomain
from gandi_tasks.spec import DomainSpec, domain_specs, register


def test_gandi_names_no_domain():
    names = {name for spec in domain_specs().values() for name in (spec.name, *spec.presets)}
    quoted = re.compile("|".join(rf"['\"]{re.escape(name)}['\"]" for name in sorted(names)))
    naming = [str(p.relative_to(ROOT)) for p in sorted((ROOT / "gandi").rglob("*.py")) if quoted.search(p.read_text())]
    assert naming == []


def test_every_domain_preset_names_its_specs_schema():
    presets = {}
    for path in sorted((CONF / "domain").glob("*.yaml")):
        preset = yaml.safe_load(path.read_text())
        schema = next(d["/schema/domain@_here_"] for d in preset["defaults"] if isinstance(d, dict))
        presets[path.stem] = schema
        assert schema in domain_spec(preset["name"]).presets, path.name  # the domain's spec declares it
    assert set(presets.values()) == set(PRESET_SCHEMAS["domain"])  # and every declared schema has its preset


def test_a_planned_domains_schema_adds_the_keys_every_planned_domain_has():
    fields = lambda schema: set(schema.__dataclass_fields__)  # noqa: E731
    common = {"name", "context_shape", "train_epochs", "budget"}
    assert fields(PRESET_SCHEMAS["domain"]["corridor"]) == common | {"trap_below"}
    assert not is_planned("toy_gmm") and fields(PRESET_SCHEMAS["domain"]["toy_gmm"]) >= {"name", "context_shape"}


def test_a_name_registers_once():
    spec = domain_specs()["corridor"]
    assert register(spec) is spec  # the same spec again: a module imported twice
    with pytest.raises(ValueError, match="'corridor' is registered twice"):
        register(DomainSpec("corridor", spec.build))


def test_a_bad_key_is_refused_by_its_domain_naming_the_key():
    config = {"name": "corridor", "context_shape": [1], "trap_below": 0.6}
    assert isinstance(make_planning_domain(config), CorridorDomain)
    with pytest.raises(ConfigError, match=r"^domain\.trap_below: must lie in \[0, 1\) \(got 1\.5\)$"):
        build_domain({**config, "trap_below": 1.5})
    with pytest.raises(ConfigError, match=r"^domain\.context_shape: corridor produces contexts of shape \[1\]"):
        build_domain({**config, "context_shape": [2]})
    with pytest.raises(ConfigError, match=r"^domain\.name: not a domain; available: .*corridor.* \(got 'nowhere'\)"):
        domain_spec("nowhere")
    with pytest.raises(ConfigError, match=r"^domain\.name: not a planning domain; available: .* \(got 'toy_gmm'\)"):
        make_planning_domain({"name": "toy_gmm"})


def test_the_specs_keys_are_what_the_instance_cache_is_keyed_by():
    """A PROBLEM key of the corridor's spec changes its instance identity; gandi reads it from the spec."""
    from gandi.config.identity import instance_fields

    base = {"name": "corridor", "context_shape": [1], "train_epochs": 100, "trap_below": 0.6, "budget": {}}
    assert instance_fields(base) != instance_fields({**base, "trap_below": 0.5})
    assert instance_fields(base) == instance_fields({**base, "train_epochs": 7})  # a SEARCH key: not the instances'
