"""A run stopped part-way, as a user meets it in a real process: Ctrl-C (SIGINT) prints where
the run was and the command that resumes it, and that command finishes it as if it had never
stopped; a failed write (a full disk, made here with RLIMIT_FSIZE) is one line naming the file,
and leaves no half-written file."""

from __future__ import annotations

import json
import os
import resource
import shlex
import signal
import subprocess
import sys
import time
from pathlib import Path

from gandi.run.job import run

TOY_GAN = [
    "domain=toy_gmm",
    "model=gan",
    "train.max_epochs=150",
    "train.last_every_seconds=0",
    "train.checkpoint_every=null",
    "train.histograms=false",
    "train.figure_every=100000",
    "eval.n_samples=300",
    "eval.ratio_points=300",
]
TIMINGS = ("seconds", "stage_seconds", "train_seconds", "targets_seconds", "steps_per_second", "resumed_from_epoch")


def _ctrl_c_as_in_a_shell() -> None:
    """SIGINT at its default and unblocked in the child, as a shell starts a command: a test
    worker may have inherited it ignored (a process that starts with SIGINT ignored never gets
    Python's KeyboardInterrupt handler; a fresh-clone CI run met it twice)."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)
    signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT})


def _env() -> dict[str, str]:
    return {k: v for k, v in os.environ.items() if k != "HYDRA_FULL_ERROR"}


def _results(run_dir: Path) -> dict:
    """The run's results without its timings and its launches (provenance)."""
    results = json.loads((run_dir / "results.json").read_text())
    results.pop("provenance")
    for part in (results, results["training"]):
        for key in TIMINGS:
            part.pop(key, None)
    return results


def test_ctrl_c_prints_the_resume_command_and_it_finishes_the_run_as_if_uninterrupted(tmp_path, compose_cfg):
    whole = tmp_path / "whole"
    run(compose_cfg(*TOY_GAN), whole)  # the uninterrupted reference, in this process: the stop is under test
    stopped = tmp_path / "stopped"
    proc = subprocess.Popen(
        [sys.executable, "-m", "gandi.main", *TOY_GAN, f"hydra.run.dir={stopped}"],
        cwd=tmp_path, env=_env(), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
        preexec_fn=_ctrl_c_as_in_a_shell,
    )  # fmt: skip
    last = stopped / "checkpoints" / "last.pt"
    deadline = time.monotonic() + 120
    while not last.exists() and proc.poll() is None and time.monotonic() < deadline:
        time.sleep(0.05)
    proc.send_signal(signal.SIGINT)  # training has begun: last.pt is written every epoch
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, err
    [line] = err.strip().splitlines()
    assert line.startswith("interrupted at train (gan seed 0: ") and "Traceback" not in err
    command = shlex.split(line.partition("; resume with: ")[2])
    assert command[:3] == ["python", "-m", "gandi.main"] and command[-1] == f"hydra.run.dir={stopped}"
    assert not (stopped / "results.json").exists()
    again = subprocess.run([sys.executable, *command[1:]], cwd=tmp_path, env=_env(), capture_output=True, text=True)
    assert again.returncode == 0, again.stderr
    resumed = json.loads((stopped / "results.json").read_text())
    assert resumed["training"]["resumed_from_epoch"] > 0
    first, resumes = resumed["provenance"], resumed["provenance"]["resumes"]
    assert len(resumes) == 1 and resumes[0]["launched_at"] >= first["launched_at"]  # its launch, then its resume
    assert _results(stopped) == _results(whole)


def test_a_failed_write_is_one_line_naming_the_file_and_leaves_no_partial_file(tmp_path):
    def small_files() -> None:  # every file this process writes stops at 30 kB: a disk that fills up
        resource.setrlimit(resource.RLIMIT_FSIZE, (30_000, 30_000))
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)

    run_dir = tmp_path / "run"
    done = subprocess.run(
        [sys.executable, "-m", "gandi.main", *TOY_GAN, "train.max_epochs=20", f"hydra.run.dir={run_dir}"],
        cwd=tmp_path, env=_env(), capture_output=True, text=True, preexec_fn=small_files,
    )  # fmt: skip
    assert done.returncode == 1
    [line] = done.stderr.strip().splitlines()
    assert line.startswith(f"error: {run_dir / 'checkpoints'}") and "File too large" in line, line
    assert "rerun the same command to resume" in line
    assert not list(run_dir.rglob("*.tmp")) and not (run_dir / "results.json").exists()


def test_a_bad_resume_is_one_line_and_exit_2(tmp_path):
    done = subprocess.run(
        [sys.executable, "-m", "gandi.main", "resume=last", "domain=toy_gmm"],
        cwd=tmp_path, env=_env(), capture_output=True, text=True,
    )  # fmt: skip
    assert done.returncode == 2
    assert done.stderr.strip() == (
        f"error: resume: no folder under {tmp_path / 'outputs' / 'runs'} was launched with these overrides (got 'last')"
    )
    assert list(tmp_path.iterdir()) == []
