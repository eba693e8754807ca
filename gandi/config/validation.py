"""Checks of the composed config, run before anything is written, with errors naming the key.

Types are the schema's job (``gandi/config/schema.py``, checked by OmegaConf while Hydra
composes), and each number's range is declared beside its field and checked by
``gandi.config.inputs``. What is left here is what neither can say: keys added with ``+``, rules
that span several keys, and choices of open tables (models, context encoders), read from their
torch-free sides (``gandi.learn.models``, ``gandi.learn.options.CONTEXT_KINDS``): torch loads only
to ask whether a CUDA device is there.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from typing import Any

from omegaconf import DictConfig, ListConfig, OmegaConf

from gandi.config.inputs import check_inputs
from gandi.core.errors import ConfigError
from gandi.learn.models import model_of
from gandi.learn.options import CONTEXT_KINDS


def unknown_keys(node: Any, prefix: str = "") -> list[tuple[str, list[str]]]:
    """Keys of ``node`` that its schema does not declare, each with the keys it does.

    Hydra lets ``+key=value`` add to a structured node; a key the code never reads would be
    ignored silently, so it is refused here."""
    out: list[tuple[str, list[str]]] = []
    if isinstance(node, DictConfig):
        schema = OmegaConf.get_type(node)
        declared = [f.name for f in dataclasses.fields(schema)] if dataclasses.is_dataclass(schema) else None
        for key in node.keys():
            full = f"{prefix}{key!s}"
            if declared is not None and key not in declared:
                out.append((full, declared))
            else:
                out.extend(unknown_keys(node._get_node(key), f"{full}."))
    return out


def not_a_key(key: str, declared: Sequence[str]) -> str:
    """The refusal of ``key``, which its group's schema does not declare (``declared`` are its keys)."""
    group = key.rpartition(".")[0] or "the config"
    return f"{key}: not a key of {group}; its keys are {', '.join(declared)}"


def _non_empty(cfg: DictConfig, key: str) -> None:
    values = OmegaConf.select(cfg, key)
    if not values:
        raise ConfigError(f"{key}: must be a non-empty list of integers >= 1 (got {_shown(values)})")


def _shown(value: Any) -> Any:
    return OmegaConf.to_container(value) if isinstance(value, (DictConfig, ListConfig)) else value


def validate(cfg: DictConfig) -> None:
    """Raise ConfigError naming the first bad key."""
    unknown = unknown_keys(cfg)
    if unknown:
        raise ConfigError(not_a_key(*unknown[0]))
    check_inputs(cfg)
    seeds = cfg.train.seeds
    if seeds is not None and (not seeds or len(set(seeds)) != len(seeds)):
        raise ConfigError(
            f"train.seeds: must be null or a non-empty list of distinct integers >= 0 (got {_shown(seeds)})"
        )
    select, every = cfg.eval.select_every, cfg.train.checkpoint_every
    if select is not None and every is not None and select % every != 0:
        raise ConfigError(
            f"eval.select_every: must be a multiple of train.checkpoint_every ({every}), since "
            f"selection tests only epochs that have a checkpoint (got {select})"
        )
    model_of(cfg.model.name)  # one of the registry's
    if cfg.arch.kind not in CONTEXT_KINDS:  # an open registry: extensions add kinds to it
        raise ConfigError(f"arch.kind: must be one of {CONTEXT_KINDS} (got {cfg.arch.kind!r})")
    for key in ("arch.d_hidden", "arch.g_hidden", "arch.w_hidden"):
        _non_empty(cfg, key)
    device = str(cfg.device)
    if device.startswith("cuda") and not _cuda_available():
        raise ConfigError(f"device: torch sees no CUDA device on this machine; use device=cpu (got {device!r})")
    if not (device == "cpu" or device.startswith("cuda")):
        raise ConfigError(f"device: must be 'cpu' or 'cuda[:N]' (got {device!r})")


def _cuda_available() -> bool:
    import torch  # only for a cuda device: the other checks run before torch loads

    return bool(torch.cuda.is_available())
