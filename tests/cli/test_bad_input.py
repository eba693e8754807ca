"""Bad input through the real command line: a short error naming the key, a non-zero exit
(2 for the errors gandi raises itself, Hydra's own for its parser and the schema's types),
and no run folder with a config_resolved.yaml."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from gandi import main as gandi_main

ROOT = Path(__file__).resolve().parents[2]

HYDRA, OURS = 1, 2  # exit statuses: Hydra's composition errors, gandi's own (gandi.run.cli.EXIT_BAD_INPUT)

BAD_INPUTS = [
    # (overrides, text the error must contain, exit status)
    ("+train.epochz=3", "train.epochz", OURS),  # a +-added key the code would never read
    ("+domain.foo=1", "domain.foo", OURS),
    ("+newkey=1", "newkey", OURS),
    ("planner.reconsider=maybe", "planner.reconsider", HYDRA),
    ("planner.reconsider_penalty=abc", "planner.reconsider_penalty", HYDRA),
    ("planner.budget.max_samples=abc", "planner.budget.max_samples", HYDRA),
    ("eval.repetitions=1.5", "eval.repetitions", HYDRA),
    ("collect.cache_instances=maybe", "collect.cache_instances", HYDRA),
    ("seed=abc", "seed", HYDRA),
    ("train.epochz=3", "train.epochz", HYDRA),
    ("model=nosuchmodel", "nosuchmodel", HYDRA),
    ("domain=toy_gmm arch.noise_dim=0", "arch.noise_dim", OURS),
    ("domain.n_obj_choices=[] domain.size_min=[] domain.size_max=[]", "domain.n_obj_choices", OURS),
    ("domain=toy_gmm arch=conv", "domain.context_shape", OURS),
    ("domain=toy_gmm domain.n_p=0", "domain.n_p", OURS),
    ("train.episodes=0", "train.episodes", OURS),
    ("planner.k=0", "planner.k", OURS),
    ("planner.policy=best_first", "planner.policy", OURS),
    ("planner.budget.max_samples=0", "planner.budget.max_samples", OURS),
    ("eval.uniform_mix=1.5", "eval.uniform_mix", OURS),
    ("eval.time_limit=-1", "eval.time_limit", OURS),
    ("device=tpu", "device", OURS),
    ("stage=deploy", "stage", OURS),
    ("seed=-1", "seed", OURS),
    ("model.importance.alpha=1.5", "model.importance.alpha", OURS),
    ("optim.d_lr=0", "optim.d_lr", OURS),
    ("arch.activation=swish", "arch.activation", OURS),
    ("arch.d_hidden=[]", "arch.d_hidden", OURS),
    ("train.checkpoint_every=3", "train.checkpoint_every", OURS),  # selection looks every 10th epoch
    ("domain.width=-0.2", "domain.width", OURS),
    ("domain=stow domain.n_objects=0", "domain.n_objects", OURS),
    ("domain.context=bogus", "domain.context", OURS),
    ("model=cvae model.beta=0", "model.beta", OURS),
]


def _run_cli(monkeypatch: pytest.MonkeyPatch, args: list[str]) -> int:
    """``python -m gandi.main <args>`` in this process; its exit status."""
    monkeypatch.setattr(sys, "argv", ["gandi.main", *args])
    monkeypatch.delenv("HYDRA_FULL_ERROR", raising=False)
    with pytest.raises(SystemExit) as exit_info:
        gandi_main.main()
    code = exit_info.value.code
    return code if isinstance(code, int) else 1


@pytest.mark.parametrize("overrides, key, status", BAD_INPUTS, ids=[b[0] for b in BAD_INPUTS])
def test_bad_input_is_one_short_error_with_no_run_folder(monkeypatch, capsys, tmp_path, overrides, key, status):
    run_dir = tmp_path / "run"
    assert _run_cli(monkeypatch, [*overrides.split(), f"hydra.run.dir={run_dir}"]) == status
    err = capsys.readouterr().err
    assert key in err
    assert "Traceback" not in err
    if status == OURS:
        lines = err.strip().splitlines()
        assert len(lines) == 1 and lines[0].startswith("error: ") and len(lines[0]) < 400, err
    assert not list(tmp_path.rglob("config_resolved.yaml"))
    assert not run_dir.exists()  # Hydra's own files are removed with the folder they were alone in


def test_the_errors_are_one_line_in_a_real_process_and_full_with_hydra_full_error(tmp_path):
    args = [sys.executable, "-m", "gandi.main", "planner.k=0", f"hydra.run.dir={tmp_path / 'run'}"]
    short = subprocess.run(args, cwd=tmp_path, capture_output=True, text=True, env=_env())
    assert short.returncode == OURS
    assert short.stderr.strip() == "error: planner.k: must be an integer >= 1 (got 0)"
    full = subprocess.run(args, cwd=tmp_path, capture_output=True, text=True, env={**_env(), "HYDRA_FULL_ERROR": "1"})
    assert full.returncode != 0 and "Traceback" in full.stderr and "ConfigError" in full.stderr


def _env() -> dict[str, str]:
    import os

    return {k: v for k, v in os.environ.items() if k != "HYDRA_FULL_ERROR"}
