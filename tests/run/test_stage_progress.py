"""Each stage logs its progress at its own group's interval."""

from __future__ import annotations

import logging

from gandi.run.job import run


def test_evaluation_logs_at_the_eval_interval_not_the_collect_one(compose_cfg, tmp_path, caplog):
    cfg = compose_cfg(
        "domain=bin_packing",
        "model=uniform",
        "eval.repetitions=3",
        "planner.budget.max_samples=100",
        "eval.progress_every_seconds=0",  # every trial
        "collect.progress_every_seconds=1000",
        f"collect.cache_dir={tmp_path / 'cache'}",
    )
    with caplog.at_level(logging.INFO, logger="gandi.evaluate.trials"):
        run(cfg, tmp_path / "run")
    lines = [r.getMessage() for r in caplog.records if r.getMessage().startswith("evaluate uniform: ")]
    counts = [line.split()[2] for line in lines]
    assert counts[:3] == ["1/3", "2/3", "3/3"] and set(counts) == {"1/3", "2/3", "3/3"}, lines  # and the final line
