"""The importance ratio's health against RuLSIF's alpha, before any GAN is trained.

For each alpha, training seed and episode count it fits GANDI's ratio net on the cached
uniform-sampler experience of the configured domain (collected if missing, as gandi.main
would) and prints w_hat's effective sample size as a share of the pool and the bootstrap's
unique actions: the numbers on which ``model.importance.alpha`` is chosen, with no success
rate involved. On the toy it also prints the ratio's error against the true relative ratio
p / (alpha p + (1 - alpha) q) on fresh q samples.

Run: python benchmarks/ratio_alpha.py --alphas 0,0.1,0.2 --episodes 10,20 --seeds 0,1,2 [overrides...]
"""

from __future__ import annotations

import argparse
import logging
import tempfile
from dataclasses import replace
from pathlib import Path

import numpy as np
import torch
from hydra import compose, initialize_config_dir

from gandi.config.schema import register_schema
from gandi.config.settings import RunSettings
from gandi.core.rng import Streams
from gandi.evaluate.metrics import ratio_nmse
from gandi.learn.fitting import training_tensors
from gandi.learn.training_data import TargetInputs, bootstrap
from gandi.plan.data import ActionScaler, ContextScaler
from gandi.plan.domains import make_planning_domain
from gandi.plan.experience import labelled_actions
from gandi.plan.samplers import learned_actions
from gandi.run.planning import collect_experience
from gandi_tasks.toy_gmm import ToyGMM

CONF = str(Path(__file__).resolve().parents[1] / "conf")


def health(run: RunSettings, alpha: float, seed: int, on, off) -> dict:
    """Fit the ratio with ``alpha`` and training seed ``seed``; the bootstrap's numbers."""
    learn = run.learn
    settings = replace(learn, train=replace(learn.train, seed=seed), importance=replace(learn.importance, alpha=alpha))
    with tempfile.TemporaryDirectory() as tmp:
        inputs = TargetInputs(settings, on, off, Path(tmp), None)
        bootstrap(inputs)
    info = inputs.info
    return {
        "ess_share": info["w_hat_ess_share"],
        "unique": info["bootstrap_unique"],
        "pool": len(on[0]) + len(off[0]),
        "val_loss": info["importance"]["val_loss_w"],
        "ratio": inputs.ratio,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--alphas", default="0,0.1,0.2")
    parser.add_argument("--episodes", default="10,20")
    parser.add_argument("--seeds", default="0,1,2")
    parser.add_argument("overrides", nargs="*", help="Hydra overrides (default: the bin packing default)")
    args = parser.parse_args()
    logging.basicConfig(level=logging.WARNING)
    logging.getLogger("gandi").setLevel(logging.ERROR)
    torch.set_num_threads(1)
    register_schema()  # the presets name the schema (gandi/config/schema.py)
    with initialize_config_dir(config_dir=CONF, version_base="1.3"):
        cfg = compose("config", overrides=["model=gandi", *args.overrides])
    run = RunSettings.from_config(cfg)
    alphas = [float(a) for a in args.alphas.split(",")]
    seeds = [int(s) for s in args.seeds.split(",")]
    print(
        f"{'alpha':>5s} {'episodes':>8s} {'seed':>4s} {'pool':>5s} {'ESS share':>9s} {'unique':>6s} "
        f"{'held-out LSIF':>13s} {'ratio error':>11s}",
        flush=True,
    )
    if run.domain["name"] == "toy_gmm":
        toy = ToyGMM.from_config(run.domain)
        scaler, none = ActionScaler(toy.action_low, toy.action_high), ContextScaler.fit(np.zeros((2, 0)))
        for seed in seeds:
            p, q = toy.sample_experience(Streams(seed).toy_experience())
            held = toy.q.sample(5000, np.random.default_rng([seed, 99]))
            for alpha in alphas:
                h = health(
                    run,
                    alpha,
                    seed,
                    training_tensors(p, np.zeros((len(p), 0)), scaler, none),
                    training_tensors(q, np.zeros((len(q), 0)), scaler, none),
                )
                w_hat = h["ratio"].weights(*training_tensors(held, np.zeros((len(held), 0)), scaler, none)).numpy()
                truth = toy.true_ratio(held)
                relative = truth / (alpha * truth + (1 - alpha))
                print(
                    f"{alpha:5.2f} {'-':>8s} {seed:4d} {h['pool']:5d} {h['ess_share']:9.3f} {h['unique']:6d} "
                    f"{h['val_loss']:13.3f} {ratio_nmse(w_hat, relative):11.3f}",
                    flush=True,
                )
        return
    domain = make_planning_domain(run.domain)
    scaler = ActionScaler(domain.action_low, domain.action_high)
    for n in (int(e) for e in args.episodes.split(",")):
        episodes, _ = collect_experience(run, domain, n)
        data = labelled_actions(episodes, lambda contexts, actions: learned_actions(domain, actions))
        context_scaler = ContextScaler.fit(np.concatenate([data.on_contexts, data.off_contexts]))
        on = training_tensors(data.on_actions, data.on_contexts, scaler, context_scaler)
        off = training_tensors(data.off_actions, data.off_contexts, scaler, context_scaler)
        for seed in seeds:
            for alpha in alphas:
                h = health(run, alpha, seed, on, off)
                print(
                    f"{alpha:5.2f} {n:8d} {seed:4d} {h['pool']:5d} {h['ess_share']:9.3f} {h['unique']:6d} "
                    f"{h['val_loss']:13.3f} {'-':>11s}",
                    flush=True,
                )


if __name__ == "__main__":
    main()
