"""Every default has one home: the schema's declaration (the settings dataclasses it is derived
from, the domains' specs). The YAML presets repeat many of them beside their comments, which is
where people read them; each value they repeat must be the declared one, so a default changed in
one place fails here instead of differing silently. The presets' own values are listed below."""

from __future__ import annotations

import pytest
import yaml
from conftest import CONF
from omegaconf import DictConfig, OmegaConf

from gandi.config.schema import PRESET_SCHEMAS, GandiConfig

# (preset composed, key) -> why the preset's value differs from the declaration
OVERRIDES = {
    ("config", "arch.d_activation"): "the optim preset's (stable: leaky_relu); ArchSettings declares the paper's relu",
    ("config", "train.episodes"): "the command line's default run trains on 20; the library's None trains on all",
    ("config", "train.histograms"): "the command line logs histograms to TensorBoard; the library does not",
    ("sir", "model.importance.alpha"): "sir's RuLSIF alpha (its probe's best); the ratio's declaration is LSIF's 0",
}


def repeated_defaults(composed: DictConfig, declared: DictConfig, prefix: str = "") -> dict[str, tuple]:
    """{key: (the preset's value, the declared default)} for each key both give a plain value."""
    out: dict[str, tuple] = {}
    for key in composed:
        if key not in declared or OmegaConf.is_missing(declared, key):
            continue
        if OmegaConf.is_interpolation(composed, key) or OmegaConf.is_interpolation(declared, key):
            continue
        value, default = composed[key], declared[key]
        if isinstance(value, DictConfig) and isinstance(default, DictConfig):
            out.update(repeated_defaults(value, default, f"{prefix}{key}."))
        elif not isinstance(value, DictConfig):
            plain = lambda v: OmegaConf.to_container(v) if OmegaConf.is_config(v) else v  # noqa: E731
            out[f"{prefix}{key}"] = (plain(value), plain(default))
    return out


def preset_repeats(group: str, path, compose_cfg) -> dict[str, tuple]:
    """``repeated_defaults`` of the ``group`` preset at ``path`` against the schema its defaults list names."""
    defaults = yaml.safe_load(path.read_text())["defaults"]
    schema = next(d[f"/schema/{group}@_here_"] for d in defaults if isinstance(d, dict))
    composed = compose_cfg(f"{group}={path.stem}")[group]
    return repeated_defaults(composed, OmegaConf.structured(PRESET_SCHEMAS[group][schema]), f"{group}.")


def differing(preset: str, repeated: dict[str, tuple]) -> dict[str, tuple]:
    return {k: v for k, v in repeated.items() if v[0] != v[1] and (preset, k) not in OVERRIDES}


def test_the_default_run_repeats_only_declared_defaults(compose_cfg):
    composed = compose_cfg()
    declared = OmegaConf.structured(GandiConfig)
    repeated = repeated_defaults(
        OmegaConf.masked_copy(composed, [k for k in composed if k not in ("domain", "model")]), declared
    )
    assert len(repeated) > 40  # eval, collect, diagnose, train, planner, arch, optim and the top-level keys
    assert differing("config", repeated) == {}
    assert all(repeated[key][0] != repeated[key][1] for preset, key in OVERRIDES if preset == "config")  # none stale


@pytest.mark.parametrize("path", sorted((CONF / "model").glob("*.yaml")), ids=lambda p: p.stem)
def test_each_model_preset_repeats_only_declared_defaults(path, compose_cfg):
    repeated = preset_repeats("model", path, compose_cfg)
    assert differing(path.stem, repeated) == {}
    assert all(repeated[key][0] != repeated[key][1] for preset, key in OVERRIDES if preset == path.stem)


@pytest.mark.parametrize("path", sorted((CONF / "domain").glob("*.yaml")), ids=lambda p: p.stem)
def test_each_domain_preset_repeats_only_its_specs_defaults(path, compose_cfg):
    repeated = preset_repeats("domain", path, compose_cfg)
    own = {k: v for k, v in repeated.items() if not k.startswith("domain.budget.")}  # each domain's, calibrated
    assert "domain.name" not in own or path.stem == "toy_gmm"  # a planned domain's name has no default
    assert differing(path.stem, own) == {}
