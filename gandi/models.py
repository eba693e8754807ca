"""The model registry: every sampler the framework trains, evaluates and reports, in one table.

An entry says what the sampler trains on (a ``gandi.training_data`` builder, or None for an
untrained sampler), which module is trained on it (``build_module``; default the GAN), how a
trained one is loaded from a checkpoint for planning, and how the report draws it. Training
(``gandi.learn``), evaluation (``gandi.evaluate``), the config check and the report read this
table; a new sampler is an entry here plus a ``conf/model/`` file.

A module is a ``gandi.trainer.TrainModule`` trained on the builder's tensors (rows of
(action, context[, weight])), with ``sample(context, noise)`` for the training figures, a
``sampling_generator`` (the net (noise, context) -> action that plans after training) and
``export_weights()`` holding that net as ``generator``, which is what
``GeneratorSampler.from_checkpoint`` loads.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

from gandi.cvae import cvae_module
from gandi.errors import ConfigError
from gandi.gan import GANModule
from gandi.rng import Streams
from gandi.samplers import GeneratorSampler
from gandi.search import Sampler
from gandi.settings import LearnSettings
from gandi.trainer import TrainModule
from gandi.training_data import TargetBuilder, bootstrap, on_target, pool
from gandi.weighted_gan import weighted_gan_module, weighted_pool

# (settings, action dim, context shape) -> the module to train, its initial weights drawn from
# torch's global generator, which training seeds just before
ModuleBuilder = Callable[[LearnSettings, int, tuple[int, ...]], TrainModule]


def gan_module(settings: LearnSettings, action_dim: int, context_shape: tuple[int, ...]) -> GANModule:
    """The paper's GAN: D and G of the configured architecture, noise from its own stream."""
    arch = settings.arch
    return GANModule(arch.discriminator(action_dim, context_shape), arch.generator(action_dim, context_shape),
                     settings.optim, noise_seed=Streams(settings.train.seed).gan_noise_seed())


@dataclass(frozen=True)
class ModelSpec:
    name: str
    targets: TargetBuilder | None  # what its GAN trains on; None: not trained (the uniform sampler)
    colour: str  # in the report's curves
    in_sample_figure: bool = False  # drawn in the report's samples.png
    # (checkpoint path, device) -> a sampler with sample_batch(contexts, rng), as GeneratorSampler has,
    # which evaluation buffers per context
    load_sampler: Callable[[str, str], Sampler] = GeneratorSampler.from_checkpoint
    build_module: ModuleBuilder = gan_module

    @property
    def trained(self) -> bool:
        return self.targets is not None


MODELS: dict[str, ModelSpec] = {spec.name: spec for spec in (
    ModelSpec("uniform", None, "0.4"),
    ModelSpec("gan", on_target, "tab:blue", in_sample_figure=True),
    ModelSpec("gan_unweighted", pool, "tab:orange"),
    ModelSpec("gan_weighted", weighted_pool, "tab:brown", build_module=weighted_gan_module),
    ModelSpec("gandi", bootstrap, "tab:red", in_sample_figure=True),
    ModelSpec("cvae", on_target, "tab:purple", build_module=cvae_module),
)}


def model_spec(name: str) -> ModelSpec:
    """The registry entry for ``model.name``, or a ConfigError naming the key."""
    if name not in MODELS:
        raise ConfigError(f"model.name: must be one of {list(MODELS)} (got {name!r})")
    return MODELS[name]
