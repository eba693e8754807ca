"""OmegaConf resolvers the configs use, registered when gandi is imported:

- ``${sum:a,b,...}``: the sum of numbers (stow's state context has n_obstacles + n_objects rows).
- ``${seed_label:${seed},${train.seeds}}``: ``seed3`` for one seed, ``seeds0-1-2`` for a
  ``train.seeds`` job (the run and sweep folder names).
- ``${selection_of:${model.family}}``: how a family's epoch is chosen by default (``eval.select_by``):
  ``nll`` for a flow, which has a held-out likelihood, ``trials`` (the paper's searches) otherwise.
"""

from __future__ import annotations

from typing import Any

from omegaconf import OmegaConf


def seed_label(seed: int, seeds: Any) -> str:
    return f"seed{seed}" if seeds is None else "seeds" + "-".join(str(s) for s in seeds)


def selection_of(family: str) -> str:
    return "nll" if family == "flow" else "trials"


def register() -> None:
    if not OmegaConf.has_resolver("sum"):
        OmegaConf.register_new_resolver("sum", lambda *values: sum(values))
    if not OmegaConf.has_resolver("seed_label"):
        OmegaConf.register_new_resolver("seed_label", seed_label)
    if not OmegaConf.has_resolver("selection_of"):
        OmegaConf.register_new_resolver("selection_of", selection_of)
