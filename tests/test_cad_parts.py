"""Solids and files for three designs: every STEP re-imported, sectioned and weighed; STL and DXF re-read.

Each design is solved and exported once per module (``export_all`` into a
temporary folder); every check below reads the files back with an independent
reader (OCC's STEP reader, trimesh, ezdxf, csv) and compares with the solver's
exact geometry, computed here from first principles where it is short.
"""

from __future__ import annotations

import csv
import functools
import json
import math

import numpy as np
import pytest
from scipy.spatial import cKDTree
from scipy.special import ellipe

from hdgear.design import default_design
from hdgear.solution import solve
from conftest import COARSE

pytest.importorskip("OCP")

DESIGNS = {
    "wei2025": {},
    "coarse": COARSE,
    "fine": dict(name="fine", gear={"module": 0.4, "z_flex": 200, "z_circ": 202}, flexspline={"d": 0.45}),
}
PARTS = ("flexspline", "circular_spline", "wave_generator")


#: the coarse design keeps the fast suite quick; the paper's and the fine one run in `make test-all`
_PARAMS = [pytest.param(name, marks=() if name == "coarse" else pytest.mark.full) for name in DESIGNS]


@pytest.fixture(scope="module", params=_PARAMS)
def built(request, tmp_path_factory):
    from hdgear.cad.export import export_all
    changes = DESIGNS[request.param]
    design = default_design().with_changes(**changes) if changes else default_design()
    sol = solve(design)
    out = tmp_path_factory.mktemp(request.param)
    stages = []
    files = export_all(sol, out, progress=lambda stage, done, total: stages.append((stage, done, total)))
    return sol, out, files, stages


@functools.lru_cache(maxsize=None)
def read_step(path):
    """The shape in a STEP file (read once per test module; the checks only read it)."""
    from OCP.STEPControl import STEPControl_Reader
    reader = STEPControl_Reader()
    assert int(reader.ReadFile(str(path))) == 1, path
    reader.TransferRoots()
    return reader.OneShape()


def solids_of(shape):
    from OCP.TopAbs import TopAbs_SOLID
    from OCP.TopExp import TopExp_Explorer
    out, exp = [], TopExp_Explorer(shape, TopAbs_SOLID)
    while exp.More():
        out.append(exp.Current())
        exp.Next()
    return out


@functools.lru_cache(maxsize=None)
def step_volume(path) -> float:
    return occ_volume(read_step(path))


def occ_volume(shape):
    from OCP.BRepGProp import BRepGProp
    from OCP.GProp import GProp_GProps
    props = GProp_GProps()
    BRepGProp.VolumeProperties_s(shape, props, 1e-7, True)
    return props.Mass()


def exact_volumes(sol) -> dict[str, float]:
    """Outline area × width for the rings; Pappus for the cup body; the offset-ellipse area for the plug."""
    d = sol.design
    v = d.resolved_values()
    dv = d.derived
    cs = v["circular_spline"]
    holes = cs["bolt_count"] * math.pi * cs["bolt_diameter"] ** 2 / 4
    v_cs = (math.pi * cs["outer_diameter"] ** 2 / 4 - sol.circular_spline_outline().area() - holes) * cs["width"]
    fs = v["flexspline"]
    r_i, r_o = dv.r_inner_flex, dv.r_inner_flex + fs["wall"]
    w, L, t, h = fs["width"], fs["cup_length"], fs["diaphragm_thickness"], fs["hub_length"]
    rim = (sol.flexspline_outline().area() - math.pi * r_i ** 2) * w
    wall = math.pi * (r_o ** 2 - r_i ** 2) * (L - w - t)
    plate = math.pi * (r_o ** 2 - fs["bore_diameter"] ** 2 / 4) * t
    hub = math.pi * (fs["hub_diameter"] ** 2 - fs["bore_diameter"] ** 2) / 4 * h
    bolts = fs["bolt_count"] * math.pi * fs["bolt_diameter"] ** 2 / 4 * (t + h)
    v_fs = rim + wall + plate + hub - bolts - _relief_removed(sol)
    wg = v["wave"]
    delta = d.flexspline.d / 2 + wg["bearing_section"]
    area = math.pi * dv.a * dv.b - 4 * dv.a * ellipe(1 - (dv.b / dv.a) ** 2) * delta + math.pi * delta ** 2
    v_wg = (area - math.pi * wg["bore_diameter"] ** 2 / 4) * wg["width"]
    return {"flexspline": v_fs, "circular_spline": v_cs, "wave_generator": v_wg}


def _relief_removed(sol, n: int = 400) -> float:
    """What a cup's coning relief takes off its rim: Zr × ∫ (unrelieved − relieved tooth area) dz, by the
    trapezoid rule on the law the flank surfaces follow (:meth:`Relief.tooth_at`); 0 without relief."""
    from hdgear.analysis.relief import relief_of
    relief = relief_of(sol)
    if relief is None:
        return 0.0

    def area(P):
        return 0.5 * float(np.sum(P[:, 0] * np.roll(P[:, 1], -1) - np.roll(P[:, 0], -1) * P[:, 1]))
    zs = np.linspace(relief.zs[0], relief.zs[-1], n + 1)
    removed = np.array([area(relief.base) - area(relief.tooth_at(float(z))[0]) for z in zs])
    return sol.design.gear.z_flex * abs(float(np.sum(0.5 * (removed[1:] + removed[:-1]) * np.diff(zs))))


# --------------------------------------------------------------------------- files
def test_every_file_is_written_and_progress_reported(built):
    sol, out, files, stages = built
    for name in [f"{p}.{ext}" for p in PARTS for ext in ("step", "stl", "dxf")] + \
            ["assembly.step", "profiles.csv", "cad_report.json"]:
        assert name in files and files[name].is_file() and files[name].stat().st_size > 0, name
        assert files[name].parent == out
    assert not [p for p in out.iterdir() if p.name.startswith(".")], "temporary file left behind"
    assert [d for _, d, _ in stages] == list(range(1, len(stages) + 1))
    assert stages[-1][1] == stages[-1][2]


def test_step_reimports_as_one_valid_solid_with_the_exact_volume(built):
    from OCP.BRepCheck import BRepCheck_Analyzer
    sol, out, _, _ = built
    exact = exact_volumes(sol)
    for part in PARTS:
        shape = read_step(out / f"{part}.step")
        assert len(solids_of(shape)) == 1, part
        assert BRepCheck_Analyzer(shape).IsValid(), part
        vol = step_volume(out / f"{part}.step")
        assert vol == pytest.approx(exact[part], rel=1e-4), part          # 0.01 %


def test_assembly_holds_the_three_parts_named_and_coloured(built):
    sol, out, _, _ = built
    shape = read_step(out / "assembly.step")
    assert len(solids_of(shape)) == 3
    text = (out / "assembly.step").read_text(errors="replace")
    for part in PARTS:
        assert f"PRODUCT('{part}'" in text
    assert text.count("COLOUR_RGB") >= 3
    assert occ_volume(shape) == pytest.approx(sum(exact_volumes(sol).values()), rel=1e-4)


def _section_points(shape, z: float, r_max: float, n: int = 41) -> np.ndarray:
    """Points where the plane at height z cuts the faces of ``shape`` lying within radius r_max.

    Per face crossing the plane: n values of u across its parameter range, and for
    each the v with S(u, v)·ẑ = z by Newton's method on the re-imported surface
    (OCC's general section takes ~15 s on 1,600 faces; this is ~1 s and as exact).
    """
    from OCP.BRepAdaptor import BRepAdaptor_Surface
    from OCP.BRepBndLib import BRepBndLib
    from OCP.BRepTools import BRepTools
    from OCP.Bnd import Bnd_Box
    from OCP.gp import gp_Pnt, gp_Vec
    from OCP.TopAbs import TopAbs_FACE
    from OCP.TopExp import TopExp_Explorer
    from OCP.TopoDS import TopoDS
    pts = []
    exp = TopExp_Explorer(shape, TopAbs_FACE)
    p, du, dv = gp_Pnt(), gp_Vec(), gp_Vec()
    while exp.More():
        face = TopoDS.Face_s(exp.Current())
        exp.Next()
        box = Bnd_Box()
        BRepBndLib.Add_s(face, box)
        x0, y0, z0, x1, y1, z1 = box.Get()
        if not (z0 < z < z1) or max(abs(x0), abs(x1), abs(y0), abs(y1)) > r_max + 0.05:
            continue
        srf = BRepAdaptor_Surface(face)
        u0, u1, v0, v1 = BRepTools.UVBounds_s(face)
        for u in np.linspace(u0, u1, n):
            v = 0.5 * (v0 + v1)
            for _ in range(30):
                srf.D1(u, v, p, du, dv)
                step = (p.Z() - z) / dv.Z()
                v -= step
                if abs(step) < 1e-13:
                    break
            srf.D1(u, v, p, du, dv)
            if v0 - 1e-9 <= v <= v1 + 1e-9 and abs(p.Z() - z) < 1e-9 and math.hypot(p.X(), p.Y()) < r_max:
                pts.append((p.X(), p.Y(), p.Z()))
    return np.array(pts)


def _distance_to_polygon(points: np.ndarray, ring: np.ndarray) -> np.ndarray:
    """Distance from each point to a closed polygon (dense), via its nearest vertices' segments."""
    tree = cKDTree(ring)
    _, idx = tree.query(points, k=6)
    n = len(ring)
    best = np.full(len(points), np.inf)
    for j in range(idx.shape[1]):
        for off in (0, -1):
            a, b = ring[(idx[:, j] + off) % n], ring[(idx[:, j] + off + 1) % n]
            ab = b - a
            t = np.clip(np.einsum("ij,ij->i", points - a, ab) / np.einsum("ij,ij->i", ab, ab), 0.0, 1.0)
            best = np.minimum(best, np.linalg.norm(a + t[:, None] * ab - points, axis=1))
    return best


def _count_teeth(points: np.ndarray, r_mid: float) -> int:
    order = np.argsort(np.arctan2(points[:, 1], points[:, 0]))
    r = np.hypot(points[order, 0], points[order, 1])
    return int(np.sum((r < r_mid) & (np.roll(r, -1) >= r_mid)))


def test_circular_spline_section_has_every_tooth_within_a_micrometre(built):
    sol, out, _, _ = built
    shape = read_step(out / "circular_spline.step")
    w = sol.design.resolved_values()["circular_spline"]["width"]
    pts = _section_points(shape, 0.5 * w, sol.flank.r_ded + 0.01)
    assert np.allclose(pts[:, 2], 0.5 * w)
    exact = sol.circular_spline_outline(per_mm=2000).polygon(max_chord=0.0005)
    dev = _distance_to_polygon(pts[:, :2], exact)
    assert dev.max() <= 1e-3, f"section deviates {dev.max() * 1e3:.3f} µm from the exact profile"
    assert _count_teeth(pts[:, :2], 0.5 * (sol.flank.r_add + sol.flank.r_ded)) == sol.design.gear.z_circ
    # the section covers the whole bore, not a part of it
    ang = np.sort(np.arctan2(pts[:, 1], pts[:, 0]))
    assert np.diff(ang).max() < 2 * np.pi / sol.design.gear.z_circ / 4


def test_stl_is_watertight_and_matches_the_step_volume(built):
    import trimesh
    sol, out, _, _ = built
    report = json.loads((out / "cad_report.json").read_text())
    for part in PARTS:
        mesh = trimesh.load(out / f"{part}.stl", force="mesh")
        assert mesh.is_watertight, part
        assert mesh.is_volume, part
        assert mesh.volume == pytest.approx(step_volume(out / f"{part}.step"), rel=1e-3), part   # 0.1 %
        assert len(mesh.faces) == report["parts"][part]["triangles"]


def _dxf_loops(path, layer: str):
    """The entities of a layer chained end to end: (closed loops, circles, sampled points).

    Works for both ``export.dxf`` modes (LINE/ARC, or LWPOLYLINE/SPLINE); end points
    are joined when within 1e-9 mm, not by rounding (ARC ends computed from angles
    differ in the last bits and could fall either side of a rounding boundary).
    """
    import ezdxf
    doc = ezdxf.readfile(str(path))
    assert doc.units == 4                                              # mm
    ends, pts = [], []
    entities = []
    for e in doc.modelspace().query(f'*[layer=="{layer}"]'):
        entities.extend(e.virtual_entities() if e.dxftype() == "LWPOLYLINE" else [e])
    for e in entities:
        kind = e.dxftype()
        if kind == "LINE":
            a, b = e.dxf.start, e.dxf.end
            p = [a, b]
        elif kind == "ARC":
            a, b = e.start_point, e.end_point
            p = list(e.flattening(1e-4))
        elif kind == "SPLINE":
            tool = e.construction_tool()
            p = list(tool.approximate(40))
            a, b = p[0], p[-1]
        elif kind == "CIRCLE":
            pts.extend(e.flattening(1e-3))
            ends.append(None)
            continue
        else:
            raise AssertionError(f"unexpected {kind} in {path.name}")
        ends.append(((a[0], a[1]), (b[0], b[1])))
        pts.extend(p)
    circles = sum(1 for x in ends if x is None)
    chain = [x for x in ends if x is not None]
    if not chain:
        return 0, circles, np.array([[p[0], p[1]] for p in pts])
    # join end points closer than 1e-9 mm into one node (union-find)
    xy = np.array([q for ab in chain for q in ab])
    parent = list(range(len(xy)))

    def root(i):
        while parent[i] != i:
            parent[i] = parent[parent[i]]
            i = parent[i]
        return i
    for i, j in cKDTree(xy).query_pairs(1e-9):
        parent[root(i)] = root(j)
    node = [root(i) for i in range(len(xy))]
    degree: dict = {}
    for v in node:
        degree[v] = degree.get(v, 0) + 1
    assert all(v == 2 for v in degree.values()), "open chain: an end point is not shared by exactly two entities"
    # count loops by walking the chain's graph
    nbrs: dict = {}
    for k in range(len(chain)):
        a, b = node[2 * k], node[2 * k + 1]
        nbrs.setdefault(a, []).append(b)
        nbrs.setdefault(b, []).append(a)
    seen, loops = set(), 0
    for start in nbrs:
        if start in seen:
            continue
        loops += 1
        stack = [start]
        while stack:
            q = stack.pop()
            if q not in seen:
                seen.add(q)
                stack.extend(nbrs[q])
    return loops, circles, np.array([[p[0], p[1]] for p in pts])


def test_dxf_entities_run_head_to_tail(built):
    """Each entity starts where the one before it ends (the order a wire-EDM path takes).

    LINE, SPLINE and polyline entities run in the sense of travel; a DXF ARC is
    counter-clockwise by definition, so an arc the path runs clockwise is read from
    its end point (it must still share that end with the entity before it).
    """
    import ezdxf
    from ezdxf import path as ezpath
    sol, out, _, _ = built
    for part in PARTS:
        ents = [e for e in ezdxf.readfile(str(out / f"{part}.dxf")).modelspace() if e.dxf.layer == "PROFILE"]
        paths = [ezpath.make_path(e) for e in ents]
        ends = []
        for k, (e, p) in enumerate(zip(ents, paths)):
            a, b = p.start, p.end
            if e.dxftype() == "ARC" and ends and ends[-1][1].distance(b) < ends[-1][1].distance(a):
                a, b = b, a                                  # a clockwise arc of the path
            elif e.dxftype() == "ARC" and not ends:          # the first: whichever end the next one takes
                nxt = paths[1]
                if min(a.distance(nxt.start), a.distance(nxt.end)) < min(b.distance(nxt.start), b.distance(nxt.end)):
                    a, b = b, a
            ends.append((a, b))
        for (_, b), (a, _) in zip(ends, ends[1:] + ends[:1]):
            assert b.distance(a) < 1e-9, part
        kinds = {e.dxftype() for e in ents}
        assert kinds <= ({"LINE", "ARC"} if sol.design.export.dxf == "arcs" else {"LWPOLYLINE", "SPLINE"}), part


def test_report_states_the_dxf_written(built):
    """cad_report.json's ``dxf`` entry: the mode, PROFILE entity counts per type as in the file, deviation."""
    import ezdxf
    sol, out, _, _ = built
    report = json.loads((out / "cad_report.json").read_text())
    assert report["export"]["dxf"] == sol.design.export.dxf
    for part in PARTS:
        rep = report["parts"][part]["dxf"]
        assert rep["mode"] == sol.design.export.dxf
        kinds = [e.dxftype() for e in ezdxf.readfile(str(out / f"{part}.dxf")).modelspace()
                 if e.dxf.layer == "PROFILE"]
        assert {k: n for k, n in rep["entities"].items() if n} == {k: kinds.count(k) for k in set(kinds)}, part
        assert 0.0 <= rep["max_deviation_um"] <= sol.design.export.spline_tol * 1e3
    assert report["parts"]["circular_spline"]["dxf"]["max_deviation_um"] > 0.0
    assert report["parts"]["flexspline"]["dxf"]["max_deviation_um"] == 0.0      # exact arcs


def test_dxf_rereads_as_closed_outlines_with_the_tooth_count(built):
    sol, out, _, _ = built
    d = sol.design
    loops, circles, pts = _dxf_loops(out / "circular_spline.dxf", "PROFILE")
    assert loops == 1 and circles == 0
    assert _count_teeth(pts, 0.5 * (sol.flank.r_add + sol.flank.r_ded)) == d.gear.z_circ
    assert _dxf_loops(out / "circular_spline.dxf", "HOLES")[1] == d.resolved_values()["circular_spline"]["bolt_count"]
    loops, circles, pts = _dxf_loops(out / "flexspline.dxf", "PROFILE")
    assert loops == 1
    assert _count_teeth(pts, 0.5 * (d.derived.r_root_flex + d.derived.r_tip_flex)) == d.gear.z_flex
    loops, circles, pts = _dxf_loops(out / "wave_generator.dxf", "PROFILE")
    assert loops == 1
    r = np.hypot(pts[:, 0], pts[:, 1])
    off = d.flexspline.d / 2 + d.resolved_values()["wave"]["bearing_section"]
    assert r.max() == pytest.approx(d.derived.a - off, abs=1e-3)
    assert r.min() == pytest.approx(d.derived.b - off, abs=1e-3)


def test_csv_holds_exact_points_of_all_three_outlines(built):
    sol, out, _, _ = built
    with open(out / "profiles.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    parts = {r["part"] for r in rows}
    assert parts == {"circular_spline", "flexspline", "wave_generator"}
    cs = np.array([[float(r["x_mm"]), float(r["y_mm"])] for r in rows if r["part"] == "circular_spline"])
    assert len({r["tooth"] for r in rows if r["part"] == "circular_spline"}) == sol.design.gear.z_circ
    r = np.hypot(cs[:, 0], cs[:, 1])
    assert r.min() == pytest.approx(sol.flank.r_add, abs=1e-9)
    assert r.max() == pytest.approx(sol.flank.r_ded, abs=1e-9)


def test_report_states_the_measured_fit(built):
    sol, out, _, _ = built
    report = json.loads((out / "cad_report.json").read_text())
    cs = report["parts"]["circular_spline"]
    assert 0.0 < cs["profile"]["max_deviation_um"] <= sol.design.export.spline_tol * 1e3
    assert cs["profile"]["poles_per_flank"] >= 4
    assert all(p["deviation_um"] <= 0.5 for p in cs["profile"]["flank_pieces"])
    assert report["parts"]["wave_generator"]["profile"]["max_deviation_um"] <= 0.5
    for part in PARTS:
        assert abs(report["parts"][part]["volume_rel_error"]) < 1e-4


# ------------------------------------------------------------------ single checks
def test_ring_type_flexspline_is_the_toothed_band_alone():
    from hdgear.cad.parts import flexspline_solid
    sol = solve(default_design().with_changes(flexspline={"type": "ring"}))
    part = flexspline_solid(sol)
    d = sol.design
    w = d.resolved_values()["flexspline"]["width"]
    exact = (sol.flexspline_outline().area() - math.pi * d.derived.r_inner_flex ** 2) * w
    assert part.volume == pytest.approx(exact, rel=1e-9)
    assert part.exact_volume == pytest.approx(exact, rel=1e-12)


def test_the_solid_check_refuses_an_open_shell_and_a_wrong_volume():
    from OCP.BRepPrimAPI import BRepPrimAPI_MakeBox
    from OCP.TopAbs import TopAbs_FACE
    from OCP.TopExp import TopExp_Explorer

    from hdgear.cad.topo import ShellBuilder, check_solid
    from hdgear.errors import KernelError
    box = BRepPrimAPI_MakeBox(10.0, 10.0, 10.0).Solid()
    assert check_solid(box, "box", 1000.0) == pytest.approx(1000.0)
    with pytest.raises(KernelError, match="differs from the exact"):
        check_solid(box, "box", 1100.0)
    shell = ShellBuilder()
    exp = TopExp_Explorer(box, TopAbs_FACE)
    exp.Next()                                    # leave one face out: an open box
    while exp.More():
        shell.add(exp.Current())
        exp.Next()
    with pytest.raises(KernelError, match="box"):
        check_solid(shell.solid(ruled=False), "open box")


def test_plug_contour_is_the_solvers_inner_wall_less_the_bearing(solution):
    """The plug's fitted contour against the solver's own deformed neutral curve, offset inward."""
    from hdgear.cad.profile import wave_generator_profile
    d = solution.design
    offset = -(d.flexspline.d / 2 + d.resolved_values()["wave"]["bearing_section"])
    exact = solution.neutral_offset(0.0, offset, 8192)
    prof = wave_generator_profile(solution)
    dev = _distance_to_polygon(exact, prof.polygon(max_chord=0.0005))
    assert dev.max() <= d.export.spline_tol
    assert dev.max() <= prof.report["max_deviation_um"] * 1e-3 + 1e-6
