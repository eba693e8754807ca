"""``pybullet``, imported on first use (so that a command refusing its input, or printing its
help, does not pay for it) and without the "pybullet build time" line it prints on stderr (C
code, so only the file descriptor can be silenced): a one-line error would otherwise be two lines."""

from __future__ import annotations

import os
import sys
from typing import Any


def _import_quietly():
    if "pybullet" in sys.modules:
        return sys.modules["pybullet"]
    sys.stderr.flush()
    saved, devnull = os.dup(2), os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(devnull, 2)
        import pybullet as module
    finally:
        os.dup2(saved, 2)
        os.close(saved)
        os.close(devnull)
    return module


class _OnFirstUse:
    """The module's attributes, each looked up once on the module imported at the first."""

    def __getattr__(self, name: str) -> Any:
        value = getattr(_import_quietly(), name)
        setattr(self, name, value)
        return value


pybullet: Any = _OnFirstUse()
