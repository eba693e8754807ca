"""``python -m gandi.main --help`` is gandi's page, and it names every preset of every group."""

from __future__ import annotations

import subprocess
import sys

import pytest
from conftest import CONF, ROOT

GROUPS = ("domain", "model", "arch", "optim", "planner", "train", "eval", "experiment", "hydra/launcher")


def test_help_is_gandis_page_and_names_every_preset():
    done = subprocess.run(
        [sys.executable, "-m", "gandi.main", "--help"], cwd=ROOT, capture_output=True, text=True, timeout=120
    )
    assert done.returncode == 0, done.stderr
    page = done.stdout
    assert page.startswith("gandi: learn an action sampler")
    for group in GROUPS:
        line = next((ln for ln in page.splitlines() if ln.startswith(f"{group} ")), None)
        assert line is not None, f"no line for the group {group}"
        block = page[page.index(line) :].split("\n\n")[0]  # the group's line and its continuation lines
        for preset in sorted(p.stem for p in (CONF / group).glob("*.yaml")):
            assert preset in block, f"{group}={preset} is missing from --help"
    for key in ("train.episodes", "eval.repetitions", "hydra.sweep.dir", "overwrite=true", "--cfg job "):
        assert key in page


def test_cfg_job_shows_resolved_values():
    done = subprocess.run(
        [sys.executable, "-m", "gandi.main", "--cfg", "job", "domain=stow"],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert done.returncode == 0, done.stderr
    train = done.stdout[done.stdout.index("\ntrain:") :]
    assert "\n  max_epochs: 500\n" in train  # stow's domain.train_epochs, not ${oc.select:...}
    assert "${" not in done.stdout
    hydra_part = subprocess.run(
        [sys.executable, "-m", "gandi.main", "--cfg", "hydra"], cwd=ROOT, capture_output=True, text=True, timeout=120
    )
    assert hydra_part.returncode == 0 and "${now:" in hydra_part.stdout  # Hydra's own part stays unresolved


HEAVY = ("torch", "pybullet", "matplotlib")
PRINT_HELP_AND_LIST_HEAVY = """
import runpy, sys
sys.argv = [sys.argv[1], "--help"]
try:
    runpy.run_module(sys.argv[0], run_name="__main__")
except SystemExit as e:
    assert e.code in (None, 0), e.code
print("loaded:", " ".join(m for m in {heavy!r} if m in sys.modules))
"""


@pytest.mark.parametrize("module", ["gandi.main", "gandi.diagnose", "gandi.report"])
def test_help_loads_neither_torch_nor_pybullet_nor_matplotlib(module):
    done = subprocess.run(
        [sys.executable, "-c", PRINT_HELP_AND_LIST_HEAVY.format(heavy=HEAVY), module],
        cwd=ROOT, capture_output=True, text=True, timeout=120,
    )  # fmt: skip
    assert done.returncode == 0, done.stderr
    assert "usage" in done.stdout.lower() or done.stdout.startswith("gandi: learn")
    assert done.stdout.rstrip().splitlines()[-1] == "loaded:"
