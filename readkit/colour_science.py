"""colour-science, imported without running its plotting package.

colour-science's `colour/__init__.py` (0.4.x) does `from colour import plotting`, which imports
matplotlib and pyplot: ~0.9 s of the ~1.2 s `import colour` costs, for a package readkit never uses
(it needs four conversion functions). Here `colour.plotting` is registered as a deferred module
before `colour` is imported: a module with its spec, file and path set, whose code runs the first
time anyone reads an attribute it does not have yet (a plotting function). colour's own import then
finds the name and succeeds. Nothing else changes: whoever uses `colour.plotting` gets the real
package at that moment. (importlib.util.LazyLoader does not do here: its module loads on any
attribute read, and the import system reads `__spec__` of a module it finds in sys.modules.)

Use: `from readkit.colour_science import colour`.
"""
from __future__ import annotations

import importlib.util
import sys
import threading
import types
from pathlib import Path

_lock = threading.RLock()


class _Deferred(types.ModuleType):
    """A module whose code has not run yet; it runs on the first read of a missing attribute."""

    def __getattr__(self, name):
        with _lock:
            if type(self) is _Deferred:
                self.__class__ = types.ModuleType
                self.__spec__.loader.exec_module(self)
        return getattr(self, name)


def _defer(parent: str, child: str) -> None:
    """Register `parent.child` (a subpackage, not yet imported) as a lazy module, found without
    importing `parent` (importlib.util.find_spec of a dotted name would run the parent's __init__)."""
    name = f"{parent}.{child}"
    if name in sys.modules or parent in sys.modules:
        return
    spec = importlib.util.find_spec(parent)
    if spec is None or not spec.submodule_search_locations:
        return
    init = Path(next(iter(spec.submodule_search_locations))) / child / "__init__.py"
    if not init.is_file():
        return
    sub = importlib.util.spec_from_file_location(name, init, submodule_search_locations=[str(init.parent)])
    if sub is None or sub.loader is None:
        return
    module = importlib.util.module_from_spec(sub)
    module.__class__ = _Deferred
    sys.modules[name] = module


_defer("colour", "plotting")
import colour  # noqa: E402

if not hasattr(colour, "plotting") and "colour.plotting" in sys.modules:
    colour.plotting = sys.modules["colour.plotting"]     # what `import colour.plotting` would have set

__all__ = ["colour"]
