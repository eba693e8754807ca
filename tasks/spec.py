"""What gandi knows of a domain: one ``DomainSpec`` per domain, registered once by the domain's
own module of this package (``register``).

A spec gives the domain's name (``domain.name``), the typed keys of each of its conf/domain/
presets (a preset names its schema in its defaults list: ``- /schema/domain@_here_: <preset>``),
how its config builds it, whether the planner plans it, and how the report's samples figure lays
it out. ``domain_specs()`` imports every module of this package once, so adding a domain is its
module here plus its conf/domain/ file; gandi reads the specs and names no domain.

The keys a domain declares are its own: gandi adds those every planned domain has (``name``,
``context_shape``, ``train_epochs``, ``budget``; ``gandi.config.schema``). Each key declares its
role (``gandi.core.declare``): PROBLEM keys make the instances, SEARCH keys change the uniform
searches on them, SAMPLER keys only the learned sampler; they decide the caches' keys.
"""

from __future__ import annotations

import functools
import importlib
import pkgutil
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

from omegaconf import MISSING as MISSING  # the schema's unset value, for the domains' keys

from gandi.core.declare import Added, Identity, Role, at_least, metadata
from gandi_tasks.figure import SampleLayout

PROBLEM = metadata(Role.PROBLEM)
SAMPLER = metadata(Role.SAMPLER)
PENALTY = metadata(Role.PROBLEM, range=at_least(0))  # per earlier expansion of a node, as planner.reconsider_penalty
# what learned samplers condition on; the experience cache predates the key
CONTEXT = metadata(
    Role.SEARCH, Added(since="2026-12-15", absent="omega", omitted_from=frozenset({Identity.EXPERIENCE}))
)
IK = metadata(Role.PROBLEM, Added(since="2026-12-17", absent="pybullet"))  # pybullet: the only IK before the key


@dataclass(frozen=True)
class DomainSpec:
    """One domain as gandi sees it."""

    name: str  # domain.name
    # the domain group as plain values -> the domain; a bad value raises ValueError("<key>: <what>")
    build: Callable[[Mapping[str, Any]], Any]
    # conf/domain/ preset -> the dataclass of its own keys, with their roles (module docstring)
    presets: Mapping[str, type] = field(default_factory=dict)
    # planned by Algorithm 1 (a gandi_tasks.base.PlanningDomain); False: the toy's density experiment
    planned: bool = True
    # the built domain -> its samples figure; None: plain scatters
    layout: Callable[[Any], SampleLayout] | None = None


_SPECS: dict[str, DomainSpec] = {}


def register(spec: DomainSpec) -> DomainSpec:
    """Add ``spec`` to the domains gandi knows (a name registers once)."""
    if spec.name in _SPECS and _SPECS[spec.name] is not spec:
        raise ValueError(f"domain {spec.name!r} is registered twice")
    _SPECS[spec.name] = spec
    return spec


@functools.cache
def _import_the_domains() -> None:
    """Import every module of this package, so that each domain's module registers its spec."""
    package = importlib.import_module(__package__ or "gandi_tasks")
    for module in pkgutil.iter_modules(package.__path__):
        importlib.import_module(f"{package.__name__}.{module.name}")


def domain_specs() -> Mapping[str, DomainSpec]:
    """Every registered domain by name, this package's modules imported first (once)."""
    _import_the_domains()
    return _SPECS
