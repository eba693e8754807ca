"""``python -m gandi.main --help`` is gandi's page, and it names every preset of every group."""

from __future__ import annotations

import subprocess
import sys

from conftest import CONF, ROOT

GROUPS = ("domain", "model", "arch", "optim", "planner", "train", "eval", "experiment", "hydra/launcher")


def test_help_is_gandis_page_and_names_every_preset():
    done = subprocess.run([sys.executable, "-m", "gandi.main", "--help"], cwd=ROOT, capture_output=True, text=True,
                          timeout=120)
    assert done.returncode == 0, done.stderr
    page = done.stdout
    assert page.startswith("gandi: learn an action sampler")
    for group in GROUPS:
        line = next((ln for ln in page.splitlines() if ln.startswith(f"{group} ")), None)
        assert line is not None, f"no line for the group {group}"
        block = page[page.index(line):].split("\n\n")[0]  # the group's line and its continuation lines
        for preset in sorted(p.stem for p in (CONF / group).glob("*.yaml")):
            assert preset in block, f"{group}={preset} is missing from --help"
    for key in ("train.episodes", "eval.repetitions", "hydra.sweep.dir", "overwrite=true", "--cfg job --resolve"):
        assert key in page
