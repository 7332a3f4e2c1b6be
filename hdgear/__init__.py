"""hdgear: a CAD generator for harmonic drives (strain wave gears).

The library is layered one way: design → tooth → kinematics → envelope →
analysis → solids → files. Names below load lazily, so ``import hdgear`` (and
``hdgear --help``) stays instant; the solver needs only numpy/scipy, and CAD
kernels load inside :mod:`hdgear.cad` only.
"""

from __future__ import annotations

import importlib

__version__ = "0.1.0"

_LAZY = {
    "Design": "design", "default_design": "design", "load_design": "design",
    "DesignError": "errors", "HdgearError": "errors", "KernelError": "errors",
    "OutputError": "errors", "SolverError": "errors",
    "Solution": "solution", "solve": "solution",
}

__all__ = sorted(_LAZY) + ["__version__"]


def __getattr__(name: str):
    if name in _LAZY:
        module = importlib.import_module(f".{_LAZY[name]}", __name__)
        return getattr(module, name)
    raise AttributeError(f"module 'hdgear' has no attribute {name!r}")
