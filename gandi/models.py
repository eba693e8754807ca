"""The model registry: every sampler the framework trains, evaluates and reports, in one table.

An entry says what the sampler trains on (a ``gandi.training_data`` builder, or None for an
untrained sampler), how a trained one is loaded from a checkpoint for planning, and how the
report draws it. Training (``gandi.learn``), evaluation (``gandi.evaluate``), the config check
and the report read this table; a new sampler is an entry here plus a ``conf/model/`` file.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

from gandi.errors import ConfigError
from gandi.samplers import GeneratorSampler
from gandi.search import Sampler
from gandi.training_data import TargetBuilder, bootstrap, on_target, pool


@dataclass(frozen=True)
class ModelSpec:
    name: str
    targets: TargetBuilder | None  # what its GAN trains on; None: not trained (the uniform sampler)
    colour: str  # in the report's curves
    in_sample_figure: bool = False  # drawn in the report's samples.png
    # (checkpoint path, device) -> a sampler with sample_batch(contexts, rng), as GeneratorSampler has,
    # which evaluation buffers per context
    load_sampler: Callable[[str, str], Sampler] = GeneratorSampler.from_checkpoint

    @property
    def trained(self) -> bool:
        return self.targets is not None


MODELS: dict[str, ModelSpec] = {spec.name: spec for spec in (
    ModelSpec("uniform", None, "0.4"),
    ModelSpec("gan", on_target, "tab:blue", in_sample_figure=True),
    ModelSpec("gan_unweighted", pool, "tab:orange"),
    ModelSpec("gandi", bootstrap, "tab:red", in_sample_figure=True),
)}


def model_spec(name: str) -> ModelSpec:
    """The registry entry for ``model.name``, or a ConfigError naming the key."""
    if name not in MODELS:
        raise ConfigError(f"model.name must be one of {list(MODELS)}, got {name!r}")
    return MODELS[name]
