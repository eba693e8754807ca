"""The report on a sweep of the toy, through the real command lines: a 2-job sweep over n_p,
then ``python -m gandi.report`` on it writes the toy's CSV, summary and curves."""

from __future__ import annotations

import csv

from helpers.cli import SMALL, gandi_cli, run_module


def test_the_report_on_a_toy_sweep_writes_its_csv_summary_and_curves(tmp_path):
    sweep = tmp_path / "sweep"
    done = gandi_cli(
        "--multirun", *SMALL, "model=gandi", "model.importance.max_epochs=200", "domain.n_p=20,40",
        "eval.repetitions=5", f"hydra.sweep.dir={sweep}",
        cwd=tmp_path,
    )  # fmt: skip
    tables = [line for line in done.stdout.splitlines() if line.startswith("sampler ") and "distance_to_p" in line]
    assert len(tables) == 2  # each run's summary table
    assert "eval.repetitions: not read by domain toy_gmm; ignored" in done.stdout + done.stderr  # Hydra logs to stdout

    report = run_module("gandi.report", str(sweep), cwd=tmp_path)
    rows = list(csv.DictReader((sweep / "results.csv").open()))
    assert [(r["model"], r["n_p"]) for r in rows] == [("gandi", "20"), ("gandi", "40")]
    for r in rows:
        assert 0.0 <= float(r["distance_to_p"]) and 0.0 <= float(r["off_mode_fraction"]) <= 1.0
        assert float(r["w_error"]) >= 0.0  # gandi's ratio is measured
    summary = (sweep / "summary.txt").read_text()
    assert summary.startswith("model \\ n_p") and "gandi" in summary and summary in report.stdout
    assert (sweep / "toy.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert not (sweep / "success_rate.png").exists()  # the planning report's figure is not drawn
