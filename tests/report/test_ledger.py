"""Rules before runs, checked: the final range's ledger is made from kept runs and refuses a
stale row, a claim settled twice, a rule that does not precede its runs and a run below the
final range; every results CSV's rule commits precede their launch commits."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from gandi.core.git import full_commit
from gandi.plan.outcomes import rows_text
from gandi.report.ledger import LEDGER_COLUMNS, ledger_problems, ledger_rows, read_ledger, rule_problems
from gandi.report.run_files import keep_run, run_id
from gandi.report.sweep_results import ReportError, csv_text

DOCS_RESULTS = Path(__file__).resolve().parents[2] / "docs" / "results"
HEAD, PARENT = full_commit("HEAD"), full_commit("HEAD~1")


def _run_folder(
    root: Path, seed: int, rule: str | None, commit: str | None, first: int = 8_000_000, model: str = "sir"
) -> Path:
    """A finished run of 20 instances from ``first``, 2 planner streams each, kept as
    ``gandi-report --keep-runs`` keeps it: sir solves every search, another model every third
    instance, uniform every other instance."""
    folder = root / "outputs" / f"{seed}_bin_packing_{model}_seed{seed}"
    (folder / ".hydra").mkdir(parents=True)
    rows = [
        {"sampler": sampler, "run_seed": seed, "instance": first + n, "repeat": r, "success": int(solved),
         "sampled_actions": 10, "checks": 5, "seconds": 0.1, "cpu_seconds": 0.1, "expansions": 3,
         "needed_samples": 9 if solved else None, "needed_checks": 4 if solved else None,
         "stop": "goal" if solved else "max_samples", "order": int(sampler == "uniform") ^ r}
        for n in range(20) for r in range(2)
        for sampler, solved in ((model, model == "sir" or n % 3 == 0), ("uniform", n % 2 == 0))
    ]  # fmt: skip
    (folder / "trials.csv").write_text(rows_text(rows))
    provenance = {"launched_at": f"2026-12-24T10:0{seed}:00+00:00", "commit": commit, "dirty": False,
                  "cpu": "test", "rule_commit": rule}  # fmt: skip
    results = {"domain": "bin_packing", "model": model, "episodes": 20, "context": "state", "seed": seed,
               "experience": {"seed_start": seed * 10_000}, "provenance": provenance,
               "budget": {"max_samples": 10}}  # fmt: skip
    (folder / "results.json").write_text(json.dumps(results))
    keep_run(folder, results, root / "runs")
    return folder


def _ledger(tmp_path: Path, rows: list[dict]) -> Path:
    path = tmp_path / "final_ledger.csv"
    path.write_text(csv_text(rows, LEDGER_COLUMNS))
    return path


def test_the_committed_ledger_is_current_and_its_rules_precede_its_runs():
    assert ledger_problems(DOCS_RESULTS / "final_ledger.csv", DOCS_RESULTS / "runs") == []


def test_every_results_csvs_rule_commits_precede_their_launch_commits():
    assert [p for path in sorted(DOCS_RESULTS.rglob("*.csv")) for p in rule_problems(path)] == []


def test_a_ledger_row_is_made_from_kept_runs_and_checked_again(tmp_path):
    assert HEAD is not None and PARENT is not None
    folders = [_run_folder(tmp_path, seed, PARENT, HEAD) for seed in (0, 1)]
    runs = [run_id(f, json.loads((f / "results.json").read_text())) for f in folders]
    rows = ledger_rows("sir ahead of uniform in bin packing", tmp_path / "runs", runs)
    assert [r["unit"] for r in rows] == ["samples", "checks", "seconds", "wall_seconds"]
    samples = rows[0]
    assert (samples["difference"], samples["verdict"], samples["rule_commit"]) == (0.5, "ahead", PARENT)
    assert (samples["baseline"], samples["baseline_runs"]) == ("uniform", "")
    assert samples["run_commits"] == f"{HEAD} {HEAD}" and samples["pairs"] == 80
    good = _ledger(tmp_path, rows)
    assert ledger_problems(good, tmp_path / "runs") == []
    assert len(read_ledger(good)) == 4

    stale = _ledger(tmp_path, [{**rows[0], "difference": 0.6}, *rows[1:]])
    assert ledger_problems(stale, tmp_path / "runs") == [
        f"'sir ahead of uniform in bin packing' (samples): stale in difference; its runs give "
        f"{ {k: '' if v is None else str(v) for k, v in rows[0].items()} }"
    ]
    twice = _ledger(tmp_path, [*rows, rows[0]])
    assert "'sir ahead of uniform in bin packing' (samples): settled twice" in ledger_problems(twice, tmp_path / "runs")


def test_a_claim_against_another_samplers_runs_pairs_each_dataset_with_its_own(tmp_path):
    assert HEAD is not None and PARENT is not None
    ids = {}
    for model in ("sir", "gan"):
        for seed in (0, 1):
            folder = _run_folder(tmp_path, seed, PARENT, HEAD, model=model)
            ids[model, seed] = run_id(folder, json.loads((folder / "results.json").read_text()))
    sir, gan = [ids["sir", s] for s in (0, 1)], [ids["gan", s] for s in (0, 1)]
    rows = ledger_rows("sir ahead of the gan", tmp_path / "runs", sir, gan)
    samples = rows[0]
    # sir solves all 20 instances, the gan 7 of them (every third): a difference of 13/20
    assert (samples["baseline"], samples["difference"], samples["verdict"]) == ("gan/state", 0.65, "ahead")
    assert samples["baseline_runs"] == " ".join(gan) and len(samples["run_commits"].split()) == 4
    assert ledger_problems(_ledger(tmp_path, rows), tmp_path / "runs") == []
    assert ledger_rows("against uniform", tmp_path / "runs", sir)[0]["difference"] == 0.5
    with pytest.raises(ReportError, match="no baseline run of its dataset"):
        ledger_rows("one short", tmp_path / "runs", sir, gan[:1])
    with pytest.raises(ReportError, match="are of the same dataset"):
        ledger_rows("twice", tmp_path / "runs", sir, [gan[0], gan[0]])


def test_a_rule_after_its_runs_a_run_below_the_final_range_and_mixed_rules_are_refused(tmp_path):
    assert HEAD is not None and PARENT is not None
    late = _run_folder(tmp_path, 0, HEAD, PARENT)  # the rule's commit came after the run's
    low = _run_folder(tmp_path, 1, PARENT, HEAD, first=5_000_000)
    ids = {f: run_id(f, json.loads((f / "results.json").read_text())) for f in (late, low)}
    problems = ledger_problems(
        _ledger(tmp_path, ledger_rows("late", tmp_path / "runs", [ids[late]])), tmp_path / "runs"
    )
    assert problems and all(
        p == f"'late': rule {HEAD} is not an ancestor of run {ids[late]}'s commit" for p in problems
    )
    problems = ledger_problems(_ledger(tmp_path, ledger_rows("low", tmp_path / "runs", [ids[low]])), tmp_path / "runs")
    assert problems and all("planned instance 5000000, below the final range" in p for p in problems)
    with pytest.raises(ReportError, match="must share one rule commit"):
        ledger_rows("mixed", tmp_path / "runs", list(ids.values()))


def test_a_kept_run_is_not_replaced_by_another(tmp_path):
    folder = _run_folder(tmp_path, 0, PARENT, HEAD)
    results = json.loads((folder / "results.json").read_text())
    kept = tmp_path / "runs" / run_id(folder, results)
    assert sorted(p.name for p in kept.iterdir()) == ["results.json", "trials.csv"]
    assert keep_run(folder, results, tmp_path / "runs") == kept  # the same run again: left as it is
    with pytest.raises(ValueError, match="holds another run's results"):
        keep_run(folder, {**results, "episodes": 50}, tmp_path / "runs")


def test_a_csv_row_whose_rule_follows_its_launch_is_named(tmp_path):
    path = tmp_path / "rows.csv"
    path.write_text(f"sampler,commit,rule_commit\nsir,{HEAD},{PARENT}\nsir,{PARENT},{HEAD}\nsir,{HEAD},\n")
    assert rule_problems(path) == [f"{path}:3: rule {HEAD} is not an ancestor of the launch commit {PARENT}"]


def test_a_claim_is_settled_once_through_the_command(tmp_path, capsys):
    from gandi.report.ledger import main

    folder = _run_folder(tmp_path, 0, PARENT, HEAD)
    run = run_id(folder, json.loads((folder / "results.json").read_text()))
    args = ["--ledger", str(tmp_path / "ledger.csv"), "--runs-root", str(tmp_path / "runs"), "--claim", "c", run]
    assert main(args) == 0 and "samples: +0.500" in capsys.readouterr().out
    assert main(args) == 1 and "'c' is settled already" in capsys.readouterr().err
    assert len(read_ledger(tmp_path / "ledger.csv")) == 4
