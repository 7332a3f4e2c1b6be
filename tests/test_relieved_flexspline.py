"""The relieved cup flexspline as a solid: its STEP re-read and sectioned, its STL, and the prism rim kept
where there is no relief.

One coarse cup (60 teeth, module 1) with five relief sections keeps this fast (the relief is most of
its time); its convex flanks are relieved from their middle up, so they take the polygon surface
(degree 1 across) and its concave flanks and tip lands the cubic one: both kinds are sectioned.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from hdgear.design import default_design
from hdgear.solution import solve
from conftest import COARSE

pytest.importorskip("OCP")

RELIEF_SECTIONS = 5


def _coarse(**changes):
    base = {k: dict(v) if isinstance(v, dict) else v for k, v in COARSE.items()}
    for k, v in changes.items():
        base[k] = {**base.get(k, {}), **v}
    return default_design().with_changes(**base)


@pytest.fixture(scope="module")
def relieved(tmp_path_factory):
    from hdgear.analysis.relief import relief_of
    from hdgear.cad.export import write_step, write_stl
    from hdgear.cad.parts import flexspline_solid
    sol = solve(_coarse(flexspline={"relief_sections": RELIEF_SECTIONS}))
    relief = relief_of(sol)
    assert relief is not None and len(relief.zs) == RELIEF_SECTIONS
    part = flexspline_solid(sol)
    out = tmp_path_factory.mktemp("relieved")
    ex = sol.design.export
    write_step(part, out / "flexspline.step")
    _, triangles = write_stl(part, out / "flexspline.stl", ex.stl_linear, ex.stl_angular_deg)
    return sol, relief, part, _read_step(out / "flexspline.step"), out, triangles


def _read_step(path):
    from OCP.STEPControl import STEPControl_Reader
    reader = STEPControl_Reader()
    assert int(reader.ReadFile(str(path))) == 1, path
    reader.TransferRoots()
    return reader.OneShape()


def _volume(shape) -> float:
    from OCP.BRepGProp import BRepGProp
    from OCP.GProp import GProp_GProps
    props = GProp_GProps()
    BRepGProp.VolumeProperties_s(shape, props, 1e-6, True)
    return props.Mass()


def _removed_volume(sol, relief, n: int = 400) -> float:
    """Zr × ∫ removed area dz, by the trapezoid rule on n + 1 heights (independent of the Simpson in exact.py)."""
    def area(P):
        x, y = P[:, 0], P[:, 1]
        return 0.5 * float(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y))
    zs = np.linspace(relief.zs[0], relief.zs[-1], n + 1)
    removed = np.array([area(relief.base) - area(relief.tooth_at(float(z))[0]) for z in zs])
    return sol.design.gear.z_flex * abs(float(np.sum(0.5 * (removed[1:] + removed[:-1]) * np.diff(zs))))


def _flank_section(shape, z: float, r_min: float, n: int = 25) -> np.ndarray:
    """(x, y) where the plane at height z cuts the B-spline side faces outside radius r_min (the flanks and tip
    lands; the root lands are cylinders, the end faces planes): n values of u per face, v by Newton."""
    from OCP.BRepAdaptor import BRepAdaptor_Surface
    from OCP.BRepTools import BRepTools
    from OCP.GeomAbs import GeomAbs_BSplineSurface
    from OCP.gp import gp_Pnt, gp_Vec
    from OCP.TopAbs import TopAbs_FACE
    from OCP.TopExp import TopExp_Explorer
    from OCP.TopoDS import TopoDS
    pts = []
    p, du, dv = gp_Pnt(), gp_Vec(), gp_Vec()
    exp = TopExp_Explorer(shape, TopAbs_FACE)
    while exp.More():
        face = TopoDS.Face_s(exp.Current())
        exp.Next()
        srf = BRepAdaptor_Surface(face)
        if srf.GetType() != GeomAbs_BSplineSurface:
            continue
        u0, u1, v0, v1 = BRepTools.UVBounds_s(face)
        srf.D1(0.5 * (u0 + u1), 0.5 * (v0 + v1), p, du, dv)
        if math.hypot(p.X(), p.Y()) < r_min or abs(dv.Z()) < 1e-9:
            continue                                          # the bore, the cup's wall
        for u in np.linspace(u0, u1, n):
            v = 0.5 * (v0 + v1)
            for _ in range(30):
                srf.D1(u, v, p, du, dv)
                step = (p.Z() - z) / dv.Z()
                v -= step
                if abs(step) < 1e-13:
                    break
            srf.D1(u, v, p, du, dv)
            if v0 - 1e-9 <= v <= v1 + 1e-9 and abs(p.Z() - z) < 1e-9:
                pts.append((p.X(), p.Y()))
    return np.array(pts)


def _to_tooth_frame(pts: np.ndarray, z_teeth: int, r_m: float) -> np.ndarray:
    """Gear-frame points to S1 of the tooth they belong to (tooth j at polar angle 2πj/Zr, y radial)."""
    ang = np.arctan2(pts[:, 1], pts[:, 0])
    j = np.rint(ang * z_teeth / (2 * np.pi))
    a = -j * 2 * np.pi / z_teeth
    x = np.cos(a) * pts[:, 0] - np.sin(a) * pts[:, 1]
    y = np.sin(a) * pts[:, 0] + np.cos(a) * pts[:, 1]
    return np.stack([y, x - r_m], -1)


def _to_polyline(P: np.ndarray, L: np.ndarray) -> np.ndarray:
    """Distance of each point P (n, 2) to the open polyline L (m, 2), in chunks of points."""
    a, d = L[:-1], np.diff(L, axis=0)
    out = []
    for k in range(0, len(P), max(1, 2_000_000 // len(a))):
        v = P[k:k + 2_000_000 // len(a), None, :] - a[None]
        t = np.clip(np.einsum("pki,ki->pk", v, d) / np.einsum("ki,ki->k", d, d), 0.0, 1.0)
        out.append(np.linalg.norm(v - t[..., None] * d[None], axis=2).min(axis=1))
    return np.concatenate(out)


# --------------------------------------------------------------------------------------------- the solid
def test_step_reimports_as_one_valid_solid_with_the_relief_taken_off(relieved):
    from OCP.BRepCheck import BRepCheck_Analyzer
    from OCP.TopAbs import TopAbs_SOLID
    from hdgear.cad import exact
    from hdgear.cad.topo import count
    sol, relief, part, shape, _, _ = relieved
    assert count(shape, TopAbs_SOLID) == 1
    assert BRepCheck_Analyzer(shape).IsValid()
    removed = _removed_volume(sol, relief)
    assert removed > 0.0
    assert exact.relief_volume(sol) == pytest.approx(removed, rel=1e-3)
    unrelieved = exact.flexspline_volume(sol) + exact.relief_volume(sol)
    assert _volume(shape) == pytest.approx(unrelieved - removed, rel=2e-6)
    assert part.volume == pytest.approx(part.exact_volume, rel=2e-6)
    rep = part.report["relieved"]
    assert {s["degree_u"] for s in rep["surfaces"]} == {1, 3}          # both kinds of surface are sectioned
    assert rep["max_deviation_um"] <= sol.design.export.spline_tol * 1e3


def test_design_section_is_todays_tooth_within_a_micrometre(relieved):
    sol, relief, _, shape, _, _ = relieved
    assert relief.coning.design_z == 0.0
    r_root = next(p for p in _profile(sol).pieces if p.label == "root-land").radius
    from hdgear.geometry.gears import flexspline_tooth_segments
    pts = _flank_section(shape, 0.0, r_root - 0.01)
    segs = flexspline_tooth_segments(sol.tooth, sol.kinematics.r_m, 400)      # today's tooth, S1, C → C
    exact = np.concatenate([s.points[:-1] for s in segs] + [segs[-1].points[-1:]])
    dev = _to_polyline(_to_tooth_frame(pts, sol.design.gear.z_flex, sol.kinematics.r_m), exact)
    assert dev.max() <= 1e-3, f"design section deviates {dev.max() * 1e3:.3f} µm from today's tooth"
    ang = np.sort(np.arctan2(pts[:, 1], pts[:, 0]))
    assert len(np.unique(np.rint(ang * sol.design.gear.z_flex / (2 * np.pi)) % sol.design.gear.z_flex)) == \
        sol.design.gear.z_flex                                        # every tooth is there


def _profile(sol):
    from hdgear.cad.profile import flexspline_profile
    return flexspline_profile(sol)


def test_sections_follow_the_relief_law_at_and_between_the_relief_sections(relieved):
    sol, relief, _, shape, _, _ = relieved
    tol = sol.design.export.spline_tol
    zs = relief.zs
    heights = np.sort(np.r_[zs, 0.5 * (zs[1:] + zs[:-1])])
    r_root = next(p for p in _profile(sol).pieces if p.label == "root-land").radius
    worst = 0.0
    for z in heights:
        pts = _flank_section(shape, float(z), r_root - 0.01)
        local = _to_tooth_frame(pts, sol.design.gear.z_flex, sol.kinematics.r_m)
        tooth, (depth, _) = relief.tooth_at(float(z))
        dev = _to_polyline(local, tooth)
        worst = max(worst, dev.max())
        assert dev.max() <= tol + 1e-6, f"z = {z:g} mm: {dev.max() * 1e3:.3f} µm from tooth_at"
        if depth > 0.0:                 # and it is the relieved tooth there, not the unrelieved one
            assert _to_polyline(relief.base, tooth).max() > 10 * tol
    assert worst > 0.0


def test_stl_is_watertight_with_the_step_volume(relieved):
    import trimesh
    _, _, _, shape, out, triangles = relieved
    mesh = trimesh.load(out / "flexspline.stl", force="mesh")
    assert mesh.is_watertight and mesh.is_volume
    assert len(mesh.faces) == triangles
    assert mesh.volume == pytest.approx(_volume(shape), rel=1e-3)


def test_stl_follows_the_relief_law_within_its_chord_tolerance(relieved):
    """Every vertex, edge midpoint and centroid of the STL's flank and tip triangles lies within
    stl_linear + spline_tol of the relieved tooth at its own height (tooth_at). Before the flank faces
    were split at the relief sections, OCC spanned each face width with single triangles: 66 µm off
    the law mid-face on this design; split but meshed without surface-deflection control, 6 µm. The triangle
    count is held too: with the mesher's interior angle criterion on, deep reliefs exploded (3.2 million
    triangles on a 274-tooth cup); here it is 42,782 (47,800 with the criterion)."""
    import trimesh
    sol, relief, _, _, out, _ = relieved
    ex = sol.design.export
    m = trimesh.load(out / "flexspline.stl", force="mesh")
    r_root = next(p for p in _profile(sol).pieces if p.label == "root-land").radius
    width = float(relief.zs[-1])
    T = m.triangles
    c = T.mean(axis=1)
    side = (np.abs(m.face_normals[:, 2]) < 0.5) & (np.hypot(c[:, 0], c[:, 1]) > r_root + 2e-3) \
        & (c[:, 2] > -1e-9) & (c[:, 2] < width + 1e-9)                # flanks and tip lands, not roots or ends
    T = T[side]
    P = np.concatenate([c[side], 0.5 * (T + np.roll(T, 1, axis=1)).reshape(-1, 3), T.reshape(-1, 3)])
    z_rows = np.round(P[:, 2], 6)
    heights = np.unique(z_rows)
    assert len(heights) > 4 * len(relief.zs)                          # the test sees between the sections
    worst = 0.0
    for z in heights:
        at = z_rows == z
        tooth, _ = relief.tooth_at(float(np.clip(z, 0.0, width)))
        d = _to_polyline(_to_tooth_frame(P[at, :2], sol.design.gear.z_flex, sol.kinematics.r_m), tooth)
        worst = max(worst, float(d.max()))
    assert worst <= ex.stl_linear + ex.spline_tol + 1e-6, f"STL {worst * 1e3:.2f} µm from the relief law"
    assert len(m.faces) < 46_000, f"{len(m.faces)} triangles: is the interior angle criterion back on?"


# ------------------------------------------------------------------------------------- no relief: a prism
@pytest.mark.parametrize("changes", [{"flexspline": {"type": "ring"}}, {"flexspline": {"coning": "none"}}],
                         ids=["ring", "coning-none"])
def test_without_relief_the_rim_is_the_prism_as_before(changes):
    from OCP.BRepAdaptor import BRepAdaptor_Surface
    from OCP.GeomAbs import GeomAbs_BSplineSurface
    from OCP.TopAbs import TopAbs_FACE
    from OCP.TopExp import TopExp_Explorer
    from OCP.TopoDS import TopoDS
    from hdgear.analysis.relief import relief_of
    from hdgear.cad import exact
    from hdgear.cad.parts import flexspline_solid
    sol = solve(_coarse(**changes))
    assert relief_of(sol) is None and exact.relief_volume(sol) == 0.0
    part = flexspline_solid(sol)
    assert "relieved" not in part.report
    d = sol.design
    v = d.resolved_values()["flexspline"]
    rim = (sol.flexspline_outline().area() - math.pi * d.derived.r_inner_flex ** 2) * v["width"]
    if d.flexspline.type == "ring":
        assert part.exact_volume == pytest.approx(rim, rel=1e-12)
    assert part.volume == pytest.approx(part.exact_volume, rel=1e-4)
    # the prism's faces: no lofted B-spline face (those are the relief's)
    exp = TopExp_Explorer(part.shape, TopAbs_FACE)
    while exp.More():
        assert BRepAdaptor_Surface(TopoDS.Face_s(exp.Current())).GetType() != GeomAbs_BSplineSurface
        exp.Next()


def test_the_relieved_step_deformed_clears_the_circular_spline(relieved):
    """The exported relieved flexspline, re-imported from its STEP, tessellated finely, deformed (each
    section at its own w0, the teeth leaning) and intersected with the circular spline's own STEP solid:
    nothing deeper than the two tessellations' chords and the polygons' sag (the relieved sections are
    clear by their allowance, the design section in contact)."""
    from hdgear.cad.export import write_step
    from hdgear.cad.parts import circular_spline_solid
    from hdgear.cad.tessellate import step_triangulation
    from hdgear.dimensions import placements
    from hdgear.mesh.deformed_interference import deformed_interference
    sol, relief, part, shape, out, triangles = relieved
    cs_step = write_step(circular_spline_solid(sol), out / "circular_spline.step")
    linear = 5e-4                                       # the smallest STL chord a design may ask for
    fs = step_triangulation(out / "flexspline.step", linear, 5.0)
    cs = step_triangulation(cs_step, linear, 5.0)
    bound = 2.0 * linear + 2.0 * sol.design.check.interference_tol / 20.0
    z_cs = placements(sol)["circular_spline"][2]
    for theta in (0.0, 0.02, 0.05):
        pieces = deformed_interference(sol, fs, cs, theta, z_cs)
        assert all(p.depth < bound for p in pieces), [(p.tooth, p.depth, p.z_min, p.z_max) for p in pieces[:3]]
