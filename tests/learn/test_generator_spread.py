"""GeneratorSpread: the training-health number (a sampler's spread for one context over the data's)."""

from __future__ import annotations

import torch

from gandi.learn.training.callbacks import GeneratorSpread
from gandi.learn.training.module_fit import health_contexts
from gandi.learn.training.trainer import TrainModule


class ScaledNoise(TrainModule):
    """Samples N(context, scale^2) per dimension: its spread is ``scale`` whatever the context."""

    def __init__(self, scale: torch.Tensor):
        super().__init__()
        self.scale = scale

    def sample(self, context: torch.Tensor, noise: torch.Generator | None = None) -> torch.Tensor:
        return context[:, :2] + self.scale * torch.randn(len(context), 2, generator=noise)


def test_spread_is_the_samplers_std_over_the_targets_per_dimension():
    contexts = torch.arange(16, dtype=torch.float32).reshape(8, 2)
    callback = GeneratorSpread(contexts, target_std=torch.tensor([0.5, 2.0]), every_n_epochs=1, draws=4000)
    spread = callback.measure(ScaledNoise(torch.tensor([0.5, 0.2])))
    assert abs(spread[0] - 1.0) < 0.05 and abs(spread[1] - 0.1) < 0.005
    assert callback.measure(ScaledNoise(torch.zeros(2))) == [0.0, 0.0]  # collapsed to a point per context
    assert callback.measure(ScaledNoise(torch.tensor([0.5, 0.2]))) == spread  # its own noise: repeatable


def test_health_contexts_are_distinct_training_contexts():
    rows = torch.tensor([[0.0], [0.0], [1.0], [2.0], [2.0], [3.0]])
    picked = health_contexts(rows, count=3)
    assert picked.tolist() == [[0.0], [2.0], [3.0]]
    assert health_contexts(rows[:2], count=8).tolist() == [[0.0]]
    assert health_contexts(torch.zeros(5, 0)).shape == (1, 0)  # the toy has no context
