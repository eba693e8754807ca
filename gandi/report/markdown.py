"""Results tables in the docs, generated from the CSVs in ``docs/results/``, so that a page
cannot drift from its data.

A page marks each table with a comment naming its CSV (relative to the page's repository root)
and, optionally, a filter, the columns that name a row and the column that heads a column:

    <!-- table: docs/results/sweep.csv where domain=stow variant!=paper rows=model,variant cols=episodes -->
    (the generated table)
    <!-- end table -->

A cell is the mean success rate (or the column ``value=`` names) over the rows' seeds, with
each seed's value after it; a cell of one row whose CSV also has ``<value>_low`` and
``<value>_high`` (``gandi-report``'s paired.csv) shows that interval after it instead, and the
row's ``verdict`` after that where the CSV has one (the final ledger).
A table whose CSV is listed in ``docs/results/untraced.csv`` (``gandi.report.traceability``)
gets a line under it saying that its runs were not kept, and why.
``python -m gandi.report --markdown PAGE...`` rewrites the blocks in place, and with ``--check``
it only says which pages are stale.
"""

from __future__ import annotations

import csv
import re
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from gandi.core.io import atomic_write_text
from gandi.report.traceability import untraced

BLOCK = re.compile(r"(<!-- table: (?P<spec>[^>]*?) -->\n)(?P<body>.*?)(<!-- end table -->)", re.S)
ROW_KEYS = ("model", "sampler")  # the first of these a CSV has names its rows by default
VALUE = "success_rate"


class MarkdownError(ValueError):
    """A table marker that names no CSV, a missing CSV or column: its message names the page and marker."""


@dataclass(frozen=True)
class TableSpec:
    """What a marker asks for; its values may not hold spaces (the marker splits on them)."""

    csv: str
    where: tuple[tuple[str, bool, str], ...] = ()  # (column, equal or not, value)
    rows: tuple[str, ...] = ()  # empty: the CSV's model (or sampler) column, and variant when it has one
    cols: str = "episodes"
    value: str = VALUE  # the column a cell averages

    @classmethod
    def parse(cls, text: str) -> TableSpec:
        parts = text.split()
        if not parts:
            raise MarkdownError("a table marker names no CSV")
        where: list[tuple[str, bool, str]] = []
        rows: tuple[str, ...] = ()
        cols, value_column = "episodes", VALUE
        for word in parts[1:]:
            if word == "where":
                continue
            negated = "!=" in word
            key, _, value = word.replace("!=", "=", 1).partition("=")
            if key == "rows":
                rows = tuple(value.split(","))
            elif key == "cols":
                cols = value
            elif key == "value":
                value_column = value
            elif value:
                where.append((key, not negated, value))
            else:
                raise MarkdownError(f"table marker {text!r}: {word!r} is not key=value")
        return cls(parts[0], tuple(where), rows, cols, value_column)


def _is_number(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def table(spec: TableSpec, root: Path) -> str:
    """The markdown table of ``spec``: one row per row key, one column per value of ``spec.cols``."""
    path = root / spec.csv
    if not path.is_file():
        raise MarkdownError(f"{spec.csv}: no such CSV")
    with open(path, newline="") as f:
        records = list(csv.DictReader(f))
    header = records[0].keys() if records else []
    rows = spec.rows or (tuple(k for k in ROW_KEYS if k in header)[:1] + (("variant",) if "variant" in header else ()))
    for key in (*rows, spec.cols, spec.value, *(k for k, _, _ in spec.where)):
        if key not in header:
            raise MarkdownError(f"{spec.csv}: has no column {key!r} (its columns: {', '.join(header)})")
    kept = [r for r in records if all((r[k] == v) == equal for k, equal, v in spec.where)]
    columns = list(dict.fromkeys(r[spec.cols] for r in kept if r[spec.cols]))  # names in the CSV's order
    if all(_is_number(c) for c in columns):
        columns.sort(key=float)
    # a row key -> column -> seed -> value; a row without a column value (the uniform sampler's
    # episodes) holds in every column, and a seed's repeated rows count once
    cells: dict[tuple[str, ...], dict[str, dict[str, float]]] = {}
    bounds = (f"{spec.value}_low", f"{spec.value}_high")
    intervals: dict[tuple[tuple[str, ...], str], tuple[float, float]] = {}
    verdicts: dict[tuple[tuple[str, ...], str], str] = {}  # the interval's word, where the CSV has one
    for i, r in enumerate(kept):
        seed = r.get("seed", r.get("dataset", str(i)))  # the replicate: a seed, or a dataset
        row_key = tuple(r[k] for k in rows)
        for c in [r[spec.cols]] if r[spec.cols] else columns:
            cells.setdefault(row_key, {}).setdefault(c, {}).setdefault(seed, float(r[spec.value]))
            if all(r.get(k) for k in bounds):
                intervals[row_key, c] = (float(r[bounds[0]]), float(r[bounds[1]]))
                verdicts[row_key, c] = r.get("verdict", "")
    lines = [
        "| " + " | ".join([*rows, *(f"{spec.cols} {c}" for c in columns)]) + " |",
        "|" + "---|" * (len(rows) + len(columns)),
    ]
    for row_key, by_column in cells.items():
        shown = []
        for c in columns:
            values = list(by_column.get(c, {}).values())
            if not values:
                shown.append("—")
                continue
            mean = sum(values) / len(values)
            if len(values) > 1:
                shown.append(f"{mean:.2f} ({', '.join(f'{v:.2f}' for v in values)})")
            elif (row_key, c) in intervals:
                low, high = intervals[row_key, c]
                shown.append(f"{mean:.2f} [{low:.2f}, {high:.2f}] {verdicts[row_key, c]}".rstrip())
            else:
                shown.append(f"{mean:.2f}")
        lines.append("| " + " | ".join([*row_key, *shown]) + " |")
    return "\n".join(lines) + "\n"


def refreshed(text: str, root: Path, page: str = "page") -> str:
    """``text`` with every marked table generated afresh from its CSV."""
    not_kept = untraced(root)

    def replace(m: re.Match[str]) -> str:
        try:
            spec = TableSpec.parse(m.group("spec"))
            generated = table(spec, root)
        except MarkdownError as e:
            raise MarkdownError(f"{page}: {e}") from e
        if spec.csv in not_kept:
            generated += f"\n*Untraced: {not_kept[spec.csv]}.*\n"
        return m.group(1) + generated + m.group(4)

    return BLOCK.sub(replace, text)


def refresh_pages(pages: Sequence[Path], root: Path, check: bool = False) -> list[Path]:
    """The pages whose tables were stale: rewritten in place, or with ``check`` only listed."""
    stale = []
    for page in pages:
        text = page.read_text()
        fresh = refreshed(text, root, str(page))
        if fresh != text:
            stale.append(page)
            if not check:
                atomic_write_text(page, fresh)
    return stale
