"""What the entry points share: bad input as one line on stderr and exit status 2, with no
half-made run folder left behind, and the check that lets a relaunched sweep skip its
finished jobs."""

from __future__ import annotations

import copy
import functools
import os
import shutil
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any, TypeVar, cast

from omegaconf import DictConfig, OmegaConf

from gandi.core.errors import CheckpointError, ConfigError
from gandi.plan.experience import ExperienceError

EXIT_BAD_INPUT = 2
# errors the project raises itself about what the user gave it (a config value, a file)
USER_ERRORS = (ConfigError, CheckpointError, ExperienceError)
# what Hydra writes into a run folder before the task starts: a folder holding only these is ours to remove
HYDRA_ONLY = {".hydra", "main.log", "diagnose.log"}

Task = TypeVar("Task", bound=Callable[[DictConfig], Any])
# Hydra's --cfg parts whose interpolations resolve before the task runs (hydra's own need its runtime)
RESOLVABLE_CFG_PARTS = {"job", "all"}


def resolve_printed_config(argv: list[str]) -> list[str]:
    """``argv`` with ``--resolve`` added when it asks Hydra to print the job's config
    (``--cfg job``, ``-c all``): the values a user looks for, e.g. ``train.max_epochs``, then
    show as numbers rather than as ``${oc.select:...}``. ``--cfg hydra`` is left as it is."""
    for i, arg in enumerate(argv[:-1]):
        if arg in ("--cfg", "-c") and argv[i + 1] in RESOLVABLE_CFG_PARTS and "--resolve" not in argv:
            return [*argv, "--resolve"]
    return argv


def one_line_errors(task: Task) -> Task:
    """Run ``task``; on a user error print ``error: <message>`` and exit 2, removing the run
    folder if the task wrote nothing into it. ``HYDRA_FULL_ERROR=1`` re-raises instead."""

    @functools.wraps(task)
    def wrapper(cfg: DictConfig) -> Any:
        try:
            return task(cfg)
        except USER_ERRORS as e:
            if os.environ.get("HYDRA_FULL_ERROR") == "1":
                raise
            discard_unused_run_dir(_run_dir())
            print(f"error: {e}", file=sys.stderr)
            sys.exit(EXIT_BAD_INPUT)

    return wrapper  # type: ignore[return-value]


def _run_dir() -> Path | None:
    from hydra.core.hydra_config import HydraConfig

    return Path(HydraConfig.get().runtime.output_dir) if HydraConfig.initialized() else None


def discard_unused_run_dir(path: Path | None) -> bool:
    """Remove ``path`` if it holds nothing but what Hydra put there; return whether it did."""
    if path is None or not path.is_dir():
        return False
    if not {p.name for p in path.iterdir()} <= HYDRA_ONLY:
        return False
    shutil.rmtree(path, ignore_errors=True)
    return True


def clear_run_dir(path: Path) -> None:
    """Remove what a run wrote into ``path``, keeping Hydra's own files (this launch's logs)."""
    for entry in path.iterdir():
        if entry.name in HYDRA_ONLY:
            continue
        if entry.is_dir() and not entry.is_symlink():
            shutil.rmtree(entry)
        else:
            entry.unlink()


# Keys that change how a run is carried out or logged, not what it computes: a finished job
# launched again with other values of these is still the same job.
BOOKKEEPING_KEYS = (
    "overwrite",
    "threads",
    "eval.workers",
    "train.last_every_seconds",
    "train.progress_every_seconds",
    "eval.progress_every_seconds",
    "collect.progress_every_seconds",
    "diagnose",
)
# keys added after caches and stored results were keyed: while null they are left out of keys
KEYS_ADDED_SINCE = ("planner.budget.max_checks", "domain.budget.max_checks")


def without_unset_added_keys(nested: dict[str, Any]) -> dict[str, Any]:
    """``nested`` (a plain config, or part of one) without the ``KEYS_ADDED_SINCE`` that are null."""
    out = copy.deepcopy(nested)
    for key in KEYS_ADDED_SINCE:
        *path, leaf = key.split(".")
        node: Any = out
        for part in path:
            node = node.get(part) if isinstance(node, dict) else None
        if isinstance(node, dict) and leaf in node and node[leaf] is None:
            del node[leaf]
    return out


def flat_config(node: Any, prefix: str = "") -> dict[str, Any]:
    """A plain (resolved) config as {dotted key: value}."""
    if isinstance(node, dict):
        out: dict[str, Any] = {}
        for key, value in node.items():
            out.update(flat_config(value, f"{prefix}{key}."))
        return out
    return {prefix[:-1]: node}


def under(key: str, groups: tuple[str, ...]) -> bool:
    """Whether the dotted ``key`` is one of ``groups`` or inside one of them."""
    return any(key == g or key.startswith(f"{g}.") for g in groups)


def changed_keys(previous: DictConfig, current: DictConfig) -> list[str]:
    """The resolved keys whose values differ between two configs, bookkeeping keys aside. A key
    one config lacks and the other holds as null is no change: a key added since, at its null
    default (``planner.budget.max_checks``), leaves earlier runs finished."""
    a, b = (flat_config(OmegaConf.to_container(c, resolve=True)) for c in (previous, current))
    return sorted(k for k in set(a) | set(b) if not under(k, BOOKKEEPING_KEYS) and a.get(k) != b.get(k))


def finished_already(cfg: DictConfig, workdir: Path, result_name: str) -> bool:
    """Whether ``workdir`` holds a finished run of these same settings (True: skip it).

    False when there is nothing finished there, or with ``overwrite=true``, which first clears
    the finished run (its checkpoints too, so that training starts afresh). A finished run of
    other settings, or one whose settings cannot be read, raises ConfigError naming the keys."""
    result = workdir / result_name
    if not result.exists():
        return False
    if cfg.overwrite:
        clear_run_dir(workdir)
        return False
    config = workdir / "config_resolved.yaml"
    remedy = "pass overwrite=true to replace it, or choose another hydra.run.dir (hydra.sweep.dir for a sweep)"
    if not config.is_file():
        raise ConfigError(f"{result} exists: this run is complete and its config_resolved.yaml is missing; {remedy}")
    changed = changed_keys(cast(DictConfig, OmegaConf.load(config)), cfg)
    if changed:
        shown = ", ".join(changed[:8]) + (", ..." if len(changed) > 8 else "")
        raise ConfigError(f"{result} exists with other settings (differs in: {shown}); {remedy}")
    return True
