"""Sweeps through the CLI with the basic and joblib launchers, and the report."""

from __future__ import annotations

import csv
import json
import runpy
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from helpers.cli import PIPELINE_BUDGET, ROOT, gandi_cli
from matplotlib.colors import to_rgb
from matplotlib.image import imread

from gandi.report.command import main as report_main

TINY = [
    "domain=bin_packing",
    "train.max_epochs=2",
    "eval.repetitions=4",
    "eval.select_trials=2",
    "eval.select_every=1",
    "eval.compare_uniform=false",
    "train.histograms=false",
    "train.figure_every=100",
    PIPELINE_BUDGET,
]


def _report(sweep, capsys, *extra) -> tuple[int, str]:
    """``gandi-report <sweep>`` in this process (the sweeps are the command lines under test here;
    tests/cli/test_toy_report.py runs the report's own): its exit status and what it printed."""
    capsys.readouterr()
    status = report_main([str(sweep), *extra])
    out = capsys.readouterr()
    return status, out.out + out.err


@pytest.mark.parametrize(
    "launcher",
    [
        pytest.param([], id="basic"),
        # parallel jobs sharing the uniform results; marked slow, so -m "not slow" keeps the basic sweep
        # only. submitit's local executor (the Slurm code path) is run by tests/cli/test_sweep_resume.py
        pytest.param(["hydra/launcher=joblib", "hydra.launcher.n_jobs=2"], id="joblib", marks=pytest.mark.slow),
    ],
)
def test_a_tiny_sweep_produces_the_csv_and_the_figure(tmp_path, launcher, capsys):
    sweep = tmp_path / "sweep"
    gandi_cli(
        "--multirun",
        f"hydra.sweep.dir={sweep}",
        f"collect.cache_dir={tmp_path / 'cache'}",
        "model=uniform,gandi",
        "train.episodes=2,3",
        *TINY,
        *launcher,
        cwd=ROOT,
    )
    results = [json.loads(p.read_text()) for p in sweep.glob("*/results.json")]
    assert sorted((r["model"], r["episodes"]) for r in results) == [
        ("gandi", 2),
        ("gandi", 3),
        ("uniform", 2),
        ("uniform", 3),
    ]
    # the uniform sampler is evaluated once: the other uniform job (whichever came second) reads its results
    uniform = sorted((r for r in results if r["model"] == "uniform"), key=lambda r: "shared_results" in r)
    assert "shared_results" not in uniform[0] and Path(uniform[1]["shared_results"]).is_file()
    logs = [p.read_text() for p in sweep.glob("*uniform*/main.log")]
    assert sum("evaluated already" in text for text in logs) == 1
    assert sum("evaluate uniform" in text for text in logs) == 1

    def same(r: dict) -> dict:
        return {k: v for k, v in r.items() if k not in ("episodes", "seconds", "shared_results", "stage_seconds")}

    assert same(uniform[0]) == same(uniform[1])
    status, printed = _report(sweep, capsys)
    assert status == 0, printed
    with open(sweep / "results.csv") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == 4 and {r["model"] for r in rows} == {"uniform", "gandi"}
    assert_shows_both_models(sweep / "success_rate.png")


def assert_shows_both_models(png) -> None:
    """The figure (5 x 3.6 in at 120 dpi) draws uniform in grey and gandi in red, gandi's 95% CI
    band (alpha 0.2, on top) across the whole episode axis."""
    rgb = imread(png)[..., :3]
    assert rgb.shape == (432, 600, 3)
    white = np.all(rgb > 0.99, axis=-1)
    assert 0.2 < white.mean() < 0.9  # a white background with something drawn on it
    for colour in ("0.4", "tab:red"):  # the lines in the plot and the legend, drawn opaque
        assert np.sum(np.all(np.abs(rgb - to_rgb(colour)) < 0.03, axis=-1)) >= 20, colour
    red, green, blue = rgb[..., 0], rgb[..., 1], rgb[..., 2]
    reddish = (red - green > 0.1) & (red - blue > 0.1)  # the band over white or over uniform's grey band
    assert reddish.sum() > 5000 and np.any(reddish, axis=0).sum() > 0.6 * rgb.shape[1]


def test_a_failed_job_leaves_the_others_and_is_named_by_the_report(tmp_path, capsys):
    sweep = tmp_path / "sweep"
    proc = gandi_cli(
        "--multirun",
        f"hydra.sweep.dir={sweep}",
        f"collect.cache_dir={tmp_path / 'cache'}",
        "model=gan",
        "train.episodes=2,-1",
        *TINY,
        cwd=ROOT,
        check=False,
    )
    assert proc.returncode != 0 and "train.episodes" in proc.stderr
    finished = [json.loads(p.read_text()) for p in sweep.glob("*/results.json")]
    assert [r["episodes"] for r in finished] == [2]
    status, printed = _report(sweep, capsys)
    assert status == 0, printed
    assert "train.episodes=-1" in printed
    with open(sweep / "results.csv") as f:
        assert [r["episodes"] for r in csv.DictReader(f)] == ["2"]


def _script(path: Path, args: list[str], monkeypatch, capsys) -> tuple[str, dict[str, Any]]:
    """``python <path> <args>`` run in this process as ``__main__`` (the sweep is the command line
    under test here): what it printed, and its module's namespace."""
    monkeypatch.setattr(sys, "argv", [str(path), *args])
    capsys.readouterr()
    namespace = runpy.run_path(str(path), run_name="__main__")
    return capsys.readouterr().out, namespace


def test_a_sweep_of_seed_batches_reports_every_seed(tmp_path, capsys, monkeypatch):
    sweep = tmp_path / "sweep"
    gandi_cli(
        "--multirun",
        f"hydra.sweep.dir={sweep}",
        f"collect.cache_dir={tmp_path / 'cache'}",
        "model=uniform,gan",
        "train.episodes=2",
        "train.seeds=[0,1]",
        *TINY,
        cwd=ROOT,
    )
    status, printed = _report(sweep, capsys)
    assert status == 0, printed
    with open(sweep / "results.csv") as f:
        rows = list(csv.DictReader(f))
    assert sorted((r["model"], r["seed"]) for r in rows) == [
        ("gan", "0"),
        ("gan", "1"),
        ("uniform", "0"),
        ("uniform", "1"),
    ]
    assert all(r["job"].endswith(f"/seed{r['seed']}") for r in rows)
    gan_log = next(sweep.glob("*gan*/main.log")).read_text()
    assert "training seeds 0, 1 as one batch" in gan_log
    # the time split: the two seeds' batched training counted once
    printed, sweep_cost = _script(ROOT / "benchmarks" / "sweep_cost.py", [str(sweep)], monkeypatch, capsys)
    lines = {line.split()[0] for line in printed.splitlines()[1:] if line.strip()}
    assert {"collect", "targets", "train", "selection", "evaluation", "all", "wall"} <= lines
    totals, runs, untimed = sweep_cost["stage_totals"](sweep)
    gan = [json.loads(p.read_text()) for p in sweep.glob("*gan*/seed*/results.json")]
    assert gan[0]["training"]["trained_with_seeds"] == [0, 1] and (runs, untimed) == (4, 0)
    assert totals["train"] == max(r["stage_seconds"]["train"] for r in gan)  # counted once, not per seed
    assert totals["selection"] == sum(r["stage_seconds"]["selection"] for r in gan)
