"""Training speed: steps/s for GAN and GANDI on the toy, the Trainer's overhead against a bare
torch loop doing the same steps, and one seed against three seeds trained as one batch
(``train.seeds``, ``gandi.learn.training.seed_batch``) on the dense and the conv architectures.
Prints tables; run: python benchmarks/train_speed.py"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np
import torch

from gandi.learn.generators.gan import GANModule
from gandi.learn.options import ArchSettings, OptimSettings
from gandi.learn.ratio.importance import RatioModule
from gandi.learn.training.callbacks import ModelCheckpoint, ProgressLog
from gandi.learn.training.logger import TensorBoardLogger
from gandi.learn.training.seed_batch import fit_seed_batch
from gandi.learn.training.trainer import ShuffledBatches, Trainer, seed_everything
from gandi.plan.data import ActionScaler

ARCH = ArchSettings(
    "dense", noise_dim=4, d_hidden=(64, 64), g_hidden=(64, 64), w_hidden=(64, 64), d_activation="leaky_relu"
)
STABLE = OptimSettings("stable", 2e-4, 2e-4, (0.5, 0.999), 0.999)


def _data(n: int) -> tuple[torch.Tensor, torch.Tensor]:
    rng = np.random.default_rng(0)
    scaler = ActionScaler(np.array([-0.5, -0.5]), np.array([4.5, 3.5]))
    a = scaler.to_unit(rng.normal([2.0, 1.0], 0.5, size=(n, 2)))
    return torch.as_tensor(a, dtype=torch.float32), torch.zeros(n, 0)


def _module() -> GANModule:
    seed_everything(0)
    return GANModule(ARCH.discriminator(2, (0,)), ARCH.generator(2, (0,)), STABLE)


def bare_loop(data, steps: int, batch_size: int = 32) -> float:
    """The same training_step calls with no Trainer: shuffle, slice, step. Returns seconds."""
    module = _module()
    opts = module.configure_optimizers()
    g = torch.Generator().manual_seed(0)
    n, done, t0 = len(data[0]), 0, time.perf_counter()
    while done < steps:
        perm = torch.randperm(n, generator=g)
        for i in range(0, n, batch_size):
            idx = perm[i : i + batch_size]
            module.training_step((data[0][idx], data[1][idx]), opts)
            done += 1
            if done == steps:
                break
    return time.perf_counter() - t0


def trainer_loop(data, steps: int, workdir: Path | None, batch_size: int = 32) -> float:
    """The Trainer with the pipeline's callbacks (checkpoint every epoch, TensorBoard scalars,
    progress lines) when ``workdir`` is given, or none."""
    callbacks, logger = [], None
    if workdir is not None:
        logger = TensorBoardLogger(workdir / "tb", enabled_histograms=False)
        callbacks = [ModelCheckpoint(workdir / "checkpoints"), ProgressLog("bench", 1e9)]
    trainer = Trainer(max_epochs=None, max_steps=steps, seed=0, callbacks=callbacks, logger=logger)
    t0 = time.perf_counter()
    trainer.fit(_module(), ShuffledBatches(data, batch_size))
    seconds = time.perf_counter() - t0
    if logger is not None:
        logger.close()
    return seconds


def ratio_steps_per_second(n_p: int, n_q: int, steps: int) -> float:
    seed_everything(0)
    module = RatioModule(ARCH.ratio(2, (0,)))
    opt = module.configure_optimizers()
    p, q = _data(n_p), _data(n_q)
    t0 = time.perf_counter()
    for _ in range(steps):
        module.training_step((p, q), opt)
    return steps / (time.perf_counter() - t0)


# the pipeline's dense nets on bin packing's omega context, and the paper's conv stacks on stow's (10 x 2)
# with the appendix's 256 filters and with 64
SEED_BATCH_CASES = {
    "dense 64-64, context (2,)": (ARCH, (2,), 3),
    **{
        f"conv {filters} filters, context (10, 2)": (
            ArchSettings(
                "conv",
                noise_dim=32,
                d_hidden=(32, 256, 32),
                g_hidden=(32, 32, 32),
                w_hidden=(32, 32, 32),
                d_activation="leaky_relu",
                conv_filters=filters,
                init="glorot",
            ),
            (10, 2),
            3,
        )
        for filters in (256, 64)
    },
}


def _seed_batch_data(context: tuple[int, ...], action_dim: int, n: int = 2000, distinct: int = 20):
    """n rows over ``distinct`` contexts: an experience cache's actions share their episode's context."""
    g = torch.Generator().manual_seed(0)
    contexts = torch.randn(distinct, *context, generator=g)[torch.randint(distinct, (n,), generator=g)]
    return torch.rand(n, action_dim, generator=g) * 2 - 1, contexts


def _gan(arch: ArchSettings, context: tuple[int, ...], action_dim: int, seed: int) -> GANModule:
    seed_everything(seed)
    return GANModule(
        arch.discriminator(action_dim, context), arch.generator(action_dim, context), STABLE, noise_seed=seed
    )


def seed_batch_rates(
    arch: ArchSettings, context: tuple[int, ...], action_dim: int, steps: int, seeds: int = 3
) -> tuple[float, float]:
    """(steps/s of one seed alone, steps/s of each seed of a batch of ``seeds``), Trainer with no callbacks."""
    data = _seed_batch_data(context, action_dim)
    module = _gan(arch, context, action_dim, 0)
    t0 = time.perf_counter()
    Trainer(max_epochs=None, max_steps=steps, seed=0).fit(module, ShuffledBatches(data, 32))
    alone = steps / (time.perf_counter() - t0)
    modules = [_gan(arch, context, action_dim, s) for s in range(seeds)]
    trainers = [Trainer(max_epochs=None, max_steps=steps, seed=s) for s in range(seeds)]
    t0 = time.perf_counter()
    fit_seed_batch(trainers, modules, [ShuffledBatches(data, 32) for _ in modules], [Path("/nonexistent")] * seeds)
    return alone, steps / (time.perf_counter() - t0)


def print_seed_batches(repeats: int) -> None:
    print(
        "\n3 seeds: one at a time against one batch (gandi.learn.training.seed_batch); GAN steps, batch 32, "
        f"stable optim (EMA); best of {repeats}"
    )
    print(f"{'architecture':36s} {'1 seed steps/s':>15s} {'batch: steps/s/seed':>20s} {'throughput':>11s}")
    for label, (arch, context, action_dim) in SEED_BATCH_CASES.items():
        steps = 600 if arch.kind == "dense" else 60
        runs = [seed_batch_rates(arch, context, action_dim, steps) for _ in range(repeats)]
        alone, batched = max(r[0] for r in runs), max(r[1] for r in runs)
        print(f"{label:36s} {alone:15.0f} {batched:20.0f} {3 * batched / alone:10.2f}x")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--steps", type=int, default=3000)
    parser.add_argument("--repeats", type=int, default=3, help="best of N for each timing")
    args = parser.parse_args()
    torch.set_num_threads(1)
    print(
        f"torch {torch.__version__}, 1 thread, {args.steps} generator steps (1 D + 1 G update each), "
        f"batch 32, dense 64-64 nets; best of {args.repeats}\n"
    )
    print(
        f"{'setting':44s} {'bare s':>8s} {'Trainer s':>10s} {'+ckpt/tb s':>11s} {'steps/s':>8s} "
        f"{'overhead':>9s} {'w/ ckpt':>8s}"
    )
    for label, n in (
        ("GANDI / gan_unweighted: 2030 rows, 64 b/epoch", 2030),
        ("GAN on Dp: 30 rows, 1 batch/epoch", 30),
    ):
        data = _data(n)
        times: dict[str, list[float]] = {"bare": [], "plain": [], "full": []}
        with tempfile.TemporaryDirectory() as tmp:
            for i in range(args.repeats):  # interleaved, so drift in machine load hits all three alike
                times["bare"].append(bare_loop(data, args.steps))
                times["plain"].append(trainer_loop(data, args.steps, None))
                times["full"].append(trainer_loop(data, args.steps, Path(tmp) / str(i)))
        bare, plain, full = (min(times[k]) for k in ("bare", "plain", "full"))
        print(
            f"{label:44s} {bare:8.2f} {plain:10.2f} {full:11.2f} {args.steps / plain:8.0f} "
            f"{100 * (plain / bare - 1):8.1f}% {100 * (full / bare - 1):7.1f}%"
        )
    print(f"\nimportance net (full batch, n_p=24, n_q=1600): {ratio_steps_per_second(24, 1600, 1000):.0f} steps/s")
    print_seed_batches(args.repeats)


if __name__ == "__main__":
    main()
