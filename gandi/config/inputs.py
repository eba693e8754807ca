"""Checks of the composed config by class of value, before anything is written: every
interpolation resolves, every number is finite and within int64 and in its key's declared range, and
every folder a run writes to can be made and written. Each failure is a ConfigError naming
the key, ``<key>: <what> (got <value>)``.

Keys with a rule of their own (a choice, a list, a cross-key constraint) are checked in
``gandi.config.validation`` and by the settings they build.
"""

from __future__ import annotations

import math
import os
import tempfile
from pathlib import Path
from typing import Any, cast

from omegaconf import DictConfig, OmegaConf
from omegaconf.errors import OmegaConfBaseException

from gandi.config.declarations import declared_keys
from gandi.config.identity import flat
from gandi.core.declare import choice_problem, range_problem
from gandi.core.errors import ConfigError

INT64 = (-(2**63), 2**63 - 1)


def resolved(cfg: DictConfig) -> dict[str, Any]:
    """The config as plain containers, every ``${...}`` resolved (ConfigError naming the key
    of one that does not)."""
    try:
        return cast(dict[str, Any], OmegaConf.to_container(cfg, resolve=True))
    except OmegaConfBaseException as e:
        key = getattr(e, "full_key", None) or "the config"
        what = str(e).splitlines()[0]
        raise ConfigError(f"{key}: does not resolve: {what} (got {_raw(cfg, key)!r})") from None


def _raw(cfg: DictConfig, key: str) -> Any:
    node: Any = OmegaConf.to_container(cfg, resolve=False)
    for part in key.split("."):
        node = node.get(part) if isinstance(node, dict) else None
    return node


def leaves(node: Any, prefix: str = "") -> list[tuple[str, Any]]:
    """(dotted key, value) of every leaf of a plain config, list elements as ``key[i]``."""
    if isinstance(node, dict):
        return [leaf for k, v in node.items() for leaf in leaves(v, f"{prefix}{k}.")]
    if isinstance(node, list):
        return [leaf for i, v in enumerate(node) for leaf in leaves(v, f"{prefix[:-1]}[{i}].")]
    return [(prefix[:-1], node)]


def check_numbers(plain: dict[str, Any], interpolated: frozenset[str] = frozenset()) -> None:
    """Every number of a resolved config finite and within int64, and every key that declares a
    range (``gandi.core.declare.Range``) or choices in it; the keys set by an interpolation last,
    so that an error names the key that was given (``eval.select_every``, not ``train.checkpoint_every``)."""
    for key, value in leaves(plain):
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            continue
        if isinstance(value, float) and not math.isfinite(value):
            raise ConfigError(f"{key}: must be a finite number (got {value})")
        if isinstance(value, int) and not INT64[0] <= value <= INT64[1]:
            raise ConfigError(f"{key}: must be an integer within int64, |n| < 2**63 (got {value})")
    for key, value in sorted(flat(plain).items(), key=lambda item: item[0] in interpolated):
        d = declared_keys().get(key)
        if d is None:
            continue
        problem = None
        if d.range is not None:
            problem = range_problem(key, value, d.range, d.integer, d.nullable)
        elif d.choices is not None:
            problem = choice_problem(key, value, d.choices)
        if problem is not None:
            raise ConfigError(problem)


def folder_problem(path: str | os.PathLike) -> str | None:
    """Why a run could not make ``path`` a folder and write into it, or None if it can. It
    tries: a folder made and removed in the nearest existing parent, so nothing is left."""
    path = Path(path).absolute()
    if path.exists() and not path.is_dir():
        return "is a file, not a folder"
    ancestor = path
    while not ancestor.exists():
        ancestor = ancestor.parent
    if not ancestor.is_dir():
        return f"cannot be made: {ancestor} is a file"
    try:
        os.rmdir(tempfile.mkdtemp(prefix=".gandi-write-check-", dir=ancestor))
    except OSError as e:
        return f"cannot be made or written here ({e.strerror} in {ancestor})"
    return None


def check_folder(key: str, path: Any) -> None:
    problem = folder_problem(str(path))
    if problem is not None:
        raise ConfigError(f"{key}: {problem} (got {str(path)!r})")


def check_inputs(cfg: DictConfig) -> None:
    """The checks of this module, on the config resolved once."""
    plain = resolved(cfg)
    raw = flat(OmegaConf.to_container(cfg, resolve=False))
    check_numbers(plain, frozenset(k for k, v in raw.items() if isinstance(v, str) and "${" in v))
    check_folder("collect.cache_dir", plain["collect"]["cache_dir"])
