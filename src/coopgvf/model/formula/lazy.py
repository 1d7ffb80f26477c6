"""Modules imported on first use: sympy takes about 0.2 s to import, and a run whose formulas
are simple enough for :mod:`coopgvf.model.formula.numeric` never needs it.

Every module of :mod:`coopgvf.model.formula` that needs sympy or mpmath imports the proxies defined
here (``from coopgvf.model.formula.lazy import sympy``). A proxy imports its module on the first
attribute access and keeps it inside itself: no module's globals are rewritten, and every
module that holds the proxy sees the real module from then on.

Examples
--------
>>> lazy_math = LazyModule("math")
>>> lazy_math
<LazyModule 'math' (not imported yet)>
>>> lazy_math.sqrt(4.0)
2.0
>>> lazy_math
<LazyModule 'math' (imported)>
"""

from __future__ import annotations

import importlib
from types import ModuleType
from typing import Any

__all__ = ["LazyModule", "mpmath", "sympy"]


class LazyModule:
    """A stand-in for the module ``name``, imported on first attribute access.

    Parameters
    ----------
    name : str
        The module's import name.

    Notes
    -----
    Every attribute is read from the module (one extra call, well under a microsecond), so
    attributes patched on the module later are seen. Before the import, dunder names are not
    looked up: introspection (``hasattr(proxy, "__wrapped__")``, copying, pickling) must not
    import the module.
    """

    __slots__ = ("_module", "_name")

    def __init__(self, name: str) -> None:
        self._name = name
        self._module: ModuleType | None = None

    def __getattr__(self, attr: str) -> Any:
        module = self._module
        if module is None:
            if attr.startswith("__") and attr.endswith("__"):
                raise AttributeError(attr)
            module = self._module = importlib.import_module(self._name)
        return getattr(module, attr)

    def __repr__(self) -> str:
        state = "imported" if self._module is not None else "not imported yet"
        return f"<{type(self).__name__} {self._name!r} ({state})>"


sympy: Any = LazyModule("sympy")
mpmath: Any = LazyModule("mpmath")
