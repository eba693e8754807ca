"""Checks of the composed config by class of value, before anything is written: every
interpolation resolves, every number is finite and within int64 and in its key's range, and
every folder a run writes to can be made and written. Each failure is a ConfigError naming
the key, ``<key>: <what> (got <value>)``.

Keys with a rule of their own (a choice, a list, a cross-key constraint) are checked in
``gandi.config.validation`` and by the settings they build.
"""

from __future__ import annotations

import fnmatch
import math
import os
import tempfile
from pathlib import Path
from typing import Any, cast

from omegaconf import DictConfig, OmegaConf
from omegaconf.errors import OmegaConfBaseException

from gandi.core.errors import ConfigError

INT64 = (-(2**63), 2**63 - 1)

# key pattern (fnmatch, on the dotted key) -> (lowest value, whether the lowest is allowed):
# the ranges a number's name implies
RANGES: dict[str, tuple[float, bool]] = {
    "seed": (0, True),
    "*seed_start": (0, True),
    "*reconsider_penalty": (0, True),
    "*_seconds": (0, True),  # progress and checkpoint intervals: 0 is every time
    "*budget.seconds": (0, False),
    "eval.time_limit": (0, False),
    "*lr": (0, False),
    "eval.mmd_bandwidth": (0, False),
    "eval.ratio_points": (1, True),
    "collect.max_searches": (1, True),
    "collect.seed_stride": (1, True),
    "eval.planner_seeds": (1, True),
    "diagnose.instances": (1, True),
    "diagnose.draws_per_state": (1, True),
    "diagnose.classify_per_state": (1, True),
    "diagnose.max_depth": (1, True),
    "diagnose.solver_samples": (1, True),
}
# keys whose every element lies in [low, high)
UNIT_INTERVALS = {"optim.betas": (0.0, 1.0)}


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


def check_numbers(plain: dict[str, Any]) -> None:
    """Every number of a resolved config finite and within int64; those whose names imply a
    range, in it."""
    for key, value in leaves(plain):
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            continue
        if isinstance(value, float) and not math.isfinite(value):
            raise ConfigError(f"{key}: must be a finite number (got {value})")
        if isinstance(value, int) and not INT64[0] <= value <= INT64[1]:
            raise ConfigError(f"{key}: must be an integer within int64, |n| < 2**63 (got {value})")
        bare = key.split("[")[0]
        for pattern, (low, inclusive) in RANGES.items():
            if fnmatch.fnmatchcase(bare, pattern) and (value < low or (value == low and not inclusive)):
                raise ConfigError(f"{key}: must be {'>=' if inclusive else '>'} {low:g} (got {value})")
        if bare in UNIT_INTERVALS:
            lo, hi = UNIT_INTERVALS[bare]
            if not lo <= value < hi:
                raise ConfigError(f"{key}: must be in [{lo:g}, {hi:g}) (got {value})")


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
    check_numbers(plain)
    check_folder("collect.cache_dir", plain["collect"]["cache_dir"])
