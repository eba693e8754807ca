"""Building domains from their config (``cfg.domain``): the one place that maps names to tasks.

A key the mapping lacks takes the task's own default, so a library caller may leave out
``context``, ``ik`` and the like. A config read back from an older run folder goes through
``gandi.config.identity.migrated`` first, which gives it the keys added since at the values
runs had before them (``domain.ik``: pybullet)."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from gandi.core.errors import ConfigError
from gandi_tasks.base import PlanningDomain


def _bin_packing(domain_cfg: Mapping[str, Any]) -> PlanningDomain:
    from gandi_tasks.bin_packing import BinGeometry, BinPacking

    n_obj = list(domain_cfg["n_obj_choices"])
    sizes: dict[str, dict[int, float]] = {}
    for key in ("size_min", "size_max"):
        values = list(domain_cfg[key])
        if len(values) != len(n_obj):
            raise ConfigError(
                f"domain.{key}: needs one entry per domain.n_obj_choices ({len(n_obj)}) (got {len(values)})"
            )
        sizes[key] = {int(n): float(v) for n, v in zip(n_obj, values)}
    width, depth = float(domain_cfg["width"]), float(domain_cfg["depth"])
    try:  # the messages start with the bad argument's name, which is its key here
        return BinPacking(
            BinGeometry(width, depth),
            n_obj,
            sizes["size_min"],
            sizes["size_max"],
            **_given(domain_cfg, "context", "ik"),
        )
    except ValueError as e:
        raise ConfigError(f"domain.{e}") from e


def _stow(domain_cfg: Mapping[str, Any]) -> PlanningDomain:
    from gandi_tasks.stow import PAPER_CROWDING, Crowding, Stow

    crowding = _given(domain_cfg, *vars(PAPER_CROWDING))
    for key, value in crowding.items():
        kind = int if isinstance(getattr(PAPER_CROWDING, key), int) else (int, float)
        if isinstance(value, bool) or not isinstance(value, kind):
            raise ConfigError(f"domain.{key}: must be {'an integer' if kind is int else 'a number'} (got {value!r})")
    try:
        return Stow(
            crowding=Crowding(**crowding),
            **_given(
                domain_cfg, "context", "uniform_placements", "ik", "base_proposal", "base_frame", "relative_uniform"
            ),
        )
    except ValueError as e:  # the messages start with the bad argument's name, which is its key here
        raise ConfigError(f"domain.{e}") from e


def _given(domain_cfg: Mapping[str, Any], *keys: str) -> dict[str, Any]:
    """Those of ``keys`` the domain's config has (the others take the task's defaults)."""
    return {key: domain_cfg[key] for key in keys if key in domain_cfg}


def _reconfiguration(domain_cfg: Mapping[str, Any]) -> PlanningDomain:
    from gandi_tasks.reconfiguration import Reconfiguration

    try:
        return Reconfiguration(min_blockers=int(domain_cfg["min_blockers"]), **_given(domain_cfg, "ik"))
    except ValueError as e:
        raise ConfigError(f"domain (reconfiguration): {e}") from e


PLANNING_DOMAINS = {"bin_packing": _bin_packing, "stow": _stow, "reconfiguration": _reconfiguration}


def make_planning_domain(domain_cfg: Mapping[str, Any]) -> PlanningDomain:
    name = domain_cfg["name"]
    if name not in PLANNING_DOMAINS:
        raise ConfigError(
            f"domain.name: not a planning domain; available: {', '.join(PLANNING_DOMAINS)} (got {name!r})"
        )
    domain = PLANNING_DOMAINS[name](domain_cfg)
    check_context_shape(domain_cfg, tuple(domain.context_shape))
    return domain


def check_context_shape(domain_cfg: Mapping[str, Any], actual: tuple[int, ...]) -> None:
    """The configured ``domain.context_shape`` must be what the domain produces. Where the
    domain has a ``context`` choice, its config picks the shape from ``context_shapes`` by it
    (conf/domain/bin_packing.yaml), and a mismatch names the entry to fix."""
    configured = domain_cfg["context_shape"]
    configured = None if configured is None else tuple(configured)
    if configured == actual:
        return
    shown = "null" if configured is None else list(configured)
    hint = ""
    if "context" in domain_cfg:
        context = domain_cfg["context"]
        table = f" (the config's domain.context_shapes.{context})" if "context_shapes" in domain_cfg else ""
        hint = f" with domain.context={context}{table}"
    raise ConfigError(
        f"domain.context_shape: {domain_cfg['name']} produces contexts of shape {list(actual)}{hint} (got {shown})"
    )
