"""GANDI against its baselines on the toy, over seeds, under both budget protocols.

* equal epochs (the paper's protocol): every model trains ``train.max_epochs`` epochs, so
  GANDI and gan_unweighted (2030 rows, 64 batches an epoch) take ~65x the steps of a GAN on
  Dp (30 rows, one batch an epoch);
* equal steps: the GAN on Dp gets as many generator steps as GANDI took.

Prints one row per model and protocol (mean and per-seed distance_to_p (energy distance),
mmd_to_p and off_mode_fraction)
and writes the raw rows to a JSON file. The header names the CPU and the kernel set torch
dispatches to (``ATEN_CPU_CAPABILITY`` chooses another): the values move with both.

Run: python benchmarks/toy_protocols.py [--seeds 5] [--seed-start 0]
     python benchmarks/toy_protocols.py --statistics   # tests/learn/test_toy_statistics.py's runs:
                                                       # seeds 10-19, each model's seeds as one batch
"""

from __future__ import annotations

import argparse
import json
import logging
import os
import tempfile
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

CONF = str(Path(__file__).resolve().parents[1] / "conf")
QUIET = ["domain=toy_gmm", "train.histograms=false", "train.figure_every=1000000", "train.checkpoint_every=null"]


def _row(label: str, seed: int, r: dict) -> dict:
    training = r["training"]
    return {
        "label": label,
        "seed": seed,
        "distance_to_p": r["distance_to_p"],
        "off_mode_fraction": r["off_mode_fraction"],
        "mmd_to_p": r["mmd_to_p"],
        "w_error": r["w_error"],
        "generator_steps": training.get("generator_steps"),
        "epochs": training.get("epochs"),
        "spread_share": training.get("spread_share"),
        "seconds": r["seconds"],
    }


def run_job(job: tuple[str, list[int], list[str]]) -> list[dict]:
    """One config's seeds: a run each, or with several seeds one ``train.seeds`` batch."""
    label, seeds, overrides = job
    import torch
    from hydra import compose, initialize_config_dir

    from gandi.config.schema import register_schema
    from gandi.run.job import run

    logging.disable(logging.INFO)
    torch.set_num_threads(1)
    register_schema()
    seed_keys = [f"seed={seeds[0]}"] if len(seeds) == 1 else [f"train.seeds=[{','.join(map(str, seeds))}]"]
    with initialize_config_dir(config_dir=CONF, version_base="1.3"):
        cfg = compose("config", overrides=[*overrides, *QUIET, *seed_keys])
    with tempfile.TemporaryDirectory() as tmp:
        r = run(cfg, Path(tmp))
    by_seed = r["seeds"] if "seeds" in r else {seeds[0]: r}
    return [_row(label, int(seed), by_seed[seed]) for seed in seeds]


def kernel_set() -> str:
    """The CPU and the kernel set torch dispatches to on it, with the variables that chose it."""
    import platform

    import torch

    cpu = platform.processor() or platform.machine()
    cpuinfo = Path("/proc/cpuinfo")
    if cpuinfo.is_file():
        names = [
            line.split(":", 1)[1].strip() for line in cpuinfo.read_text().splitlines() if line.startswith("model name")
        ]
        cpu = names[0] if names else cpu
    chosen = {
        k: os.environ[k]
        for k in ("ATEN_CPU_CAPABILITY", "MKL_ENABLE_INSTRUCTIONS", "ONEDNN_MAX_CPU_ISA")
        if k in os.environ
    }
    return f"{cpu}, torch {torch.__version__} kernels {torch.backends.cpu.get_cpu_capability()}" + (
        f" ({', '.join(f'{k}={v}' for k, v in chosen.items())})" if chosen else " (native)"
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--seeds", type=int, default=5)
    parser.add_argument("--seed-start", type=int, default=0)
    parser.add_argument("--epochs", type=int, default=100)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument(
        "--statistics",
        action="store_true",
        help="only tests/learn/test_toy_statistics.py's runs: gandi, gan_unweighted and gan, seeds 10-19, "
        "each model's seeds trained as one batch",
    )
    parser.add_argument("--out", default="outputs/benchmarks/toy_protocols.json")
    args = parser.parse_args()
    ep = f"train.max_epochs={args.epochs}"
    if args.statistics:
        seeds = list(range(10, 20))
        configs = {m: [f"model={m}", ep] for m in ("gandi", "gan_unweighted", "gan")}
        jobs = [(label, seeds, o) for label, o in configs.items()]
    else:
        seeds = list(range(args.seed_start, args.seed_start + args.seeds))
        # GANDI's step count at equal epochs: bootstrapped set of n_p + n_q = 2030 rows, batch 32
        gandi_steps = args.epochs * int(np.ceil(2030 / 32))
        configs = {
            "gandi (stable)": ["model=gandi", ep],
            "gandi, alpha 0.1 (stable)": ["model=gandi", ep, "model.importance.alpha=0.1"],
            "gan_weighted (stable)": ["model=gan_weighted", ep],
            "gan_unweighted (stable)": ["model=gan_unweighted", ep],
            "cvae, equal epochs": ["model=cvae", ep],
            "cvae, equal steps": ["model=cvae", "train.max_epochs=null", f"train.max_steps={gandi_steps}"],
            "gan, equal epochs (stable)": ["model=gan", ep],
            "gan, equal steps (stable)": ["model=gan", "train.max_epochs=null", f"train.max_steps={gandi_steps}"],
            "gandi (paper optim)": ["model=gandi", ep, "optim=paper"],
            "gan, equal steps (paper optim)": [
                "model=gan",
                "optim=paper",
                "train.max_epochs=null",
                f"train.max_steps={gandi_steps}",
            ],
            "uniform": ["model=uniform"],
        }
        jobs = [(label, [s], o) for label, o in configs.items() for s in seeds]
    t0 = time.perf_counter()
    with ProcessPoolExecutor(args.workers) as pool:
        rows = [row for job_rows in pool.map(run_job, jobs) for row in job_rows]
    print(f"toy_gmm, n_p=30, n_q=2000, seeds {seeds}, {time.perf_counter() - t0:.0f} s")
    print(f"on {kernel_set()}\n")
    keys = (
        ("distance_to_p", "off_mode_fraction", "w_error")
        if args.statistics
        else ("distance_to_p", "mmd_to_p", "off_mode_fraction")
    )
    for key in keys:
        print(f"{key}: mean, median [per seed]")
        for label in configs:
            v = [r[key] for r in rows if r["label"] == label]
            if None in v:
                continue
            steps = next(r["generator_steps"] for r in rows if r["label"] == label) or 0
            print(f"  {label:32s} {steps:6d} steps  {np.mean(v):.3f} {np.median(v):.3f} {np.round(v, 3).tolist()}")
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    Path(args.out).write_text(json.dumps({"kernel_set": kernel_set(), "rows": rows}, indent=1))
    print(f"\nrows written to {args.out}")


if __name__ == "__main__":
    main()
