"""The multirun report: jobs gathered against the sweep, the CSV, the plot data and the figures,
on fabricated sweep folders with a real (tiny) generator checkpoint and experience cache."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np
import pytest
import torch
import yaml

from gandi.callbacks import epoch_checkpoint_name
from gandi.checkpoint import GENERATOR_FORMAT, save_checkpoint
from gandi.experience import Episode
from gandi.gan import GANModule, GanOptim
from gandi.nets import ArchConfig
from gandi.report import ReportError, aggregate, csv_rows, expected_jobs, gather, main, success_curves

ARCH = ArchConfig("dense", noise_dim=4, d_hidden=(16,), g_hidden=(16,), w_hidden=(16,))
OPTIM = GanOptim("stable", 2e-4, 2e-4, (0.5, 0.999), 0.999)
ACTION_LOW, ACTION_HIGH = [-0.5, 0.0], [0.5, 0.3]
OMEGA_5 = np.array([5.0, 0.07], dtype=np.float32)
OMEGA_6 = np.array([6.0, 0.09], dtype=np.float32)
SWEEP = ["domain=bin_packing", "model=uniform,gan,gandi", "train.episodes=10,20", "train.histograms=false"]
PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


def write_generator_checkpoint(path: Path) -> None:
    torch.manual_seed(0)
    module = GANModule(ARCH.discriminator(2, (2,)), ARCH.generator(2, (2,)), OPTIM)
    meta = {"model": "gan", "action_low": ACTION_LOW, "action_high": ACTION_HIGH,
            "context_mean": [6.0, 0.08], "context_std": [1.0, 0.01]}
    save_checkpoint(path, {"epoch": 7, "global_step": 7, "meta": meta, **module.export_weights()}, GENERATOR_FORMAT)


def write_cache(folder: Path) -> Path:
    """Two episodes, n_obj 6 first so that the default omega has to be searched for."""
    folder.mkdir(parents=True)
    entries = []
    for seed, omega, n_on in [(0, OMEGA_6, 6), (1, OMEGA_5, 5)]:
        rng = np.random.default_rng(seed)
        on = rng.uniform(ACTION_LOW, ACTION_HIGH, size=(n_on, 2))
        episode = Episode(seed, omega, np.zeros(0), np.repeat(omega[None], n_on, 0), on,
                          np.repeat(omega[None], 3, 0), rng.uniform(ACTION_LOW, ACTION_HIGH, size=(3, 2)))
        name = f"episode_{seed:07d}.npz"
        (folder / name).write_bytes(episode.to_bytes())
        entries.append({"seed": seed, "file": name, "n_on": n_on, "n_off": 3})
    (folder / "manifest.json").write_text(json.dumps({"format": "gandi.experience/1", "episodes": entries}))
    return folder


def results(model: str, episodes: int, seed: int, rate: float, cache: Path) -> dict:
    r = {"domain": "bin_packing", "model": model, "episodes": episodes, "seed": seed, "success_rate": rate,
         "ci95_low": rate - 0.1, "ci95_high": rate + 0.1, "repetitions": 100, "ci_method": "wilson"}
    if model != "uniform":
        r.update(chosen_epoch=7, experience={"cache": str(cache), "episodes": episodes})
    return r


def write_job(sweep: Path, num: int, overrides: list[str], result: dict | None) -> Path:
    values = dict(o.split("=", 1) for o in overrides)
    job = sweep / f"{num}_bin_packing_{values['model']}_seed{values.get('seed', 0)}"
    (job / ".hydra").mkdir(parents=True)
    (job / ".hydra" / "overrides.yaml").write_text(yaml.safe_dump(overrides))
    (job / "main.log").write_text("")
    if result is not None:
        (job / "results.json").write_text(json.dumps(result))
        if result["model"] != "uniform":
            write_generator_checkpoint(job / "checkpoints" / epoch_checkpoint_name(result["chosen_epoch"]))
    return job


# success rates of the finished jobs; gandi/20 has a folder but no results.json, gan/10 no folder
RATES = {("uniform", 10): 0.5, ("uniform", 20): 0.5, ("gan", 20): 0.6, ("gandi", 10): 0.8}


@pytest.fixture
def sweep(tmp_path) -> Path:
    folder = tmp_path / "sweep"
    folder.mkdir()
    (folder / "multirun.yaml").write_text(yaml.safe_dump({"hydra": {"overrides": {"task": SWEEP}}}))
    cache = write_cache(tmp_path / "cache" / "bin_packing" / "abc")
    num = 0
    for model in ("uniform", "gan", "gandi"):
        for episodes in (10, 20):
            overrides = ["domain=bin_packing", f"model={model}", f"train.episodes={episodes}", "train.histograms=False"]
            if (model, episodes) == ("gandi", 20):
                write_job(folder, num, overrides, None)
            elif (model, episodes) in RATES:
                write_job(folder, num, overrides, results(model, episodes, 0, RATES[model, episodes], cache))
            num += 1
    return folder


def test_failed_and_absent_jobs_are_named_and_the_rest_reported(sweep, tmp_path, capsys):
    out = tmp_path / "report"
    assert main([str(sweep), "--out", str(out)]) == 0
    missing = (out / "missing_jobs.txt").read_text()
    assert "model=gandi train.episodes=20  [5_bin_packing_gandi_seed0: no results.json" in missing
    assert "model=gan train.episodes=10  [no job folder]" in missing
    assert missing.count("[") == 2
    printed = capsys.readouterr().out
    assert "model=gan train.episodes=10  [no job folder]" in printed and str(out / "samples.png") in printed

    with open(out / "results.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    assert [(r["model"], r["episodes"]) for r in rows] == [("uniform", "10"), ("uniform", "20"), ("gan", "20"),
                                                           ("gandi", "10")]
    for r in rows:
        rate = RATES[r["model"], int(r["episodes"])]
        assert float(r["success_rate"]) == rate and float(r["ci95_low"]) == pytest.approx(rate - 0.1)
        assert float(r["ci95_high"]) == pytest.approx(rate + 0.1)
        assert (r["domain"], r["seed"], r["repetitions"]) == ("bin_packing", "0", "100")
        assert r["chosen_epoch"] == ("" if r["model"] == "uniform" else "7")
        assert (sweep / r["job"] / "results.json").is_file()

    for name in ("success_rate.png", "samples.png"):
        data = (out / name).read_bytes()
        assert data.startswith(PNG_SIGNATURE) and len(data) > 10_000
    assert "gandi" in (out / "summary.txt").read_text()


def test_the_report_goes_into_the_sweep_folder_by_default(sweep):
    assert main([str(sweep)]) == 0
    assert {"results.csv", "missing_jobs.txt", "summary.txt", "success_rate.png", "samples.png"} <= {
        p.name for p in sweep.iterdir()}


def test_the_expected_jobs_are_hydras_product_in_hydras_rendering(tmp_path):
    path = tmp_path / "multirun.yaml"
    record = {"hydra": {"sweeper": {"params": {"seed": "range(0,2)"}},
                        "overrides": {"task": ["model=gan,gandi", "train.histograms=false"]}}}
    path.write_text(yaml.safe_dump(record))
    jobs = expected_jobs(path)
    assert [(j["model"], j["seed"]) for j in jobs] == [("gan", "0"), ("gandi", "0"), ("gan", "1"), ("gandi", "1")]
    assert {j["train.histograms"] for j in jobs} == {"False"}  # as Hydra writes it in .hydra/overrides.yaml


def test_the_uniform_line_spans_the_episode_range(sweep):
    curves = {c.model: c for c in success_curves(aggregate(csv_rows(gather(sweep).finished)))}
    uniform = curves["uniform"]
    assert curves["gandi"].x.tolist() == [10.0] and curves["gan"].x.tolist() == [20.0]
    assert uniform.x.tolist() == [10.0, 20.0]
    np.testing.assert_allclose(uniform.mean, [0.5, 0.5])
    np.testing.assert_allclose([uniform.low, uniform.high], [[0.4, 0.4], [0.6, 0.6]])


def test_seeds_are_averaged_with_a_band_over_their_intervals(tmp_path):
    """Also a folder without multirun.yaml: the job folders alone are reported."""
    cache = write_cache(tmp_path / "cache")
    sweep = tmp_path / "sweep"
    for seed, rate in enumerate([0.2, 0.4, 0.9]):
        write_job(sweep, seed, ["model=gan", "train.episodes=5", f"seed={seed}"], results("gan", 5, seed, rate, cache))
    write_job(sweep, 3, ["model=gan", "train.episodes=15", "seed=0"], results("gan", 15, 0, 0.7, cache))
    for seed in (0, 1):
        write_job(sweep, 4 + seed, ["model=uniform", f"seed={seed}"], results("uniform", None, seed, 0.3 + seed / 10, cache))
    points = aggregate(csv_rows(gather(sweep).finished))
    by_key = {(p.model, p.episodes): p for p in points}
    gan5 = by_key["gan", 5]
    assert gan5.n_seeds == 3 and gan5.mean == pytest.approx(0.5)
    assert (gan5.low, gan5.high) == pytest.approx((0.1, 1.0))
    uniform = {c.model: c for c in success_curves(points)}["uniform"]
    assert uniform.x.tolist() == [5.0, 15.0] and uniform.max_seeds == 2
    np.testing.assert_allclose(uniform.mean, [0.35, 0.35])
    np.testing.assert_allclose([uniform.low[0], uniform.high[0]], [0.2, 0.5])


def test_without_gan_or_gandi_the_samples_figure_is_skipped(tmp_path, capsys):
    sweep = tmp_path / "sweep"
    write_job(sweep, 0, ["model=uniform"], results("uniform", None, 0, 0.5, tmp_path))
    assert main([str(sweep)]) == 0
    assert "samples.png skipped" in capsys.readouterr().out
    assert (sweep / "success_rate.png").is_file() and not (sweep / "samples.png").exists()


def test_a_folder_that_is_not_a_multirun_is_named(tmp_path, capsys):
    with pytest.raises(ReportError, match=f"{tmp_path}: not a multirun folder"):
        gather(tmp_path)
    assert main([str(tmp_path)]) == 1
    assert str(tmp_path) in capsys.readouterr().err


def test_results_without_a_success_rate_name_the_file(tmp_path):
    job = write_job(tmp_path, 0, ["model=uniform"], None)
    (job / "results.json").write_text(json.dumps({"domain": "toy_gmm", "model": "uniform", "seed": 0}))
    with pytest.raises(ReportError, match=str(job / "results.json")):
        gather(tmp_path)
