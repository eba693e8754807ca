"""The command line as Hydra is to get it (``gandi.run.cli``): ``--resolve`` added to a printed
job config, and a removed key refused naming what replaced it."""

from __future__ import annotations

import pytest

from gandi.core.errors import ConfigError
from gandi.run.cli import refuse_removed_keys, resolve_printed_config


def test_resolve_is_added_for_the_jobs_config_only():
    assert resolve_printed_config(["--cfg", "job", "seed=1"]) == ["--cfg", "job", "seed=1", "--resolve"]
    assert resolve_printed_config(["-c", "all"]) == ["-c", "all", "--resolve"]
    assert resolve_printed_config(["--cfg", "job", "--resolve"]) == ["--cfg", "job", "--resolve"]
    assert resolve_printed_config(["--cfg", "hydra"]) == ["--cfg", "hydra"]
    assert resolve_printed_config(["seed=1"]) == ["seed=1"]


def test_a_removed_key_on_the_command_line_says_what_replaced_it():
    with pytest.raises(ConfigError, match=r"^model\.proposal: removed on 2026-12-21; use model\.generator alone"):
        refuse_removed_keys(["model=sir", "model.proposal=generator"])
    refuse_removed_keys(["model=sir", "model.generator=null"])  # its replacement passes
