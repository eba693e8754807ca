"""Bad input in a real process: one line on stderr and gandi's exit status, and the whole
traceback with HYDRA_FULL_ERROR=1. Each class of bad input is tested in this process, through
the Hydra entry point, in tests/run/test_one_line_errors.py."""

from __future__ import annotations

import subprocess
import sys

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
