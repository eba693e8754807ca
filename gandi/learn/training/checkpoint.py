"""Checkpoint files: written atomically, tagged with a format, loaded with errors that name the file."""

from __future__ import annotations

import io
import os
from pathlib import Path
from typing import Any

import torch

from gandi.core.errors import CheckpointError
from gandi.core.io import atomic_write

GENERATOR_FORMAT = "gandi.generator/1"  # per-epoch weights the evaluator needs
TRAINER_FORMAT = "gandi.trainer/1"  # full training state in last.pt
RATIO_FORMAT = "gandi.ratio/1"  # the trained importance-ratio net


def save_checkpoint(path: str | os.PathLike, payload: dict[str, Any], fmt: str) -> Path:
    """Save ``payload`` (plain containers and tensors only) under the format tag ``fmt``. It is
    serialised in memory first, so that a failed write (a full disk) raises the OSError itself,
    not torch's RuntimeError about its zip stream."""
    buffer = io.BytesIO()
    torch.save({"format": fmt, **payload}, buffer)
    return atomic_write(path, lambda f: f.write(buffer.getbuffer()))


def unreadable_remedy(path: Path) -> str:
    """What to do about an unreadable checkpoint of a run folder. Deleting ``last.pt`` makes the rerun
    train from epoch 0 and rewrite every checkpoint; an ``epoch_XXX.pt`` (or ``ratio.pt``) alone would
    not be rewritten while ``last.pt`` says training is done, so ``last.pt`` goes with it.
    ``overwrite=true`` only lets a run replace results.json; it does not remake checkpoints."""
    last = path.parent / "last.pt"
    doomed = [path] if path.name == last.name or not last.is_file() else [path, last]
    return (
        f"To recover, delete {' and '.join(map(str, doomed))} and rerun with the same settings and "
        "hydra.run.dir (training starts again from epoch 0; add overwrite=true if the folder already "
        "holds results.json), or start the run afresh in a new hydra.run.dir"
    )


class UnreadableCheckpoint(CheckpointError):
    """A checkpoint file that does not load; the message says how a run folder recovers."""

    def __init__(self, path: Path, reason: str):
        self.path, self.reason = path, reason
        super().__init__(f"{path}: not a readable checkpoint ({reason}). {unreadable_remedy(path)}")


def load_checkpoint(path: str | os.PathLike, fmt: str, map_location: str = "cpu") -> dict[str, Any]:
    """Load a checkpoint of format ``fmt``; a missing, truncated or foreign file raises CheckpointError."""
    path = Path(path)
    if not path.is_file():
        raise CheckpointError(f"{path}: no such checkpoint file")
    try:
        obj = torch.load(path, map_location=map_location, weights_only=True)
    except Exception as e:  # whatever a foreign file makes the unpickler raise (KeyError for a text file)
        raise UnreadableCheckpoint(path, f"truncated, corrupt or another kind of file: {type(e).__name__}") from e
    if not isinstance(obj, dict) or obj.get("format") != fmt:
        found = obj.get("format") if isinstance(obj, dict) else type(obj).__name__
        raise CheckpointError(f"{path}: expected a {fmt!r} checkpoint, found {found!r}")
    return obj
