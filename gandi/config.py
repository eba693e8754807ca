"""Checks of the composed config, run before anything is written, with errors naming the key."""

from __future__ import annotations

from typing import Any

import torch
from omegaconf import DictConfig, OmegaConf

from gandi.errors import ConfigError
from gandi.models import MODELS
from gandi.nets import CONTEXT_ENCODERS, INITS


def _int(cfg: DictConfig, key: str, minimum: int, nullable: bool = False) -> None:
    value: Any = OmegaConf.select(cfg, key, throw_on_missing=True)
    if value is None and nullable:
        return
    if not isinstance(value, int) or isinstance(value, bool) or value < minimum:
        null = " or null" if nullable else ""
        raise ConfigError(f"{key} must be an integer >= {minimum}{null}, got {value!r}")


def validate(cfg: DictConfig) -> None:
    """Raise ConfigError naming the first bad key."""
    _int(cfg, "seed", 0)
    _int(cfg, "threads", 1)
    _int(cfg, "train.episodes", 1, nullable=True)
    _int(cfg, "train.max_epochs", 1, nullable=True)
    _int(cfg, "train.max_steps", 1, nullable=True)
    if cfg.train.max_epochs is None and cfg.train.max_steps is None:
        raise ConfigError("train.max_epochs and train.max_steps are both null: set at least one")
    for key in ("train.batch_size", "train.figure_every", "train.histogram_every",
                "eval.n_samples", "eval.repetitions", "eval.select_trials", "eval.workers", "eval.sampler_buffer"):
        _int(cfg, key, 1)
    _int(cfg, "eval.select_every", 1, nullable=True)
    _int(cfg, "train.checkpoint_every", 1, nullable=True)
    select, every = cfg.eval.select_every, cfg.train.checkpoint_every
    if select is not None and every is not None and select % every != 0:
        raise ConfigError(f"eval.select_every ({select}) must be a multiple of train.checkpoint_every ({every}): "
                          "selection tests only epochs that have a checkpoint")
    _int(cfg, "eval.sampler_lookahead", 0)
    limit = cfg.eval.time_limit
    if limit is not None and (isinstance(limit, bool) or not isinstance(limit, (int, float)) or limit <= 0):
        raise ConfigError(f"eval.time_limit must be a positive number of seconds or null, got {limit!r}")
    mix = cfg.eval.uniform_mix
    if isinstance(mix, bool) or not isinstance(mix, (int, float)) or not 0.0 <= mix <= 1.0:
        raise ConfigError(f"eval.uniform_mix must be a number in [0, 1], got {mix!r}")
    if cfg.model.name not in MODELS:
        raise ConfigError(f"model.name must be one of {list(MODELS)}, got {cfg.model.name!r}")
    if not isinstance(cfg.collect.cache_instances, bool):
        raise ConfigError(f"collect.cache_instances must be true or false, got {cfg.collect.cache_instances!r}")
    if cfg.stage not in ("all", "collect", "train"):
        raise ConfigError(f"stage must be 'all', 'collect' or 'train', got {cfg.stage!r}")
    if cfg.arch.kind not in CONTEXT_ENCODERS:
        raise ConfigError(f"arch.kind must be one of {list(CONTEXT_ENCODERS)}, got {cfg.arch.kind!r}")
    if cfg.arch.init not in INITS:
        raise ConfigError(f"arch.init must be one of {list(INITS)}, got {cfg.arch.init!r}")
    device = str(cfg.device)
    if device.startswith("cuda") and not torch.cuda.is_available():
        raise ConfigError(f"device={device} but torch sees no CUDA device on this machine; use device=cpu")
    if not (device == "cpu" or device.startswith("cuda")):
        raise ConfigError(f"device must be 'cpu' or 'cuda[:N]', got {device!r}")
