"""IK seed tables kept on disk: a process loads in milliseconds the table that takes it seconds
to build (bin packing ~5 s, stow ~11 s), so every CLI job, evaluation worker and sweep job
after the first skips the build.

The file name carries a hash of everything the table depends on: the table's name (a domain
and its geometry), the source of the modules that build it, and the pybullet and numpy
versions. Changing any of these builds a new table; a file that does not load is rebuilt.
The folder is ``$GANDI_SEED_TABLE_CACHE``, else ``$XDG_CACHE_HOME/gandi/seed_tables``, else
``~/.cache/gandi/seed_tables``; ``GANDI_SEED_TABLE_CACHE=off`` builds every time, and a folder
that cannot be written is used for nothing. Files are written to a temporary name and renamed,
so processes building the same table at once never read half a file.
"""

from __future__ import annotations

import hashlib
import inspect
import os
import re
import secrets
import zipfile
from collections.abc import Callable, Sequence
from pathlib import Path
from types import ModuleType

import numpy as np

from gandi_tasks.quiet_pybullet import pybullet
from gandi_tasks.side_grasp import SeedTable

CACHE_ENV = "GANDI_SEED_TABLE_CACHE"


def cache_dir() -> Path | None:
    """Where seed tables are kept, or None when caching is off."""
    configured = os.environ.get(CACHE_ENV)
    if configured == "off":
        return None
    if configured:
        return Path(configured)
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "gandi" / "seed_tables"


def table_key(name: str, modules: Sequence[ModuleType]) -> str:
    """A hash of what a table depends on (see the module docstring)."""
    digest = hashlib.sha256()
    for part in (name, pybullet.getAPIVersion(), np.__version__, *(inspect.getsource(m) for m in modules)):
        digest.update(str(part).encode())
        digest.update(b"\0")
    return digest.hexdigest()[:16]


def save_table(path: Path, table: SeedTable) -> None:
    """Write ``table`` to ``path`` (a .npz) atomically: cells and seeds in their order."""
    cells = np.array(list(table), dtype=np.int64).reshape(-1, 2)
    counts = np.array([len(seeds) for seeds in table.values()], dtype=np.int64)
    seeds = [seed for cell_seeds in table.values() for seed in cell_seeds]
    width = len(seeds[0][0]) if seeds else 0
    joints = np.array([joints for joints, _ in seeds], dtype=np.float64).reshape(-1, width)
    branches = np.array([branch for _, branch in seeds], dtype=np.int64)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.{secrets.token_hex(4)}.tmp")
    try:
        with open(tmp, "xb") as f:  # plain open: the file gets the umask's mode, as gandi.core.io's writes do
            np.savez(f, cells=cells, counts=counts, joints=joints, branches=branches)
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def load_table(path: Path) -> SeedTable:
    """The table ``save_table`` wrote to ``path``."""
    with np.load(path) as data:
        cells, counts, joints, branches = data["cells"], data["counts"], data["joints"], data["branches"]
    if len(cells) != len(counts) or int(counts.sum()) != len(joints) or len(joints) != len(branches):
        raise ValueError(f"{path}: the table's arrays do not line up")
    table: SeedTable = {}
    start = 0
    for (ix, iy), n in zip(cells.tolist(), counts.tolist()):
        table[(ix, iy)] = [(joints[i].copy(), int(branches[i])) for i in range(start, start + n)]
        start += n
    return table


def table_path(name: str, modules: Sequence[ModuleType]) -> Path | None:
    """The file that holds table ``name``, or None when caching is off."""
    folder = cache_dir()
    if folder is None:
        return None
    return folder / f"{re.sub(r'[^A-Za-z0-9._-]', '_', name)}-{table_key(name, modules)}.npz"


def cached_seed_table(name: str, modules: Sequence[ModuleType], build: Callable[[], SeedTable]) -> SeedTable:
    """The seed table ``build()`` makes, from the disk cache when it holds it (module docstring)."""
    path = table_path(name, modules)
    if path is None:
        return build()
    try:
        return load_table(path)
    except FileNotFoundError:
        pass
    except (OSError, ValueError, KeyError, zipfile.BadZipFile):
        pass  # unreadable or from an interrupted writer of another format: built anew below
    table = build()
    try:
        save_table(path, table)
    except OSError:
        pass  # a read-only or missing cache folder: the table is still built, just not kept
    return table
