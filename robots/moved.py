"""Old module paths kept importable after a layout change.

0.2 moved modules into subpackages that show the layers (``controllers.viz.static_html`` was
``controllers.static_html``); 0.3 gave each on-line form its own folder
(``controllers.online.single_step.gate`` was ``controllers.online.gatekeeper``). Code written
against 0.1 imports the old paths; :func:`keep` installs an import hook that answers an old path
with the module now at the new one (the same module object, so ``isinstance`` and monkeypatching see
one module), and warns (``DeprecationWarning``) with the new path. :func:`renamed` does the same
for a name inside a module (0.3's ``SingleStepAvoidance`` was ``ReactiveAvoidance``).
"""

from __future__ import annotations

import importlib
import importlib.abc
import importlib.util
import sys
import warnings
from collections.abc import Callable, Mapping
from types import ModuleType
from typing import Any

__all__ = ["keep", "renamed"]


class _Aliases(importlib.abc.MetaPathFinder, importlib.abc.Loader):
    """Finds an old module path and loads it as the module at its new path."""

    def __init__(self) -> None:
        self.moved: dict[str, str] = {}
        self.notes: dict[str, str] = {}  # what else an old path's warning says
        self.since: dict[str, str] = {}  # the version each old path moved in

    def find_spec(self, fullname: str, path: object = None, target: object = None):
        """A spec for an old path, None for every other."""
        if fullname not in self.moved:
            return None
        return importlib.util.spec_from_loader(fullname, self)

    def create_module(self, spec) -> ModuleType:
        """The module at the new path, with a :class:`DeprecationWarning` naming it."""
        new = self.moved[spec.name]
        note = self.notes.get(spec.name, "")
        warnings.warn(
            f"{spec.name} is {new} since armguard {self.since[spec.name]}: import it from "
            f"there{note}",
            DeprecationWarning,
            stacklevel=2,
        )
        return importlib.import_module(new)

    def exec_module(self, module: ModuleType) -> None:
        """Nothing: the module is already executed."""


_ALIASES = _Aliases()


def keep(
    moved: Mapping[str, str], notes: Mapping[str, str] | None = None, since: str = "0.2"
) -> None:
    """Answer every old module path of ``moved`` (old -> new) with the new one's module.

    Importing an old path warns (:class:`DeprecationWarning`), naming the version it moved in
    (``since``), with ``notes[old]`` appended where a name there changed meaning.
    """
    _ALIASES.moved.update(moved)
    _ALIASES.since.update(dict.fromkeys(moved, since))
    _ALIASES.notes.update(notes or {})
    if _ALIASES not in sys.meta_path:
        sys.meta_path.append(_ALIASES)


def renamed(
    module: str,
    names: Mapping[str, str],
    since: str = "0.3",
    otherwise: Callable[[str], Any] | None = None,
) -> Callable[[str], Any]:
    """A module ``__getattr__``: each old name of ``names`` (old -> new) gives the new one's.

    It warns (:class:`DeprecationWarning`) with the new name. ``otherwise``: what answers any
    other missing name (else :class:`AttributeError`).
    """

    def attribute(name: str) -> Any:
        if name in names:
            new = names[name]
            warnings.warn(
                f"{module}.{name} is {module}.{new} since armguard {since}; the old name is "
                "kept for one release",
                DeprecationWarning,
                stacklevel=2,
            )
            return getattr(sys.modules[module], new)
        if otherwise is not None:
            return otherwise(name)
        raise AttributeError(f"module {module!r} has no attribute {name!r}")

    return attribute
