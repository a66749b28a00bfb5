"""Framework adapters: each solves a femcheck Problem into a Solution in the Problem's node order.

``ADAPTERS`` maps a name to its Adapter class; ``get_adapter(name)`` makes one. A name of
the form "module:Class" is also accepted (tests use it for deliberately broken adapters).
Importing this package imports no framework: each adapter imports its framework in
``available()``/``solve()``. ``run_isolated`` (adapters.isolation) runs one in its own process.
"""

from __future__ import annotations

import importlib

from .base import Adapter
from .felupe_adapter import FelupeAdapter
from .fenicsx.adapter import FenicsxAdapter
from .getfem_adapter import GetfemAdapter
from .kratos_adapter import KratosAdapter
from .mfem_adapter import MfemAdapter
from .ngsolve_adapter import NgsolveAdapter
from .nutils_adapter import NutilsAdapter
from .reference_adapter import ReferenceAdapter
from .sfepy_adapter import SfepyAdapter
from .skfem_adapter import SkfemAdapter

ADAPTERS: dict[str, type[Adapter]] = {
    "reference": ReferenceAdapter,
    "skfem": SkfemAdapter,
    "fenicsx": FenicsxAdapter,
    "ngsolve": NgsolveAdapter,
    "felupe": FelupeAdapter,
    "nutils": NutilsAdapter,
    "mfem": MfemAdapter,
    "getfem": GetfemAdapter,
    "kratos": KratosAdapter,
    "sfepy": SfepyAdapter,
}


def get_adapter(name: str) -> Adapter:
    """The adapter registered as ``name``, or the class at a "module:Class" import string."""
    if name in ADAPTERS:
        return ADAPTERS[name]()
    if ":" in name:
        return load_adapter_class(name)()
    raise KeyError(f"unknown adapter {name!r}; valid: {', '.join(ADAPTERS)} (or 'module:Class')")


def load_adapter_class(name: str) -> type[Adapter]:
    """The Adapter subclass at the import string "module:Class" (this imports user code:
    the harness does it only in a child process, see adapters.isolation.describe_adapter)."""
    module, _, attribute = name.partition(":")
    if not module or not attribute:
        raise ValueError(f"adapter {name!r}: expected 'module:Class'")
    found = getattr(importlib.import_module(module), attribute)
    if not (isinstance(found, type) and issubclass(found, Adapter)):
        raise TypeError(f"{name} is {found!r}, not a subclass of femcheck.adapters.base.Adapter")
    return found


__all__ = ["ADAPTERS", "Adapter", "get_adapter", "load_adapter_class"]
