"""Progress of a stage: a tqdm bar with counts, rate and ETA on a terminal (forced here with
GANDI_PROGRESS=bar), periodic log lines otherwise."""

from __future__ import annotations

import logging
import re

from gandi.core.progress import Progress

log = logging.getLogger("test_progress")


def test_without_a_terminal_progress_is_log_lines_with_counts_rate_and_eta(monkeypatch, caplog):
    monkeypatch.setenv("GANDI_PROGRESS", "log")
    with caplog.at_level(logging.INFO, logger="test_progress"):
        progress = Progress("collect", 10, "episodes", log, every_seconds=0.0, initial=2)
        assert progress.bar is None
        for _ in range(3):
            progress.update(1, "7 searches (43% solved)")
        progress.close()
    lines = [r.getMessage() for r in caplog.records]
    assert len(lines) == 4  # one per update (every_seconds=0) and the last at close
    assert re.fullmatch(r"collect: 3/10 episodes, [\d.]+ episodes/s, ETA \d+:\d\d; 7 searches \(43% solved\)", lines[0])
    assert lines[-1].startswith("collect: 5/10 episodes")


def test_on_a_terminal_progress_is_a_tqdm_bar(monkeypatch, capsys):
    monkeypatch.setenv("GANDI_PROGRESS", "bar")
    progress = Progress("selection", 20, "trials", log, initial=0)
    for _ in range(20):
        progress.update(1, "epoch 50: 3/10 solved")
    progress.close()
    err = capsys.readouterr().err
    assert "selection: 100%" in err and "20/20" in err and "trials/s" in err and "epoch 50: 3/10 solved" in err
