"""Bad input in a real process: one line on stderr and gandi's exit status (Hydra's own
composition errors too), before torch loads, and the whole traceback with HYDRA_FULL_ERROR=1.
Each class of bad input is tested in this process, through the console script, in
tests/run/test_one_line_errors.py."""

from __future__ import annotations

import subprocess
import sys

import pytest

OURS = 2  # gandi's own exit status for bad input (gandi.run.cli.EXIT_BAD_INPUT)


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


def test_the_report_refuses_a_missing_folder_before_torch_or_matplotlib_load(tmp_path):
    missing = tmp_path / "no_such_sweep"
    probe = (
        "import sys\nfrom gandi.report.command import main\n"
        f"status = main([{str(missing)!r}])\n"
        "print(status, sorted(m for m in ('torch', 'matplotlib') if m in sys.modules))"
    )
    done = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, env=_env())
    assert done.stdout.strip() == "1 []", done.stderr
    assert done.stderr.strip() == f"error: {missing}: no such folder"


COMPOSITION_ERRORS = [
    # (override, the one line on stderr): Hydra's own errors while it composes, as gandi says them
    ("domain=nosuch", "error: domain: must be one of ["),
    ("model=nosuch", "error: model: must be one of ['cvae', 'gan', "),
    ("arch=nosuch", "error: arch: must be one of ['conv', 'dense'] (got 'nosuch')"),
    ("train.episodes=abc", "error: train.episodes: must be an integer (got 'abc')"),
    ("planner.k=x", "error: planner.k: must be an integer (got 'x')"),
    ("planner.reconsider=maybe", "error: planner.reconsider: must be true or false (got 'maybe')"),
    ("train.epochz=3", "error: train.epochz: not a key of train; its keys are episodes, "),
    ("+nosuchkey=1", "error: nosuchkey: not a key of the config; its keys are domain, "),
]


@pytest.mark.parametrize("override, line", COMPOSITION_ERRORS, ids=[c[0] for c in COMPOSITION_ERRORS])
def test_hydra_s_composition_errors_are_gandi_s_one_line_with_no_run_folder(tmp_path, override, line):
    done = subprocess.run(
        [sys.executable, "-m", "gandi.main", override], cwd=tmp_path, capture_output=True, text=True, env=_env()
    )
    assert done.returncode == OURS, done.stderr
    assert len(done.stderr.strip().splitlines()) == 1 and done.stderr.startswith(line), done.stderr
    assert not list(tmp_path.iterdir())  # no outputs/: Hydra refuses before it makes the run folder


def test_a_refused_sweep_leaves_no_sweep_folder(tmp_path):
    args = [sys.executable, "-m", "gandi.main", "-m", "model=uniform,nosuch", f"hydra.sweep.dir={tmp_path / 'sweep'}"]
    done = subprocess.run(args, cwd=tmp_path, capture_output=True, text=True, env=_env())
    assert done.returncode == OURS and done.stderr.startswith("error: model: must be one of ["), done.stderr
    assert not list(tmp_path.iterdir())


def test_a_composition_error_is_hydra_s_whole_report_with_hydra_full_error(tmp_path):
    args = [sys.executable, "-m", "gandi.main", "train.episodes=abc"]
    done = subprocess.run(args, cwd=tmp_path, capture_output=True, text=True, env={**_env(), "HYDRA_FULL_ERROR": "1"})
    assert done.returncode == 1 and "Traceback" in done.stderr and "ConfigCompositionException" in done.stderr


def test_a_bad_value_is_refused_before_torch_loads(tmp_path):
    """The config's checks run before ``gandi.run.job`` (and torch with it) is imported."""
    probe = (
        "import atexit, sys\n"
        "atexit.register(lambda: print(sorted(m for m in ('torch', 'matplotlib') if m in sys.modules)))\n"
        f"sys.argv = ['gandi', 'train.episodes=-1', 'hydra.run.dir={tmp_path / 'run'}']\n"
        "from gandi.main import cli\n"
        "cli()\n"
    )
    done = subprocess.run([sys.executable, "-c", probe], cwd=tmp_path, capture_output=True, text=True, env=_env())
    assert done.returncode == OURS and done.stdout.strip() == "[]", done.stdout + done.stderr
    assert done.stderr.strip() == "error: train.episodes: must be an integer >= 1 or null (got -1)"
    assert not (tmp_path / "run").exists()
