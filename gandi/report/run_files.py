"""The files of the runs that a docs table or verdict cites, kept in git.

Run folders live under outputs/, which git ignores, and get lost. A run that a table or a
verdict in docs/ rests on is kept under ``docs/results/runs/<run id>/``: its results.json
without the curves that trials.csv gives again (``DERIVED_KEYS``), its trials.csv, its launch
provenance and resolved config, and its diagnostics.json where it has one. The run id names the
launch, so two runs never share one, whatever their folders are called. ``gandi-report
--keep-runs DIR`` keeps every run a report reads, and the paired CSVs name each run by its id.
"""

from __future__ import annotations

import json
import re
import shutil
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from gandi.core.io import atomic_write_json

KEPT_FILES = ("trials.csv", "provenance.json", "config_resolved.yaml", "diagnostics.json")
RESULTS_FILE = "results.json"
# what trials.csv gives again: the anytime curves (gandi.plan.anytime.success_by_budget)
DERIVED_KEYS = ("success_by_budget",)


class RunFilesError(ValueError):
    """A kept run folder would replace a different run's; the message names it."""


def run_id(folder: Path, results: Mapping[str, Any]) -> str:
    """The run's id: its launch time, its commit's first 8 digits and its folder's name (with
    the job folder's for a seed folder of a ``train.seeds`` job), e.g.
    ``20261224T092119_71cb3787_3_bin_packing_sir_seed0-seed1``."""
    provenance = results.get("provenance") or {}
    launched = re.sub(r"[^0-9T]", "", str(provenance.get("launched_at") or ""))[:15] or "unlaunched"
    commit = str(provenance.get("commit") or "nocommit")[:8]
    name = folder.name if (folder / ".hydra").is_dir() else f"{folder.parent.name}-{folder.name}"
    return f"{launched}_{commit}_{name}"


def kept_results(results: Mapping[str, Any]) -> dict[str, Any]:
    """results.json as kept: without the keys trials.csv gives again (uniform's included)."""
    out = {k: v for k, v in results.items() if k not in DERIVED_KEYS}
    if isinstance(out.get("uniform"), Mapping):
        out["uniform"] = {k: v for k, v in out["uniform"].items() if k not in DERIVED_KEYS}
    return out


def keep_run(folder: Path, results: Mapping[str, Any], root: Path) -> Path:
    """Copy the run's cited files into ``root/<run id>/`` and return that folder. A folder kept
    already with the same results is left as it is; one holding other results is refused."""
    dest = root / run_id(folder, results)
    kept = kept_results(results)
    existing = dest / RESULTS_FILE
    if existing.is_file():
        if json.loads(existing.read_text()) != json.loads(json.dumps(kept)):
            raise RunFilesError(f"{dest}: holds another run's results; refusing to replace them")
        return dest
    dest.mkdir(parents=True, exist_ok=True)
    for name in KEPT_FILES:
        if (folder / name).is_file():
            shutil.copyfile(folder / name, dest / name)
    atomic_write_json(existing, kept)
    return dest
