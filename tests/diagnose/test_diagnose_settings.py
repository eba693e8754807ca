"""gandi.diagnose.settings: the diagnose keys, checked, and the planners it measures."""

from __future__ import annotations

import pytest


@pytest.mark.parametrize(
    "override, key",
    [
        ("diagnose.instances=0", "diagnose.instances"),
        ("diagnose.budgets=[100,-1]", "diagnose.budgets"),
        ("diagnose.checkpoint=/no/such/epoch_001.pt", "diagnose.checkpoint"),
        ("planner.budget.max_samples=null", "planner.budget.max_samples"),
        ("domain=toy_gmm", "domain.name"),
    ],
)
def test_bad_diagnose_settings_name_the_key(compose_cfg, override, key):
    from gandi.core.errors import ConfigError
    from gandi.diagnose.settings import diagnose_settings

    overrides = [override] if override.startswith("domain=") else ["domain=bin_packing", override]
    if "max_samples=null" in override:
        overrides.append("planner.budget.max_expansions=100")
    with pytest.raises(ConfigError, match=key.replace(".", r"\.")):
        diagnose_settings(compose_cfg(*overrides))


def test_the_depth_first_planners_compose(compose_cfg):
    assert compose_cfg("domain=bin_packing").planner.reconsider_penalty == 0.5  # the domain's calibration
    stow = compose_cfg("domain=stow").planner
    assert (stow.reconsider_penalty, stow.budget.max_samples) == (0.5, 1800)
    assert compose_cfg("domain=reconfiguration", "planner=dfs").planner.reconsider_penalty == 1.0  # no calibration
    strict = compose_cfg("domain=bin_packing_wide", "planner=dfs_strict").planner
    assert (strict.policy, strict.budget.max_samples) == ("dfs_strict", 35)
