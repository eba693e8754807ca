"""A run folder resumed: a run stopped after some epochs (last.pt there, no results.json) goes
on to the weights of an uninterrupted run; other settings are refused, naming the group.
In-process (``gandi.run.job.run``); the command line's resume is tests/cli/test_interrupt.py."""

from __future__ import annotations

import json

import pytest
import torch
from helpers.cli import SMALL

from gandi.core.errors import ConfigError
from gandi.learn.checkpoint import GENERATOR_FORMAT, load_checkpoint
from gandi.run.job import run


def test_a_stopped_run_resumes_on_the_same_folder(compose_cfg, tmp_path):
    """A run that stopped after 2 epochs, started again on the same folder with the full
    budget, ends with the weights of an uninterrupted run."""
    straight, resumed = tmp_path / "straight", tmp_path / "resumed"
    common = ["domain=toy_gmm", "model=gan_unweighted", "eval.n_samples=300", "train.histograms=false"]
    run(compose_cfg(*common, "train.max_epochs=4"), straight)
    run(compose_cfg(*common, "train.max_epochs=2"), resumed)
    (resumed / "results.json").unlink()  # as if the process had been stopped after epoch 2
    results = run(compose_cfg(*common, "train.max_epochs=4"), resumed)
    assert results["training"]["resumed_from_epoch"] == 2
    assert json.loads((resumed / "results.json").read_text())["training"]["resumed_from_epoch"] == 2
    a = load_checkpoint(straight / "checkpoints" / "epoch_004.pt", GENERATOR_FORMAT)["generator"]
    b = load_checkpoint(resumed / "checkpoints" / "epoch_004.pt", GENERATOR_FORMAT)["generator"]
    for k in a:
        torch.testing.assert_close(a[k], b[k], rtol=0, atol=0)
    assert json.loads((straight / "results.json").read_text())["distance_to_p"] == results["distance_to_p"]


def test_resume_with_other_settings_is_refused(compose_cfg, tmp_path):
    run(compose_cfg("model=gan", *SMALL), tmp_path)
    (tmp_path / "results.json").unlink()
    with pytest.raises(ConfigError, match=r"different configuration.*optim"):
        run(compose_cfg("model=gan", *SMALL, "optim=paper"), tmp_path)
