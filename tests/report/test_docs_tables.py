"""The docs' results tables are generated from docs/results/*.csv: none is stale, and the
generator reads what a CSV says."""

from __future__ import annotations

from pathlib import Path

import pytest
from helpers.cli import ROOT

from gandi.report.command import main
from gandi.report.markdown import MarkdownError, TableSpec, refreshed, table

PAGES = sorted([ROOT / "README.md", *(ROOT / "docs").rglob("*.md")])


def test_no_docs_table_is_stale():
    stale = [p.relative_to(ROOT) for p in PAGES if refreshed(p.read_text(), ROOT, str(p)) != p.read_text()]
    assert not stale, f"regenerate with: python -m gandi.report --markdown {' '.join(map(str, stale))}"
    assert any("<!-- table:" in p.read_text() for p in PAGES)


def _csv(tmp_path: Path) -> Path:
    path = tmp_path / "runs.csv"
    path.write_text(
        "domain,model,episodes,seed,success_rate\n"
        "stow,gan,10,0,0.2\nstow,gan,10,1,0.4\nstow,gan,20,0,0.5\nbin_packing,gan,10,0,0.9\n"
        "stow,uniform,10,0,0.45\n"
    )
    return path


def test_a_cell_is_the_mean_over_seeds_with_each_seed_after_it(tmp_path):
    _csv(tmp_path)
    text = table(TableSpec.parse("runs.csv where domain=stow"), tmp_path)
    assert text.splitlines() == [
        "| model | episodes 10 | episodes 20 |",
        "|---|---|---|",
        "| gan | 0.30 (0.20, 0.40) | 0.50 |",
        "| uniform | 0.45 | — |",
    ]


def test_value_names_the_column_a_cell_averages(tmp_path):
    (tmp_path / "pairs.csv").write_text(
        "sampler,episodes,seed,success_rate,difference\nsir,20,0,0.8,0.3\nsir,20,1,0.6,-0.1\n"
    )
    text = table(TableSpec.parse("pairs.csv value=difference"), tmp_path)
    assert text.splitlines()[-1] == "| sir | 0.10 (0.30, -0.10) |"


def test_a_cell_of_one_row_with_an_interval_shows_the_interval(tmp_path):
    (tmp_path / "cells.csv").write_text(
        "sampler,episodes,unit,difference,difference_low,difference_high\n"
        "sir,20,samples,0.29,0.23,0.35\nsir,10,samples,0.19,,\n"
    )
    text = table(TableSpec.parse("cells.csv value=difference"), tmp_path)
    assert text.splitlines()[-1] == "| sir | 0.19 | 0.29 [0.23, 0.35] |"
    (tmp_path / "ledger.csv").write_text(
        "claim,unit,difference,difference_low,difference_high,verdict\n1,samples,0.25,0.14,0.37,ahead\n"
    )
    text = table(TableSpec.parse("ledger.csv value=difference rows=claim cols=unit"), tmp_path)
    assert text.splitlines()[-1] == "| 1 | 0.25 [0.14, 0.37] ahead |"  # and the interval's word


def test_the_cli_rewrites_a_stale_page_and_check_only_reports_it(tmp_path, monkeypatch, capsys):
    _csv(tmp_path)
    page = tmp_path / "page.md"
    page.write_text(
        "before\n<!-- table: runs.csv where domain=bin_packing cols=seed -->\nold\n<!-- end table -->\nafter\n"
    )
    monkeypatch.chdir(tmp_path)
    assert main(["--markdown", str(page), "--check"]) == 1 and "old" in page.read_text()
    assert main(["--markdown", str(page)]) == 0
    assert page.read_text() == (
        "before\n<!-- table: runs.csv where domain=bin_packing cols=seed -->\n"
        "| model | seed 0 |\n|---|---|\n| gan | 0.90 |\n<!-- end table -->\nafter\n"
    )
    assert main(["--markdown", str(page), "--check"]) == 0


def test_a_marker_naming_a_missing_column_is_an_error_naming_the_page(tmp_path):
    _csv(tmp_path)
    with pytest.raises(MarkdownError, match=r"page\.md: runs\.csv: has no column 'variant'"):
        refreshed("<!-- table: runs.csv rows=variant -->\n<!-- end table -->\n", tmp_path, "page.md")
