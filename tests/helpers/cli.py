"""The command line as a user runs it: ``python -m <module>`` in a subprocess."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
SMALL = ["domain=toy_gmm", "train.max_epochs=3", "eval.n_samples=300", "eval.ratio_points=300"]
# a quarter of bin packing's count budget, for tests of the pipeline rather than of the search
PIPELINE_BUDGET = "planner.budget.max_samples=500"


def run_module(module: str, *args: str, cwd: Path, check: bool = True) -> subprocess.CompletedProcess:
    """``python -m <module> <args>`` in a subprocess, as a user would run it."""
    env = {**os.environ, "HYDRA_FULL_ERROR": "0"}
    proc = subprocess.run(
        [sys.executable, "-m", module, *args], cwd=cwd, env=env, capture_output=True, text=True, timeout=300
    )
    if check and proc.returncode != 0:
        raise AssertionError(f"{module} failed ({proc.returncode}):\n{proc.stdout}\n{proc.stderr}")
    return proc


def gandi_cli(*args: str, cwd: Path, check: bool = True) -> subprocess.CompletedProcess:
    return run_module("gandi.main", *args, cwd=cwd, check=check)
