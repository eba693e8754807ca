"""The eval, collect and diagnose settings check their own declared ranges, so a library caller
building them by hand is refused as the command line is, naming the key."""

from __future__ import annotations

import pytest

from gandi.config.groups import CollectSettings, DiagnoseSettings, EvalSettings
from gandi.core.errors import ConfigError


@pytest.mark.parametrize(
    "build, message",
    [
        (lambda: EvalSettings(repetitions=0), r"^eval\.repetitions: must be an integer >= 1 \(got 0\)$"),
        (lambda: EvalSettings(uniform_mix=1.5), r"^eval\.uniform_mix: must be .*1.* \(got 1\.5\)$"),
        (lambda: EvalSettings(select_by="luck"), r"^eval\.select_by: must be one of \['trials', 'nll'\]"),
        (lambda: CollectSettings(seed_stride=0), r"^collect\.seed_stride: must be an integer >= 1 \(got 0\)$"),
        (lambda: DiagnoseSettings(seed_start=-1), r"^diagnose\.seed_start: must be an integer >= 0 \(got -1\)$"),
        (
            lambda: DiagnoseSettings(seed_start=0, budgets=(10, 0)),
            r"^diagnose\.budgets\[1\]: must be an integer >= 1 or null \(got 0\)$",
        ),
    ],
)
def test_a_group_refuses_a_value_outside_its_declared_range(build, message):
    with pytest.raises(ConfigError, match=message):
        build()


def test_the_defaults_pass_their_own_checks():
    assert EvalSettings().repetitions == 100 and CollectSettings().seed_stride == 10_000
    assert DiagnoseSettings(seed_start=0).instances == 20
