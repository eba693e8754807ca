"""Bad input through the Hydra entry points, run in this process with their command line: a
short error naming the key, exit 2 (the errors gandi raises itself, and Hydra's own while it
composes: its parser's, the schema's types', a missing option of a group, which the command
line turns into gandi's one line), no run folder and no cache file. The same in a real
process: tests/cli/test_bad_input.py.

gandi checks its inputs by class (gandi.config.inputs): numbers (finite, in range), integers
(within int64), interpolations (resolve), folders (can be made and written) and checkpoints
(the right format, fitting the domain); each class has cases here. ``{file}`` in a case is a
regular file of the test's own."""

from __future__ import annotations

import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest

from gandi import main as gandi_main

ROOT = Path(__file__).resolve().parents[2]

OURS = 2  # gandi's exit status for bad input (gandi.run.cli.EXIT_BAD_INPUT), Hydra's composition errors too

BAD_INPUTS = [
    # (overrides, text the error must contain)
    ("+train.epochz=3", "train.epochz"),  # a +-added key the code would never read
    ("+domain.foo=1", "domain.foo"),
    ("+newkey=1", "newkey"),
    ("planner.reconsider=maybe", "planner.reconsider"),
    ("planner.reconsider_penalty=abc", "planner.reconsider_penalty"),
    ("planner.budget.max_samples=abc", "planner.budget.max_samples"),
    ("eval.repetitions=1.5", "eval.repetitions"),
    ("collect.cache_instances=maybe", "collect.cache_instances"),
    ("seed=abc", "seed"),
    ("train.epochz=3", "train.epochz"),
    ("model=nosuchmodel", "nosuchmodel"),
    ("domain=nosuch", "domain: must be one of ["),  # a group's missing option
    ("arch=nosuch", "arch: must be one of ['conv', 'dense'] (got 'nosuch')"),
    ("train.episodes=abc", "train.episodes: must be an integer (got 'abc')"),
    ("train.episodes=[1", "train.episodes: not an override Hydra can parse"),
    ("~nosuchkey", "nosuchkey"),
    ("model=gan_weighted model.family=flow", "model.family: model=gan_weighted has the families ['gan']"),
    ("domain=toy_gmm arch.noise_dim=0", "arch.noise_dim"),
    ("domain.n_obj_choices=[] domain.size_min=[] domain.size_max=[]", "domain.n_obj_choices"),
    ("domain=toy_gmm arch=conv", "domain.context_shape"),
    ("domain=toy_gmm domain.n_p=0", "domain.n_p"),
    ("train.episodes=0", "train.episodes"),
    ("planner.k=0", "planner.k"),
    ("planner.policy=best_first", "planner.policy"),
    ("planner.budget.max_samples=0", "planner.budget.max_samples"),
    ("eval.uniform_mix=1.5", "eval.uniform_mix"),
    ("eval.time_limit=-1", "eval.time_limit"),
    ("device=tpu", "device"),
    ("stage=deploy", "stage"),
    ("seed=-1", "seed"),
    ("model.importance.alpha=1.5", "model.importance.alpha"),
    ("optim.d_lr=0", "optim.d_lr"),
    ("arch.activation=swish", "arch.activation"),
    ("arch.d_hidden=[]", "arch.d_hidden"),
    ("train.checkpoint_every=3", "train.checkpoint_every"),  # selection looks every 10th epoch
    ("domain.width=-0.2", "domain.width"),
    ("domain=stow domain.n_objects=0", "domain.n_objects"),
    ("domain.context=bogus", "domain.context"),
    ("model=cvae model.beta=0", "model.beta"),
    # numbers: finite and in range
    ("planner.reconsider_penalty=nan", "planner.reconsider_penalty"),
    ("planner.reconsider_penalty=-1", "planner.reconsider_penalty"),
    ("planner.reconsider_penalty=inf", "planner.reconsider_penalty"),
    ("domain.reconsider_penalty=-1", "domain.reconsider_penalty"),
    ("eval.time_limit=nan", "eval.time_limit"),
    ("eval.time_limit=0", "eval.time_limit"),
    ("optim.betas=[1.5,0.9]", "optim.betas[0]"),
    ("domain=toy_gmm eval.mmd_bandwidth=0", "eval.mmd_bandwidth"),
    ("train.last_every_seconds=-1", "train.last_every_seconds"),
    ("collect.max_searches=0", "collect.max_searches"),
    ("model.importance.lr=-1", "model.importance.lr"),
    ("domain.width=inf", "domain.width"),
    # integers: within int64
    ("seed=123456789012345678901234567890", "seed"),
    ("train.episodes=99999999999999999999999", "train.episodes"),
    ("domain=toy_gmm domain.n_q=99999999999999999999999", "domain.n_q"),
    # interpolations: resolve
    ("train.max_epochs=${oops}", "train.max_epochs"),
    ("train.batch_size=${oc.env:GANDI_TEST_NOT_SET}", "train.batch_size"),
    # folders: can be made and written
    ("hydra.run.dir=/proc/gandi_run", "hydra.run.dir"),
    ("hydra.run.dir={file}/run", "hydra.run.dir"),
    ("collect.cache_dir={file}", "collect.cache_dir"),
    ("collect.cache_dir=/proc/gandi_cache", "collect.cache_dir"),
]


def _run_cli(monkeypatch: pytest.MonkeyPatch, args: list[str], entry: Callable[[], Any] | None = None) -> int:
    """``python -m gandi.main <args>`` (the console script, or another entry point) in this process; its exit status."""
    monkeypatch.setattr(sys, "argv", ["gandi", *args])
    monkeypatch.delenv("HYDRA_FULL_ERROR", raising=False)
    with pytest.raises(SystemExit) as exit_info:
        (entry or gandi_main.cli)()
    code = exit_info.value.code
    return code if isinstance(code, int) else 1


@pytest.mark.parametrize("overrides, key", BAD_INPUTS, ids=[b[0] for b in BAD_INPUTS])
def test_bad_input_is_one_short_error_with_no_run_folder(monkeypatch, capsys, tmp_path, overrides, key):
    run_dir, cache = tmp_path / "run", tmp_path / "cache"
    a_file = tmp_path / "a_file.txt"
    a_file.write_text("not a folder\n")
    args = overrides.replace("{file}", str(a_file)).split()
    args += [f"{k}={v}" for k, v in (("hydra.run.dir", run_dir), ("collect.cache_dir", cache)) if k not in overrides]
    monkeypatch.chdir(tmp_path)
    assert _run_cli(monkeypatch, args) == OURS
    err = capsys.readouterr().err
    assert key in err
    assert "Traceback" not in err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: ") and len(lines[0]) < 400, err
    assert not list(tmp_path.rglob("config_resolved.yaml"))
    assert not run_dir.exists()  # Hydra's own files are removed with the folder they were alone in
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a_file.txt"]  # no cache, no outputs/, no probe left


# checkpoints: the right format, fitting the domain


def _one_line(err: str) -> str:
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: ") and "Traceback" not in err, err
    return lines[0]


@pytest.fixture(scope="module")
def toy_checkpoint(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A toy GAN's epoch_001.pt: contexts of shape (0,), two action columns (a run in this
    process: the checkpoint is the input here, the command line is the diagnose one below)."""
    from conftest import CONF
    from helpers.cli import SMALL
    from hydra import compose, initialize_config_dir

    from gandi.config.schema import register_schema
    from gandi.run.job import run

    folder = tmp_path_factory.mktemp("toy")
    register_schema()
    with initialize_config_dir(config_dir=str(CONF), version_base="1.3"):
        cfg = compose("config", overrides=[*SMALL, "model=gan", "train.max_epochs=1", "train.checkpoint_every=1"])
    run(cfg, folder / "run")
    return folder / "run" / "checkpoints" / "epoch_001.pt"


@pytest.mark.parametrize("checkpoint", ["text", "toy"])
def test_a_foreign_diagnose_checkpoint_is_one_line_before_any_work(
    monkeypatch, capsys, tmp_path, checkpoint, toy_checkpoint
):
    path = tmp_path / "notes.txt"
    path.write_text("these are not weights\n")
    given = path if checkpoint == "text" else toy_checkpoint
    monkeypatch.chdir(tmp_path)
    args = [
        "model=gan",
        f"diagnose.checkpoint={given}",
        "diagnose.instances=2",
        f"hydra.run.dir={tmp_path / 'run'}",
        f"collect.cache_dir={tmp_path / 'cache'}",
    ]
    from gandi.diagnose import diagnose

    assert _run_cli(monkeypatch, args, diagnose.main) == OURS
    line = _one_line(capsys.readouterr().err)
    assert str(given) in line
    assert ("not a readable checkpoint" if checkpoint == "text" else "contexts of shape (0,)") in line
    assert sorted(p.name for p in tmp_path.iterdir()) == ["notes.txt"]  # no run folder, no cache


def test_an_unreadable_last_pt_is_refused_before_the_run_writes_anything(monkeypatch, capsys, tmp_path):
    run_dir = tmp_path / "run"
    (run_dir / "checkpoints").mkdir(parents=True)
    (run_dir / "checkpoints" / "last.pt").write_text("not a checkpoint\n")
    monkeypatch.chdir(tmp_path)
    args = ["domain=toy_gmm", f"hydra.run.dir={run_dir}", f"collect.cache_dir={tmp_path / 'cache'}"]
    assert _run_cli(monkeypatch, args) == OURS
    line = _one_line(capsys.readouterr().err)
    assert "last.pt" in line and "delete" in line
    assert sorted(p.name for p in (run_dir / "checkpoints").iterdir()) == ["last.pt"]  # no ratio.pt, no epochs
    assert not (run_dir / "config_resolved.yaml").exists() and not (run_dir / "tb").exists()
    assert not (tmp_path / "cache").exists()
