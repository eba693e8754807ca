"""GANDI against its baselines on the toy, over seeds, under both budget protocols.

* equal epochs (the paper's protocol): every model trains ``train.max_epochs`` epochs, so
  GANDI and gan_unweighted (2030 rows, 64 batches an epoch) take ~65x the steps of a GAN on
  Dp (30 rows, one batch an epoch);
* equal steps: the GAN on Dp gets as many generator steps as GANDI took.

Prints one row per model and protocol (mean and per-seed distance_to_p (energy distance),
mmd_to_p and off_mode_fraction)
and writes the raw rows to a JSON file. Run: python benchmarks/toy_protocols.py [--seeds 5]
"""

from __future__ import annotations

import argparse
import json
import logging
import tempfile
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

CONF = str(Path(__file__).resolve().parents[1] / "conf")
QUIET = ["domain=toy_gmm", "train.histograms=false", "train.figure_every=1000000", "train.checkpoint_every=null"]


def run_one(job: tuple[str, int, list[str]]) -> dict:
    label, seed, overrides = job
    import torch
    from hydra import compose, initialize_config_dir

    from gandi.main import run

    logging.disable(logging.INFO)
    torch.set_num_threads(1)
    with initialize_config_dir(config_dir=CONF, version_base="1.3"):
        cfg = compose("config", overrides=[*overrides, *QUIET, f"seed={seed}"])
    with tempfile.TemporaryDirectory() as tmp:
        r = run(cfg, Path(tmp))
    return {"label": label, "seed": seed, "distance_to_p": r["distance_to_p"], "off_mode_fraction": r["off_mode_fraction"], "mmd_to_p": r["mmd_to_p"],
            "w_error": r["w_error"], "generator_steps": r["training"].get("generator_steps"),
            "epochs": r["training"].get("epochs"), "seconds": r["seconds"]}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--seeds", type=int, default=5)
    parser.add_argument("--epochs", type=int, default=100)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--out", default="outputs/benchmarks/toy_protocols.json")
    args = parser.parse_args()
    seeds = range(args.seeds)
    ep = f"train.max_epochs={args.epochs}"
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
        "gan, equal steps (paper optim)": ["model=gan", "optim=paper", "train.max_epochs=null", f"train.max_steps={gandi_steps}"],
        "uniform": ["model=uniform"],
    }
    jobs = [(label, s, o) for label, o in configs.items() for s in seeds]
    t0 = time.perf_counter()
    with ProcessPoolExecutor(args.workers) as pool:
        rows = list(pool.map(run_one, jobs))
    print(f"toy_gmm, n_p=30, n_q=2000, seeds {list(seeds)}, {time.perf_counter() - t0:.0f} s\n")
    for key in ("distance_to_p", "mmd_to_p", "off_mode_fraction"):
        print(f"{key}: mean [per seed]")
        for label in configs:
            rs = [r for r in rows if r["label"] == label]
            v = [r[key] for r in rs]
            print(f"  {label:32s} {rs[0]['generator_steps'] or 0:6d} steps  {np.mean(v):.3f} {np.round(v, 3).tolist()}")
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    Path(args.out).write_text(json.dumps(rows, indent=1))
    print(f"\nrows written to {args.out}")


if __name__ == "__main__":
    main()
