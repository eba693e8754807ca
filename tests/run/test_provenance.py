"""Provenance at launch: the commit, the tree and the machine before any stage runs, kept over
resumes, and a rule commit that must precede the run (the final range needs one)."""

from __future__ import annotations

import json
import re

import pytest

from gandi.core.errors import ConfigError
from gandi.core.git import full_commit, is_ancestor
from gandi.run.provenance import PROVENANCE_FILE, check_rule, launch_provenance, run_provenance


def test_the_launch_records_the_commit_the_tree_and_the_machine():
    launch = launch_provenance(None, final=False)
    assert re.fullmatch(r"[0-9a-f]{40}", launch["commit"]) and isinstance(launch["dirty"], bool)
    assert launch["launched_at"].endswith("+00:00") and launch["cpu"] and launch["rule_commit"] is None


def test_a_rule_commit_must_be_an_ancestor_of_the_launch_commit():
    head = full_commit("HEAD")
    assert head is not None and is_ancestor(head, head)
    parent = full_commit("HEAD~1")
    assert parent is not None and is_ancestor(parent, head) and not is_ancestor(head, parent)
    clean = {"commit": head, "dirty": False}
    assert check_rule(parent[:10], clean, final=True) == parent  # a short hash is taken as its commit
    with pytest.raises(ConfigError, match=rf"^rule_commit: {head} is not an ancestor of the launch commit {parent}"):
        check_rule(head, {"commit": parent, "dirty": False}, final=False)
    with pytest.raises(ConfigError, match="^rule_commit: 'f00dfeed' names no commit"):
        check_rule("f00dfeed", clean, final=False)


def test_the_final_range_needs_a_rule_commit_and_a_clean_tree():
    head = full_commit("HEAD")
    with pytest.raises(ConfigError, match=r"^rule_commit: eval.seed_start reaches the final range \(8,000,000\+\)"):
        check_rule(None, {"commit": head, "dirty": False}, final=True)
    with pytest.raises(ConfigError, match="^rule_commit: a final-range run must be launched from a clean tree"):
        check_rule(head, {"commit": head, "dirty": True}, final=True)
    assert check_rule(head, {"commit": head, "dirty": True}, final=False) == head  # development looks may be dirty
    assert check_rule(None, {"commit": head, "dirty": True}, final=False) is None


def test_a_relaunched_run_keeps_its_first_launch_and_adds_each_resume(tmp_path):
    first, second, third = ({"commit": c, "launched_at": t} for c, t in (("a", "1"), ("b", "2"), ("c", "3")))
    assert run_provenance(tmp_path, first, fresh=False) == first
    run_provenance(tmp_path, second, fresh=False)
    assert run_provenance(tmp_path, third, fresh=False) == {**first, "resumes": [second, third]}
    assert json.loads((tmp_path / PROVENANCE_FILE).read_text())["resumes"] == [second, third]
    assert run_provenance(tmp_path, second, fresh=True) == second  # overwrite=true: a new run
