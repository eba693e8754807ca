"""OmegaConf resolvers the configs use, registered when gandi is imported:

- ``${sum:a,b,...}``: the sum of numbers (stow's state context has n_obstacles + n_objects rows).
"""

from __future__ import annotations

from omegaconf import OmegaConf


def register() -> None:
    if not OmegaConf.has_resolver("sum"):
        OmegaConf.register_new_resolver("sum", lambda *values: sum(values))
