"""Building domains from their config (``cfg.domain``) by their specs: each domain's module of
gandi_tasks registers one (``gandi_tasks.spec``), and nothing here names a domain.

A key the mapping lacks takes the task's own default, so a library caller may leave out
``context``, ``ik`` and the like. A config read back from an older run folder goes through
``gandi.config.identity.migrated`` first, which gives it the keys added since at the values
runs had before them (``domain.ik``: pybullet)."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from gandi.core.errors import ConfigError
from gandi_tasks.base import PlanningDomain
from gandi_tasks.spec import DomainSpec, domain_specs


def domain_spec(name: str) -> DomainSpec:
    """The spec of ``domain.name``; a ConfigError listing the known domains."""
    specs = domain_specs()
    if name not in specs:
        raise ConfigError(f"domain.name: not a domain; available: {', '.join(sorted(specs))} (got {name!r})")
    return specs[name]


def is_planned(name: object) -> bool:
    """Whether ``name`` is a domain the planner plans (not the toy, not an unknown name)."""
    spec = domain_specs().get(str(name))
    return spec is not None and spec.planned


def build_domain(domain_cfg: Mapping[str, Any]) -> Any:
    """The domain ``domain_cfg`` configures, its context shape checked against the config's;
    a bad value is a ConfigError naming its key."""
    spec = domain_spec(str(domain_cfg["name"]))
    try:
        domain = spec.build(domain_cfg)
    except ValueError as e:  # the spec's messages start with the bad key's name in the group
        raise ConfigError(f"domain.{e}") from e
    check_context_shape(domain_cfg, tuple(domain.context_shape))
    return domain


def planned_spec(name: str) -> DomainSpec:
    """The spec of a domain the planner plans; a ConfigError listing those domains."""
    spec = domain_spec(name)
    if not spec.planned:
        planned = sorted(n for n, s in domain_specs().items() if s.planned)
        raise ConfigError(f"domain.name: not a planning domain; available: {', '.join(planned)} (got {name!r})")
    return spec


def make_planning_domain(domain_cfg: Mapping[str, Any]) -> PlanningDomain:
    """``build_domain`` for a domain the planner plans."""
    planned_spec(str(domain_cfg["name"]))
    domain: PlanningDomain = build_domain(domain_cfg)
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
