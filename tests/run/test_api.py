"""gandi.api's refusals name the file and what is missing (its use is docs/extending.md's
example, which tests/run/test_guide_examples.py runs)."""

from __future__ import annotations

import pytest
from omegaconf import OmegaConf

from gandi.api import load_run
from gandi.core.errors import ConfigError


def test_a_folder_without_a_run_is_refused_by_name(tmp_path):
    with pytest.raises(ConfigError, match=r"config_resolved.yaml: no such file, so .* is not a run folder"):
        load_run(tmp_path)


@pytest.mark.parametrize(
    "overrides, message",
    [
        (("domain=toy_gmm",), "domain 'toy_gmm' is not planned"),
        (("model=uniform",), "model 'uniform' is not trained"),
        ((), r"results.json: no chosen_epoch \(an unfinished run\?\); name the checkpoint"),
    ],
)
def test_a_run_without_a_trained_sampler_to_plan_with_is_refused(compose_cfg, tmp_path, overrides, message):
    (tmp_path / "config_resolved.yaml").write_text(OmegaConf.to_yaml(compose_cfg(*overrides), resolve=True))
    with pytest.raises(ConfigError, match=message):
        load_run(tmp_path)
