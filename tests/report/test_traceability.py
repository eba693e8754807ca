"""Every results CSV the docs cite traces to kept run files, or is listed as untraced with why,
and its tables say so."""

from __future__ import annotations

from pathlib import Path

from helpers.cli import ROOT

from gandi.report.markdown import refreshed
from gandi.report.traceability import cited_csvs, trace_problems

PAGES = sorted([ROOT / "README.md", *(ROOT / "docs").rglob("*.md")])


def test_every_cited_results_csv_traces_to_kept_runs_or_is_listed_untraced():
    cited = cited_csvs(PAGES, ROOT)
    assert "docs/results/final_ledger.csv" in cited
    assert trace_problems(cited, ROOT) == []


def _tree(tmp_path: Path, untraced: str = "") -> Path:
    results = tmp_path / "docs" / "results"
    (results / "runs" / "run-a").mkdir(parents=True)
    (results / "runs" / "run-a" / "results.json").write_text("{}")
    (results / "kept.csv").write_text("sampler,episodes,success_rate,run\nsir,20,0.8,run-a\n")
    (results / "lost.csv").write_text("sampler,episodes,success_rate,run\nsir,20,0.7,run-b\n")
    (results / "old.csv").write_text("sampler,episodes,success_rate\nsir,20,0.6\n")
    (results / "untraced.csv").write_text("csv,reason\n" + untraced)
    return tmp_path


def test_a_csv_traces_when_each_run_it_names_is_kept(tmp_path):
    root = _tree(tmp_path, "docs/results/old.csv,its runs were lost\n")
    page = root / "docs" / "page.md"
    page.write_text("See [kept](results/kept.csv), [lost](results/lost.csv) and results/old.csv.\n")
    assert cited_csvs([page], root) == {"docs/results/kept.csv", "docs/results/lost.csv", "docs/results/old.csv"}
    assert trace_problems(cited_csvs([page], root), root) == [
        "docs/results/lost.csv: runs not kept under docs/results/runs: run-b"
    ]


def test_an_unlisted_csv_without_runs_and_stale_list_entries_are_named(tmp_path):
    root = _tree(tmp_path, "docs/results/kept.csv,stale\ndocs/results/lost.csv,uncited\n")
    problems = trace_problems(["docs/results/old.csv", "docs/results/kept.csv"], root)
    assert problems == [
        "docs/results/kept.csv: every run it names is kept; take it out of docs/results/untraced.csv",
        "docs/results/old.csv: names no kept run; keep its runs or list it in docs/results/untraced.csv with why",
        "docs/results/untraced.csv: lists docs/results/lost.csv, which no page cites",
    ]


def test_an_untraced_table_says_so_under_it(tmp_path):
    root = _tree(tmp_path, "docs/results/old.csv,its runs were lost\n")
    marker = "<!-- table: docs/results/{} -->\n<!-- end table -->\n"
    text = refreshed(marker.format("old.csv") + marker.format("kept.csv"), root)
    old, kept = text.split("<!-- end table -->")[:2]
    assert old.rstrip().endswith("*Untraced: its runs were lost.*")
    assert "Untraced" not in kept
