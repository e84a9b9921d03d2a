"""Module paths of armguard 0.1 kept importable after the 0.2 layout.

0.2 moved modules into subpackages that show the layers (``controllers.viz.static_html`` was
``controllers.static_html``). Code written against 0.1 imports the old paths; :func:`keep`
installs an import hook that answers an old path with the module now at the new one (the same
module object, so ``isinstance`` and monkeypatching see one module).
"""

from __future__ import annotations

import importlib
import importlib.abc
import importlib.util
import sys
from collections.abc import Mapping
from types import ModuleType

__all__ = ["keep"]


class _Aliases(importlib.abc.MetaPathFinder, importlib.abc.Loader):
    """Finds an old module path and loads it as the module at its new path."""

    def __init__(self) -> None:
        self.moved: dict[str, str] = {}

    def find_spec(self, fullname: str, path: object = None, target: object = None):
        """A spec for an old path, None for every other."""
        if fullname not in self.moved:
            return None
        return importlib.util.spec_from_loader(fullname, self)

    def create_module(self, spec) -> ModuleType:
        """The module at the new path."""
        return importlib.import_module(self.moved[spec.name])

    def exec_module(self, module: ModuleType) -> None:
        """Nothing: the module is already executed."""


_ALIASES = _Aliases()


def keep(moved: Mapping[str, str]) -> None:
    """Answer every old module path of ``moved`` (old -> new) with the new one's module."""
    _ALIASES.moved.update(moved)
    if _ALIASES not in sys.meta_path:
        sys.meta_path.append(_ALIASES)
