"""Where a result was computed: the code's version and the machine, for every results.json.

Float rounding differs between CPU kernel sets (AVX2, AVX-512, AMX), and GAN training
amplifies it, so a number is traceable only with the commit, whether the tree held uncommitted
changes, the CPU model and torch's kernel set.
"""

from __future__ import annotations

import functools
import os
import platform
import subprocess
from importlib import metadata
from pathlib import Path
from typing import Any

import numpy as np
import torch

SOURCE_ROOT = Path(__file__).resolve().parents[2]  # the checkout an editable install runs from


def _git(*args: str) -> str | None:
    try:
        done = subprocess.run(
            ["git", "-C", str(SOURCE_ROOT), *args], capture_output=True, text=True, timeout=10, check=True
        )
    except (OSError, subprocess.SubprocessError):
        return None
    return done.stdout.strip()


def code_version() -> dict[str, Any]:
    """The package version, and from a git checkout its commit and whether tracked files differ
    from it (``dirty``); commit and dirty are None outside a checkout (an installed wheel)."""
    try:
        version: str | None = metadata.version("gandi")
    except metadata.PackageNotFoundError:
        version = None
    commit = _git("rev-parse", "HEAD")
    status = _git("status", "--porcelain", "--untracked-files=no") if commit else None
    return {"version": version, "commit": commit or None, "dirty": None if status is None else bool(status)}


def cpu_model() -> str:
    """The CPU's model name (Linux: /proc/cpuinfo), else what the platform says."""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


@functools.cache
def provenance() -> dict[str, Any]:
    """The code version and the machine, computed once per process."""
    return {
        **code_version(),
        "cpu": cpu_model(),
        "cores": os.cpu_count(),
        "torch": torch.__version__,
        "torch_cpu_capability": torch.backends.cpu.get_cpu_capability(),
        "numpy": np.__version__,
        "python": platform.python_version(),
    }
