"""Bin packing through the CLI: the uniform sampler evaluated on held-out instances, and a
learned sampler collected, trained and evaluated, with pybullet really checking placements."""

from __future__ import annotations

import json

import pytest
from helpers.cli import PIPELINE_BUDGET, ROOT, gandi_cli

from gandi.run.job import run

KEYS = {
    "domain",
    "model",
    "episodes",
    "seed",
    "success_rate",
    "ci95_low",
    "ci95_high",
    "repetitions",
    "budget",
    "mean_planning_seconds",
    "mean_expansions",
}


def test_uniform_sampler_success_rate_on_held_out_instances(tmp_path):
    gandi_cli(
        f"hydra.run.dir={tmp_path}",
        f"collect.cache_dir={tmp_path / 'cache'}",
        "domain=bin_packing",
        "model=uniform",
        "eval.repetitions=8",
        cwd=ROOT,
    )
    r = json.loads((tmp_path / "results.json").read_text())
    assert KEYS <= set(r) and r["repetitions"] == 8 and r["model"] == "uniform"
    assert r["ci95_low"] <= r["success_rate"] <= r["ci95_high"]
    assert r["budget"]["max_samples"] > 0


@pytest.mark.parametrize("model", ["gan", "gandi"])
def test_learned_sampler_collects_trains_and_evaluates(tmp_path, model, compose_cfg):
    cache = tmp_path / "cache"
    args = [
        f"collect.cache_dir={cache}",
        "domain=bin_packing",
        f"model={model}",
        "train.episodes=3",
        "train.max_epochs=2",
        "eval.repetitions=4",
        "eval.select_trials=2",
        "train.histograms=false",
        PIPELINE_BUDGET,
        *(["model.importance.max_epochs=50", "model.family=gan"] if model == "gandi" else []),  # the paper's GANDI
    ]
    gandi_cli(f"hydra.run.dir={tmp_path / 'run'}", *args, cwd=ROOT)
    r = json.loads((tmp_path / "run" / "results.json").read_text())
    assert KEYS <= set(r) and r["episodes"] == 3 and r["experience"]["episodes"] == 3
    assert r["training"]["n_on_target"] >= 3 * 5  # 5-8 placements per solved episode
    assert r["training"]["n_off_target"] > 0  # the backtracking search keeps what it gave up on
    if model == "gandi":
        pool = r["training"]["n_on_target"] + r["training"]["n_off_target"]
        assert 1 <= r["training"]["w_hat_ess"] <= pool and 1 <= r["training"]["bootstrap_unique"] <= pool
    (key_dir,) = (cache / "bin_packing").iterdir()
    manifest = json.loads((key_dir / "manifest.json").read_text())
    assert len(manifest["episodes"]) == 3 and all(e["seed"] < 1_000_000 for e in manifest["episodes"])
    assert sorted(p.name for p in key_dir.glob("episode_*.npz")) == sorted(e["file"] for e in manifest["episodes"])
    before = snapshot(cache)
    # a second run (in-process: the command line is the first's) reuses the cache: no search
    # recorded, no file written, the same training data
    again = run(compose_cfg(*args), tmp_path / "again")
    assert snapshot(cache) == before
    assert (
        again["experience"]
        == r["experience"]
        == {
            "cache": str(key_dir),
            "episodes": 3,
            "n_draws": sum(e["n_draws"] for e in manifest["episodes"]),
            "failed_searches": len(manifest["failed_seeds"]),
            "seed_start": 0,
            "shared_across_seeds": False,
            "episode_seeds": [e["seed"] for e in manifest["episodes"]],
        }
    )
    assert (again["training"]["n_on_target"], again["training"]["n_off_target"]) == (
        r["training"]["n_on_target"],
        r["training"]["n_off_target"],
    )


def snapshot(folder) -> dict[str, tuple[int, bytes]]:
    """Every data file under ``folder`` (not the lock files) with its mtime and contents."""
    return {
        str(p.relative_to(folder)): (p.stat().st_mtime_ns, p.read_bytes())
        for p in sorted(folder.rglob("*"))
        if p.is_file() and p.name != ".lock"
    }
