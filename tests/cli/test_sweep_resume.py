"""A sweep relaunched into its own folder is a sweep resumed: finished jobs of the same settings
are skipped (their results returned), unfinished ones resume from last.pt, a job whose
settings changed is refused with the keys named, and overwrite=true reruns."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from helpers.cli import ROOT, gandi_cli

from gandi.run.job import run

# a GAN on 300 p samples: 10 steps an epoch, last.pt after every one, so a kill lands mid-training
TOY_SWEEP = [
    "--multirun",
    "domain=toy_gmm",
    "domain.n_p=300",
    "model=gan",
    "seed=0,1,2",  # two run side by side, the third after one of them
    "train.max_epochs=40",
    "train.last_every_seconds=0",
    "eval.n_samples=300",
    "eval.ratio_points=300",
    "train.histograms=false",
    "train.figure_every=1000",
    "hydra/launcher=joblib",
    "hydra.launcher.n_jobs=2",
]


TIMING_KEYS = ("seconds", "stage_seconds", "train_seconds", "targets_seconds", "steps_per_second", "resumed_from_epoch")


def _untimed(results: dict) -> dict:
    """``results`` without its timings, where training resumed and its launches (provenance)."""
    results = json.loads(json.dumps(results))
    results.pop("provenance")
    for key in TIMING_KEYS:
        results.pop(key, None)
        results["training"].pop(key, None)
    return results


def _results(sweep: Path) -> dict[str, dict]:
    """Each job's results.json without its timings, by job folder."""
    return {path.parent.name: _untimed(json.loads(path.read_text())) for path in sorted(sweep.glob("*/results.json"))}


def _kill_when_some_jobs_are_done(args: list[str], sweep: Path, timeout: float = 240.0) -> None:
    """Launch the sweep in its own process group and SIGKILL the whole group (the joblib
    workers too) once one job has finished and another has a last.pt but no results."""
    proc = subprocess.Popen(
        [sys.executable, "-m", "gandi.main", *args],
        cwd=ROOT,
        start_new_session=True,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    deadline = time.monotonic() + timeout
    try:
        while time.monotonic() < deadline and proc.poll() is None:
            finished = {p.parent for p in sweep.glob("*/results.json")}
            started = {p.parents[1] for p in sweep.glob("*/checkpoints/last.pt")}
            if finished and started - finished:
                break
            time.sleep(0.05)
        assert proc.poll() is None, "the sweep ended before it could be interrupted"
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
        proc.wait()


@pytest.mark.slow
def test_a_killed_joblib_sweep_relaunched_gives_the_results_of_an_uninterrupted_one(tmp_path, compose_cfg):
    killed = tmp_path / "killed"
    # the uninterrupted runs, each seed's job as the sweep would run it, here in this process
    job = [o for o in TOY_SWEEP if not o.startswith(("--", "hydra", "seed="))]
    whole = {seed: run(compose_cfg(*job, f"seed={seed}"), tmp_path / "whole" / str(seed)) for seed in (0, 1, 2)}
    _kill_when_some_jobs_are_done([*TOY_SWEEP, f"hydra.sweep.dir={killed}"], killed)
    done_before = set(_results(killed))
    assert 1 <= len(done_before) < 3
    resumed = gandi_cli(*TOY_SWEEP, f"hydra.sweep.dir={killed}", cwd=ROOT)
    log = resumed.stdout + resumed.stderr + "".join(p.read_text() for p in killed.glob("*/main.log"))
    assert log.count("finished already with these settings; skipped") >= len(done_before)
    assert "resumed from" in log  # the job killed mid-training went on from its last.pt
    assert {r["seed"]: r for r in _results(killed).values()} == {seed: _untimed(r) for seed, r in whole.items()}


@pytest.mark.slow
def test_a_submitit_local_sweep_relaunched_skips_its_finished_jobs_and_resumes_the_other(tmp_path):
    sweep = tmp_path / "sweep"
    args = [
        "--multirun",
        "domain=toy_gmm",
        "domain.n_p=300",
        "model=gan",
        "seed=0,1",
        "train.max_epochs=3",
        "eval.n_samples=300",
        "eval.ratio_points=300",
        "train.histograms=false",
        "train.figure_every=1000",
        "hydra/launcher=local",
        f"hydra.sweep.dir={sweep}",
    ]
    gandi_cli(*args, cwd=ROOT)
    first = _results(sweep)
    assert len(first) == 2
    kept, unfinished = sorted(sweep.glob("*/results.json"))
    written = kept.stat().st_mtime_ns
    unfinished.unlink()  # as if its job had been killed after its last checkpoint
    gandi_cli(*args, cwd=ROOT)
    assert kept.stat().st_mtime_ns == written  # skipped, not rerun
    assert "finished already with these settings; skipped" in (kept.parent / "main.log").read_text()
    assert "resumed from" in (unfinished.parent / "main.log").read_text()
    assert _results(sweep) == first
    changed = gandi_cli(*args, "eval.n_samples=200", cwd=ROOT, check=False)
    assert changed.returncode != 0 and "differs in: eval.n_samples" in changed.stdout + changed.stderr
