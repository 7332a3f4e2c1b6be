"""The solver imports no CAD kernel: the line between geometry and solids is held by a test."""

from __future__ import annotations

import subprocess
import sys

BLOCK = """
import sys, importlib.abc
BLOCKED = ("OCP", "cadquery", "build123d", "trimesh", "manifold3d", "vtk", "ezdxf")
class Block(importlib.abc.MetaPathFinder):
    def find_spec(self, name, path, target=None):
        if name.split(".")[0] in BLOCKED:
            raise ImportError(f"blocked CAD import: {name}")
sys.meta_path.insert(0, Block())
"""


def test_solver_runs_with_cad_kernels_blocked():
    code = BLOCK + """
import hdgear
from hdgear.solution import solve
sol = solve(hdgear.default_design())
sol.circular_spline_outline(); sol.flexspline_outline(0.0)
print(sorted(m for m in sys.modules if m.split('.')[0] in BLOCKED))
"""
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "[]"


def test_help_is_instant_without_numeric_imports():
    code = """
import sys
from hdgear.cli import main
assert main(["--help"]) == 0
print("numpy" in sys.modules, "scipy" in sys.modules)
"""
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip().splitlines()[-1] == "False False"
