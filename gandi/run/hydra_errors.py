"""Hydra's own composition errors (a config group's missing option, a value the schema's type
refuses, a key the schema lacks, an override that does not parse) as gandi's one line,
``<key>: <what>``.

Hydra raises them while it composes the config, before the task runs and before any run folder
is made, and its ``run_and_report`` prints them over several lines and exits 1. While
``hydra_errors_as_one_line`` is on, its ``run_and_report`` hands the errors its config loader
raised to ``one_line`` first; what is raised inside a job (``hydra.core.utils.run_job``: the
task and its folder) and errors of another kind stay Hydra's. ``HYDRA_FULL_ERROR=1`` keeps
Hydra's whole report.
"""

from __future__ import annotations

import contextlib
import dataclasses
import os
import re
import traceback
from collections.abc import Callable, Iterator
from typing import Any, NoReturn

from hydra.errors import ConfigCompositionException, MissingConfigException, OverrideParseException
from omegaconf.errors import ConfigAttributeError, ConfigKeyError, OmegaConfBaseException

from gandi.config.validation import not_a_key

# OmegaConf's names of the schema's types, as gandi's errors say them
TYPE_NAMES = {"Integer": "an integer", "Float": "a number", "String": "a string", "Path": "a path"}
CONVERTED = re.compile(r"Value '(?P<value>.*)' of type '(?P<type>\w+)' could not be converted to (?P<target>\w+)")
# OmegaConf's other refusals of a value: what the key must be instead ({key}: the key)
REFUSALS = (
    (re.compile(r"Value '.*' is not a valid bool"), "must be true or false"),
    (re.compile(r"Invalid value assigned: \w+ is not a ListConfig"), "must be a list"),
    (
        re.compile(r"Invalid type assigned: \w+ is not a subclass of"),
        "is a group of keys: set each, {key}.<name>=<value>",
    ),
    (re.compile(r"field '.*' is not Optional"), "must not be null"),
)
MERGING = re.compile(r"Error merging override (?P<override>.*)")
NOT_DELETED = re.compile(r"Could not delete from config\. '(?P<key>.+)' does not exist")
TWICE = re.compile(r"Multiple values for (?P<key>[\w/.]+)\. To override a value use 'override (?P<choice>.*)'")


def one_line(error: BaseException) -> str | None:
    """``error`` as ``<key>: <what>``, or None for an error that is not a composition error."""
    if isinstance(error, MissingConfigException):
        return _missing_config(error)
    if isinstance(error, OverrideParseException):
        return _unparsed(error)
    if isinstance(error, OmegaConfBaseException):
        return _refused_value(error, None)
    if isinstance(error, ConfigCompositionException):
        merging = MERGING.match(str(error))
        if isinstance(error.__cause__, OmegaConfBaseException):
            return _refused_value(error.__cause__, merging["override"] if merging else None)
        return _composition(str(error))
    return None


def _missing_config(error: MissingConfigException) -> str:
    """``domain=nosuch``: the group's options, as gandi says a choice (``hydra/launcher`` is ``hydra.launcher``)."""
    group, _, name = str(error.missing_cfg_file).rpartition("/")
    key = group.replace("/", ".") or "--config-name"
    if error.options:
        return f"{key}: must be one of {list(error.options)} (got {name!r})"
    return f"{key}: no such config (got {name!r})"


def _unparsed(error: OverrideParseException) -> str:
    key = error.override.partition("=")[0] if "=" in error.override else error.override
    why = [line for line in error.message.splitlines() if not line.startswith(("Error parsing override", "See "))]
    detail = f" ({why[0]})" if why else ""
    return f"{key}: not an override Hydra can parse{detail} (got {error.override!r}); write key=value"


def _refused_value(error: OmegaConfBaseException, override: str | None) -> str:
    """A value the schema refuses, or a key it lacks, named by OmegaConf's ``full_key``."""
    key = str(getattr(error, "full_key", None) or (override or "").partition("=")[0].lstrip("+~") or "the config")
    if isinstance(error, (ConfigAttributeError, ConfigKeyError)) and dataclasses.is_dataclass(error.object_type):
        return not_a_key(key, [f.name for f in dataclasses.fields(error.object_type)])
    message = str(getattr(error, "msg", error)).splitlines()[0]
    converted = CONVERTED.match(message)
    if converted:
        value = converted["value"] if converted["type"] != "str" else repr(converted["value"])
        return f"{key}: must be {TYPE_NAMES.get(converted['target'], converted['target'])} (got {value})"
    what = next((what.format(key=key) for pattern, what in REFUSALS if pattern.match(message)), message)
    given = f" (got {override.partition('=')[2]!r})" if override and "=" in override else ""
    return f"{key}: {what}{given}"


def _composition(message: str) -> str:
    first = message.splitlines()[0]
    not_deleted, twice = NOT_DELETED.match(first), TWICE.match(first)
    if not_deleted:
        return f"{not_deleted['key']}: not in the config, so ~{not_deleted['key']} deletes nothing"
    if twice:
        return f"{twice['key'].replace('/', '.')}: chosen twice; choose it once, {twice['key']}=<option> without a +"
    return f"the command line: {first}"


def raised_composing(error: BaseException) -> bool:
    """Whether ``error`` came out of Hydra's config loader and not out of a job
    (``hydra.core.utils.run_job``: the task and its run folder)."""
    frames = [(f.f_globals.get("__name__"), f.f_code.co_name) for f, _ in traceback.walk_tb(error.__traceback__)]
    return any(module == "hydra._internal.config_loader_impl" for module, _ in frames) and not any(
        frame == ("hydra.core.utils", "run_job") for frame in frames
    )


@contextlib.contextmanager
def hydra_errors_as_one_line(report: Callable[[str], NoReturn]) -> Iterator[None]:
    """Within: Hydra's composition errors go to ``report`` (which exits) as ``one_line`` has them.
    It wraps ``hydra._internal.utils.run_and_report``, Hydra's own, which is why hydra-core is
    pinned below 1.4 (pyproject.toml)."""
    import hydra._internal.utils as hydra_utils

    hydra_report = hydra_utils.run_and_report

    def run_and_report(func: Callable[[], Any]) -> Any:
        def translated() -> Any:
            try:
                return func()
            except Exception as e:
                line = None if os.environ.get("HYDRA_FULL_ERROR") == "1" or not raised_composing(e) else one_line(e)
                if line is None:
                    raise
                report(line)

        return hydra_report(translated)

    hydra_utils.run_and_report = run_and_report
    try:
        yield
    finally:
        hydra_utils.run_and_report = hydra_report
