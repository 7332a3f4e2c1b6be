"""Line-and-arc DXF (``export.dxf = "arcs"``) and the biarc fitter behind it.

The DXF files are read back with ezdxf and measured against the exact profile
from :mod:`hdgear.geometry` (the solver's flank points and tangents, the exact
circles, the offset ellipse from its formula), not with the biarc code: entity
types, one closed head-to-tail chain, tangent continuity except at the exact
profile's own corners, the deviation both ways, and ezdxf's audit. The biarc
fitter itself is checked on analytic curves (an ellipse arc, an involute, a sine
with inflections, a line, a circle) against dense exact points.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.spatial import cKDTree

from hdgear.design import default_design
from hdgear.errors import KernelError
from hdgear.geometry.gears import circular_spline_space
from hdgear.solution import solve
from conftest import COARSE

pytest.importorskip("OCP")
ezdxf = pytest.importorskip("ezdxf")

PARTS = ("circular_spline", "flexspline", "wave_generator")


# ------------------------------------------------------------------ independent geometry helpers
def polyline_distance(Q: np.ndarray, P: np.ndarray, joined: np.ndarray | None = None, k: int = 6) -> np.ndarray:
    """Distance of points Q (m, 2) from the polyline through P (n, 2); ``joined[i]`` false cuts segment i → i+1."""
    if joined is None:
        joined = np.ones(len(P) - 1, bool)
    _, idx = cKDTree(P).query(Q, k=min(k, len(P)))
    idx = np.atleast_2d(idx.T).T if idx.ndim == 1 else idx
    best = np.full(len(Q), np.inf)
    for c in range(idx.shape[1]):
        i = idx[:, c]
        best = np.minimum(best, np.linalg.norm(Q - P[i], axis=1))
        for s in (i - 1, i):                                   # the two segments at vertex i
            ok = (s >= 0) & (s < len(P) - 1)
            s = np.clip(s, 0, len(P) - 2)
            ok &= joined[s]
            A, B = P[s], P[s + 1]
            AB = B - A
            L2 = np.maximum(np.einsum("ij,ij->i", AB, AB), 1e-300)
            h = np.clip(np.einsum("ij,ij->i", Q - A, AB) / L2, 0.0, 1.0)
            d = np.linalg.norm(Q - A - h[:, None] * AB, axis=1)
            best = np.where(ok, np.minimum(best, d), best)
    return best


def entity_points(e, step: float) -> np.ndarray:
    """Points on a DXF LINE or ARC, at most ``step`` apart, from its stored start to its stored end (ezdxf)."""
    if e.dxftype() == "LINE":
        a, b = np.array(e.dxf.start)[:2], np.array(e.dxf.end)[:2]
        n = max(2, int(math.ceil(np.linalg.norm(b - a) / step)) + 1)
        return a + np.linspace(0.0, 1.0, n)[:, None] * (b - a)
    sweep = (e.dxf.end_angle - e.dxf.start_angle) % 360.0
    n = max(3, int(math.ceil(e.dxf.radius * math.radians(sweep) / step)) + 1)
    return np.array([(v.x, v.y) for v in e.vertices(e.dxf.start_angle + np.linspace(0.0, sweep, n))])


def travel(entities) -> list[tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]]:
    """The entities in file order as (start, end, start tangent, end tangent) in the sense of travel.

    A LINE must run forward; an ARC (counter-clockwise by definition) may be run
    either way, and the chain decides which: its travel start is the end point it
    shares with the previous entity. Asserts the chain is connected and closed.
    """
    def ends(e):
        if e.dxftype() == "LINE":
            a, b = np.array(e.dxf.start)[:2], np.array(e.dxf.end)[:2]
            t = (b - a) / np.linalg.norm(b - a)
            return a, b, t, t
        c = np.array(e.dxf.center)[:2]
        a0, a1 = math.radians(e.dxf.start_angle), math.radians(e.dxf.end_angle)
        return (np.array(e.start_point)[:2], np.array(e.end_point)[:2],
                np.array([-math.sin(a0), math.cos(a0)]), np.array([-math.sin(a1), math.cos(a1)]))

    raw = [ends(e) for e in entities]
    kinds = [e.dxftype() for e in entities]
    out = []
    prev_end = None
    for k, (a, b, ta, tb) in enumerate(raw):
        if prev_end is None:                      # the first: whichever end the next entity shares
            na, nb = raw[1][0], raw[1][1]
            fwd = min(np.linalg.norm(b - na), np.linalg.norm(b - nb)) < min(np.linalg.norm(a - na),
                                                                              np.linalg.norm(a - nb))
        else:
            fwd = np.linalg.norm(a - prev_end) < np.linalg.norm(b - prev_end)
        if kinds[k] == "LINE":
            assert fwd, f"LINE {k} runs against the sense of travel"
        s, t, ts, tt = (a, b, ta, tb) if fwd else (b, a, -tb, -ta)
        if prev_end is not None:
            assert np.linalg.norm(s - prev_end) < 1e-9, f"gap of {np.linalg.norm(s - prev_end):.3g} mm before entity {k}"
        out.append((s, t, ts, tt))
        prev_end = t
    assert np.linalg.norm(out[0][0] - prev_end) < 1e-9, "the chain does not close"
    return out


def turn(t0: np.ndarray, t1: np.ndarray) -> float:
    return abs(math.atan2(t0[0] * t1[1] - t0[1] * t1[0], t0 @ t1))


def rot(a: float) -> np.ndarray:
    return np.array([[math.cos(a), -math.sin(a)], [math.sin(a), math.cos(a)]])


def oriented(seg):
    """A geometry segment's exact points and tangents, tangents turned into the points' order."""
    X, T = seg.points, seg.tangents / np.linalg.norm(seg.tangents, axis=1, keepdims=True)
    if np.einsum("ij,ij->i", np.gradient(X, axis=0), T).sum() < 0:
        T = -T
    return X, T


def exact_sector(sol, per_mm: float = 10000.0, chord: float = 5e-5):
    """Tooth space 0's exact outline over the sector |angle| ≤ π/Zc, in order of travel, from hdgear.geometry:
    (points (n, 2), junctions [(point, exact turn there, rad)])."""
    f = sol.flank
    z = sol.design.gear.z_circ
    half = math.pi / z
    psi = f.psi_add
    unit = circular_spline_space(f, per_mm)
    n_tip = int(math.ceil(f.r_add * (half - psi) / chord)) + 1
    lo = f.r_add * np.stack([np.cos(a := np.linspace(-half, -psi, n_tip)), np.sin(a)], -1)
    hi = f.r_add * np.stack([np.cos(a := np.linspace(psi, half, n_tip)), np.sin(a)], -1)
    parts = [lo]
    junctions = []
    prev_t = np.array([-math.sin(-psi), math.cos(-psi)])       # the tip land's tangent where it ends
    for seg in unit:
        X, T = oriented(seg)
        if seg.kind == "arc":
            X = seg.polyline(chord)
        junctions.append((X[0], turn(prev_t, T[0])))
        parts.append(X)
        prev_t = T[-1]
    junctions.append((unit[-1].end, turn(prev_t, np.array([-math.sin(psi), math.cos(psi)]))))
    parts.append(hi)
    return np.concatenate(parts), junctions


# ---------------------------------------------------------------------------- the DXF files
@pytest.fixture(scope="module", params=["wei2025", pytest.param("coarse", marks=pytest.mark.full)])   # coarse: make test-all
def dxf(request, tmp_path_factory, solution):
    """Both modes of every part's DXF, written with write_dxf from the profiles (no solids needed)."""
    from hdgear.cad.export import _dxf_circles, dxf_outline, exact_curves, write_dxf
    from hdgear.cad.profile import circular_spline_profile, flexspline_profile, wave_generator_profile
    sol = solution if request.param == "wei2025" else solve(default_design().with_changes(**COARSE))
    out = tmp_path_factory.mktemp(f"dxf_{request.param}")
    tol = sol.design.export.spline_tol
    files, reports, profiles = {}, {}, {}
    for name, build in (("circular_spline", circular_spline_profile), ("flexspline", flexspline_profile),
                        ("wave_generator", wave_generator_profile)):
        profiles[name] = prof = build(sol)
        for mode in ("arcs", "splines"):
            outline = dxf_outline(prof, mode, exact_curves(sol, name), tol)
            path = out / f"{name}_{mode}.dxf"
            write_dxf(path, prof, _dxf_circles(sol, name), outline=outline)
            files[name, mode], reports[name, mode] = path, outline[1]
    return sol, files, reports, profiles


def profile_entities(path):
    doc = ezdxf.readfile(str(path))
    return doc, [e for e in doc.modelspace() if e.dxf.layer == "PROFILE"]


def test_arcs_mode_writes_lines_and_arcs_only_and_passes_the_audit(dxf):
    sol, files, reports, _ = dxf
    for part in PARTS:
        doc, ents = profile_entities(files[part, "arcs"])
        kinds = {e.dxftype() for e in doc.modelspace()}
        assert kinds <= {"LINE", "ARC", "CIRCLE"}, (part, kinds)
        assert {e.dxftype() for e in ents} <= {"LINE", "ARC"}
        for e in ents:
            assert tuple(e.dxf.extrusion) == (0.0, 0.0, 1.0)          # plain arcs, no mirrored OCS
        counts = {k: sum(e.dxftype() == k for e in ents) for k in ("LINE", "ARC")}
        assert counts == reports[part, "arcs"]["entities"], part
        auditor = doc.audit()
        assert not auditor.has_errors, (part, [str(x.message) for x in auditor.errors])
        assert doc.units == 4
    # the flexspline is exact arcs only: six per tooth
    assert reports["flexspline", "arcs"]["entities"] == {"LINE": 0, "ARC": 6 * sol.design.gear.z_flex}


def test_arcs_chain_is_closed_head_to_tail_and_counter_clockwise(dxf):
    _, files, _, profiles = dxf
    for part in PARTS:
        _, ents = profile_entities(files[part, "arcs"])
        chain = travel(ents)
        runs = [entity_points(e, 0.05) for e in ents]
        pts = np.concatenate([p if np.linalg.norm(p[0] - s) < 1e-9 else p[::-1] for p, (s, *_) in zip(runs, chain)])
        area = 0.5 * np.sum(pts[:-1, 0] * pts[1:, 1] - pts[1:, 0] * pts[:-1, 1])
        assert area > 0, part
        # the chain starts where the profile starts
        assert np.linalg.norm(chain[0][0] - profiles[part].pieces[0].start) < 1e-9


def test_circular_spline_arcs_are_tangent_continuous_except_at_the_exact_corners(dxf):
    sol, files, _, _ = dxf
    _, ents = profile_entities(files["circular_spline", "arcs"])
    chain = travel(ents)
    _, junctions = exact_sector(sol, per_mm=200.0)
    J = np.array([p for p, _ in junctions])
    corner = np.array([a for _, a in junctions])
    pitch = 2.0 * math.pi / sol.design.gear.z_circ
    corners_seen = 0
    worst_smooth = 0.0
    for (_, end, _, t_in), (_, _, t_out, _) in zip(chain, chain[1:] + chain[:1]):
        j = round(math.atan2(end[1], end[0]) / pitch)
        p = rot(-j * pitch) @ end
        d = np.linalg.norm(J - p, axis=1)
        expected = corner[np.argmin(d)] if d.min() < 1e-7 else 0.0      # inside an exact piece: smooth
        got = turn(t_in, t_out)
        assert got == pytest.approx(expected, abs=1e-6), (p, got, expected)
        if expected > 1e-3:
            corners_seen += 1
        else:
            worst_smooth = max(worst_smooth, got)
    # the real corners stay corners: as many per space as the exact profile has
    assert corners_seen == sol.design.gear.z_circ * int(np.sum(corner > 1e-3))
    assert worst_smooth < 1e-6


def test_circular_spline_arcs_deviate_from_the_exact_flank_within_the_tolerance(dxf):
    sol, files, reports, _ = dxf
    tol = sol.design.export.spline_tol
    _, ents = profile_entities(files["circular_spline", "arcs"])
    exact, _ = exact_sector(sol)
    z = sol.design.gear.z_circ
    pitch = 2.0 * math.pi / z
    # every entity of every space, rotated into space 0's sector, against the exact outline
    Q = np.concatenate([entity_points(e, 0.002) for e in ents])
    j = np.round(np.arctan2(Q[:, 1], Q[:, 0]) / pitch)
    c, s = np.cos(-j * pitch), np.sin(-j * pitch)
    Q0 = np.stack([c * Q[:, 0] - s * Q[:, 1], s * Q[:, 0] + c * Q[:, 1]], -1)
    dxf_to_exact = polyline_distance(Q0, exact).max()
    # the exact outline of spaces 0 and z/2 against the DXF entities near them
    worst = 0.0
    for space in (0, z // 2):
        E = exact @ rot(space * pitch).T
        ang = space * pitch
        near = [e for e in ents if abs((math.atan2(*entity_points(e, 1.0)[0][::-1]) - ang + math.pi)
                                       % (2 * math.pi) - math.pi) < 1.6 * pitch]
        polys = [entity_points(e, 5e-5) for e in near]
        P = np.concatenate(polys)
        joined = np.concatenate([np.r_[np.ones(len(p) - 1, bool), False] for p in polys])[:-1]
        worst = max(worst, polyline_distance(E, P, joined).max())
    rep = reports["circular_spline", "arcs"]
    assert dxf_to_exact <= tol + 2e-6 and worst <= tol + 2e-6, (dxf_to_exact, worst)
    # what the report says is what an independent reader measures
    assert rep["max_deviation_um"] <= tol * 1e3
    assert max(dxf_to_exact, worst) * 1e3 == pytest.approx(rep["max_deviation_um"], abs=0.02)
    assert rep["entities"]["ARC"] > 0 and rep["max_inner_kink_rad"] < 1e-9


def test_plug_and_flexspline_arcs_match_their_exact_curves(dxf):
    sol, files, reports, _ = dxf
    d = sol.design
    tol = d.export.spline_tol
    # the plug: the neutral ellipse (a cos t, b sin t) offset inward along its normal, from its formula
    a, b = d.derived.a, d.derived.b
    off = d.flexspline.d / 2 + d.resolved_values()["wave"]["bearing_section"]
    t = np.linspace(0.0, 2.0 * np.pi, 400001)
    P = np.stack([a * np.cos(t), b * np.sin(t)], -1)
    N = np.stack([b * np.cos(t), a * np.sin(t)], -1)
    N /= np.linalg.norm(N, axis=1, keepdims=True)
    exact = P - off * N
    _, ents = profile_entities(files["wave_generator", "arcs"])
    assert {e.dxftype() for e in ents} == {"ARC"}
    Q = np.concatenate([entity_points(e, 0.01) for e in ents])
    dev = polyline_distance(Q, exact).max()
    polys = [entity_points(e, 0.005) for e in ents]
    back = polyline_distance(exact[::4], np.concatenate(polys),
                             np.concatenate([np.r_[np.ones(len(p) - 1, bool), False] for p in polys])[:-1]).max()
    assert max(dev, back) <= tol + 1e-6
    assert max(dev, back) * 1e3 == pytest.approx(reports["wave_generator", "arcs"]["max_deviation_um"], abs=0.02)
    # the flexspline: every ARC is one of the exact tooth arcs, on its exact circle
    outline = sol.flexspline_outline()
    _, ents = profile_entities(files["flexspline", "arcs"])
    assert len(ents) == len(outline.segments)
    for e, seg in zip(ents, outline.segments):
        assert e.dxf.radius == pytest.approx(seg.radius, abs=1e-12)
        assert np.linalg.norm(np.array(e.dxf.center)[:2] - seg.center) < 1e-9
    travel(ents)


def test_splines_mode_keeps_polylines_and_splines(dxf):
    _, files, reports, profiles = dxf
    for part in PARTS:
        doc, ents = profile_entities(files[part, "splines"])
        kinds = [e.dxftype() for e in ents]
        counts = {k: kinds.count(k) for k in set(kinds)}
        assert counts == reports[part, "splines"]["entities"], part
        assert not doc.audit().has_errors
    assert reports["circular_spline", "splines"]["entities"]["SPLINE"] == \
        sum(p.kind == "bspline" for p in profiles["circular_spline"].pieces)
    assert set(reports["flexspline", "splines"]["entities"]) == {"LWPOLYLINE"}
    assert set(reports["wave_generator", "splines"]["entities"]) == {"SPLINE"}


def test_arcs_mode_refuses_a_fitted_piece_without_its_exact_curve(dxf):
    from hdgear.cad.export import dxf_outline
    _, _, _, profiles = dxf
    with pytest.raises(KernelError, match="no exact curve"):
        dxf_outline(profiles["circular_spline"], "arcs", exact=[])
    with pytest.raises(ValueError):
        dxf_outline(profiles["circular_spline"], "polylines")


# ----------------------------------------------------------------------------- the biarc fitter
def _ellipse(a=3.0, b=1.0):
    def evaluate(t):
        X = np.stack([a * np.cos(t), b * np.sin(t)], -1)
        T = np.stack([-a * np.sin(t), b * np.cos(t)], -1)
        return X, T / np.linalg.norm(T, axis=1, keepdims=True)
    return evaluate


def _involute(r=1.0):
    def evaluate(t):
        X = r * np.stack([np.cos(t) + t * np.sin(t), np.sin(t) - t * np.cos(t)], -1)
        return X, np.stack([np.cos(t), np.sin(t)], -1)
    return evaluate


def _sine(evaluate_amp=1.0):
    def evaluate(t):
        X = np.stack([t, evaluate_amp * np.sin(t)], -1)
        T = np.stack([np.ones_like(t), evaluate_amp * np.cos(t)], -1)
        return X, T / np.linalg.norm(T, axis=1, keepdims=True)
    return evaluate


def arc_polyline(arc, step):
    """Points on a fitted arc from its centre, radius and end points alone (not Arc.points)."""
    if arc.is_line:
        n = max(2, int(math.ceil(np.linalg.norm(arc.end - arc.start) / step)) + 1)
        return arc.start + np.linspace(0, 1, n)[:, None] * (arc.end - arc.start)
    c, r = arc.center, arc.radius
    a0 = math.atan2(*(arc.start - c)[::-1])
    a1 = math.atan2(*(arc.end - c)[::-1])
    sweep = (a1 - a0) % (2 * math.pi) if arc.ccw else -((a0 - a1) % (2 * math.pi))
    n = max(3, int(math.ceil(r * abs(sweep) / step)) + 1)
    a = a0 + np.linspace(0.0, sweep, n)
    return c + r * np.stack([np.cos(a), np.sin(a)], -1)


def check_chain(arcs, evaluate, t0, t1, tol):
    """Independent measurements of a fitted chain: ends, G1 joints, deviation both ways on dense exact points."""
    (P0, P1), (T0, T1) = evaluate(np.array([t0, t1]))
    assert np.linalg.norm(arcs[0].start - P0) < 1e-12 and np.linalg.norm(arcs[-1].end - P1) < 1e-12
    assert turn(arcs[0].tangent, T0) < 1e-9 and turn(arcs[-1].end_tangent, T1) < 1e-9
    for a, b in zip(arcs[:-1], arcs[1:]):
        assert np.array_equal(a.end, b.start)
        if not a.is_line:                         # the tangent at the joint from the centre, not from the fit
            n = (a.end - a.center) / a.radius
            t = np.array([-n[1], n[0]]) * (1 if a.ccw else -1)
        else:
            t = (a.end - a.start) / np.linalg.norm(a.end - a.start)
        assert turn(t, b.tangent) < 1e-9
    X, _ = evaluate(np.linspace(t0, t1, 50001))
    polys = [arc_polyline(a, 5e-5) for a in arcs]
    P = np.concatenate(polys)
    joined = np.concatenate([np.r_[np.ones(len(p) - 1, bool), False] for p in polys])[:-1]
    exact_to_chain = polyline_distance(X, P, joined).max()
    chain_to_exact = polyline_distance(P, X).max()
    assert exact_to_chain <= tol * 1.002 + 1e-8 and chain_to_exact <= tol * 1.002 + 1e-8
    return max(exact_to_chain, chain_to_exact)


@pytest.mark.parametrize("curve, t0, t1", [(_ellipse(), 0.2, 3.0), (_involute(), 0.1, 1.5)],
                         ids=["ellipse", "involute"])
def test_biarcs_of_an_analytic_curve_stay_within_the_tolerance(curve, t0, t1):
    from hdgear.cad.biarc import fit_curve_biarcs
    counts = []
    for tol in (1e-2, 1e-3, 1e-4, 1e-5):
        fit = fit_curve_biarcs(curve, t0, t1, tol)
        measured = check_chain(fit.arcs, curve, t0, t1, tol)
        assert fit.deviation == pytest.approx(measured, rel=0.05, abs=2e-9)
        assert fit.kink < 1e-12 and fit.lines == 0
        counts.append(len(fit.arcs))
    # a biarc's error falls with the cube of its length: ten times tighter, about 10^(1/3) ≈ 2.2× the arcs
    ratios = np.array(counts[1:]) / np.array(counts[:-1])
    assert np.all(ratios > 1.2) and np.all(ratios < 4.0), counts


def test_biarcs_through_inflections_and_lines():
    from hdgear.cad.biarc import fit_curve_biarcs
    sine = _sine()
    fit = fit_curve_biarcs(sine, 0.0, 4 * math.pi, 1e-4)
    check_chain(fit.arcs, sine, 0.0, 4 * math.pi, 1e-4)
    senses = np.sign([a.curvature for a in fit.arcs if not a.is_line])
    assert np.count_nonzero(np.diff(senses)) >= 3          # turns left and right: through the inflections
    line = fit_curve_biarcs(lambda t: (np.stack([t, 2 * t], -1), np.tile([1 / 5 ** .5, 2 / 5 ** .5], (len(t), 1))),
                            0.0, 1.0, 1e-6)
    assert len(line.arcs) == 1 and line.arcs[0].is_line and line.deviation < 1e-12


def test_biarc_primitive_and_its_degenerate_spans():
    from hdgear.cad.biarc import Arc, biarc, fit_biarcs
    # two points with tangents on one circle: both arcs on that circle
    c, r = np.array([0.3, -0.2]), 2.0
    a0, a1 = 0.4, 1.3
    pts = c + r * np.array([[math.cos(a0), math.sin(a0)], [math.cos(a1), math.sin(a1)]])
    tans = np.array([[-math.sin(a0), math.cos(a0)], [-math.sin(a1), math.cos(a1)]])
    arcs = biarc(pts[0], tans[0], pts[1], tans[1])
    assert len(arcs) == 2
    for a in arcs:
        assert a.radius == pytest.approx(r, rel=1e-12) and np.allclose(a.center, c, atol=1e-12) and a.ccw
    # collinear tangents: a line; S-shaped: split first; a half circle (U-turn): split first
    assert [a.is_line for a in biarc([0, 0], [1, 0], [2, 0], [1, 0])] == [True]
    assert biarc([0, 0], [1, 0.2] / np.hypot(1, 0.2), [2, 0], [1, 0.2] / np.hypot(1, 0.2)) is None
    assert len(biarc([0, 0], [1, 0.2] / np.hypot(1, 0.2), [2, 0], [1, 0.2] / np.hypot(1, 0.2),
                     split_inflections=False)) == 2
    assert biarc([1, 0], [0, 1], [-1, 0], [0, -1]) is None
    # Arc.distance against brute force, inside and beyond the ends, for both senses
    rng = np.random.default_rng(1)
    for arc in (Arc.through([0, 0], [1, 0], [1, 0.4]), Arc.through([0, 0], [1, 0], [1, -0.4]),
                Arc.through([0, 0], [1, 0], [2, 0])):
        X = rng.uniform(-0.5, 2.5, (400, 2))
        dense = arc.points(200001)
        brute = np.min(np.linalg.norm(X[:, None] - dense[None, ::50], axis=2), axis=1)
        assert np.allclose(arc.distance(X), brute, atol=2e-4)
    # too few samples for the tolerance: refused, not silently exceeded
    t = np.linspace(0.0, 2 * math.pi, 3)
    X, T = _sine(3.0)(t)
    with pytest.raises(KernelError):
        fit_biarcs(X, T, 1e-9)
