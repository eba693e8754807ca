"""A domain added only as its tasks/ module and its conf/domain/ file (tasks/corridor.py and
conf/domain/corridor.yaml) runs the whole job from the command line: collected, trained,
selected and evaluated against the uniform sampler, its keys typed by its spec."""

from __future__ import annotations

import csv
import json

from helpers.cli import ROOT, gandi_cli


def test_the_corridor_runs_the_whole_job(tmp_path):
    gandi_cli(
        f"hydra.run.dir={tmp_path}",
        f"collect.cache_dir={tmp_path / 'cache'}",
        "domain=corridor",
        "model=gan",
        "train.episodes=10",
        "train.max_epochs=20",
        "eval.repetitions=10",
        "eval.select_trials=2",
        cwd=ROOT,
    )
    r = json.loads((tmp_path / "results.json").read_text())
    assert (r["domain"], r["model"], r["episodes"], r["repetitions"]) == ("corridor", "gan", 10, 10)
    assert r["chosen_epoch"] in {int(e) for e in r["selection"]} and 0 <= r["uniform"]["success_rate"] <= 1
    with open(tmp_path / "trials.csv", newline="") as f:
        assert {row["sampler"] for row in csv.DictReader(f)} == {"gan", "uniform"}
    assert any((tmp_path / "checkpoints").glob("epoch_*.pt"))


def test_the_corridors_keys_are_typed_by_its_spec(tmp_path):
    for override, key in (
        ("domain.trap_below=wide", "domain.trap_below"),
        ("domain.trap_below=-1", "domain.trap_below"),
    ):
        proc = gandi_cli(f"hydra.run.dir={tmp_path / 'run'}", "domain=corridor", override, cwd=ROOT, check=False)
        assert proc.returncode != 0 and key in proc.stderr, proc.stderr
    assert not (tmp_path / "run" / "results.json").exists()
