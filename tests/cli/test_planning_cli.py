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
        *(["model.importance.max_epochs=50"] if model == "gandi" else []),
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


def test_collect_stage_only_collects(compose_cfg, tmp_path):
    from gandi.run.job import run

    cfg = compose_cfg(
        "domain=bin_packing", "stage=collect", "train.episodes=2", f"collect.cache_dir={tmp_path / 'cache'}"
    )
    r = run(cfg, tmp_path / "run")
    assert r["experience"]["episodes"] == 2 and "success_rate" not in r
    assert not (tmp_path / "run" / "checkpoints").exists()
    assert len(list((tmp_path / "cache").glob("bin_packing/*/episode_*.npz"))) == 2


def test_train_stage_trains_without_selection_or_evaluation(compose_cfg, tmp_path):
    from gandi.run.job import run

    cfg = compose_cfg(
        "domain=bin_packing",
        "model=gan",
        "stage=train",
        "train.episodes=2",
        "train.max_epochs=3",
        "train.histograms=false",
        f"collect.cache_dir={tmp_path / 'cache'}",
    )
    r = run(cfg, tmp_path / "run")
    assert r["training"]["epochs"] == 3 and "success_rate" not in r and "chosen_epoch" not in r
    assert (tmp_path / "run" / "checkpoints" / "epoch_003.pt").is_file()
    assert len(r["training"]["spread_share"]) == 2 and all(v > 0 for v in r["training"]["spread_share"])


def test_uniform_mix_runs_and_is_recorded_with_the_coverage(tmp_path, compose_cfg):
    # in this process: the command line is the tests' above, this one is about what a mixed sampler records
    args = [
        f"collect.cache_dir={tmp_path / 'cache'}",
        "domain=bin_packing",
        "model=gandi",
        "train.episodes=2",
        "train.max_epochs=2",
        "eval.repetitions=4",
        "eval.select_trials=2",
        "train.histograms=false",
        "planner.budget.max_samples=300",
        "eval.compare_uniform=false",
    ]
    run(compose_cfg(*args, "eval.uniform_mix=0.5"), tmp_path / "mixed")
    r = json.loads((tmp_path / "mixed" / "results.json").read_text())
    assert r["uniform_mix"] == 0.5 and 0 < r["feasible_share"] <= 1
    assert r["feasible_share_by_depth"]["0"] > 0 and set(r["feasible_share_by_depth"]) >= {"0", "1"}
    assert r["failed_budget_infeasible"] is None or 0 <= r["failed_budget_infeasible"] <= 1
