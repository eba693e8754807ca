"""Building domains from their config (``cfg.domain``): the one place that maps names to tasks."""

from __future__ import annotations

from typing import Any, Mapping

from gandi.errors import ConfigError
from tasks.base import PlanningDomain


def _bin_packing(domain_cfg: Mapping[str, Any]) -> PlanningDomain:
    from tasks.bin_packing import BinPacking

    n_obj, size_max = list(domain_cfg["n_obj_choices"]), list(domain_cfg["size_max"])
    if len(n_obj) != len(size_max):
        raise ConfigError(f"domain.size_max needs one entry per domain.n_obj_choices ({len(n_obj)}), got {len(size_max)}")
    try:
        return BinPacking(n_obj_choices=n_obj, size_max=dict(zip(n_obj, size_max)))
    except ValueError as e:
        raise ConfigError(f"domain (bin_packing): {e}") from e


def _stow(domain_cfg: Mapping[str, Any]) -> PlanningDomain:
    from tasks.stow import Stow

    return Stow()


def _reconfiguration(domain_cfg: Mapping[str, Any]) -> PlanningDomain:
    from tasks.reconfiguration import Reconfiguration

    try:
        return Reconfiguration(min_blockers=int(domain_cfg["min_blockers"]))
    except ValueError as e:
        raise ConfigError(f"domain (reconfiguration): {e}") from e


# Domain config keys that change no uniform-sampler search: how learned samplers are batched
# at evaluation. Caches of instances and experience leave them out of their keys.
SAMPLER_ONLY_KEYS = ("sampler_buffer", "sampler_lookahead")

PLANNING_DOMAINS = {"bin_packing": _bin_packing, "stow": _stow, "reconfiguration": _reconfiguration}


def make_planning_domain(domain_cfg: Mapping[str, Any]) -> PlanningDomain:
    name = domain_cfg["name"]
    if name not in PLANNING_DOMAINS:
        raise ConfigError(f"domain.name {name!r} is not a planning domain; available: {', '.join(PLANNING_DOMAINS)}")
    domain = PLANNING_DOMAINS[name](domain_cfg)
    check_context_shape(domain_cfg, tuple(domain.context_shape))
    return domain


def check_context_shape(domain_cfg: Mapping[str, Any], actual: tuple[int, ...]) -> None:
    """The configured ``domain.context_shape`` must be what the domain produces."""
    configured = tuple(domain_cfg["context_shape"])
    if configured != actual:
        raise ConfigError(f"domain.context_shape is {list(configured)} but {domain_cfg['name']} produces contexts "
                          f"of shape {list(actual)}")
