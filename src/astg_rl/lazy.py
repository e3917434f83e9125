"""Names resolved on first use, so that checking a config imports no torch.

Two pieces:

- :class:`Registry`, a name -> entry mapping whose shipped entries may be held as :class:`Lazy`
  (``"module:attribute"``), imported on their first lookup. ``name in registry`` and ``sorted(registry)``
  import nothing, so a config key naming an entry is checked in a process that never loads the code
  behind it. A registry may instead be given ``fill``, the modules whose import registers its
  entries, imported on its first read (the scenarios: NumPy only).
- :func:`lazy_exports`, the module ``__getattr__`` of a package that exports its submodules' names
  without importing the submodules until a name is used.
"""

from __future__ import annotations

import importlib
from collections.abc import Iterator, MutableMapping
from typing import Any, Callable, Iterable, Mapping


class Lazy:
    """An entry held by where it lives, ``"package.module:attribute"``; resolved by :meth:`load`."""

    __slots__ = ("target",)

    def __init__(self, target: str) -> None:
        if ":" not in target:
            raise ValueError(f"a lazy entry is 'module:attribute', got {target!r}")
        self.target = target

    def load(self) -> Any:
        module, _, attribute = self.target.partition(":")
        return getattr(importlib.import_module(module), attribute)

    def __repr__(self) -> str:
        return f"Lazy({self.target!r})"


class Registry(MutableMapping):
    """A registry: name -> entry (a class, a function, an instance).

    Args:
        entries: the shipped entries, each an object or a :class:`Lazy` (imported on first lookup and
            kept, as a registration by the module itself would).
        fill: the modules whose import registers the shipped entries, imported once on the first read
            of any kind (a lookup, ``in``, a listing). An entry registered before that (a plugin's) is
            kept over a shipped one of the same name, as if the plugin had registered after it. A fill
            that fails is tried again on the next read.
    """

    def __init__(self, entries: Mapping[str, Any] | None = None, fill: Iterable[str] = ()) -> None:
        self._entries: dict[str, Any] = dict(entries or {})
        self._fill: tuple[str, ...] = tuple(fill)

    def _filled(self) -> dict[str, Any]:
        if self._fill:
            modules, self._fill = self._fill, ()
            registered_first = dict(self._entries)
            try:
                for module in modules:
                    importlib.import_module(module)
            except BaseException:
                self._fill = modules
                raise
            finally:
                self._entries.update(registered_first)
        return self._entries

    def __getitem__(self, name: str) -> Any:
        entries = self._filled()
        entry = entries[name]
        if isinstance(entry, Lazy):
            loaded = entry.load()  # its module may register it itself while importing: the same object
            entries[name] = loaded
            return loaded
        return entry

    def __setitem__(self, name: str, entry: Any) -> None:
        self._entries[name] = entry

    def __delitem__(self, name: str) -> None:
        del self._filled()[name]

    def __contains__(self, name: object) -> bool:
        return name in self._filled()

    def __iter__(self) -> Iterator[str]:
        return iter(list(self._filled()))

    def __len__(self) -> int:
        return len(self._filled())

    def pending(self, name: str) -> str | None:
        """The ``"module:attribute"`` of ``name`` while it is a shipped entry not imported yet (its module
        may register it itself then), else None."""
        entry = self._entries.get(name)
        return entry.target if isinstance(entry, Lazy) else None

    def __repr__(self) -> str:
        return f"Registry({sorted(self._filled())})"


class Loaded:
    """An attribute of a registry's entry that holds a value or a :class:`Lazy`, loaded on its first read
    and kept (``ModelEntry.build``, ``AlgorithmEntry.loss``)."""

    def __set_name__(self, owner: type, name: str) -> None:
        self.slot = f"_{name}"

    def __get__(self, obj: Any, owner: type | None = None) -> Any:
        if obj is None:
            return self
        value = getattr(obj, self.slot)
        if isinstance(value, Lazy):
            value = value.load()
            setattr(obj, self.slot, value)
        return value

    def __set__(self, obj: Any, value: Any) -> None:
        setattr(obj, self.slot, value)


def lazy_exports(package: str, names: Mapping[str, str]) -> tuple[Callable[[str], Any], Callable[[], list[str]]]:
    """A package's ``__getattr__`` and ``__dir__``: ``names`` maps an exported name to the submodule
    (relative to ``package``) that defines it, imported on the name's first use; a submodule itself
    (``package.sub``) is imported as usual."""

    def __getattr__(name: str) -> Any:
        if name in names:
            value = getattr(importlib.import_module(f"{package}.{names[name]}"), name)
            importlib.import_module(package).__dict__[name] = value  # the next use is a plain attribute
            return value
        try:
            return importlib.import_module(f"{package}.{name}")
        except ModuleNotFoundError as err:
            if err.name != f"{package}.{name}":
                raise
        raise AttributeError(f"module {package!r} has no attribute {name!r}")

    def __dir__() -> list[str]:
        return sorted(set(names) | set(importlib.import_module(package).__dict__))

    return __getattr__, __dir__
