"""A disk cache of problem instances, for domains where making one is costly (a stow instance
is drawn until a greedy stow proves it solvable, ~1.5 s; every sweep job plans the same
selection and evaluation instances).

A domain takes part by overriding ``DomainBase.instance_from_omega(seed, omega)``, the inverse of
``omega(instance)``. One ``<seed>.npy`` per instance, written atomically, under a key of the
domain's config (its budget aside, which does not change instances), and beside it
``<seed>.sha256``, the hash of the .npy's bytes, written atomically after it. A file that does not
load, whose hash does not match or that has no hash (a cache from before the hashes) is not
trusted: it is named in a warning, remade and replaced (the instance is a deterministic function
of the seed). Processes sharing the folder write identical bytes for a seed, so a reader that
catches a pair mid-rewrite sees a mismatch and remakes the instance; it never accepts a wrong one.
"""

from __future__ import annotations

import hashlib
import io
import logging
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from gandi.core.io import atomic_write
from gandi.plan.experience import cache_key
from gandi_tasks.base import offers

log = logging.getLogger(__name__)


def instance_cache_dir(root: str | Path, domain_name: str, fields: Mapping[str, Any]) -> Path:
    """The folder of a domain's instances, keyed by ``fields``: the domain's problem keys
    (``gandi.config.identity.instance_fields``), not its budget, its training epochs or its
    context kind."""
    return Path(root) / "instances" / domain_name / cache_key(dict(fields))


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
        cached = self._load(seed, path) if path.is_file() else None
        if cached is not None:
            return cached
        instance = self.domain.instance(seed)
        self._save(path, np.asarray(self.domain.omega(instance)))
        return instance

    def _load(self, seed: int, path: Path) -> Any | None:
        """The instance in ``path`` if its hash vouches for it and it loads; None (and a warning) if not."""
        data = _trusted_bytes(path)
        if data is None:
            return None
        try:
            return self.domain.instance_from_omega(seed, np.load(io.BytesIO(data)))
        except (OSError, ValueError) as e:
            log.warning("%s: unreadable cached instance (%s); making it again", path, e)
            return None

    @staticmethod
    def _save(path: Path, omega: np.ndarray) -> None:
        buf = io.BytesIO()
        np.save(buf, omega)
        data = buf.getvalue()
        atomic_write(path, lambda f: f.write(data))
        # the hash goes second: a hash on disk always belongs to a complete .npy
        atomic_write(hash_path(path), lambda f: f.write(_sha256(data).encode()))


def hash_path(path: Path) -> Path:
    """The sidecar holding the sha256 of an instance file's bytes."""
    return path.with_suffix(".sha256")


def _sha256(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


def _trusted_bytes(path: Path) -> bytes | None:
    """The bytes of ``path`` when its recorded hash matches them, else None, with a warning naming it.
    The hash is checked against the very bytes that are then loaded, so a file replaced between
    the two reads cannot slip through."""
    try:
        data = path.read_bytes()
    except OSError as e:
        log.warning("%s: unreadable cached instance (%s); making it again", path, e)
        return None
    try:
        recorded = hash_path(path).read_text().strip()
    except FileNotFoundError:
        log.warning(
            "%s: cached instance without a hash (no %s; an older cache?); not trusted, making it again",
            path,
            hash_path(path).name,
        )
        return None
    except (OSError, UnicodeDecodeError) as e:
        log.warning("%s: unreadable hash of a cached instance (%s); making it again", hash_path(path), e)
        return None
    if recorded != _sha256(data):
        log.warning(
            "%s: cached instance does not match its hash in %s; not trusted, making it again",
            path,
            hash_path(path).name,
        )
        return None
    return data
