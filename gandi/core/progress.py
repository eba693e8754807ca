"""Progress of a long stage (collection, training, selection, evaluation): a tqdm bar with
counts, rate and ETA when stderr is a terminal, otherwise a log line every few seconds, so
that files and Slurm logs stay readable.

``GANDI_PROGRESS=bar`` or ``GANDI_PROGRESS=log`` forces one or the other.
"""

from __future__ import annotations

import contextlib
import logging
import os
import sys
import time
from collections.abc import Iterator

from tqdm import tqdm

_stage = ""  # the stage a job is in (gandi.run.job), for the line Ctrl-C prints
_latest: Progress | None = None  # the progress shown last


def enter_stage(name: str) -> None:
    global _stage, _latest
    _stage, _latest = name, None


@contextlib.contextmanager
def timed(seconds: dict[str, float], stage: str) -> Iterator[None]:
    """Record the wall-clock seconds of the block as ``seconds[stage]`` (results.json's ``stage_seconds``)."""
    t0 = time.perf_counter()
    yield
    seconds[stage] = round(time.perf_counter() - t0, 3)


def where_now() -> str:
    """The job's stage and the progress shown last: ``train (gan seed 0: 12/500 epochs)``."""
    shown = ""
    if _latest is not None:
        of = f"/{_latest.total}" if _latest.total else ""
        shown = f"{_latest.stage}: {_latest.count}{of} {_latest.unit}"
    if _stage and shown:
        return f"{_stage} ({shown})"
    return _stage or shown or "start-up"


def bars_wanted() -> bool:
    choice = os.environ.get("GANDI_PROGRESS", "auto")
    if choice in ("bar", "log"):
        return choice == "bar"
    return sys.stderr.isatty()


class Progress:
    """``update(n, status)`` as work gets done; ``close()`` at the end (a last log line)."""

    def __init__(
        self,
        stage: str,
        total: int | None,
        unit: str,
        logger: logging.Logger,
        every_seconds: float = 5.0,
        initial: int = 0,
    ):
        """``initial``: units done before this process started (a resumed stage); rates leave them out."""
        self.stage, self.total, self.unit, self.logger, self.every_seconds = stage, total, unit, logger, every_seconds
        self.count, self.initial, self.status = initial, initial, ""
        global _latest
        _latest = self
        self._t0 = self._last = time.perf_counter()
        self.bar = (
            tqdm(total=total, initial=initial, desc=stage, unit=f" {unit}", dynamic_ncols=True)
            if bars_wanted()
            else None
        )

    def update(self, n: int = 1, status: str = "") -> None:
        self.count += n
        self.status = status or self.status
        if self.bar is not None:
            if status:
                self.bar.set_postfix_str(status, refresh=False)
            self.bar.update(n)
            return
        now = time.perf_counter()
        if now - self._last >= self.every_seconds:
            self._last = now
            self._log(now)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()
        else:
            self._log(time.perf_counter())

    def _log(self, now: float) -> None:
        elapsed = max(now - self._t0, 1e-9)
        rate = (self.count - self.initial) / elapsed
        of = f"/{self.total}" if self.total else ""
        eta = ""
        if self.total and 0 < self.count < self.total and rate > 0:
            eta = f", ETA {_duration((self.total - self.count) / rate)}"
        status = f"; {self.status}" if self.status else ""
        self.logger.info(
            "%s: %d%s %s, %.2f %s/s%s%s", self.stage, self.count, of, self.unit, rate, self.unit, eta, status
        )


def _duration(seconds: float) -> str:
    minutes, secs = divmod(int(round(seconds)), 60)
    hours, minutes = divmod(minutes, 60)
    return f"{hours}:{minutes:02d}:{secs:02d}" if hours else f"{minutes}:{secs:02d}"
