"""A small named registry: robots, retargeters, blenders, tasks and operators are each one of these."""

from __future__ import annotations

from collections.abc import Callable, Iterator
from typing import Generic, TypeVar

from dexshare.errors import DuplicateNameError, InvalidFieldError, UnknownNameError

T = TypeVar("T")


class Registry(Generic[T]):
    """A mapping from names to objects that rejects duplicates and lists the valid names on a miss.

    Args:
        kind: what the registry holds, used in error messages ("robot", "task", ...).
        error: the :class:`UnknownNameError` subclass raised by :meth:`get` on a miss.
        builtins: called once with the registry before its first use, to register the built-in items
            lazily (so that building the registry imports nothing heavy).

    """

    def __init__(
        self,
        kind: str,
        error: type[UnknownNameError] = UnknownNameError,
        builtins: Callable[[Registry[T]], None] | None = None,
    ) -> None:
        self.kind = kind
        self._error = error
        self._items: dict[str, T] = {}
        self._builtins = builtins

    def _load_builtins(self) -> None:
        if self._builtins is not None:
            load, self._builtins = self._builtins, None
            load(self)

    def register(self, name: str, item: T) -> T:
        """Add ``item`` under ``name``; raise :class:`DuplicateNameError` if the name is taken."""
        self._load_builtins()
        if not isinstance(name, str) or not name:
            raise InvalidFieldError("name", name, f"a non-empty string naming the {self.kind}")
        if name in self._items:
            raise DuplicateNameError(self.kind, name)
        self._items[name] = item
        return item

    def decorator(self, name: str) -> Callable[[T], T]:
        """``@registry.decorator("name")`` registers the decorated object."""

        def wrap(item: T) -> T:
            return self.register(name, item)

        return wrap

    def get(self, name: str) -> T:
        """Return the object registered under ``name``, or raise the registry's :class:`UnknownNameError`."""
        self._load_builtins()
        try:
            return self._items[name]
        except (KeyError, TypeError):
            raise self._error(str(name), self.names()) from None

    def names(self) -> list[str]:
        """The registered names, sorted."""
        self._load_builtins()
        return sorted(self._items)

    def __contains__(self, name: object) -> bool:
        self._load_builtins()
        return name in self._items

    def __iter__(self) -> Iterator[str]:
        return iter(self.names())

    def __len__(self) -> int:
        self._load_builtins()
        return len(self._items)
