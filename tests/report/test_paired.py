"""Paired comparisons against uniform (gandi.report.paired) on outcomes with known answers."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from gandi.plan.outcomes import Outcome
from gandi.plan.search import Budget
from gandi.report.paired import (
    EqualBudget,
    PairedCell,
    PairedRun,
    clustered_difference,
    equal_budget,
    mcnemar_p,
    paired_differences,
    solved_within,
    verdict,
)


def _run(learned, uniform, dataset="0", streams=1) -> PairedRun:
    n = len(learned)
    return PairedRun(
        "d", "s", 20, dataset, "samples", EqualBudget(100.0, "direct", 0.0), np.array(learned, float),
        np.array(uniform, float), Path("."), np.arange(n) // streams, np.arange(n) % streams,
    )  # fmt: skip


def _outcome(success: bool, checks: int, seconds: float, needed_checks: int | None = None, stop: str | None = None):
    stop = stop or ("goal" if success else "max_samples")
    needed_samples = 90 if success else None
    return Outcome("s", 0, 0, 0, success, 100, checks, seconds, 10, needed_samples, needed_checks, seconds, stop)


def test_mcnemar_is_the_exact_binomial_test_of_the_discordant_pairs():
    assert mcnemar_p(10, 0) == pytest.approx(2 / 2**10)
    assert mcnemar_p(0, 0) == 1.0 and mcnemar_p(3, 3) == 1.0
    assert mcnemar_p(8, 2) == pytest.approx(2 * (1 + 10 + 45) / 2**10)  # P(X <= 2), X ~ Bin(10, 1/2), twice


def test_the_clustered_interval_centres_on_the_mean_difference_and_holds_a_sure_win_fixed():
    always = [_run([1] * 50, [0] * 50, str(i)) for i in range(3)]
    diff, low, high, method = clustered_difference(always)
    assert (diff, low, high) == (1.0, 1.0, 1.0) and method
    rng = np.random.default_rng(0)
    runs = [_run(rng.random(300) < 0.7, rng.random(300) < 0.5, str(i), streams=3) for i in range(5)]
    diff, low, high, _ = clustered_difference(runs)
    assert diff == pytest.approx(np.mean([(r.learned - r.uniform).mean() for r in runs]))
    assert low < diff < high and 0.0 < low  # a real gain of 0.2 over 1500 pairs
    level = [_run(rng.random(300) < 0.5, rng.random(300) < 0.5, str(i), streams=3) for i in range(5)]
    _, low, high, _ = clustered_difference(level)
    assert low < 0.0 < high


def test_the_paired_differences_are_laid_out_by_run_instance_and_planner_stream():
    a, b = _run([1, 0, 1, 1], [0, 0, 1, 0], "0", streams=2), _run([1, 1], [1, 0], "1", streams=2)
    grid = paired_differences([a, b])
    assert grid.shape == (2, 2, 2)
    assert grid[0].tolist() == [[1.0, 0.0], [0.0, 1.0]] and grid[1, 0].tolist() == [0.0, 1.0]
    assert np.isnan(grid[1, 1]).all()  # the second run has no instance 1


def test_a_cell_gives_each_datasets_rate_ratio_test_and_verdict():
    row = PairedCell((_run([1, 1, 0, 0], [1, 0, 0, 0], "0"), _run([1, 1, 1, 0], [0, 1, 1, 0], "10000"))).row()
    assert (row["datasets"], row["runs"], row["pairs"]) == (2, 2, 8)
    assert row["rates"] == "0.50 0.75" and row["uniform_rates"] == "0.25 0.50"
    assert row["median_ratio"] == pytest.approx(1.75) and row["min_ratio"] == pytest.approx(1.5)
    assert row["difference"] == pytest.approx(0.25) and row["dataset_ids"] == "0 10000"
    assert row["interval"] and row["censored_share"] == 0 and row["budget_rule"] == "direct"
    assert row["verdict"] == verdict(row["difference_low"], row["difference_high"], 0.0)


def test_the_verdict_words_follow_the_interval():
    assert verdict(0.01, 0.2, 0.0) == "ahead" and verdict(-0.3, -0.02, 0.0) == "behind"
    assert verdict(-0.04, 0.05, 0.0) == "level" and verdict(-0.06, 0.04, 0.0) == "unresolved"
    assert verdict(0.1, 0.2, 0.01) == "censored"  # an outcome within the budget is unknown


def test_the_equal_budget_is_where_no_failed_search_of_either_sampler_stopped_short():
    learned = [_outcome(True, 40, 0.1, needed_checks=30), _outcome(False, 80, 0.4), _outcome(False, 60, 0.2)]
    uniform = [_outcome(True, 20, 0.1, needed_checks=20), _outcome(False, 100, 0.3)]
    limits = (Budget(max_samples=100), Budget(max_samples=100))
    assert equal_budget(learned, uniform, "checks", limits) == EqualBudget(60.0, "least_failed", 0.0)
    assert equal_budget(learned, uniform, "seconds", limits) == EqualBudget(pytest.approx(0.2), "least_failed", 0.0)
    assert equal_budget(learned, uniform, "samples", limits) == EqualBudget(100.0, "direct", 0.0)
    assert solved_within(learned, "checks", 25).tolist() == [0, 0, 0]  # needed 30 > 25
    assert solved_within(learned, "checks", 30).tolist() == [1, 0, 0]
    # a search whose queue ran empty fails at every budget: it does not lower the budget
    ended = [*learned, _outcome(False, 5, 0.01, stop="empty_queue")]
    assert equal_budget(ended, uniform, "checks", limits) == EqualBudget(60.0, "least_failed", 0.0)
    # both under a checks budget: that budget, and a search the samples stopped short is censored
    checked = (Budget(max_samples=100, max_checks=70), Budget(max_samples=100, max_checks=70))
    assert equal_budget(learned, uniform, "checks", checked) == EqualBudget(70.0, "direct", pytest.approx(1 / 5))
    # files from before searches recorded their stop: every failed search may have stopped short
    old = [Outcome("s", 0, 0, 0, False, 100, 5, 0.01, 10, None, None)]
    assert equal_budget([*learned, *old], uniform, "checks", limits).value == 5.0
    assert equal_budget([learned[0]], [uniform[0]], "checks", limits) == EqualBudget(30.0, "none_failed", 0.0)


def test_the_model_options_set_tell_a_samplers_variants_apart(tmp_path):
    from gandi.report.sweep_report import write_paired
    from gandi.report.sweep_results import FinishedJob

    solves = {"sir": {0, 1, 2, 3}, "uniform": {1, 3}}  # sir solves every instance, uniform every other
    jobs = [
        _job_with_trials(tmp_path, f"{i}_sir", seed, solves, {"model.target_ess": ess})
        for i, (ess, seed) in enumerate([("null", 10), ("0.9", 10), ("0.9", 11)])
    ]
    folder, results = jobs[-1].folder, jobs[-1].results
    jobs.append(FinishedJob(folder, {"model": "sir", "train.seeds": "[12]"}, {**results, "episodes": 10}))
    write_paired(jobs, tmp_path, lambda text: None)
    import csv

    with open(tmp_path / "paired.csv", newline="") as f:
        cells = {(r["sampler"], r["unit"]): r for r in csv.DictReader(f)}
    assert {s for s, _ in cells} == {"sir/state model.target_ess=null", "sir/state model.target_ess=0.9", "sir/state"}
    both = cells["sir/state model.target_ess=0.9", "samples"]
    assert (both["datasets"], both["pairs"], both["difference"]) == ("2", "8", "0.5")
    alone = tmp_path / "alone"  # a folder of one variant keeps its name
    alone.mkdir()
    write_paired(jobs[1:3], alone, lambda text: None)
    with open(alone / "paired.csv", newline="") as f:
        assert {r["sampler"] for r in csv.DictReader(f)} == {"sir/state model.target_ess=0.9"}


def _job_with_trials(tmp_path: Path, name: str, seed: int, solves: dict[str, set[int]], overrides: dict[str, str]):
    """A finished sir run folder whose trials.csv holds four instances, each sampler solving ``solves[sampler]``."""
    from gandi.plan.outcomes import rows_text
    from gandi.report.sweep_results import FinishedJob

    folder = tmp_path / name / f"seed{seed}"
    folder.mkdir(parents=True)
    rows = []
    for sampler, solved_ones in solves.items():
        for n in range(4):
            solved = n in solved_ones
            rows.append(
                {"sampler": sampler, "run_seed": seed, "instance": n, "repeat": 0, "success": int(solved),
                 "sampled_actions": 10, "checks": 5, "seconds": 0.1, "expansions": 3,
                 "needed_samples": 9 if solved else None, "needed_checks": 4 if solved else None}
            )  # fmt: skip
    (folder / "trials.csv").write_text(rows_text(rows))
    results = {"domain": "bin_packing", "model": "sir", "episodes": 20, "context": "state",
               "experience": {"seed_start": seed * 10_000}}  # fmt: skip
    return FinishedJob(folder, {"model": "sir", **overrides, "train.seeds": f"[{seed}]"}, results)


def test_against_pairs_each_sampler_with_another_samplers_run_on_the_same_dataset(tmp_path):
    import csv

    from gandi.report.sweep_report import write_paired
    from gandi.report.sweep_results import ReportError

    uniform = {1, 3}
    jobs = [
        _job_with_trials(tmp_path, f"{i}_sir", seed, {"sir": solves, "uniform": uniform}, {"model.feasibility": flag})
        for i, (flag, seed, solves) in enumerate(
            [("false", 10, {0, 1}), ("true", 10, {0, 1, 2, 3}), ("false", 11, {0}), ("true", 11, {0, 1, 2})]
        )
    ]
    write_paired(jobs, tmp_path, lambda text: None, against="sir/state model.feasibility=false")
    with open(tmp_path / "against.csv", newline="") as f:
        cells = {(r["sampler"], r["unit"]): r for r in csv.DictReader(f)}
    assert {s for s, _ in cells} == {"sir/state model.feasibility=true"}  # the baseline is not paired with itself
    row = cells["sir/state model.feasibility=true", "samples"]
    assert (row["datasets"], row["pairs"], row["rates"], row["uniform_rates"]) == ("2", "8", "1.00 0.75", "0.50 0.25")
    assert row["difference"] == "0.5"
    with open(tmp_path / "against_runs.csv", newline="") as f:
        per_run = [r for r in csv.DictReader(f) if r["unit"] == "samples"]
    assert sorted((r["dataset"], r["wins"], r["losses"]) for r in per_run) == [
        ("100000", "2", "0"),
        ("110000", "2", "0"),
    ]
    with pytest.raises(ReportError, match="--against: no finished run of 'gan'"):
        write_paired(jobs, tmp_path, lambda text: None, against="gan")


def test_run_folders_are_told_apart_by_their_own_hydra_overrides(tmp_path):
    import csv

    from gandi.report.sweep_report import write_report

    uniform = {1, 3}
    folders = []
    for flag, solves in (("false", {0, 1}), ("true", {0, 1, 2, 3})):
        job = _job_with_trials(tmp_path, f"run_{flag}", 0, {"sir": solves, "uniform": uniform}, {})
        folder = job.folder
        (folder / ".hydra").mkdir()
        (folder / ".hydra" / "overrides.yaml").write_text(f"- model=sir\n- model.feasibility={flag}\n")
        results = {**job.results, "seed": 0, "success_rate": len(solves) / 4, "ci95_low": 0.0, "ci95_high": 1.0}
        results["repetitions"] = 4
        (folder / "results.json").write_text(json.dumps(results))
        folders.append(folder)
    write_report(folders, tmp_path / "out", say=lambda text: None, against="sir/state model.feasibility=False")
    with open(tmp_path / "out" / "paired.csv", newline="") as f:
        assert {r["sampler"] for r in csv.DictReader(f)} == {
            "sir/state model.feasibility=False",
            "sir/state model.feasibility=True",
        }
    with open(tmp_path / "out" / "against.csv", newline="") as f:
        assert [(r["sampler"], r["difference"]) for r in csv.DictReader(f) if r["unit"] == "samples"] == [
            ("sir/state model.feasibility=True", "0.5")
        ]


def test_a_samplers_variants_are_its_model_keys_and_the_domains_keys_of_the_samplers_role():
    from gandi.report.sweep_report import is_sampler_option

    assert is_sampler_option("model.feasibility") and is_sampler_option("domain.base_proposal")
    assert not is_sampler_option("domain.budget.max_samples") and not is_sampler_option("domain.n_objects")
    assert not is_sampler_option("train.episodes") and not is_sampler_option("domain.no_such_key")
    assert not is_sampler_option("model.family")  # the sampler's label names it


def test_a_sampler_is_named_by_its_model_family_and_context():
    from gandi.report.paired import sampler_label

    assert sampler_label({"model": "gandi", "family": "gan", "context": "omega"}) == "gandi"
    assert sampler_label({"model": "gandi", "family": "replay", "context": "omega"}) == "gandi-replay"
    assert sampler_label({"model": "gan", "family": "flow", "context": "state"}) == "gan-flow/state"
    assert sampler_label({"model": "sir", "context": "state"}) == "sir/state"
