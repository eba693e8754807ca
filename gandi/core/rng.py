"""Named random streams: each consumer of randomness draws from its own sub-stream of a seed.

A stream is numpy's generator for a fixed entropy list, named after its consumer.
``Streams(run_seed)`` holds the streams of one run; collection's planner stream depends on the
instance alone, so experience is shared across run seeds.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

_BOOTSTRAP = 1
_ROLLOUT = 1
_TOY_EXPERIENCE = 0
_TOY_EVALUATION = 2
_COLLECTION = 7
_GAN_NOISE = 3
_CALIBRATION = 11
_FEASIBILITY_SPLIT = 13


@dataclass(frozen=True)
class Streams:
    """The streams of the run with seed ``seed``."""

    seed: int

    def planner(self, instance_seed: int, repeat: int = 0) -> np.random.Generator:
        """The planner's rng for one selection, evaluation or diagnostics search of an instance;
        ``repeat`` r > 0 is the r-th further, independent search of it (``eval.planner_seeds``)."""
        return np.random.default_rng([self.seed, instance_seed] if repeat == 0 else [self.seed, instance_seed, repeat])

    def bootstrap(self) -> np.random.Generator:
        """GANDI's resampling of the pool in proportion to w_hat."""
        return np.random.default_rng([self.seed, _BOOTSTRAP])

    def rollout(self, instance_seed: int, sampler_index: int) -> np.random.Generator:
        """gandi.diagnose: the draws of sampler number ``sampler_index`` along an instance's rollout."""
        return np.random.default_rng([self.seed, instance_seed, _ROLLOUT, sampler_index])

    def calibration(self) -> np.random.Generator:
        """sir's uniform candidates that measure its ratio's sharpness (``gandi.learn.ratio.sharpness``)."""
        return np.random.default_rng([self.seed, _CALIBRATION])

    def feasibility_split(self) -> np.random.Generator:
        """Which episodes' draws a feasibility (or base reach) classifier holds out
        (``gandi.learn.classifiers.feasibility``)."""
        return np.random.default_rng([self.seed, _FEASIBILITY_SPLIT])

    def gan_noise_seed(self) -> int:
        """The seed of the torch generator the GAN draws its training noise from."""
        return int(np.random.SeedSequence([self.seed, _GAN_NOISE]).generate_state(1, np.uint64)[0] >> 1)

    def toy_experience(self) -> np.random.Generator:
        return np.random.default_rng([self.seed, _TOY_EXPERIENCE])

    def toy_evaluation(self) -> np.random.Generator:
        return np.random.default_rng([self.seed, _TOY_EVALUATION])


def collection_planner(instance_seed: int) -> np.random.Generator:
    """The planner's rng for collecting experience on an instance (no run seed: caches are shared)."""
    return np.random.default_rng([instance_seed, _COLLECTION])
