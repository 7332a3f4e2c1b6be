"""The cad_templates run headless and give valid solids; the ecosystem objects share one build."""

from __future__ import annotations

import math
import runpy
import subprocess
import sys
from pathlib import Path

import pytest

pytest.importorskip("OCP")
TEMPLATES = sorted((Path(__file__).resolve().parent.parent / "cad_templates").glob("*.py"))


def test_there_is_a_cadquery_and_a_build123d_template():
    text = [p.read_text() for p in TEMPLATES]
    assert any("import cadquery" in t for t in text)
    assert any("from build123d import" in t for t in text)


@pytest.mark.full      # each template builds every part and flange; make test-all
@pytest.mark.parametrize("path", TEMPLATES, ids=lambda p: p.stem)
def test_template_runs_headless_and_builds_valid_solids(path, monkeypatch):
    monkeypatch.setenv("HDGEAR_HEADLESS", "1")
    g = runpy.run_path(str(path), run_name="__main__")
    solids = g["solids"]
    assert {"flexspline", "circular_spline", "wave_generator", "housing_flange", "output_flange"} <= set(solids)
    for name, s in solids.items():
        shape = s.wrapped
        from OCP.BRepCheck import BRepCheck_Analyzer
        from OCP.BRepGProp import BRepGProp
        from OCP.GProp import GProp_GProps
        assert BRepCheck_Analyzer(shape).IsValid(), name
        props = GProp_GProps()
        BRepGProp.VolumeProperties_s(shape, props, 1e-7, True)
        assert props.Mass() > 0, name
    parts = g["parts"]
    for name in ("flexspline", "circular_spline", "wave_generator"):
        assert solids[name].wrapped.IsSame(parts[name].shape), "the template re-built a gear"
    assert math.isclose(parts["circular_spline"].volume, parts["circular_spline"].exact_volume, rel_tol=1e-4)


def test_ecosystem_objects_wrap_the_same_build(solution):
    from hdgear.cad.ecosystems import build123d_assembly, build123d_parts, cadquery_assembly, cadquery_parts
    from hdgear.cad.parts import build_parts
    parts = build_parts(solution)
    cq_parts = cadquery_parts(solution, parts)
    bd_parts = build123d_parts(solution, parts)
    for name, part in parts.items():
        assert cq_parts[name].val().wrapped.IsSame(part.shape)
        assert bd_parts[name].wrapped.IsSame(part.shape)
        assert bd_parts[name].label == name
    assy = cadquery_assembly(solution, parts)
    assert sorted(c.name for c in assy.children) == sorted(parts)
    drive = build123d_assembly(solution, parts)
    assert sorted(c.label for c in drive.children) == sorted(parts)
    z = {c.label: c.location.position.Z for c in drive.children}
    assert z["flexspline"] == 0.0 and z["circular_spline"] == pytest.approx(0.0)


def test_profile_fitting_modules_import_no_kernel():
    code = """
import sys, importlib.abc
class Block(importlib.abc.MetaPathFinder):
    def find_spec(self, name, path, target=None):
        if name.split('.')[0] in ("OCP", "cadquery", "build123d"):
            raise ImportError(name)
sys.meta_path.insert(0, Block())
from hdgear.design import default_design
from hdgear.solution import solve
from hdgear.cad.profile import circular_spline_profile
from hdgear.cad import exact
sol = solve(default_design())
prof = circular_spline_profile(sol)
print(prof.report["max_deviation_um"] <= 0.5, exact.circular_spline_volume(sol) > 0)
"""
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.split() == ["True", "True"]
