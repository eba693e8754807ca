"""A run folder resumed: a run stopped after some epochs (last.pt there, no results.json) goes
on to the weights of an uninterrupted run; other settings are refused, naming the group; a
finished run is skipped; ``resume=last`` finds the newest folder of the same launch.
In-process (``gandi.run.job.run``); the command line's resume is tests/cli/test_interrupt.py."""

from __future__ import annotations

import json
import os
from pathlib import Path

import pytest
import torch
from helpers.cli import SMALL

from gandi.core.errors import ConfigError
from gandi.learn.training.checkpoint import GENERATOR_FORMAT, load_checkpoint
from gandi.run.job import run
from gandi.run.resume import newest_launch, resolve_resume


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


def test_a_finished_run_is_skipped_refused_with_other_settings_and_rerun_with_overwrite(compose_cfg, tmp_path):
    tiny = [*SMALL, "model=gan", "train.histograms=false"]
    first = run(compose_cfg(*tiny), tmp_path)
    written = (tmp_path / "results.json").stat().st_mtime_ns
    # the same settings (bookkeeping keys aside): the stored results, nothing rerun
    again = run(compose_cfg(*tiny, "eval.workers=2", "train.progress_every_seconds=1"), tmp_path)
    assert again == json.loads((tmp_path / "results.json").read_text()) == first
    assert (tmp_path / "results.json").stat().st_mtime_ns == written
    # other settings: refused, naming the keys that differ
    with pytest.raises(ConfigError, match=r"differs in: eval\.n_samples, seed\).*overwrite=true"):
        run(compose_cfg(*tiny, "eval.n_samples=200", "seed=1"), tmp_path)
    assert (tmp_path / "results.json").stat().st_mtime_ns == written
    rerun = run(compose_cfg(*tiny, "eval.n_samples=200", "seed=1", "overwrite=true"), tmp_path)
    assert rerun["seed"] == 1 and (tmp_path / "results.json").stat().st_mtime_ns != written


def _launch(folder: Path, overrides: list[str], mtime: float) -> Path:
    record = folder / ".hydra" / "overrides.yaml"
    record.parent.mkdir(parents=True)
    record.write_text("".join(f"- {o}\n" for o in overrides))
    os.utime(record, (mtime, mtime))
    return folder


def test_resume_last_is_the_newest_folder_launched_with_the_same_overrides(tmp_path):
    runs = tmp_path / "outputs" / "runs" / "2026-12-18"
    _launch(runs / "10-00-00_toy_gmm_gan_seed0", ["domain=toy_gmm", "model=gan"], 1000)
    newest = _launch(runs / "11-00-00_toy_gmm_gan_seed0", ["model=gan", "domain=toy_gmm"], 2000)
    _launch(runs / "12-00-00_toy_gmm_gan_seed1", ["domain=toy_gmm", "model=gan", "seed=1"], 3000)
    argv = ["domain=toy_gmm", "resume=last", "model=gan"]
    assert resolve_resume(argv, cwd=tmp_path) == ["domain=toy_gmm", "model=gan", f"hydra.run.dir={newest}"]
    assert newest_launch(tmp_path / "outputs" / "runs", ["seed=2"], sweep=False) is None
    with pytest.raises(ConfigError, match="resume: no folder under"):
        resolve_resume(["seed=2", "resume=last"], cwd=tmp_path)
    with pytest.raises(ConfigError, match=r"resume: not a run folder \(no .hydra/\)"):
        resolve_resume([f"resume={tmp_path}"], cwd=tmp_path)
    assert resolve_resume([f"resume={newest}"]) == [f"hydra.run.dir={newest}"]
    assert resolve_resume(["seed=1"]) == ["seed=1"]
