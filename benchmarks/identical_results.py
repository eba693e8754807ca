"""Are a refactor's results identical? Runs five small jobs (the main job, the paper's GANDI, sir,
the toy, a reconfiguration sweep) into a folder and writes what they computed, timings and
paths left out: each results.json, each trials.csv's count columns, and the cache's file
names. Compare two such digests, before and after a change, on the same machine (float
rounding differs between machines, so a digest is no reference across them).

    python benchmarks/identical_results.py --out /tmp/before
    python benchmarks/identical_results.py --out /tmp/after
    python benchmarks/identical_results.py --compare /tmp/before/digest.json /tmp/after/digest.json
"""

from __future__ import annotations

import argparse
import csv
import json
import subprocess
import sys
from pathlib import Path
from typing import Any

SMALL = ["train.episodes=4", "eval.repetitions=12", "eval.select_trials=2", "train.histograms=false"]
JOBS: dict[str, list[str]] = {
    "main": [],
    "paper_gandi": ["model.family=gan", "train.max_epochs=20"],
    "sir": ["model=sir"],
    "toy": ["domain=toy_gmm", "train.max_epochs=20"],
    "reconfiguration_sweep": [
        "--multirun",
        "domain=reconfiguration",
        "planner=bfs",
        "model=uniform,gan",
        "train.max_epochs=10",
    ],
}
TIMED = ("seconds", "per_second", "launched", "provenance", "cache", "shared_results", "trials_file")
TIMED_COLUMNS = {"seconds", "cpu_seconds"}


def computed(value: Any) -> Any:
    """``value`` without the keys that time or locate a run."""
    if isinstance(value, dict):
        return {k: computed(v) for k, v in value.items() if not any(t in k for t in TIMED)}
    if isinstance(value, list):
        return [computed(v) for v in value]
    return value


def digest(out: Path) -> dict[str, Any]:
    runs = out / "runs"
    paths = sorted(runs.rglob("results.json"))
    results = {str(path.relative_to(runs)): computed(json.loads(path.read_text())) for path in paths}
    trials = {}
    for path in sorted(runs.rglob("trials.csv")):
        with open(path, newline="") as f:
            trials[str(path.relative_to(runs))] = [
                {k: v for k, v in row.items() if k not in TIMED_COLUMNS} for row in csv.DictReader(f)
            ]
    caches = sorted(str(p.relative_to(out / "cache")) for p in (out / "cache").rglob("*") if p.is_file())
    return {"results": results, "trials": trials, "cache_files": caches}


def run_jobs(out: Path) -> None:
    for name, args in JOBS.items():
        folder = out / "runs" / name
        where = f"hydra.sweep.dir={folder}" if "--multirun" in args else f"hydra.run.dir={folder}"
        command = [sys.executable, "-m", "gandi.main", *args, *SMALL, f"collect.cache_dir={out / 'cache'}", where]
        print(f"{name}: {' '.join(command[3:])}", flush=True)
        subprocess.run(command, check=True, capture_output=True)


def differences(a: Any, b: Any, where: str = "") -> list[str]:
    if isinstance(a, dict) and isinstance(b, dict):
        return [d for k in sorted(a.keys() | b.keys()) for d in differences(a.get(k), b.get(k), f"{where}/{k}")]
    if isinstance(a, list) and isinstance(b, list) and len(a) == len(b):
        return [d for i, (x, y) in enumerate(zip(a, b)) for d in differences(x, y, f"{where}[{i}]")]
    return [] if a == b else [f"{where}: {a!r} != {b!r}"]


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, help="run the jobs into this (new) folder and write its digest.json")
    parser.add_argument("--compare", nargs=2, type=Path, metavar="DIGEST")
    args = parser.parse_args()
    if args.compare:
        found = differences(*(json.loads(p.read_text()) for p in args.compare))
        print("\n".join(found[:50]) or "identical")
        if len(found) > 50:
            print(f"... {len(found) - 50} more")
        return 1 if found else 0
    if args.out is None:
        parser.error("give --out or --compare")
    if args.out.exists():
        parser.error(f"--out: {args.out} exists; nothing is overwritten")
    run_jobs(args.out)
    path = args.out / "digest.json"
    path.write_text(json.dumps(digest(args.out), indent=1, sort_keys=True))
    print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
