"""Three seeds of bin packing's GAN (conf/arch/dense.yaml, the stable preset, batch 32, omega
context (2,), 3-d actions) trained one after another against as one batch
(``gandi.learn.training.seed_batch``), when each seed has its own number of rows (its own episodes) and
when all have the same. Trainer with no callbacks, one torch thread; prints each repeat's
seconds and the min and median.

run: python benchmarks/seed_batch_speed.py [--epochs 20] [--repeats 5] [--rows 1700,2000,2300]
     python benchmarks/seed_batch_speed.py --only batched --repeats 1   # one timing, for an outside timer
"""

from __future__ import annotations

import argparse
import statistics
import time
from collections.abc import Callable, Sequence
from pathlib import Path

import torch
from train_speed import ARCH, _gan, _seed_batch_data

from gandi.learn.training.seed_batch import fit_seed_batch
from gandi.learn.training.trainer import ShuffledBatches, Trainer

CONTEXT, ACTION_DIM, BATCH = (2,), 3, 32


def _sources(rows: Sequence[int]) -> list[ShuffledBatches]:
    return [ShuffledBatches(_seed_batch_data(CONTEXT, ACTION_DIM, n), BATCH) for n in rows]


def one_after_another(rows: Sequence[int], epochs: int) -> float:
    """Seconds to train every seed alone, one after another."""
    t0 = time.perf_counter()
    for seed, source in enumerate(_sources(rows)):
        Trainer(max_epochs=epochs, seed=seed).fit(_gan(ARCH, CONTEXT, ACTION_DIM, seed), source)
    return time.perf_counter() - t0


def batched(rows: Sequence[int], epochs: int) -> float:
    """Seconds to train the seeds as one batch."""
    modules = [_gan(ARCH, CONTEXT, ACTION_DIM, seed) for seed in range(len(rows))]
    trainers = [Trainer(max_epochs=epochs, seed=seed) for seed in range(len(rows))]
    t0 = time.perf_counter()
    fit_seed_batch(trainers, modules, _sources(rows), [Path("/nonexistent")] * len(rows))
    return time.perf_counter() - t0


WAYS: dict[str, Callable[[Sequence[int], int], float]] = {"alone": one_after_another, "batched": batched}


def _row(label: str, rows: Sequence[int], epochs: int, times: dict[str, list[float]]) -> str:
    """Min / median seconds of each way, steps/s at the medians, and the median of the repeats'
    paired speed-ups (each repeat ran both ways back to back)."""
    steps = epochs * sum(-(-n // BATCH) for n in rows)  # every seed's own steps
    alone, batch = (statistics.median(times[k]) for k in WAYS)
    speedup = statistics.median(a / b for a, b in zip(times["alone"], times["batched"]))
    cells = [f"{min(times[k]):6.2f} / {statistics.median(times[k]):6.2f}" for k in WAYS]
    return (
        f"{label:28s} {steps:7d} {cells[0]:>17s} {cells[1]:>17s} {steps / alone:10.0f} {steps / batch:10.0f} "
        f"{speedup:7.2f}x"
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--epochs", type=int, default=20)
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--rows", default="1700,2000,2300", help="each seed's rows, comma separated")
    parser.add_argument("--only", choices=sorted(WAYS), help="time one way once, on the ragged rows, and print it")
    args = parser.parse_args()
    torch.set_num_threads(1)
    ragged = [int(n) for n in args.rows.split(",")]
    if args.only:
        print(f"{args.only}: {WAYS[args.only](ragged, args.epochs):.2f} s")
        return
    for way in WAYS.values():  # warm-up: torch's first calls are slower
        way(ragged, 1)
    cases = {f"ragged {'/'.join(map(str, ragged))}": ragged, f"equal {ragged[1]} each": [ragged[1]] * len(ragged)}
    print(f"torch {torch.__version__}, 1 thread, {args.epochs} epochs, batch {BATCH}; {args.repeats} repeats")
    print(
        f"{'rows of the 3 seeds':28s} {'steps':>7s} {'alone s min/med':>17s} {'batch s min/med':>17s} "
        f"{'alone st/s':>10s} {'batch st/s':>10s} {'speed-up':>8s}"
    )
    for label, rows in cases.items():
        times: dict[str, list[float]] = {k: [] for k in WAYS}
        for _ in range(args.repeats):  # interleaved, so drift in machine load hits both alike
            for key, way in WAYS.items():
                times[key].append(way(rows, args.epochs))
        print(_row(label, rows, args.epochs, times))


if __name__ == "__main__":
    main()
