"""Every fingerprint and cache key of a run, derived from the roles its schema declares
(``gandi.config.declarations``):

- ``run_identity``: what a finished run in a folder is compared by (``gandi.run.resume``);
- ``training_fingerprint``: what a ``last.pt`` resumes under (the trainer);
- ``experience_fields``, ``instance_fields``, ``untrained_fields``: the keys of the caches of
  episodes, instances and untrained-sampler results.

The seed a run's episodes start from (``collect.first_seed``) is derived from ``seed`` and the
``collect`` keys whose role is ``EPISODES``. ``migrated`` brings a config read back from an old
run folder up to date: the keys removed since (``Removed``) dropped, and every key added since
(``Added``) that it lacks, at its ``absent`` value.
"""

from __future__ import annotations

import copy
import dataclasses
from collections.abc import Mapping
from typing import Any

from gandi.config.declarations import PRESET_GROUPS, REMOVED, Declaration, declaration_of, declared_keys
from gandi.config.schema import PRESET_SCHEMAS
from gandi.config.seed_ranges import first_episode_seed
from gandi.core.declare import Identity
from gandi.plan.domains import is_planned

FIRST_SEED = "collect.first_seed"


def keyed(node: Mapping[str, Any], identity: Identity, prefix: str = "") -> dict[str, Any]:
    """The part of the plain (nested) config ``node``, found at ``prefix``, that ``identity``
    depends on: the entries whose role is in it, less the keys added since that it was made
    before, while they hold their ``absent`` value. A key its group's schema does not declare
    takes the group's role, and one outside every group is kept: such keys only come from configs
    read back from older run folders, and are compared as they are."""
    out: dict[str, Any] = {}
    for name, value in node.items():
        key = f"{prefix}{name}"
        declared = declaration_of(key)
        if declared is not None and declared.group and isinstance(value, Mapping) and value:
            inner = keyed(value, identity, f"{key}.")
            if inner:
                out[name] = inner
            continue
        if declared is None:
            out[name] = value
            continue
        if identity not in declared.identities():
            continue
        added = declared.added if declared.key == key else None  # a dict-valued field's entries were not added
        if added is not None and added.left_out(identity, value, node):
            continue
        out[name] = value
    return out


def flat(node: Any, prefix: str = "") -> dict[str, Any]:
    """A plain config as {dotted key: value} (lists are values)."""
    if isinstance(node, Mapping):
        out: dict[str, Any] = {}
        for key, value in node.items():
            out.update(flat(value, f"{prefix}{key}."))
        return out
    return {prefix[:-1]: node}


def first_seed(plain: Mapping[str, Any]) -> int | None:
    """The first instance seed of the run's episodes (None: the domain is not planned, the toy
    draws its samples from the run seed)."""
    if not is_planned(plain.get("domain", {}).get("name")):
        return None
    collect = plain.get("collect", {})
    return first_episode_seed(
        int(collect.get("seed_start") or 0),
        int(plain.get("seed") or 0),
        collect.get("seed_stride"),
        bool(collect.get("shared_across_seeds", True)),
    )


def run_identity(plain: Mapping[str, Any]) -> dict[str, Any]:
    """{dotted key: value} a finished run is compared by, with ``collect.first_seed``."""
    out = flat(keyed(plain, Identity.RUN))
    seed = first_seed(plain)
    if seed is not None:
        out[FIRST_SEED] = seed
    return out


def training_fingerprint(plain: Mapping[str, Any]) -> dict[str, str]:
    """What a resumed run must share with the run that wrote ``last.pt``: {key: repr(value)},
    a whole group where all of its keys are in the training identity, else its keys one by one,
    and ``collect.first_seed`` where the run's episodes are its own (absent: shared)."""
    out: dict[str, str] = {}
    declared = declared_keys()
    for key in _fingerprint_keys(declared, ""):
        out[key] = repr(_tracked(_at(plain, key.split(".")), key, declared))
    seed = first_seed(plain)
    if seed is not None and seed != int(plain["collect"]["seed_start"]):
        out[FIRST_SEED] = repr(seed)
    return out


def _tracked(value: Any, key: str, declared: Mapping[str, Declaration]) -> Any:
    """``value`` (the config at ``key``) without the keys below it that are of no identity."""
    if not isinstance(value, Mapping):
        return value
    return {
        k: _tracked(v, f"{key}.{k}", declared)
        for k, v in value.items()
        if f"{key}.{k}" not in declared or declared[f"{key}.{k}"].identities()
    }


def _fingerprint_keys(declared: Mapping[str, Declaration], prefix: str) -> list[str]:
    keys = []
    for key, d in declared.items():
        if not key.startswith(prefix) or "." in key[len(prefix) :]:
            continue  # not a direct child of prefix
        # keys of no identity (a group's bookkeeping) neither split a whole group nor enter it
        inner = [v for k, v in declared.items() if k.startswith(f"{key}.") and v.identities()]
        if all(Identity.TRAINING in v.identities() for v in [d, *inner]):
            keys.append(key)
        elif d.group:
            keys.extend(_fingerprint_keys(declared, f"{key}."))
    return keys


def experience_fields(domain: Mapping[str, Any], planner: Mapping[str, Any], seed_start: int) -> dict[str, Any]:
    """The experience cache's key fields: what the uniform searches of one seed's episodes depend on."""
    return {
        "domain": keyed(domain, Identity.EXPERIENCE, "domain."),
        "planner": keyed(planner, Identity.EXPERIENCE, "planner."),
        "seed_start": seed_start,
        "sampler": "uniform",
    }


def instance_fields(domain: Mapping[str, Any]) -> dict[str, Any]:
    """The instance cache's key fields: the domain's problem keys."""
    return keyed(domain, Identity.INSTANCES, "domain.")


def untrained_fields(plain: Mapping[str, Any]) -> dict[str, Any]:
    """{dotted key: value} an untrained sampler's evaluation depends on."""
    return flat(keyed(plain, Identity.UNTRAINED))


def migrated(plain: Mapping[str, Any]) -> dict[str, Any]:
    """A plain config read back from a run folder, without the keys removed since (``REMOVED``)
    and with every key added since that its groups lack at its ``absent`` value (a domain's, for
    the keys its domain's schema has; the model's keys added since are null when absent, and a
    null is no difference anywhere)."""
    out = copy.deepcopy(dict(plain))
    for key in REMOVED:
        *path, leaf = key.split(".")
        node = _at(out, path)
        if isinstance(node, dict):
            node.pop(leaf, None)
    domain_schema = _domain_schema(out)
    for key, d in declared_keys().items():
        if d.added is None:
            continue
        *path, leaf = key.split(".")
        group = path[0] if path else None
        if group in PRESET_GROUPS and not (group == "domain" and key.split(".")[1] in domain_schema):
            continue
        node = _at(out, path)
        if isinstance(node, dict) and leaf not in node:
            node[leaf] = copy.deepcopy(d.added.absent)
    return out


def _at(plain: Any, path: list[str]) -> Any:
    """The value at the dotted ``path`` of a plain config, or None where it has none."""
    for part in path:
        plain = plain.get(part) if isinstance(plain, Mapping) else None
    return plain


def _domain_schema(plain: Mapping[str, Any]) -> set[str]:
    """The keys of the schema of the config's domain (by ``domain.name``), or none."""
    name = plain.get("domain", {}).get("name")
    schema = PRESET_SCHEMAS["domain"].get(str(name))
    return {f.name for f in dataclasses.fields(schema)} if schema is not None else set()
