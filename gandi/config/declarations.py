"""What every key of the config declares (``gandi.core.declare``), read from the schema once.

Each schema field declares its ``Role``, or inherits its group's; ``declarations`` reads them
all, with the field's ``Added`` and ``Range``, refusing a field that has no role, by name.
``gandi.config.identity`` derives a run's fingerprints and cache keys from the roles, and
``gandi.config.inputs`` checks each number against its range.
"""

from __future__ import annotations

import dataclasses
import functools
import types
import typing
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, Union

from gandi.config.schema import PRESET_SCHEMAS, GandiConfig
from gandi.core.declare import (
    ADDED,
    CHOICES,
    RANGE,
    ROLE,
    ROLE_IDENTITIES,
    Added,
    Identity,
    Range,
    Removed,
    Role,
    number_kind,
)

# the groups whose schema is the preset's: what the config's ``domain.name`` and ``model`` name
PRESET_GROUPS = ("domain", "model")

# keys the schema no longer has, which configs read back from older run folders may carry
REMOVED: Mapping[str, Removed] = {
    "model.proposal": Removed(
        "2026-12-21", "model.generator alone: null for the uninformed sampler's candidates, a checkpoint for a GAN's"
    ),
}


class UndeclaredRole(TypeError):
    """A schema field declares no role and inherits none: a defect of the schema, not of a config."""


@dataclass(frozen=True)
class Declaration:
    """One schema field's declarations (its own, or inherited from the field holding it)."""

    key: str  # dotted, e.g. "domain.budget.max_checks"
    role: Role | None  # None: a group whose fields declare their own
    added: Added | None = None
    group: bool = False  # holds declared fields of its own
    range: Range | None = None
    integer: bool = False  # the type is int (or a list of ints)
    nullable: bool = False  # the type admits null
    choices: tuple[str, ...] | None = None

    def declared(self) -> tuple[Any, ...]:
        """What the field declares (its type aside), which every preset declaring the key must agree on."""
        return (self.role, self.added, self.range, self.group, self.choices)

    def identities(self) -> frozenset[Identity]:
        """The identities the key is part of (a group without a role of its own: all, to be safe)."""
        return frozenset(Identity) if self.role is None else ROLE_IDENTITIES[self.role]


def declarations(
    root: type = GandiConfig, presets: Mapping[str, Mapping[str, type]] = PRESET_SCHEMAS
) -> dict[str, Declaration]:
    """{dotted key: its Declaration} for every field of ``root``, the preset schemas of the
    ``PRESET_GROUPS`` merged (a key two presets declare differently is refused). Raises
    UndeclaredRole naming a field with no role."""
    out: dict[str, Declaration] = {}
    _walk(root, "", None, presets, out)
    return out


@functools.cache
def declared_keys() -> dict[str, Declaration]:
    return declarations()


def _walk(
    schema: type, prefix: str, inherited: Role | None, presets: Mapping[str, Mapping[str, type]], out: dict
) -> None:
    hints = typing.get_type_hints(schema)
    for f in dataclasses.fields(schema):
        key = f"{prefix}{f.name}"
        role = f.metadata.get(ROLE, inherited)
        nested = list(presets[key].values()) if key in presets else _dataclass_in(hints[f.name])
        if role is None and not nested:
            raise UndeclaredRole(
                f"{key}: the schema field {schema.__name__}.{f.name} declares no role; give it "
                "metadata=gandi.core.declare.metadata(Role....), or its group one"
            )
        integer, nullable = number_kind(hints[f.name])
        declaration = Declaration(
            key,
            role,
            f.metadata.get(ADDED),
            bool(nested),
            f.metadata.get(RANGE),
            integer,
            nullable,
            f.metadata.get(CHOICES),
        )
        earlier = out.setdefault(key, declaration)
        if earlier.declared() != declaration.declared():
            raise UndeclaredRole(f"{key}: declared as {earlier} by one preset schema and {declaration} by another")
        if declaration.nullable and not earlier.nullable:  # null where any preset allows it: the schema checks the rest
            out[key] = dataclasses.replace(earlier, nullable=True)
        for inner in nested:
            _walk(inner, f"{key}.", role, presets, out)


def _dataclass_in(hint: Any) -> list[type]:
    """The schema a field's type holds, as a one-item list (unwrapping Optional), else []."""
    if typing.get_origin(hint) in (Union, types.UnionType):
        return [t for arg in typing.get_args(hint) for t in _dataclass_in(arg)]
    return [hint] if isinstance(hint, type) and dataclasses.is_dataclass(hint) else []


def declaration_of(key: str) -> Declaration | None:
    """The declaration that governs the dotted ``key``: its own, or that of the nearest field
    holding it (a dict-valued field's entries); None for a key no schema declares."""
    declared = declared_keys()
    parts = key.split(".")
    for n in range(len(parts), 0, -1):
        found = declared.get(".".join(parts[:n]))
        if found is not None:
            return found
    return None
