"""Where a result was computed: the code's version and the machine, taken when a job is
launched, before any stage runs, for every results.json.

Float rounding differs between CPU kernel sets (AVX2, AVX-512, AMX), and GAN training
amplifies it, so a number is traceable only with the commit, whether the tree held changes
(untracked files count), the CPU model and torch's kernel set. Taken at launch, the commit is
the code the run ran even when the checkout moves on while it runs; a resumed run keeps its
first launch and adds each resume's. A run on the final range (``FINAL_RANGE_START``) settles
a claim once, by a rule committed before it: it needs ``rule_commit``, an ancestor of the
launch commit, and a clean tree.
"""

from __future__ import annotations

import datetime
import json
import os
import platform
from importlib import metadata
from pathlib import Path
from typing import Any

import numpy as np
import torch

from gandi.config.seed_ranges import FINAL_RANGE_START
from gandi.core.errors import ConfigError
from gandi.core.git import SOURCE_ROOT, full_commit, git, is_ancestor
from gandi.core.io import atomic_write_json

PROVENANCE_FILE = "provenance.json"


def code_version() -> dict[str, Any]:
    """The package version, and from a git checkout its commit and whether the tree differs from
    it (``dirty``: changed, staged or untracked files, the ignored ones aside); commit and dirty
    are None outside a checkout (an installed wheel)."""
    try:
        version: str | None = metadata.version("gandi")
    except metadata.PackageNotFoundError:
        version = None
    commit = git("rev-parse", "HEAD")
    status = git("status", "--porcelain") if commit else None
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


def provenance() -> dict[str, Any]:
    """The code version and the machine now."""
    return {
        "launched_at": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
        **code_version(),
        "cpu": cpu_model(),
        "cores": os.cpu_count(),
        "torch": torch.__version__,
        "torch_cpu_capability": torch.backends.cpu.get_cpu_capability(),
        "numpy": np.__version__,
        "python": platform.python_version(),
    }


def launch_provenance(rule_commit: str | None, final: bool) -> dict[str, Any]:
    """``provenance()`` at a job's launch, with the rule commit it runs under (``check_rule``)."""
    launch = provenance()
    launch["rule_commit"] = check_rule(rule_commit, launch, final)
    return launch


def run_provenance(workdir: Path, launch: dict[str, Any], fresh: bool) -> dict[str, Any]:
    """The run folder's provenance, written to ``PROVENANCE_FILE`` at once: ``launch``, or for a
    relaunch of an unfinished run (not ``fresh``) its first launch with ``launch`` added to its
    ``resumes``."""
    path = workdir / PROVENANCE_FILE
    record = dict(launch)
    if not fresh and path.is_file():
        first = json.loads(path.read_text())
        record = {**first, "resumes": [*first.get("resumes", []), launch]}
    atomic_write_json(path, record)
    return record


def check_rule(rule_commit: str | None, launch: dict[str, Any], final: bool) -> str | None:
    """``rule_commit`` as a full hash, checked against the launch (``provenance()``): it must be
    an ancestor of the launch commit; a final-range run needs one, and a clean tree."""
    if rule_commit is None:
        if final:
            raise ConfigError(
                f"rule_commit: eval.seed_start reaches the final range ({FINAL_RANGE_START:,}+), which settles a "
                "claim once by a rule committed before the run; set rule_commit=<the rule's commit>"
            )
        return None
    if launch["commit"] is None:
        raise ConfigError(f"rule_commit: {rule_commit!r} cannot be checked outside a git checkout")
    full = full_commit(rule_commit)
    if full is None:
        raise ConfigError(f"rule_commit: {rule_commit!r} names no commit of {SOURCE_ROOT}")
    if not is_ancestor(full, launch["commit"]):
        raise ConfigError(f"rule_commit: {rule_commit} is not an ancestor of the launch commit {launch['commit']}")
    if final and launch["dirty"]:
        raise ConfigError(
            "rule_commit: a final-range run must be launched from a clean tree (commit or remove the changes and "
            "untracked files `git status` shows)"
        )
    return full
