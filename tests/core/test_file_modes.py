"""Atomic writes leave files with the mode the umask gives, as a plain open() would, not mkstemp's 0600.

The umask is process-wide, so each case runs in its own subprocess."""

from __future__ import annotations

import json
import stat
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]

# writes each kind of file under the umask argv[1] into the folder argv[2]; argv[3] == "fallback"
# hides /proc/self/status, so the umask is read by os.umask set-and-restore instead
WRITER = """
import os, sys
from pathlib import Path
os.umask(int(sys.argv[1], 8))
import torch
import gandi.core.io
from gandi.learn.training.checkpoint import GENERATOR_FORMAT, save_checkpoint
if sys.argv[3] == "fallback":
    gandi.core.io._PROC_STATUS = Path("/nonexistent/status")
out = Path(sys.argv[2])
with open(out / "plain.txt", "w") as f:
    f.write("for reference")
gandi.core.io.atomic_write_text(out / "notes.txt", "hello")
gandi.core.io.atomic_write_json(out / "results.json", {"success_rate": 0.5})
save_checkpoint(out / "epoch_001.pt", {"generator": {"w": torch.zeros(2)}}, GENERATOR_FORMAT)
print(oct(gandi.core.io.current_umask()), oct(os.umask(0)))
"""

WRITTEN = ("notes.txt", "results.json", "epoch_001.pt")


def _write_under(umask: str, folder: Path, how: str = "proc") -> str:
    proc = subprocess.run(
        [sys.executable, "-c", WRITER, umask, str(folder), how], cwd=ROOT, capture_output=True, text=True, timeout=300
    )
    assert proc.returncode == 0, proc.stderr
    return proc.stdout.split()


def _mode(path: Path) -> int:
    return stat.S_IMODE(path.stat().st_mode)


@pytest.mark.parametrize("umask, mode", [("022", 0o644), ("002", 0o664)])
def test_atomic_writes_get_the_umask_mode(tmp_path, umask, mode):
    read, after = _write_under(umask, tmp_path)
    assert int(read, 8) == int(after, 8) == int(umask, 8)  # read, and left as it was
    assert _mode(tmp_path / "plain.txt") == mode
    assert {name: oct(_mode(tmp_path / name)) for name in WRITTEN} == {name: oct(mode) for name in WRITTEN}
    assert json.loads((tmp_path / "results.json").read_text()) == {"success_rate": 0.5}
    assert not list(tmp_path.glob(".*.tmp"))  # no temporary file left behind


def test_the_umask_fallback_without_proc_gives_the_same_modes(tmp_path):
    read, after = _write_under("002", tmp_path, how="fallback")
    assert int(read, 8) == int(after, 8) == 0o002  # the set-and-restore put the umask back
    assert {_mode(tmp_path / name) for name in WRITTEN} == {0o664}
