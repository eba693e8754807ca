"""A table of implementations by name that keeps another table, of what is known of each name
without loading the implementations, in step: how a registry of torch code (models, context
encoders) stays open to new entries while the config check reads only its torch-free side."""

from __future__ import annotations

from collections.abc import Callable, Iterator, Mapping, MutableMapping
from typing import TypeVar

V = TypeVar("V")


class MirroredTable(MutableMapping[str, V]):
    """A dict of entries by name that calls ``on_set(name, entry)`` for each entry set (those it
    starts with too) and ``on_delete(name)`` for each deleted, so that the names' torch-free
    table follows every change, ``monkeypatch.setitem`` and ``clear``/``update`` included."""

    def __init__(
        self,
        entries: Mapping[str, V],
        on_set: Callable[[str, V], None],
        on_delete: Callable[[str], None],
    ) -> None:
        self._entries: dict[str, V] = {}
        self._on_set, self._on_delete = on_set, on_delete
        self.update(entries)

    def __getitem__(self, name: str) -> V:
        return self._entries[name]

    def __setitem__(self, name: str, entry: V) -> None:
        self._entries[name] = entry
        self._on_set(name, entry)

    def __delitem__(self, name: str) -> None:
        del self._entries[name]
        self._on_delete(name)

    def __iter__(self) -> Iterator[str]:
        return iter(self._entries)

    def __len__(self) -> int:
        return len(self._entries)

    def __repr__(self) -> str:
        return f"{type(self).__name__}({self._entries!r})"
