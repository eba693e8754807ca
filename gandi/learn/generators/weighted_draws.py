"""A trained generator's draws weighed by the feasibility model (``model.feasibility`` of the
models with a generator: the GANs, the CVAE).

Training fits P_hat(feasible | context, action) on every draw of the experience's searches
(``gandi.learn.classifiers.feasibility``) beside the generator, into ``checkpoints/feasibility.pt``. At
planning time each action returned is one of ``feasibility_candidates`` generated ones, drawn
with probability proportional to P_hat ** ``feasibility_power``: sampling importance
resampling of the generator toward what the domain accepts.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np

from gandi.core.errors import CheckpointError
from gandi.learn.classifiers.feasibility import FeasibilityScorer, classifier_entry, classifier_from_entry
from gandi.learn.generators.generator import GeneratorSampler, repeated_context
from gandi.learn.options import GeneratorSettings
from gandi.learn.training.checkpoint import load_checkpoint, save_checkpoint

FEASIBILITY_FORMAT = "gandi.feasibility/1"  # a generator model's feasibility classifier
FEASIBILITY_CHECKPOINT = "feasibility.pt"  # under the run's checkpoints/, beside the epochs' weights


def save_feasibility(checkpoint_dir: Path, scorer: FeasibilityScorer) -> Path:
    """Write the classifier beside a generator's checkpoints (atomically)."""
    return save_checkpoint(
        checkpoint_dir / FEASIBILITY_CHECKPOINT, {"feasibility": classifier_entry(scorer)}, FEASIBILITY_FORMAT
    )


def load_feasibility(generator_checkpoint: str | Path, device: str = "cpu") -> FeasibilityScorer:
    """The classifier saved beside ``generator_checkpoint`` (an ``epoch_XXX.pt``), or a
    CheckpointError that names the key and the file."""
    path = Path(generator_checkpoint).parent / FEASIBILITY_CHECKPOINT
    if not path.is_file():
        raise CheckpointError(
            f"model.feasibility: {path} is missing: the generator was trained without the feasibility "
            "model; retrain it with model.feasibility=true, or evaluate it with model.feasibility=false"
        )
    entry = load_checkpoint(path, FEASIBILITY_FORMAT, map_location=device)["feasibility"]
    try:
        return classifier_from_entry(entry, device)
    except (KeyError, RuntimeError, TypeError) as e:
        raise CheckpointError(f"{path}: the feasibility model does not load: {e}") from e


def weighted_choice(weights: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """One column per row of ``weights`` (n, m), drawn with probability proportional to the row's
    weights (uniformly where a row's weights are all zero)."""
    total = weights.sum(axis=1, keepdims=True)
    probabilities = np.where(total > 0, weights / np.where(total > 0, total, 1.0), 1.0 / weights.shape[1])
    below = probabilities.cumsum(axis=1) < rng.random((len(weights), 1))
    return np.minimum(below.sum(axis=1), weights.shape[1] - 1)


class FeasibilityWeighted:
    """A ``GeneratorSampler`` whose every action is one of ``candidates`` generated ones, drawn by
    ``feasibility`` (P_hat ** power); a drop-in for the generator (``BufferedSampler`` wraps it)."""

    def __init__(self, inner: GeneratorSampler, feasibility: FeasibilityScorer, candidates: int):
        self.inner, self.feasibility, self.candidates = inner, feasibility, candidates
        self.scaler, self.spec = inner.scaler, inner.spec

    @property
    def context_shape(self) -> tuple[int, ...]:
        return self.inner.context_shape

    def sample(self, context: np.ndarray, k: int, rng: np.random.Generator) -> np.ndarray:
        return self.sample_batch(repeated_context(context, self.context_shape, k), rng)

    def sample_batch(self, contexts: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """One action per context row, each the pick of ``candidates`` generated at that row."""
        contexts = np.asarray(contexts, dtype=np.float32)
        n, m = len(contexts), self.candidates
        drawn = self.inner.sample_batch(np.repeat(contexts, m, axis=0), rng).reshape(n, m, -1)
        pick = weighted_choice(self.feasibility.many(contexts, drawn), rng)
        return drawn[np.arange(n), pick]


def weighted_generator(
    generator: GeneratorSampler, options: GeneratorSettings | None
) -> GeneratorSampler | FeasibilityWeighted:
    """``generator`` as its model's settings plan with it: weighed by the feasibility model saved
    beside its checkpoint where ``model.feasibility`` asks for it."""
    if options is None or not options.feasibility:
        return generator
    if generator.feasibility is None:  # once per loaded generator, not per search
        if generator.source is None:
            raise CheckpointError("model.feasibility: weighs a generator loaded from its checkpoint; this one was not")
        generator.feasibility = load_feasibility(generator.source, str(generator.device))
    scorer = dataclasses.replace(generator.feasibility, power=options.feasibility_power)
    return FeasibilityWeighted(generator, scorer, options.feasibility_candidates)
