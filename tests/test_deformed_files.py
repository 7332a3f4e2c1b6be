"""The deformed state's files from ``export_all``: ``flexspline_deformed.stl`` and ``assembly_deformed.3mf``,
listed with the other files, read back the way their users read them."""

from __future__ import annotations

import json

import numpy as np
import pytest

from conftest import COARSE
from hdgear.design import default_design
from hdgear.solution import solve

pytest.importorskip("OCP")


@pytest.fixture(scope="module")
def exported(tmp_path_factory):
    from hdgear.cad.export import export_all
    sol = solve(default_design().with_changes(**COARSE))
    out = tmp_path_factory.mktemp("coarse")
    return sol, out, export_all(sol, out)


def test_deformed_files_are_written_and_listed(exported):
    sol, out, files = exported
    for name in ("flexspline_deformed.stl", "assembly_deformed.3mf"):
        assert files[name] == out / name and files[name].stat().st_size > 0
    report = json.loads((out / "cad_report.json").read_text())
    assert {"flexspline_deformed.stl", "assembly_deformed.3mf"} <= set(report["files"])
    assert not [p for p in out.iterdir() if p.name.startswith(".")]          # no temporary left


def test_deformed_stl_is_a_closed_volume_like_the_undeformed_one(exported):
    import trimesh
    sol, out, _ = exported
    deformed = trimesh.load_mesh(out / "flexspline_deformed.stl")
    plain = trimesh.load_mesh(out / "flexspline.stl")
    assert deformed.is_watertight and deformed.is_volume
    assert deformed.volume == pytest.approx(plain.volume, rel=2e-3)
    # the open end is oval: wider on the wave generator's major axis (x) than on the minor one (y)
    rim = deformed.vertices[deformed.vertices[:, 2] < 0.2]          # the open end (the tilt moves it by ≤ 0.08 mm)
    assert rim[:, 0].max() - rim[:, 0].min() > rim[:, 1].max() - rim[:, 1].min() + 1.5 * sol.design.derived.w0


def test_deformed_assembly_3mf_holds_the_three_named_parts(exported):
    import trimesh
    _, out, _ = exported
    scene = trimesh.load(out / "assembly_deformed.3mf")
    names = {scene.graph[n][1] for n in scene.graph.nodes_geometry}
    assert len(scene.geometry) == 3, names
    assert all(g.is_watertight for g in scene.geometry.values())
    assert any("flexspline" in n for n in scene.geometry) and any("circular_spline" in n for n in scene.geometry)
