"""Where a sweep's time goes: each stage's seconds summed over its runs, its share, and the
sweep's wall time. Reads a finished multirun folder (its runs' results.json ``stage_seconds``):

    python benchmarks/sweep_cost.py outputs/multirun/paper_bin_packing/<date_time>

Stages: collect (the uniform searches that fill the experience cache; jobs that find it
filled, or wait on its lock, count their wait), targets (the training data: GANDI's ratio
fit and bootstrap), train (the GAN; seeds of one ``train.seeds`` job share one batched
training, counted once), selection (the best epoch, planned on selection instances) and
evaluation (the chosen weights on held-out instances). The wall time runs from the sweep's
multirun.yaml to its last results.json.
"""

from __future__ import annotations

import argparse
from collections import defaultdict
from pathlib import Path

from gandi.report.sweep_results import gather

STAGES = ("collect", "targets", "train", "selection", "evaluation")


def stage_totals(sweep_dir: Path) -> tuple[dict[str, float], int, int]:
    """(seconds per stage summed over the runs, runs, runs without stage_seconds)."""
    totals: dict[str, float] = defaultdict(float)
    shared_training: dict[Path, float] = {}  # a train.seeds job's batched training, once per job folder
    runs = untimed = 0
    for job in gather(sweep_dir).finished:
        runs += 1
        stages = job.results.get("stage_seconds")
        if stages is None:
            untimed += 1
            continue
        for stage in STAGES:
            if stage == "train" and job.results.get("training", {}).get("trained_with_seeds"):
                shared_training[job.folder.parent] = max(shared_training.get(job.folder.parent, 0.0), stages[stage])
            else:
                totals[stage] += stages.get(stage, 0.0)
    totals["train"] += sum(shared_training.values())
    return dict(totals), runs, untimed


def wall_seconds(sweep_dir: Path) -> float | None:
    start = sweep_dir / "multirun.yaml"
    ends = [p.stat().st_mtime for p in sweep_dir.rglob("results.json")]
    if not start.is_file() or not ends:
        return None
    return max(ends) - start.stat().st_mtime


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("sweep", type=Path, help="a multirun folder")
    args = parser.parse_args()
    totals, runs, untimed = stage_totals(args.sweep)
    job_seconds = sum(totals.values())
    print(f"{args.sweep}: {runs} finished runs" + (f" ({untimed} without stage_seconds, left out)" if untimed else ""))
    print(f"{'stage':12s} {'seconds':>10s} {'share':>7s}")
    for stage in STAGES:
        seconds = totals.get(stage, 0.0)
        print(f"{stage:12s} {seconds:10.0f} {100 * seconds / max(job_seconds, 1e-9):6.1f}%")
    print(f"{'all':12s} {job_seconds:10.0f}")
    wall = wall_seconds(args.sweep)
    if wall is not None:
        print(f"wall time {wall / 60:.1f} min (multirun.yaml to the last results.json)")


if __name__ == "__main__":
    main()
