"""docs/extending.md stays true: its Python blocks run, in order, in one namespace."""

from __future__ import annotations

import re
import sys
import types

import pytest
from conftest import ROOT

from gandi.learn.nets import CONTEXT_ENCODERS
from gandi.learn.registry import MODELS

GUIDE = ROOT / "docs" / "extending.md"


@pytest.fixture
def registries_restored():
    """The guide registers a model and an architecture; other tests must not see them."""
    saved = [(table, dict(table)) for table in (MODELS, CONTEXT_ENCODERS)]
    yield
    for table, contents in saved:
        table.clear()
        table.update(contents)


def test_the_guide_s_examples_run(registries_restored, monkeypatch):
    blocks = re.findall(r"```python\n(.*?)```", GUIDE.read_text(), flags=re.S)
    assert len(blocks) >= 5  # a domain, planning it, a sampler (two), an architecture
    assert blocks[0] == (ROOT / "tasks" / "corridor.py").read_text()  # the domain: its module, shown whole
    monkeypatch.chdir(ROOT)  # the guide composes conf/ from the project root
    module = types.ModuleType("extending_guide")  # a real module: the guide's dataclasses need one
    monkeypatch.setitem(sys.modules, module.__name__, module)
    for block in blocks[1:]:
        exec(compile(block, str(GUIDE), "exec"), module.__dict__)
    assert "gan_off_target" in MODELS and "mean_pose" in CONTEXT_ENCODERS


def test_the_guide_s_config_files_compose():
    """Its YAML examples are valid config: the domain file has the keys the runner reads."""
    import yaml

    blocks = re.findall(r"```yaml\n(.*?)```", GUIDE.read_text(), flags=re.S)
    assert blocks[0] == (ROOT / "conf" / "domain" / "corridor.yaml").read_text()
    domain = yaml.safe_load(blocks[0])
    assert {"name", "context_shape", "train_epochs", "budget"} <= set(domain)
    preset = yaml.safe_load(blocks[1])
    assert preset["hydra"]["mode"] == "MULTIRUN" and "model" in preset["hydra"]["sweeper"]["params"]
