"""The CLI for real: Hydra launches in subprocesses, runs write their folders, TensorBoard
files read back, multirun (the joblib and submitit launchers: test_sweeps.py, test_sweep_resume.py;
a run folder resumed: tests/run/test_resume_folder.py)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from helpers.cli import ROOT, SMALL, gandi_cli
from omegaconf import OmegaConf
from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

from gandi.learn.training.checkpoint import GENERATOR_FORMAT, load_checkpoint


@pytest.fixture(scope="module")
def gandi_run(tmp_path_factory) -> Path:
    """One small GANDI run through the CLI, with figures and histograms on."""
    out = tmp_path_factory.mktemp("run") / "gandi"
    gandi_cli(
        f"hydra.run.dir={out}",
        "model=gandi",
        *SMALL,
        "model.importance.max_epochs=60",
        "train.figure_every=1",
        "train.histogram_every=1",
        cwd=ROOT,
    )
    return out


def test_a_run_writes_its_folder(gandi_run):
    names = {p.name for p in gandi_run.iterdir()}
    assert {"results.json", "config_resolved.yaml", "main.log", "tb", "checkpoints", ".hydra"} <= names
    results = json.loads((gandi_run / "results.json").read_text())
    assert {
        "domain",
        "model",
        "n_p",
        "n_q",
        "episodes",
        "seed",
        "distance_to_p",
        "distance_metric",
        "w_error",
        "w_error_metric",
        "off_mode_fraction",
    } <= set(results)
    # what follows from the run's config
    cfg = OmegaConf.load(gandi_run / "config_resolved.yaml")
    assert (
        (results["domain"], results["model"], results["n_p"], results["n_q"], results["seed"])
        == ("toy_gmm", "gandi", cfg.domain.n_p, cfg.domain.n_q, cfg.seed)
        == ("toy_gmm", "gandi", 30, 2000, 0)
    )
    training = results["training"]
    assert (training["n_on_target"], training["n_off_target"]) == (cfg.domain.n_p, cfg.domain.n_q)
    assert training["epochs"] == cfg.train.max_epochs == 3
    assert training["importance"]["epochs"] == cfg.model.importance.max_epochs == 60  # patience 200: no early stop
    # a share of the eval.n_samples=300 generated samples
    off_mode = results["off_mode_fraction"] * cfg.eval.n_samples
    assert 0 <= off_mode <= 300 and off_mode == pytest.approx(round(off_mode), abs=1e-6)
    # TensorBoard's final metrics are the numbers in results.json
    acc = EventAccumulator(str(gandi_run / "tb"), size_guidance={"scalars": 0})
    acc.Reload()
    for key in ("distance_to_p", "distance_floor", "mmd_to_p", "off_mode_fraction", "w_error", "n_p", "seed"):
        (event,) = acc.Scalars(f"metrics/{key}")
        assert event.value == pytest.approx(results[key], rel=1e-6, abs=1e-7), key
    # weights every train.checkpoint_every epochs and at the last, which has the step count the results report
    every = cfg.train.checkpoint_every
    epochs = sorted({e for e in range(1, 4) if every is not None and e % every == 0} | {3})
    ckpts = sorted(p.name for p in (gandi_run / "checkpoints").iterdir())
    assert ckpts == [f"epoch_{e:03d}.pt" for e in epochs] + ["last.pt", "ratio.pt"]
    for epoch in epochs:
        ckpt = load_checkpoint(gandi_run / "checkpoints" / f"epoch_{epoch:03d}.pt", GENERATOR_FORMAT)
        assert ckpt["epoch"] == epoch and ckpt["global_step"] == epoch * training["generator_steps"] // 3


def test_tensorboard_holds_losses_figures_histograms_and_hparams(gandi_run):
    events = list((gandi_run / "tb").glob("events.out.tfevents.*"))
    assert len(events) == 1
    acc = EventAccumulator(str(gandi_run / "tb"), size_guidance={"scalars": 0, "images": 0, "histograms": 0})
    acc.Reload()
    tags = acc.Tags()
    assert {"train/loss_d", "train/loss_g", "train/loss_w", "val/loss_w", "metrics/distance_to_p"} <= set(
        tags["scalars"]
    )
    assert [e.step for e in acc.Scalars("train/loss_d")] == [1, 2, 3]
    assert "samples/generated_vs_target" in tags["images"] and "samples/final_vs_fresh_p" in tags["images"]
    assert "importance/w_hat" in tags["histograms"]
    assert any(t.startswith("weights/generator.") for t in tags["histograms"])
    assert any(t.startswith("weights/discriminator.") for t in tags["histograms"])
    hparams = acc.PluginTagToContent("hparams")
    assert "_hparams_/experiment" in hparams and "_hparams_/session_start_info" in hparams


@pytest.fixture(scope="module")
def toy_sweep(tmp_path_factory) -> Path:
    """One small sweep through the CLI, uniform and a GAN, with histograms off."""
    # the joblib and submitit launchers: tests/cli/test_sweeps.py and tests/cli/test_sweep_resume.py
    sweep = tmp_path_factory.mktemp("sweep")
    gandi_cli("--multirun", f"hydra.sweep.dir={sweep}", "model=uniform,gan", *SMALL, "train.histograms=false", cwd=ROOT)
    return sweep


def job_folder(sweep: Path, model: str) -> Path:
    """The folder of ``sweep``'s job of ``model``."""
    (folder,) = [p.parent for p in sweep.glob("*/results.json") if json.loads(p.read_text())["model"] == model]
    return folder


def test_histograms_can_be_turned_off(toy_sweep):
    acc = EventAccumulator(str(job_folder(toy_sweep, "gan") / "tb"), size_guidance={"histograms": 0})
    acc.Reload()
    assert acc.Tags()["histograms"] == []
    assert "train/loss_d" in acc.Tags()["scalars"]


def test_multirun_writes_one_results_file_per_job(toy_sweep):
    results = sorted(toy_sweep.glob("*/results.json"))
    assert len(results) == 2
    assert sorted(json.loads(p.read_text())["model"] for p in results) == ["gan", "uniform"]


def test_unknown_option_fails_with_a_message_naming_it(tmp_path):
    proc = gandi_cli(f"hydra.run.dir={tmp_path}", "model=nosuchmodel", cwd=ROOT, check=False)
    assert proc.returncode != 0
    assert "nosuchmodel" in proc.stderr and "model" in proc.stderr
    assert not (tmp_path / "results.json").exists()


def test_negative_count_fails_naming_the_key(tmp_path):
    proc = gandi_cli(f"hydra.run.dir={tmp_path}", "domain=toy_gmm", "domain.n_p=-1", cwd=ROOT, check=False)
    assert proc.returncode != 0 and "domain.n_p" in proc.stderr
    assert not (tmp_path / "results.json").exists() and not (tmp_path / "checkpoints").exists()
