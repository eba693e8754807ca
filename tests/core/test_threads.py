"""numpy's BLAS threads: one by default (gandi/__init__.py), the environment's when it says."""

from __future__ import annotations

import os
import subprocess
import sys

from helpers.cli import ROOT

SHOW = "import gandi, os; print(os.environ.get('OPENBLAS_NUM_THREADS'))"


def test_importing_gandi_first_gives_numpy_one_blas_thread_unless_the_environment_says():
    env = {k: v for k, v in os.environ.items() if k != "OPENBLAS_NUM_THREADS"}

    def run(code: str, e: dict[str, str]) -> str:
        return subprocess.run(
            [sys.executable, "-c", code], cwd=ROOT, env=e, capture_output=True, text=True, check=True
        ).stdout.strip()

    assert run(SHOW, env) == "1"
    assert run(SHOW, {**env, "OPENBLAS_NUM_THREADS": "2"}) == "2"
    assert run("import numpy; " + SHOW, env) == "None"  # numpy already loaded its threads: left alone
