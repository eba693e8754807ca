"""The same paired comparison idle and under load: what the instrument sees of the machine.

Runs one learned sampler against uniform on the same instances and planner streams twice,
each evaluation's pairs interleaved (``eval.compare_uniform``): once as the machine is, once
with ``--busy`` processes spinning beside it (two by default: both cores of a 2-core machine).
Then it prints each unit's paired difference from both runs' ``paired.csv``. Under a count
budget the searches are identical, so the equal-samples differences must be equal; CPU
seconds should move little; wall-clock seconds show what load does.

    python benchmarks/paired_under_load.py --out /tmp/load model=sir train.episodes=20 \\
        eval.seed_start=5000000 eval.repetitions=100
"""

from __future__ import annotations

import argparse
import csv
import multiprocessing
import subprocess
import sys
import time
from pathlib import Path


def spin(stop_at: float) -> None:
    """Keep one core busy until ``stop_at`` (time.time())."""
    x = 0
    while time.time() < stop_at:
        x += 1


def run(overrides: list[str], folder: Path) -> float:
    """One run of ``gandi.main`` into ``folder`` and its report; the run's wall seconds."""
    t0 = time.perf_counter()
    subprocess.run([sys.executable, "-m", "gandi.main", *overrides, f"hydra.run.dir={folder}"], check=True)
    seconds = time.perf_counter() - t0
    subprocess.run([sys.executable, "-m", "gandi.report", str(folder)], check=True, capture_output=True)
    return seconds


def differences(folder: Path) -> dict[str, tuple[str, str, str, str, str]]:
    """unit -> (difference, low, high, budget rule, budgets) from the run's paired.csv."""
    with open(folder / "paired.csv", newline="") as f:
        return {
            r["unit"]: (r["difference"], r["difference_low"], r["difference_high"], r["budget_rule"], r["budget"])
            for r in csv.DictReader(f)
        }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--out", type=Path, required=True, help="a new folder for the two runs")
    parser.add_argument("--busy", type=int, default=2, help="spinning processes beside the loaded run")
    parser.add_argument("--max-seconds", type=float, default=3600.0, help="the spinners stop by then at the latest")
    args, overrides = parser.parse_known_args()
    if args.out.exists():
        parser.error(f"--out: {args.out} exists; give a new folder")
    cache = [f"collect.cache_dir={args.out / 'cache'}"]
    idle_seconds = run([*overrides, *cache], args.out / "idle")
    spinners = [
        multiprocessing.Process(target=spin, args=(time.time() + args.max_seconds,), daemon=True)
        for _ in range(args.busy)
    ]
    for p in spinners:
        p.start()
    try:
        loaded_seconds = run([*overrides, *cache], args.out / "loaded")
    finally:
        for p in spinners:
            p.terminate()
    idle, loaded = differences(args.out / "idle"), differences(args.out / "loaded")
    print(f"run wall seconds: idle {idle_seconds:.0f}, with {args.busy} spinning processes {loaded_seconds:.0f}")
    print(f"{'unit':14s} {'idle: difference [95%]':34s} {'loaded':34s} shift  budgets idle / loaded")
    for unit in idle:
        a, b = idle[unit], loaded.get(unit)
        if b is None:
            continue
        shift = float(b[0]) - float(a[0])
        print(
            f"{unit:14s} {a[0]:>7s} [{a[1]:>7s}, {a[2]:>7s}] {a[3]:12s} {b[0]:>7s} [{b[1]:>7s}, {b[2]:>7s}] "
            f"{b[3]:12s} {shift:+.3f}  {a[4]} / {b[4]}"
        )


if __name__ == "__main__":
    main()
