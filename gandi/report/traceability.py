"""Whether each results table in the docs traces to kept run files.

A table's CSV traces when every run its rows name (a ``run`` column, or the final ledger's
space-separated ``runs``) is kept under ``docs/results/runs/<run id>/``. The tables made before
runs were kept cannot trace: their CSVs are listed, each with why, in
``docs/results/untraced.csv``, and their tables say so under them (``gandi.report.markdown``).
A cited CSV that neither traces nor is listed there is a problem, as is a listed one that traces
or that no page cites.
"""

from __future__ import annotations

import csv
import re
from collections.abc import Iterable
from pathlib import Path

from gandi.report.run_files import RESULTS_FILE

RUNS_ROOT = "docs/results/runs"
UNTRACED = "docs/results/untraced.csv"  # columns: csv, reason
RUN_COLUMNS = ("run", "runs")
CSV_MENTION = re.compile(r"[\w./-]+\.csv")


def cited_csvs(pages: Iterable[Path], root: Path) -> set[str]:
    """The results CSVs (relative to ``root``) that the pages cite, by a table marker or in
    their text, a path read from the page's folder or from ``root``."""
    results = (root / "docs" / "results").resolve()
    cited = set()
    for page in pages:
        for mention in CSV_MENTION.findall(page.read_text()):
            for base in (page.parent, root):
                path = (base / mention).resolve()
                if path.is_file() and path.parent == results:
                    cited.add(str(path.relative_to(root.resolve())))
                    break
    return cited - {UNTRACED}


def untraced(root: Path) -> dict[str, str]:
    """The CSVs (relative to ``root``) whose runs were not kept, with the reason for each."""
    path = root / UNTRACED
    if not path.is_file():
        return {}
    with open(path, newline="") as f:
        return {r["csv"]: r["reason"] for r in csv.DictReader(f)}


def cited_runs(path: Path) -> list[str] | None:
    """The run ids the CSV's rows name, in order; None where it has no run column."""
    with open(path, newline="") as f:
        reader = csv.DictReader(f)
        column = next((c for c in RUN_COLUMNS if c in (reader.fieldnames or ())), None)
        if column is None:
            return None
        return [run for row in reader for run in row[column].split()]


def missing_runs(path: Path, root: Path) -> list[str] | None:
    """The runs the CSV names that are not kept; None where it names none."""
    runs = cited_runs(path)
    if not runs:
        return None
    return [run for run in dict.fromkeys(runs) if not (root / RUNS_ROOT / run / RESULTS_FILE).is_file()]


def trace_problems(cited: Iterable[str], root: Path) -> list[str]:
    """What keeps the cited CSVs (relative to ``root``) from tracing, and stale entries of the
    untraced list."""
    cited = sorted(set(cited))
    listed = untraced(root)
    problems = []
    for name in cited:
        missing = missing_runs(root / name, root)
        if name in listed:
            if missing == []:
                problems.append(f"{name}: every run it names is kept; take it out of {UNTRACED}")
        elif missing is None:
            problems.append(f"{name}: names no kept run; keep its runs or list it in {UNTRACED} with why")
        elif missing:
            problems.append(f"{name}: runs not kept under {RUNS_ROOT}: {', '.join(missing[:3])}")
    problems += [f"{UNTRACED}: lists {name}, which no page cites" for name in sorted(set(listed) - set(cited))]
    return problems
