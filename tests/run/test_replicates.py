"""A replicate is a dataset and a net: each training seed collects its own episodes, every
evaluation keeps its searches (trials.csv) and its provenance, and the report pairs them."""

from __future__ import annotations

import csv
import json
import re
from pathlib import Path

import numpy as np
import pytest
from helpers.cli import PIPELINE_BUDGET
from omegaconf import OmegaConf

from gandi.config.groups import CollectSettings
from gandi.core.errors import ConfigError
from gandi.core.rng import Streams
from gandi.report.command import main as report_main
from gandi.run.job import run
from gandi.run.resume import changed_keys


def plain(cfg):
    return OmegaConf.to_container(cfg, resolve=True)


SIR = (
    "domain=bin_packing",
    "model=sir",
    "train.episodes=2",
    "model.importance.max_epochs=30",
    "eval.repetitions=3",
    "eval.planner_seeds=2",
    "train.histograms=false",
    PIPELINE_BUDGET,
)


def _results(folder: Path) -> dict:
    return json.loads((folder / "results.json").read_text())


def _trials(folder: Path) -> list[dict[str, str]]:
    with open(folder / "trials.csv", newline="") as f:
        return list(csv.DictReader(f))


@pytest.fixture(scope="module")
def two_seeds(tmp_path_factory, request) -> Path:
    """One train.seeds=[0,1] sir job on bin packing, and the same with shared episodes."""
    from hydra import compose, initialize_config_dir

    from gandi.config.schema import register_schema

    register_schema()
    root = tmp_path_factory.mktemp("replicates")
    conf = Path(__file__).resolve().parents[2] / "conf"
    for name, extra in (("own", ()), ("shared", ("collect.shared_across_seeds=true",))):
        overrides = [*SIR, "train.seeds=[0,1]", f"collect.cache_dir={root / 'cache'}", *extra]
        with initialize_config_dir(config_dir=str(conf), version_base="1.3"):
            run(compose("config", overrides=overrides), root / name)
    return root


def test_each_training_seed_learns_from_its_own_episodes(two_seeds):
    own = [_results(two_seeds / "own" / f"seed{s}")["experience"] for s in (0, 1)]
    assert [e["seed_start"] for e in own] == [0, 10_000]
    assert all(0 <= s < 10_000 for s in own[0]["episode_seeds"])
    assert all(10_000 <= s < 20_000 for s in own[1]["episode_seeds"])
    assert own[0]["cache"] != own[1]["cache"] and not own[1]["shared_across_seeds"]
    shared = [_results(two_seeds / "shared" / f"seed{s}")["experience"] for s in (0, 1)]
    assert [e["seed_start"] for e in shared] == [0, 0] and shared[0]["episode_seeds"] == shared[1]["episode_seeds"]
    assert shared[0]["episode_seeds"] == own[0]["episode_seeds"]  # seed 0 is the same dataset either way


def test_every_search_is_kept_with_its_pair_and_the_result_names_its_commit(two_seeds):
    folder = two_seeds / "own" / "seed1"
    results, rows = _results(folder), _trials(folder)
    assert results["trials_file"] == "trials.csv" and results["planner_seeds"] == 2
    assert results["repetitions"] == 6 and results["instances"] == 3
    by_sampler = {
        s: {(r["run_seed"], r["instance"], r["repeat"]) for r in rows if r["sampler"] == s} for s in ("sir", "uniform")
    }
    assert by_sampler["sir"] == by_sampler["uniform"] and len(by_sampler["sir"]) == 6
    assert {r["repeat"] for r in rows} == {"0", "1"} and {r["run_seed"] for r in rows} == {"1"}
    sir = [r for r in rows if r["sampler"] == "sir"]
    assert sum(int(r["success"]) for r in sir) / len(sir) == results["success_rate"]
    for r in rows:  # a success records the least budget that still succeeds, a failure none
        assert (r["needed_samples"] != "") == (r["success"] == "1")
        if r["success"] == "1":
            assert 0 < int(r["needed_samples"]) <= int(r["sampled_actions"])
    for r in rows:  # each search's CPU time, what stopped it, and its place in its interleaved pair
        assert float(r["cpu_seconds"]) > 0 and r["stop"] in ("goal", "max_samples", "empty_queue")
    orders = {(r["instance"], r["repeat"]): {} for r in rows}
    for r in rows:
        orders[r["instance"], r["repeat"]][r["sampler"]] = r["order"]
    assert all(sorted(pair.values()) == ["0", "1"] for pair in orders.values())
    assert [pair["sir"] for _, pair in sorted(orders.items())] == ["0", "1"] * 3  # sir goes first every other pair
    provenance = results["provenance"]
    assert re.fullmatch(r"[0-9a-f]{40}", provenance["commit"]) and isinstance(provenance["dirty"], bool)
    assert provenance["cpu"] and provenance["torch_cpu_capability"] and provenance["launched_at"]
    assert json.loads((folder / "provenance.json").read_text()) == provenance  # written at launch


def test_the_report_joins_folders_and_pairs_each_dataset_with_uniform(two_seeds, tmp_path):
    out = tmp_path / "report"
    assert report_main([str(two_seeds / "own"), str(two_seeds / "shared" / "seed1"), "--out", str(out)]) == 0
    with open(out / "results.csv", newline="") as f:
        jobs = {r["job"] for r in csv.DictReader(f)}
    assert jobs == {"own/seed0", "own/seed1", "shared/seed1"}
    with open(out / "paired.csv", newline="") as f:
        cells = {r["unit"]: r for r in csv.DictReader(f)}
    assert set(cells) == {"samples", "checks", "seconds", "wall_seconds"}
    assert all(c["censored_share"] == "0.0" and c["interval"] and c["verdict"] for c in cells.values())
    assert cells["samples"]["budget_rule"] == "direct" and cells["checks"]["budget_rule"] != "direct"
    samples = cells["samples"]
    assert (samples["sampler"], samples["datasets"], samples["runs"], samples["pairs"]) == ("sir/state", "2", "3", "18")
    assert samples["dataset_ids"].split() == ["0", "0", "10000"]  # shared seed 1 learned from seed 0's dataset
    rates = [float(x) for x in samples["rates"].split()]
    assert float(samples["mean_rate"]) == pytest.approx(np.mean(rates), abs=0.006)  # rates shown to 2 places
    assert float(samples["difference_low"]) <= float(samples["difference"]) <= float(samples["difference_high"])
    assert "sir/state" in (out / "paired.txt").read_text()
    with open(out / "paired_runs.csv", newline="") as f:
        runs = [r for r in csv.DictReader(f) if r["unit"] == "samples"]
    assert sorted(r["dataset"] for r in runs) == ["0", "0", "10000"] and all(r["pairs"] == "6" for r in runs)
    assert all(re.fullmatch(r"[0-9a-f]{40}", r["commit"]) and r["dirty"] in ("True", "False") for r in runs)
    assert all(r["cpu"] and r["budget_rule"] == "direct" and r["budget"] == "500.0" for r in runs)


def test_several_folders_need_out(two_seeds, capsys):
    with pytest.raises(SystemExit):
        report_main([str(two_seeds / "own"), str(two_seeds / "shared")])
    assert "--out" in capsys.readouterr().err


def test_a_finished_run_from_before_the_experience_keys_keeps_its_convention(compose_cfg):
    """A config written before collect.seed_stride existed shared its episodes: it stays the
    finished run of seed 0, and is not taken for seed 1's run with its own episodes."""
    for seed, changed in ((0, []), (1, ["collect.first_seed"])):
        current = plain(compose_cfg("domain=bin_packing", f"seed={seed}"))
        old = {
            **current,
            "collect": {k: v for k, v in current["collect"].items() if k not in ("seed_stride", "shared_across_seeds")},
        }
        assert changed_keys(old, current) == changed
        shared = plain(compose_cfg("domain=bin_packing", f"seed={seed}", "collect.shared_across_seeds=true"))
        assert changed_keys(old, shared) == []


def test_collection_stays_in_its_seeds_range(compose_cfg, tmp_path):
    cfg = compose_cfg(*SIR, "seed=2", "collect.seed_stride=2", f"collect.cache_dir={tmp_path}", "train.episodes=3")
    with pytest.raises(RuntimeError, match=r"\[4, 6\) \(collect.seed_stride\)"):
        run(cfg, tmp_path / "run")
    assert CollectSettings(seed_start=7, seed_stride=5).first_seed(3) == 22
    assert CollectSettings(seed_start=7, shared_across_seeds=True).first_seed(3) == 7


def test_a_seed_range_that_starts_among_the_held_out_instances_is_refused_before_collecting(compose_cfg, tmp_path):
    cfg = compose_cfg(*SIR, "seed=100", f"collect.cache_dir={tmp_path}")  # 100 x 10,000 = eval.seed_start
    with pytest.raises(ConfigError, match="overlap"):
        run(cfg, tmp_path / "run")
    assert not list(tmp_path.glob("bin_packing/*/episode_*.npz"))


def test_the_first_planner_stream_is_the_one_evaluations_always_had():
    first = Streams(4).planner(9).random(3)
    assert np.array_equal(first, np.random.default_rng([4, 9]).random(3))
    assert np.array_equal(Streams(4).planner(9, 0).random(3), first)
    assert not np.array_equal(Streams(4).planner(9, 1).random(3), first)


def test_a_run_on_the_final_range_without_a_rule_commit_is_refused_before_it_starts(compose_cfg, tmp_path):
    cfg = compose_cfg(*SIR, "eval.seed_start=8000000", f"collect.cache_dir={tmp_path / 'cache'}")
    with pytest.raises(ConfigError, match=r"^rule_commit: eval.seed_start reaches the final range"):
        run(cfg, tmp_path / "run")
    assert not (tmp_path / "run").exists() and not (tmp_path / "cache").exists()
