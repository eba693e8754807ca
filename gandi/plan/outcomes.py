"""Per-trial outcomes: ``trials.csv`` beside a run's results.json, one row per search.

A row names the sampler, the run seed and the instance seed with its planner stream
(``repeat``), so that two samplers' rows on the same instance and stream pair up, across
runs and folders (``gandi.report.paired``). It keeps what the search spent, in each unit of
``gandi.plan.anytime``, on success the least count budget that still succeeds, what stopped
it (``stop``), and in an interleaved pair whether it ran first (``order`` 0) or second (1).
Files written before ``cpu_seconds``, ``stop`` and ``order`` existed read with them None.
"""

from __future__ import annotations

import csv
import io
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

TRIALS_FILE = "trials.csv"
COLUMNS = (
    "sampler",
    "run_seed",
    "instance",
    "repeat",
    "success",
    "sampled_actions",
    "checks",
    "seconds",
    "expansions",
    "needed_samples",
    "needed_checks",
    "cpu_seconds",
    "stop",
    "order",
)
ADDED_COLUMNS = ("cpu_seconds", "stop", "order")  # absent from files written before 2026-12-24


class OutcomesError(ValueError):
    """A trials.csv is not readable as one; the message names the file."""


@dataclass(frozen=True)
class Outcome:
    """One search, read back from trials.csv."""

    sampler: str
    run_seed: int
    instance: int
    repeat: int
    success: bool
    sampled_actions: int
    checks: int
    seconds: float
    expansions: int
    needed_samples: int | None
    needed_checks: int | None
    cpu_seconds: float | None = None  # the searching thread's CPU time (``seconds``: the wall clock's)
    stop: str | None = None  # what ended the search: "goal", "empty_queue" or the budget key that ran out
    order: int | None = None  # in an interleaved pair: 0 ran first, 1 second; None: not interleaved

    @property
    def pair_key(self) -> tuple[int, int, int]:
        """What the same search of another sampler shares: run seed, instance, planner stream."""
        return self.run_seed, self.instance, self.repeat

    @property
    def needed(self) -> dict[str, int]:
        """As ``gandi.plan.anytime.SpentTrial.needed``: on success, the least count budget per unit."""
        out = {"samples": self.needed_samples, "checks": self.needed_checks}
        return {k: v for k, v in out.items() if v is not None}


def trial_rows(trials: Iterable[Any], sampler: str, run_seed: int) -> list[dict[str, Any]]:
    """``trials`` (``gandi.evaluate.trials.Trial``) as rows of trials.csv."""
    return [
        {
            "sampler": sampler,
            "run_seed": run_seed,
            "instance": t.seed,
            "repeat": t.repeat,
            "success": int(t.success),
            "sampled_actions": t.sampled_actions,
            "checks": t.checks,
            "seconds": round(float(t.seconds), 6),
            "expansions": t.expansions,
            "needed_samples": t.needed.get("samples") if t.success else None,
            "needed_checks": t.needed.get("checks") if t.success else None,
            "cpu_seconds": round(float(t.cpu_seconds), 6),
            "stop": t.stop,
            "order": t.order,
        }
        for t in trials
    ]


def rows_text(rows: Sequence[dict[str, Any]]) -> str:
    """Rows as the CSV text of trials.csv (None as an empty cell)."""
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=COLUMNS, lineterminator="\n")
    writer.writeheader()
    writer.writerows({k: "" if r.get(k) is None else r[k] for k in COLUMNS} for r in rows)
    return buf.getvalue()


def _optional_int(value: str | None) -> int | None:
    return None if value in ("", None) else int(value)


def _optional_float(value: str | None) -> float | None:
    return None if value in ("", None) else float(value)


def read_outcomes(path: Path) -> list[Outcome]:
    """The rows of one trials.csv."""
    try:
        with open(path, newline="") as f:
            reader = csv.DictReader(f)
            missing = [c for c in COLUMNS if c not in (reader.fieldnames or []) and c not in ADDED_COLUMNS]
            if missing:
                raise OutcomesError(f"{path}: no column {', '.join(missing)} (not a trials.csv)")
            return [
                Outcome(
                    r["sampler"],
                    int(r["run_seed"]),
                    int(r["instance"]),
                    int(r["repeat"]),
                    r["success"] == "1",
                    int(r["sampled_actions"]),
                    int(r["checks"]),
                    float(r["seconds"]),
                    int(r["expansions"]),
                    _optional_int(r["needed_samples"]),
                    _optional_int(r["needed_checks"]),
                    _optional_float(r.get("cpu_seconds")),
                    r.get("stop") or None,
                    _optional_int(r.get("order")),
                )
                for r in reader
            ]
    except (OSError, UnicodeDecodeError, ValueError, KeyError) as e:
        if isinstance(e, OutcomesError):
            raise
        raise OutcomesError(f"{path}: not a readable trials.csv: {e}") from e
