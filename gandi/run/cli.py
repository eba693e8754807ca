"""What the entry points share: the command line as Hydra gets it (``--help``, ``resume=``,
``--cfg job`` resolved), and every failure as one line on stderr with its exit status (bad
input 2, Hydra's composition errors among it; a failed write 1; Ctrl-C 130) and no half-made
run folder left behind."""

from __future__ import annotations

import functools
import os
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any, ClassVar, NoReturn, TypeVar

from hydra.experimental.callback import Callback
from omegaconf import DictConfig, OmegaConf

from gandi.config.declarations import REMOVED
from gandi.config.inputs import check_folder
from gandi.core.errors import CheckpointError, ConfigError
from gandi.core.progress import where_now
from gandi.plan.experience import ExperienceError
from gandi.run.hydra_errors import hydra_errors_as_one_line
from gandi.run.resume import discard_unused_run_dir, resolve_resume, resume_command

EXIT_BAD_INPUT = 2
EXIT_FAILED = 1
EXIT_INTERRUPTED = 130  # 128 + SIGINT, as a shell reports it
# errors the project raises itself about what the user gave it (a config value, a file)
USER_ERRORS = (ConfigError, CheckpointError, ExperienceError)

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


def refuse_removed_keys(argv: list[str]) -> None:
    """Raise ConfigError for an override of a key the schema no longer has, saying what replaced
    it (Hydra's own error would only call it unknown)."""
    for arg in argv:
        key = arg.partition("=")[0].lstrip("+~")
        if key in REMOVED:
            raise ConfigError(f"{key}: removed on {REMOVED[key].since}; use {REMOVED[key].instead} (got {arg!r})")


def command_line(argv: list[str]) -> list[str]:
    """``argv`` as Hydra is to get it: ``resume=`` made the run folder, ``--resolve`` added to
    ``--cfg job``. A bad ``resume=`` or a removed key is one line and exit 2."""
    try:
        refuse_removed_keys(argv)
        return resolve_printed_config(resolve_resume(argv))
    except ConfigError as e:
        exit_bad_input(e)


def asks_for_help(argv: list[str]) -> bool:
    return "--help" in argv or "-h" in argv


def launch(hydra_main: Callable[[], Callable[[], object]]) -> None:
    """A console script: gandi's ``--help`` page printed without composing, else the Hydra main
    that ``hydra_main`` returns (imported only then) run on ``command_line``'s arguments, Hydra's
    composition errors as one line and exit 2 (``gandi.run.hydra_errors``)."""
    if asks_for_help(sys.argv[1:]):
        print(help_page())
        return
    sys.argv[1:] = command_line(sys.argv[1:])
    OutputFolderCheck.sweep_dirs.clear()  # this launch's
    with hydra_errors_as_one_line(refuse_composition):
        hydra_main()()


def refuse_composition(line: str) -> NoReturn:
    """One of Hydra's composition errors as gandi's one line and exit 2. No run folder exists
    yet; the folder of a sweep refused as it composes its jobs is removed where it holds only
    Hydra's multirun.yaml."""
    for sweep_dir in OutputFolderCheck.sweep_dirs:
        discard_unused_run_dir(sweep_dir, {"multirun.yaml"})
    exit_bad_input(ConfigError(line))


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
                exit_bad_input(e)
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


def exit_bad_input(error: Exception) -> NoReturn:
    print(f"error: {error}", file=sys.stderr)
    sys.exit(EXIT_BAD_INPUT)


def _what_failed(e: OSError) -> str:
    if e.filename is not None:
        return f"{e.filename}: {e.strerror or e}"
    return str(e) or type(e).__name__


class OutputFolderCheck(Callback):
    """A Hydra callback (conf/config.yaml) that refuses, before Hydra makes it, a run folder
    (``hydra.run.dir``) or sweep folder (``hydra.sweep.dir``) that cannot be made or written.
    It notes the sweep folders of this process's launches (``refuse_composition`` reads them)."""

    sweep_dirs: ClassVar[list[Path]] = []

    def on_run_start(self, config: DictConfig, **kwargs: Any) -> None:
        _check_output_folder("hydra.run.dir", config.hydra.run.dir)

    def on_multirun_start(self, config: DictConfig, **kwargs: Any) -> None:
        _check_output_folder("hydra.sweep.dir", config.hydra.sweep.dir)
        OutputFolderCheck.sweep_dirs.append(Path(config.hydra.sweep.dir))


def _check_output_folder(key: str, path: str) -> None:
    try:
        check_folder(key, path)
    except ConfigError as e:
        if os.environ.get("HYDRA_FULL_ERROR") == "1":
            raise
        exit_bad_input(e)


def _run_dir() -> Path | None:
    from hydra.core.hydra_config import HydraConfig

    return Path(HydraConfig.get().runtime.output_dir) if HydraConfig.initialized() else None
