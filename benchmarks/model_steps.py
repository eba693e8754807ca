"""Training step time of every model in the registry that trains a module, on bin-packing-shaped batches.

Each model's module is built as training builds it (its ``TrainModuleFit.build_module`` from the
composed config; sir trains none), then ``training_step`` runs on random batches of 32 rows of the domain's
action and context shapes (weights of 1 for a weighted loss). Rounds alternate between the
models, so a loaded machine slows them alike; prints steps/s and the ratio to the GAN.

Run: python benchmarks/model_steps.py [--steps 2000 --rounds 3] [overrides, e.g. domain.context=state]
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np
import torch
from hydra import compose, initialize_config_dir

from gandi.config.schema import register_schema
from gandi.config.settings import RunSettings
from gandi.learn.registry import MODELS
from gandi.learn.training.module_fit import TrainModuleFit
from gandi.learn.training.trainer import seed_everything

CONF = str(Path(__file__).resolve().parents[1] / "conf")


def steps_per_second(model: str, overrides: list[str], steps: int) -> float:
    register_schema()  # the presets name the schema (gandi/config/schema.py)
    with initialize_config_dir(config_dir=CONF, version_base="1.3"):
        cfg = compose("config", overrides=["domain=bin_packing", f"model={model}", *overrides])
    learn = RunSettings.from_config(cfg).learn
    context_shape = tuple(cfg.domain.context_shape)
    seed_everything(0)
    fit = MODELS[model].fit
    assert isinstance(fit, TrainModuleFit)
    module = fit.build_module(learn, 2, context_shape)
    optimizers = module.configure_optimizers()
    g = torch.Generator().manual_seed(0)
    batch = (torch.rand(32, 2, generator=g) * 2 - 1, torch.randn(32, *context_shape, generator=g), torch.ones(32))
    module.train()
    t0 = time.perf_counter()
    for _ in range(steps):
        module.training_step(batch, optimizers)
    return steps / (time.perf_counter() - t0)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=2000)
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("overrides", nargs="*")
    args = parser.parse_args()
    torch.set_num_threads(1)
    trained = [name for name, spec in MODELS.items() if spec.trained and isinstance(spec.fit, TrainModuleFit)]
    rates: dict[str, list[float]] = {name: [] for name in trained}
    for _ in range(args.rounds):
        for name in trained:
            rates[name].append(steps_per_second(name, args.overrides, args.steps))
    base = np.median(rates["gan"])
    print(
        f"bin packing {' '.join(args.overrides)}: {args.steps} training steps x {args.rounds} rounds, "
        "batch 32, one thread"
    )
    print(f"{'model':16s} {'steps/s (median)':>16s} {'vs gan':>7s}  per round")
    for name in trained:
        print(
            f"{name:16s} {np.median(rates[name]):16.0f} {np.median(rates[name]) / base:7.2f}  "
            f"{[round(r) for r in rates[name]]}"
        )


if __name__ == "__main__":
    main()
