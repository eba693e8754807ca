"""Relaunching: a finished run of the same settings is skipped (a relaunched sweep resumes),
other settings are refused; ``resume=<folder>|last`` names the folder to resume; and the
command line that resumes an interrupted run."""

from __future__ import annotations

import shlex
import shutil
import sys
from collections.abc import Mapping, Set
from pathlib import Path
from typing import Any, cast

from omegaconf import OmegaConf

from gandi.config.identity import migrated, run_identity
from gandi.core.errors import ConfigError

# what Hydra writes into a run folder before the task starts: a folder holding only these is ours to remove
HYDRA_ONLY = {".hydra", "main.log", "diagnose.log"}


def resolve_resume(argv: list[str], cwd: Path | None = None) -> list[str]:
    """``argv`` with ``resume=<folder>`` or ``resume=last`` made ``hydra.run.dir=<folder>``
    (``hydra.sweep.dir`` with ``--multirun``). ``last`` is the newest folder under
    ``outputs/runs`` (``outputs/multirun``) launched with the same overrides. Raises ConfigError
    when there is no such folder."""
    given = [a for a in argv if a.startswith("resume=")]
    if not given:
        return argv
    value = given[-1].partition("=")[2]
    rest = [a for a in argv if not a.startswith("resume=")]
    sweep = "--multirun" in rest or "-m" in rest
    key = "hydra.sweep.dir" if sweep else "hydra.run.dir"
    if any(a.startswith(f"{key}=") for a in rest):
        raise ConfigError(f"resume: names the folder, so {key} must not be given too (got {value!r})")
    if value == "last":
        root = (cwd or Path.cwd()) / "outputs" / ("multirun" if sweep else "runs")
        folder = newest_launch(root, [a for a in rest if not a.startswith(("-", "hydra."))], sweep)
        if folder is None:
            raise ConfigError(f"resume: no folder under {root} was launched with these overrides (got 'last')")
    else:
        folder = Path(value).resolve()
        marker = folder / ("multirun.yaml" if sweep else ".hydra")
        if not marker.exists():
            what = "sweep folder (no multirun.yaml)" if sweep else "run folder (no .hydra/)"
            raise ConfigError(f"resume: not a {what} (got {value!r})")
    return [*rest, f"{key}={folder}"]


def newest_launch(root: Path, overrides: list[str], sweep: bool) -> Path | None:
    """The newest folder under ``root/<date>/`` whose launch had exactly ``overrides``."""
    found = []
    pattern = "*/*/multirun.yaml" if sweep else "*/*/.hydra/overrides.yaml"
    for record in root.glob(pattern):
        try:
            loaded = OmegaConf.load(record)
            launched = loaded.hydra.overrides.task if sweep else loaded
        except Exception:  # a damaged record is not a match
            continue
        if sorted(str(o) for o in launched) == sorted(overrides):
            folder = record.parent if sweep else record.parent.parent
            found.append((record.stat().st_mtime, str(folder)))
    return Path(max(found)[1]) if found else None


def resume_command(argv: list[str] | None = None) -> str:
    """The command line of this process with the run folder (a sweep's: the sweep folder) named,
    which resumes it."""
    from hydra.core.hydra_config import HydraConfig
    from hydra.types import RunMode

    argv = list(sys.argv if argv is None else argv)
    script = Path(argv[0])
    command = [script.name] if script.suffix != ".py" else ["python", "-m", f"gandi.{script.stem}"]
    sweep, folder = False, "<the run folder>"
    if HydraConfig.initialized():
        hydra = HydraConfig.get()
        sweep = hydra.mode == RunMode.MULTIRUN
        folder = hydra.sweep.dir if sweep else hydra.runtime.output_dir
    key = "hydra.sweep.dir" if sweep else "hydra.run.dir"
    kept = [a for a in argv[1:] if not a.startswith((f"{key}=", "resume="))]
    return shlex.join([*command, *kept, f"{key}={Path(folder).resolve()}"])


def discard_unused_run_dir(path: Path | None, hydra_only: Set[str] = HYDRA_ONLY) -> bool:
    """Remove ``path`` if it holds nothing but what Hydra put there (``hydra_only``: a run
    folder's by default), and the folders above it that this leaves empty inside the working
    folder (``outputs/runs/<date>/``); return whether it did."""
    if path is None or not path.is_dir():
        return False
    if not {p.name for p in path.iterdir()} <= hydra_only:
        return False
    shutil.rmtree(path, ignore_errors=True)
    _remove_empty_parents(path)
    return True


def _remove_empty_parents(path: Path) -> None:
    cwd = Path.cwd().resolve()
    for parent in path.resolve().parents:
        if cwd not in parent.parents:
            return
        try:
            parent.rmdir()
        except OSError:  # not empty: another run's, or the user's
            return


def clear_run_dir(path: Path) -> None:
    """Remove what a run wrote into ``path``, keeping Hydra's own files (this launch's logs)."""
    for entry in path.iterdir():
        if entry.name in HYDRA_ONLY:
            continue
        if entry.is_dir() and not entry.is_symlink():
            shutil.rmtree(entry)
        else:
            entry.unlink()


def changed_keys(previous: Mapping[str, Any], current: Mapping[str, Any]) -> list[str]:
    """The keys whose values differ between a finished run's plain config (read back, so
    migrated) and this one, in what identifies a run (``gandi.config.identity.run_identity``).
    A key one config lacks and the other holds as null is no change."""
    a, b = (run_identity(migrated(c)) for c in (previous, current))
    return sorted(k for k in set(a) | set(b) if a.get(k) != b.get(k))


def finished_already(resolved: Mapping[str, Any], overwrite: bool, workdir: Path, result_name: str) -> bool:
    """Whether ``workdir`` holds a finished run of the settings ``resolved`` (True: skip it).

    False when there is nothing finished there, or with ``overwrite=true``, which first clears
    the finished run (its checkpoints too, so that training starts afresh). A finished run of
    other settings, or one whose settings cannot be read, raises ConfigError naming the keys."""
    result = workdir / result_name
    if not result.exists():
        return False
    if overwrite:
        clear_run_dir(workdir)
        return False
    config = workdir / "config_resolved.yaml"
    remedy = "pass overwrite=true to replace it, or choose another hydra.run.dir (hydra.sweep.dir for a sweep)"
    if not config.is_file():
        raise ConfigError(f"{result} exists: this run is complete and its config_resolved.yaml is missing; {remedy}")
    previous = OmegaConf.to_container(OmegaConf.load(config), resolve=True)
    changed = changed_keys(cast(dict[str, Any], previous), resolved)
    if changed:
        shown = ", ".join(changed[:8]) + (", ..." if len(changed) > 8 else "")
        raise ConfigError(f"{result} exists with other settings (differs in: {shown}); {remedy}")
    return True
