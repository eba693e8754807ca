"""The checkout the code runs from, asked through git: its commit, its state, and whether one
commit precedes another (what provenance and the rules-before-runs checks rest on)."""

from __future__ import annotations

import subprocess
from pathlib import Path

SOURCE_ROOT = Path(__file__).resolve().parents[2]  # the checkout an editable install runs from


def git(*args: str) -> str | None:
    """git's output for ``args`` in the checkout, or None where git fails (no checkout, no git)."""
    try:
        done = subprocess.run(
            ["git", "-C", str(SOURCE_ROOT), *args], capture_output=True, text=True, timeout=10, check=True
        )
    except (OSError, subprocess.SubprocessError):
        return None
    return done.stdout.strip()


def is_ancestor(older: str, newer: str) -> bool:
    """Whether commit ``older`` is ``newer`` or one of its ancestors (False where git cannot tell)."""
    return git("merge-base", "--is-ancestor", older, newer) is not None


def full_commit(ref: str) -> str | None:
    """The full hash of the commit ``ref`` names in the checkout, or None where it names none."""
    return git("rev-parse", "--verify", "--quiet", f"{ref}^{{commit}}") or None
