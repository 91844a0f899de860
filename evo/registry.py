"""One registry for every plug-in kind: register, look up and list by name, with one error message.

Rankers, diversity measures, selections, crossovers, mutations, reinsertion policies, migration
topologies and policies, backends, presets, benchmark problems and trajectories are each a
:class:`Registry`. A registry reads like a read-only mapping (``name in REG``, ``REG[name]``,
``list(REG)``, ``REG.items()``), adds entries with :meth:`Registry.register` (directly or as a
decorator) and fails on an unknown name with the same sentence everywhere::

    unknown ranker 'pareto'; valid rankers are 'block', 'quantity', 'slice', 'weighted-sum'
"""

from __future__ import annotations

from collections.abc import Callable, Iterator, Mapping
from typing import Any, Generic, TypeVar

__all__ = ["Registry"]

T = TypeVar("T")


class Registry(Mapping[str, T], Generic[T]):
    """Named plug-ins of one kind.

    Args:
        kind: what an entry is, singular (``"ranker"``), used in error messages.
        plural: the plural when it is not ``kind + "s"`` (``"topologies"``).
    """

    def __init__(self, kind: str, plural: str | None = None) -> None:
        self.kind = kind
        self.plural = plural or f"{kind}s"
        self._entries: dict[str, T] = {}

    def register(self, name: str, entry: T | None = None) -> Any:
        """Register ``entry`` under ``name``; without ``entry``, a decorator that registers its target.

        Raises:
            ValueError: ``name`` is not a non-empty string, or is taken by another entry.
        """
        if not isinstance(name, str) or not name:
            raise ValueError(f"{self.kind} name must be a non-empty string; got {name!r}")

        def add(item: T) -> T:
            if name in self._entries and self._entries[name] is not item:
                raise ValueError(f"a {self.kind} named {name!r} is already registered")
            self._entries[name] = item
            return item

        if entry is None:
            return add
        return add(entry)

    def get(self, name: str, default: Any = None) -> T:  # type: ignore[override]
        """The entry registered as ``name`` (the lookup every plug-in kind shares).

        Unlike ``Mapping.get`` an unknown name is an error unless ``default`` is given.

        Raises:
            ValueError: unknown name; the message lists the valid names.
        """
        if isinstance(name, str) and name in self._entries:
            return self._entries[name]
        if default is not None:
            return default
        raise ValueError(self.unknown_message(name))

    def unknown_message(self, name: Any) -> str:
        """``unknown <kind> <name>; valid <kinds> are 'a', 'b'``."""
        valid = ", ".join(repr(k) for k in sorted(self._entries))
        return f"unknown {self.kind} {name!r}; valid {self.plural} are {valid}"

    def build(self, name: str, **params: Any) -> Any:
        """Call the factory registered as ``name`` with ``params``.

        Raises:
            ValueError: unknown name, or a parameter the factory does not accept.
        """
        factory: Callable[..., Any] = self.get(name)  # type: ignore[assignment]
        try:
            return factory(**params)
        except TypeError as exc:
            raise ValueError(f"bad parameters for {self.kind} {name!r}: {exc}") from None

    def names(self) -> list[str]:
        """The registered names, sorted."""
        return sorted(self._entries)

    def __getitem__(self, name: str) -> T:
        return self.get(name)

    def __iter__(self) -> Iterator[str]:
        return iter(self._entries)

    def __len__(self) -> int:
        return len(self._entries)

    def __contains__(self, name: object) -> bool:
        return isinstance(name, str) and name in self._entries

    def __repr__(self) -> str:
        return f"Registry({self.kind!r}, {self.names()})"
