"""What the entry points share: bad input as one line on stderr and exit status 2, with no
half-made run folder left behind, and the check that lets a relaunched sweep skip its
finished jobs."""

from __future__ import annotations

import copy
import functools
import os
import shlex
import shutil
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any, TypeVar, cast

from hydra.experimental.callback import Callback
from omegaconf import DictConfig, OmegaConf

from gandi.config.inputs import folder_problem
from gandi.core.errors import CheckpointError, ConfigError
from gandi.core.progress import where_now
from gandi.plan.experience import ExperienceError

EXIT_BAD_INPUT = 2
EXIT_FAILED = 1
EXIT_INTERRUPTED = 130  # 128 + SIGINT, as a shell reports it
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


def command_line(argv: list[str]) -> list[str]:
    """``argv`` as Hydra is to get it: ``resume=`` made the run folder, ``--resolve`` added to
    ``--cfg job``. A bad ``resume=`` is one line and exit 2."""
    try:
        return resolve_printed_config(resolve_resume(argv))
    except ConfigError as e:
        print(f"error: {e}", file=sys.stderr)
        sys.exit(EXIT_BAD_INPUT)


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


def asks_for_help(argv: list[str]) -> bool:
    return "--help" in argv or "-h" in argv


def help_page() -> str:
    """gandi's ``--help`` page (``conf/hydra/help/gandi.yaml``), rendered without composing the
    config: Hydra's own rendering lists every config group first, which takes seconds."""
    from importlib.resources import files

    page = OmegaConf.create({"hydra": {"help": OmegaConf.load(str(files("gandi_conf") / "hydra/help/gandi.yaml"))}})
    return str(page.hydra.help.template)


def one_line_errors(task: Task) -> Task:
    """Run ``task`` and end it with one line on stderr where it fails:

    - a user error (``USER_ERRORS``): ``error: <message>``, exit 2, the run folder removed if
      the task wrote nothing into it;
    - a failure of the machine (``OSError``: a full disk, a lost mount): what failed and what
      to do, exit 1; what the run wrote is complete (atomic writes), and a rerun resumes it;
    - Ctrl-C: where the run was and the command that resumes it, exit 130.

    ``HYDRA_FULL_ERROR=1`` re-raises instead."""

    @functools.wraps(task)
    def wrapper(cfg: DictConfig) -> Any:
        try:
            return task(cfg)
        except (*USER_ERRORS, OSError, KeyboardInterrupt) as e:
            if os.environ.get("HYDRA_FULL_ERROR") == "1":
                raise
            run_dir = _run_dir()
            if isinstance(e, USER_ERRORS):
                discard_unused_run_dir(run_dir)
                print(f"error: {e}", file=sys.stderr)
                sys.exit(EXIT_BAD_INPUT)
            if isinstance(e, KeyboardInterrupt):
                print(f"interrupted at {where_now()}; resume with: {resume_command()}", file=sys.stderr)
                sys.exit(EXIT_INTERRUPTED)
            kept = "" if discard_unused_run_dir(run_dir) or run_dir is None else f" {run_dir} keeps what finished;"
            print(
                f"error: {_what_failed(e)} (at {where_now()});{kept} fix that and rerun the same command to resume",
                file=sys.stderr,
            )
            sys.exit(EXIT_FAILED)

    return wrapper  # type: ignore[return-value]


def _what_failed(e: OSError) -> str:
    if e.filename is not None:
        return f"{e.filename}: {e.strerror or e}"
    return str(e) or type(e).__name__


def resume_command(argv: list[str] | None = None) -> str:
    """The command line of this process with the run folder (a sweep's: the sweep folder) named,
    which resumes it."""
    from hydra.core.hydra_config import HydraConfig
    from hydra.types import RunMode

    argv = list(sys.argv if argv is None else argv)
    script = Path(argv[0])
    command = [script.name] if script.suffix != ".py" else ["python", "-m", f"gandi.{script.stem}"]
    sweep = HydraConfig.initialized() and HydraConfig.get().mode == RunMode.MULTIRUN
    key = "hydra.sweep.dir" if sweep else "hydra.run.dir"
    if HydraConfig.initialized():
        hydra = HydraConfig.get()
        folder = hydra.sweep.dir if sweep else hydra.runtime.output_dir
    else:
        folder = "<the run folder>"
    kept = [a for a in argv[1:] if not a.startswith((f"{key}=", "resume="))]
    return shlex.join([*command, *kept, f"{key}={Path(folder).resolve()}"])


class OutputFolderCheck(Callback):
    """A Hydra callback (conf/config.yaml) that refuses, before Hydra makes it, a run folder
    (``hydra.run.dir``) or sweep folder (``hydra.sweep.dir``) that cannot be made or written."""

    def on_run_start(self, config: DictConfig, **kwargs: Any) -> None:
        _check_output_folder("hydra.run.dir", config.hydra.run.dir)

    def on_multirun_start(self, config: DictConfig, **kwargs: Any) -> None:
        _check_output_folder("hydra.sweep.dir", config.hydra.sweep.dir)


def _check_output_folder(key: str, path: str) -> None:
    problem = folder_problem(path)
    if problem is None:
        return
    error = ConfigError(f"{key}: {problem} (got {path!r})")
    if os.environ.get("HYDRA_FULL_ERROR") == "1":
        raise error
    print(f"error: {error}", file=sys.stderr)
    sys.exit(EXIT_BAD_INPUT)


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
