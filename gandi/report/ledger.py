"""The final range's ledger: each claim settled on instances 8,000,000+, once, by a rule
committed before its runs (``docs/results/final_ledger.csv``).

A row is one claim in one unit: the sampler against its baseline in a domain (uniform, on the
runs' own paired searches, or another learned sampler's kept runs of the same datasets, as
``gandi-report --against`` pairs them), the rule's commit, the kept runs it rests on
(``gandi.report.run_files``: ``docs/results/runs/<run id>/``), their launch commits, the paired
difference with its clustered interval, and the verdict. Rows are made from the kept runs and
nothing else (``ledger_rows``), and ``ledger_problems`` makes them again to check that none is
stale, that each rule commit is an ancestor of its runs' launch commits and is the one they
were launched under, that the runs are on the final range, and that no claim is settled twice.
``rule_problems`` checks any results CSV the same way: each row's rule commit must be an
ancestor of its launch commit.
"""

from __future__ import annotations

import argparse
import csv
import json
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from gandi.config.seed_ranges import FINAL_RANGE_START
from gandi.core.git import is_ancestor
from gandi.core.io import atomic_write_text
from gandi.plan.outcomes import TRIALS_FILE, read_outcomes
from gandi.report.paired import (
    PairedCell,
    PairedRun,
    dataset_label,
    paired_against,
    paired_cells,
    paired_runs,
    sampler_label,
)
from gandi.report.run_files import RESULTS_FILE
from gandi.report.sweep_results import ReportError, csv_text

CELL_KEYS = ("datasets", "pairs", "difference", "difference_low", "difference_high", "interval", "censored_share")
LEDGER_COLUMNS = (
    "claim",
    "domain",
    "sampler",
    "baseline",
    "episodes",
    "unit",
    "rule_commit",
    "runs",
    "baseline_runs",
    "run_commits",
    *CELL_KEYS,
    "verdict",
)


def _results(runs_root: Path, run: str) -> dict[str, Any]:
    path = runs_root / run / RESULTS_FILE
    if not path.is_file():
        raise ReportError(f"{path}: no kept run of that id (gandi-report --keep-runs)")
    return json.loads(path.read_text())


def ledger_rows(
    claim: str, runs_root: Path, runs: Sequence[str], baseline_runs: Sequence[str] = ()
) -> list[dict[str, Any]]:
    """The claim's rows, one per unit, from the kept runs ``runs`` (their ids under ``runs_root``),
    against uniform or, given ``baseline_runs``, against those runs of one other sampler, each run
    paired with the baseline run of its dataset: they must be one cell (domain, sampler,
    episodes) under one rule commit."""
    cells, baseline = _cells(runs_root, runs, baseline_runs)
    if len(cells) != 1:
        raise ReportError(f"{claim!r}: its runs make {len(cells)} cells (domain, sampler, episodes), not one")
    every = [*runs, *baseline_runs]
    provenances = [_results(runs_root, run).get("provenance") or {} for run in every]
    rules = {p.get("rule_commit") for p in provenances}
    if len(rules) != 1 or None in rules:
        raise ReportError(f"{claim!r}: its runs must share one rule commit (got {sorted(map(str, rules))})")
    rule = rules.pop()
    out = []
    for cell in next(iter(cells.values())):
        row = cell.row()
        out.append(
            {
                "claim": claim,
                "domain": row["domain"],
                "sampler": row["sampler"],
                "baseline": baseline,
                "episodes": row["episodes"],
                "unit": row["unit"],
                "rule_commit": rule,
                "runs": " ".join(runs),
                "baseline_runs": " ".join(baseline_runs),
                "run_commits": " ".join(str(p.get("commit")) for p in provenances),
                **{k: row[k] for k in CELL_KEYS},
                "verdict": row["verdict"],
            }
        )
    return out


def _cells(
    runs_root: Path, runs: Sequence[str], baseline_runs: Sequence[str]
) -> tuple[dict[tuple[Any, ...], list[PairedCell]], str]:
    """The kept runs' paired cells, by (domain, sampler, episodes), and the baseline's label."""
    if baseline_runs:
        pairs, baseline = _against(runs_root, runs, baseline_runs)
    else:
        pairs, baseline = (
            [pair for run in runs for pair in paired_runs(runs_root / run, _results(runs_root, run))],
            "uniform",
        )
    grouped: dict[tuple[Any, ...], list[PairedCell]] = {}
    for cell in paired_cells(pairs):
        grouped.setdefault(cell.key[:3], []).append(cell)
    return grouped, baseline


def _against(runs_root: Path, runs: Sequence[str], baseline_runs: Sequence[str]) -> tuple[list[PairedRun], str]:
    """Each run's pairs against the baseline run of its domain, episodes and dataset."""

    def cell(results: dict[str, Any]) -> tuple[Any, ...]:
        return results["domain"], results.get("episodes"), dataset_label(results)

    baselines: dict[tuple[Any, ...], tuple[str, dict[str, Any]]] = {}
    for run in baseline_runs:
        results = _results(runs_root, run)
        if cell(results) in baselines:
            raise ReportError(f"baseline runs {baselines[cell(results)][0]} and {run} are of the same dataset")
        baselines[cell(results)] = run, results
    labels = {sampler_label(results) for _, results in baselines.values()}
    if len(labels) != 1:
        raise ReportError(f"baseline runs must be of one sampler (got {sorted(labels)})")
    pairs = []
    for run in runs:
        results = _results(runs_root, run)
        if cell(results) not in baselines:
            raise ReportError(f"run {run}: no baseline run of its dataset {cell(results)}")
        base, base_results = baselines[cell(results)]
        found = paired_against(runs_root / run, results, "", runs_root / base, base_results)
        if not found:
            raise ReportError(f"run {run}: no searches paired with baseline run {base}")
        pairs += found
    return pairs, labels.pop()


def read_ledger(path: Path) -> list[dict[str, str]]:
    with open(path, newline="") as f:
        reader = csv.DictReader(f)
        if tuple(reader.fieldnames or ()) != LEDGER_COLUMNS:
            raise ReportError(f"{path}: its columns are not the ledger's ({', '.join(LEDGER_COLUMNS)})")
        return list(reader)


ROUNDING = 2e-4  # numbers are written to 4 places; another machine's last bits may round the other way


def same_cell(made: str | None, written: str) -> bool:
    """Whether a ledger cell made again equals the written one: numbers within ``ROUNDING``."""
    if made == written:
        return True
    try:
        return made is not None and abs(float(made) - float(written)) <= ROUNDING
    except ValueError:
        return False


def ledger_problems(path: Path, runs_root: Path) -> list[str]:
    """What is wrong with the ledger at ``path``: each problem names its claim."""
    problems: list[str] = []
    rows = read_ledger(path)
    seen: set[tuple[str, str]] = set()
    for row in rows:
        claim, key = row["claim"], (row["claim"], row["unit"])
        if key in seen:
            problems.append(f"{claim!r} ({row['unit']}): settled twice")
        seen.add(key)
        runs, baseline_runs = row["runs"].split(), row["baseline_runs"].split()
        try:
            fresh = {r["unit"]: r for r in ledger_rows(claim, runs_root, runs, baseline_runs)}
        except ReportError as e:
            problems.append(str(e))
            continue
        made = {k: "" if v is None else str(v) for k, v in fresh.get(row["unit"], {}).items()}
        stale = [k for k in LEDGER_COLUMNS if not same_cell(made.get(k), row[k])]
        if stale:
            problems.append(f"{claim!r} ({row['unit']}): stale in {', '.join(stale)}; its runs give {made}")
        for run, commit in zip([*runs, *baseline_runs], row["run_commits"].split()):
            if not is_ancestor(row["rule_commit"], commit):
                problems.append(f"{claim!r}: rule {row['rule_commit']} is not an ancestor of run {run}'s commit")
            first = min(o.instance for o in read_outcomes(runs_root / run / TRIALS_FILE))
            if first < FINAL_RANGE_START:
                problems.append(f"{claim!r}: run {run} planned instance {first}, below the final range")
    return problems


def rule_problems(path: Path) -> list[str]:
    """The rows of the CSV at ``path`` whose ``rule_commit`` is not an ancestor of their launch
    ``commit``; none where the file has no such columns."""
    with open(path, newline="") as f:
        reader = csv.DictReader(f)
        if not {"rule_commit", "commit"} <= set(reader.fieldnames or ()):
            return []
        rows = list(reader)
    return [
        f"{path}:{i + 2}: rule {r['rule_commit']} is not an ancestor of the launch commit {r['commit']}"
        for i, r in enumerate(rows)
        if r["rule_commit"] and not is_ancestor(r["rule_commit"], r["commit"])
    ]


def append_claim(
    path: Path, claim: str, runs_root: Path, runs: Sequence[str], baseline_runs: Sequence[str] = ()
) -> list[dict[str, Any]]:
    """Add the claim's rows (``ledger_rows``) to the ledger at ``path``; a claim already in it is refused."""
    rows = read_ledger(path) if path.is_file() else []
    if any(r["claim"] == claim for r in rows):
        raise ReportError(f"{path}: {claim!r} is settled already; the final range settles a claim once")
    new = ledger_rows(claim, runs_root, runs, baseline_runs)
    atomic_write_text(path, csv_text([*rows, *new], LEDGER_COLUMNS))
    return new


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m gandi.report.ledger --claim TEXT RUN_ID... [--against RUN_ID...]``: settle a
    claim in the ledger, against uniform or against the kept runs given to --against."""
    parser = argparse.ArgumentParser(prog="python -m gandi.report.ledger", description=main.__doc__)
    parser.add_argument("runs", nargs="+", metavar="RUN_ID", help="kept runs (gandi-report --keep-runs)")
    parser.add_argument("--claim", required=True, help="the claim, as its rule in docs/ words it")
    parser.add_argument(
        "--against", nargs="+", default=[], metavar="RUN_ID", help="the baseline's kept runs, one per dataset"
    )
    parser.add_argument("--ledger", type=Path, default=Path("docs/results/final_ledger.csv"))
    parser.add_argument("--runs-root", type=Path, default=Path("docs/results/runs"))
    args = parser.parse_args(argv)
    try:
        rows = append_claim(args.ledger, args.claim, args.runs_root, args.runs, args.against)
    except (ReportError, OSError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 1
    print(
        "\n".join(
            f"{r['unit']}: {r['difference']:+.3f} [{r['difference_low']:+.3f}, {r['difference_high']:+.3f}] "
            f"{r['verdict']}"
            for r in rows
        )
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
