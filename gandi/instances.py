"""A disk cache of problem instances, for domains where making one is costly (a stow instance
is drawn until a greedy stow proves it solvable, ~1.5 s; every sweep job plans the same
selection and evaluation instances).

A domain takes part by overriding ``DomainBase.instance_from_omega(seed, omega)``, the inverse of
``omega(instance)``. One ``<seed>.npy`` per instance, written atomically, under a key of the
domain's config (its budget aside, which does not change instances). A file that does not
load is remade and replaced: the instance is a deterministic function of the seed.
"""

from __future__ import annotations

import logging
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from gandi.domains import SAMPLER_ONLY_KEYS
from gandi.experience import cache_key
from gandi.io import atomic_write
from tasks.base import offers

log = logging.getLogger(__name__)


def instance_cache_dir(root: str | Path, domain_cfg: Mapping[str, Any]) -> Path:
    """Instances depend on the domain's problem keys, not on its budget, its training epochs or
    the context kind (``context_shape`` stays in the key, as it was before ``context`` existed,
    so existing caches remain valid; a state-context run makes its own copy once)."""
    ignored = ("budget", "train_epochs", "context", *SAMPLER_ONLY_KEYS)
    fields = {k: v for k, v in domain_cfg.items() if k not in ignored}
    return Path(root) / "instances" / str(domain_cfg["name"]) / cache_key(fields)


class InstanceStore:
    """``get(seed)``: the domain's instance for a seed, from ``directory`` when it is there.
    With ``directory`` None, or a domain without ``instance_from_omega``, it just makes it."""

    def __init__(self, domain: Any, directory: str | Path | None):
        self.domain = domain
        cacheable = offers(domain, "instance_from_omega")
        self.directory = Path(directory) if directory is not None and cacheable else None

    def get(self, seed: int) -> Any:
        if self.directory is None:
            return self.domain.instance(seed)
        path = self.directory / f"{seed}.npy"
        if path.is_file():
            try:
                return self.domain.instance_from_omega(seed, np.load(path))
            except (OSError, ValueError) as e:
                log.warning("%s: unreadable cached instance (%s); making it again", path, e)
        instance = self.domain.instance(seed)
        omega = np.asarray(self.domain.omega(instance))
        atomic_write(path, lambda f: np.save(f, omega))
        return instance
