"""Binary STL at float32: triangles that the file's precision collapses are dropped, and the mesh stays closed.

Sweep seed 5086 (m = 0.64, 278/280) built an open circular-spline STL. Each tooth space has a
5 nm piece, and at r ≈ 90 mm float32 resolves 7.6 nm (2⁻¹⁷ mm). On some spaces that piece's ends
rounded to one point, and ``read_stl`` refused the file, which ended the build with exit 4.
"""

from __future__ import annotations

import random
import sys
from pathlib import Path

import numpy as np
import pytest

from hdgear.mesh.stl import drop_collapsed

trimesh = pytest.importorskip("trimesh")


def _binary_stl(V: np.ndarray, F: np.ndarray) -> bytes:
    return trimesh.exchange.stl.export_stl(trimesh.Trimesh(V, F, process=False))


def _split_tetrahedron(offset: float, split: float):
    """A closed tetrahedron near ``offset`` mm from the origin whose edge AB carries an extra vertex ``split`` mm from A."""
    A, B, C, D = (np.array(p, float) + offset for p in ((0, 0, 0), (1, 0, 0), (0, 1, 0), (0, 0, 1)))
    P = A + split * (B - A)
    V = np.array([A, B, C, D, P])
    # faces outward; ABC → APC + PBC and ABD → APD + PBD (the edge split in both faces that share it)
    F = np.array([[0, 2, 4], [4, 2, 1], [0, 4, 3], [4, 1, 3], [0, 3, 2], [1, 2, 3]])
    return V, F


def test_a_vertex_closer_than_float32_collapses_and_its_triangles_are_dropped():
    V, F = _split_tetrahedron(90.0, 1e-6)
    assert trimesh.Trimesh(V, F, process=True).is_watertight           # closed in float64
    data = _binary_stl(V, F)
    opened = trimesh.load_mesh(trimesh.util.wrap_as_stream(data), file_type="stl")
    assert not opened.is_watertight                                    # float32 merged P into A
    out, dropped = drop_collapsed(data)
    assert dropped == 2
    m = trimesh.load_mesh(trimesh.util.wrap_as_stream(out), file_type="stl")
    assert len(m.faces) == 4 and m.is_watertight and m.is_winding_consistent
    assert m.volume == pytest.approx(1.0 / 6.0, rel=1e-6)
    assert out[:80] == data[:80]                                       # the header travels as it was


def test_a_file_with_nothing_collapsed_is_returned_as_it_was():
    V, F = _split_tetrahedron(90.0, 1e-3)                              # 1 µm ≫ float32's 7.6 nm there
    data = _binary_stl(V, F)
    out, dropped = drop_collapsed(data)
    assert dropped == 0 and out is data


@pytest.mark.parametrize("cut", [1, 50, 83])
def test_a_file_that_is_no_binary_stl_is_refused(cut):
    data = _binary_stl(*_split_tetrahedron(0.0, 0.5))
    with pytest.raises(ValueError, match="binary STL"):
        drop_collapsed(data[:-cut])


def test_seed_5086s_circular_spline_stl_is_watertight(tmp_path):
    """The real part: the sweep design whose STL was open. Its file now re-reads closed (as 3MF needs)."""
    pytest.importorskip("OCP")
    sys.path.insert(0, str(Path(__file__).parent))
    from random_designs import random_design_file
    from hdgear.cad.export import write_stl
    from hdgear.cad.parts import circular_spline_solid
    from hdgear.design import load_design
    from hdgear.mesh.formats import read_stl
    from hdgear.solution import solve
    path = tmp_path / "d.toml"
    random_design_file(random.Random(5086), path)
    design = load_design(path)
    part = circular_spline_solid(solve(design))
    stl, n = write_stl(part, tmp_path / "circular_spline.stl", design.export.stl_linear,
                       design.export.stl_angular_deg)
    mesh = read_stl(stl, "circular_spline")                            # raised KernelError before
    assert len(mesh.faces) == n == (stl.stat().st_size - 84) // 50
    assert mesh.is_winding_consistent
    bolts = design.resolved_values()["circular_spline"]["bolt_count"]
    assert mesh.euler_number == -2 * bolts                             # a ring with its bolt holes: genus 1 + bolts
    from hdgear.cad.tessellate import triangulation
    V, F = triangulation(part.shape)                                   # float64: closed, the same triangles
    # (float32 corners move the volume by ~1e-8 of it)
    assert mesh.volume == pytest.approx(trimesh.Trimesh(V, F, process=False).volume, rel=1e-7)


def test_seed_5472s_circular_spline_triangulation_is_closed(tmp_path):
    """Sweep seed 5472 (m = 0.47, 142/146, w0* = 2.24): the tip corner's path leads the flank for 0.26 nm,
    and as an edge of the solid, under three times OCC's confusion tolerance, it left the faces beside it
    meshed apart: 552 open edges in the float64 triangulation, which manifold3d refused (NotManifold) in
    the parts' 3D check, so the build failed with exit 4 on a design the check accepts. The profile now
    drops a piece under MIN_EDGE and joins its neighbours (reported); the triangulation is closed."""
    pytest.importorskip("OCP")
    import manifold3d as m3
    sys.path.insert(0, str(Path(__file__).parent))
    from random_designs import random_design_file
    from hdgear.cad.export import mesh
    from hdgear.cad.parts import circular_spline_solid
    from hdgear.cad.profile import MIN_EDGE
    from hdgear.cad.tessellate import triangulation
    from hdgear.design import load_design
    from hdgear.solution import solve
    random_design_file(random.Random(5472), tmp_path / "d.toml")
    sol = solve(load_design(tmp_path / "d.toml"))
    tip = next(p for p in sol.flank.pieces if p.kind == "tip-path")
    X, _ = sol.flank.evaluate_piece(tip, [tip.t0, tip.t1])
    assert np.linalg.norm(X[1] - X[0]) < 1e-6                 # the design still has the sub-nm piece
    part = circular_spline_solid(sol)
    ex = sol.design.export
    mesh(part, ex.stl_linear, ex.stl_angular_deg)
    V, F = triangulation(part.shape)
    edges = np.sort(np.concatenate([F[:, [0, 1]], F[:, [1, 2]], F[:, [2, 0]]]), axis=1)
    _, count = np.unique(edges, axis=0, return_counts=True)
    assert (count == 2).all(), f"{(count != 2).sum()} edges not shared by two triangles"
    solid = m3.Manifold(m3.Mesh64(np.ascontiguousarray(V), np.ascontiguousarray(F, np.uint64)))
    assert solid.status() == m3.Error.NoError
    rows = part.profile.report["pieces_per_flank"]
    assert [r["label"] for r in rows if "dropped" in r] == ["flank:tip-path"]
