"""The circular spline's tooth and the whole-gear outlines, checked independently.

The tooth space must contain the flexspline tooth at every φ, and must not be
needlessly larger: checked against a dense union of swept tooth positions
computed with shapely, a path that shares nothing with the envelope solver.
"""

from __future__ import annotations

import numpy as np
import pytest
import shapely

from hdgear.geometry.outline import mirror_s2

UM = 1e-3


def _swept(solution, phis):
    polys = [shapely.Polygon(mirror_s2(solution.flexspline_tooth_s2(p))) for p in phis]
    return polys


# the second design and two of the random ones are the full tier's (make test-all): the fast suite keeps one of each
@pytest.fixture(scope="module", params=["default", pytest.param("second", marks=pytest.mark.full)])
def case(request, solution, second_solution):
    sol = solution if request.param == "default" else second_solution
    bore = shapely.Polygon(sol.circular_spline_outline(per_mm=1000).polygon(max_chord=0.002))
    phis = np.radians(np.linspace(-89.0, 89.0, 4451))          # every 0.04°
    return sol, bore, phis


def test_tooth_space_contains_the_flexspline_tooth_at_every_phi(case):
    sol, bore, phis = case
    assert bore.is_valid
    worst = _worst_outside(bore, _swept_teeth(sol, phis))
    assert worst < UM, f"flexspline tooth leaves the tooth space by {worst * 1e3:.3f} µm"


def test_conjugate_flank_touches_the_swept_region(case):
    """Where the flank is an envelope, it lies on the boundary of the swept union (within 1 µm)."""
    sol, bore, phis = case
    union = shapely.union_all(_swept(sol, phis))
    for piece, X, _ in sol.flank.sample(per_mm=200):
        if piece.kind != "envelope":
            continue
        pts = mirror_s2(X)
        d = shapely.distance(union, shapely.points(pts))
        assert d.max() < UM, f"{piece} stands {d.max() * 1e3:.3f} µm off the swept region"


def test_outline_closes_with_the_right_tooth_count(solution, second_solution):
    for sol in (solution, second_solution):
        z = sol.design.gear.z_circ
        cs = sol.circular_spline_outline()
        assert cs.max_gap() < 1e-9
        assert sum(s.label == "root-land" for s in cs.segments) == z
        assert cs.area() > 0
        r_lo, r_hi = cs.radii()
        assert r_lo == pytest.approx(sol.design.derived.r_add_circ, abs=1e-9)
        assert r_hi == pytest.approx(sol.design.derived.r_ded_circ, abs=1e-9)
        poly = shapely.Polygon(cs.polygon())
        assert poly.is_valid and poly.area == pytest.approx(cs.area(), rel=1e-5)
        for s in cs.segments:
            np.testing.assert_allclose(np.linalg.norm(s.tangents, axis=1), 1.0, atol=1e-9)


def test_flank_pieces_join_exactly(solution, second_solution):
    for sol in (solution, second_solution):
        ends = [(sol.flank.evaluate_piece(p, [p.t0])[0][0], sol.flank.evaluate_piece(p, [p.t1])[0][0])
                for p in sol.flank.pieces]
        for (_, e), (s, _) in zip(ends[:-1], ends[1:]):
            assert np.linalg.norm(e - s) < 1e-9
        assert np.hypot(*ends[0][0]) == pytest.approx(sol.flank.r_add, abs=1e-12)
        assert np.hypot(*ends[-1][1]) == pytest.approx(sol.flank.r_ded, abs=1e-12)


def test_tangents_are_the_derivative_of_the_points(solution):
    for piece in solution.flank.pieces:
        t = np.linspace(piece.t0, piece.t1, 41)[1:-1]
        h = 1e-6 * (piece.t1 - piece.t0)
        X, T = solution.flank.evaluate_piece(piece, t)
        d = solution.flank.evaluate_piece(piece, t + h)[0] - solution.flank.evaluate_piece(piece, t - h)[0]
        d /= np.linalg.norm(d, axis=1, keepdims=True)
        assert np.abs(d - T).max() < 1e-5, piece
        np.testing.assert_allclose(np.linalg.norm(T, axis=1), 1.0, atol=1e-12)


def test_flexspline_outlines(solution):
    z = solution.design.gear.z_flex
    und = solution.flexspline_outline()
    assert und.max_gap() < 1e-12 and und.area() > 0
    assert sum(s.label == "tip-land" for s in und.segments) == z
    dv = solution.design.derived
    r_lo, r_hi = und.radii()
    # the rigid tooth's corners A and C sit at hypot(r, x) on the undeformed gear: lands pass through them
    assert r_hi == pytest.approx(np.hypot(dv.r_tip_flex, dv.x_tip), abs=1e-9)
    assert r_lo == pytest.approx(np.hypot(dv.r_root_flex, dv.x_root), abs=1e-9)
    assert r_hi - dv.r_tip_flex < 0.5e-3 and r_lo - dv.r_root_flex < 3e-3
    for theta in (0.0, 0.3, 1.0):
        de = solution.flexspline_outline(theta)
        assert de.max_gap() < 1e-12
        assert shapely.Polygon(de.polygon()).is_valid
        # the neutral layer is inextensible: the deformed band keeps its area to 0.1 %
        assert de.area() == pytest.approx(und.area(), rel=1e-3)
        # the major axis carries the tooth tip to a + d/2 + hf + ha
        r = np.hypot(*de.polygon().T)
        assert r.max() == pytest.approx(dv.a + solution.design.flexspline.d / 2 + dv.hf + dv.ha, abs=2e-3)


@pytest.mark.full    # the clearance engine and its independent check see the deformed teeth in the fast suite
def test_deformed_flexspline_fits_the_circular_spline(solution):
    bore = shapely.Polygon(solution.circular_spline_outline().polygon(0.002))
    pitch = 2 * np.pi / solution.design.gear.z_circ
    for theta in np.linspace(0.0, pitch, 5):
        fs = shapely.Polygon(solution.flexspline_outline(theta).polygon(0.002))
        out = fs.difference(bore)
        depth = 0.0 if out.is_empty else float(shapely.distance(bore.boundary, shapely.points(
            shapely.get_coordinates(out))).max())
        assert depth < UM


def _swept_teeth(sol, phis) -> list[np.ndarray]:
    """The flexspline tooth's closed outline in the circular spline's frame at each φ of ``phis`` (rad)."""
    return [mirror_s2(sol.flexspline_tooth_s2(p)) for p in phis]


def _worst_outside(bore, teeth) -> float:
    """Largest distance, mm, by which any of the tooth outlines ``teeth`` leaves the polygon ``bore``."""
    worst = 0.0
    for pts in teeth:
        out = ~shapely.contains_xy(bore, pts[:, 0], pts[:, 1])
        if out.any():
            worst = max(worst, float(shapely.distance(bore.boundary, shapely.points(pts[out])).max()))
    return worst


def _containment_and_tightness(sol, n_phi=2001):
    bore = shapely.Polygon(sol.circular_spline_outline(per_mm=1000).polygon(0.002))
    teeth = _swept_teeth(sol, np.radians(np.linspace(-89.0, 89.0, n_phi)))
    worst = _worst_outside(bore, teeth)
    union = shapely.union_all([shapely.Polygon(pts) for pts in teeth])
    tight = max(float(shapely.distance(union, shapely.points(mirror_s2(X))).max())
                for piece, X, _ in sol.flank.sample(per_mm=200) if piece.kind == "envelope")
    return worst, tight


def _random_solution(seed):
    import random
    import sys
    from pathlib import Path
    sys.path.insert(0, str(Path(__file__).parent))
    from test_fuzz import random_valid_design
    from hdgear.solution import solve
    return solve(random_valid_design(random.Random(seed)))


@pytest.mark.parametrize("seed", [pytest.param(s, marks=pytest.mark.full) for s in (4, 9, 16)])   # the slow sweep has 60 more   # one each of the flank topologies seen in sweeps
def test_random_designs_contain_and_touch_the_swept_tooth(seed):
    worst, tight = _containment_and_tightness(_random_solution(seed))
    assert worst < UM and tight < UM


@pytest.mark.slow
@pytest.mark.parametrize("seed", range(60))
def test_random_designs_contain_and_touch_the_swept_tooth_sweep(seed):
    from hdgear.errors import DesignError
    try:
        sol = _random_solution(seed)
    except DesignError:
        pytest.skip("refused by validation")
    worst, tight = _containment_and_tightness(sol, 4001)
    assert worst < UM and tight < UM


@pytest.mark.parametrize("change", [{"rho_f": 1.2}, pytest.param({"k": 1.8}, marks=pytest.mark.full)])
def test_nanometre_structure_next_to_b_is_resolved(change):
    """Designs whose curves 1-4 meet within a micrometre of B (found by review): the flank
    routes through the fold's other branch or bridges < 0.1 µm, and still contains the tooth."""
    from hdgear.design import default_design
    from hdgear.solution import solve
    from hdgear.tolerances import TOLERANCES
    sol = solve(default_design().with_changes(tooth=change))
    for p in sol.flank.pieces:
        if p.kind == "bridge":
            assert np.linalg.norm(np.subtract(*p.ends)) <= TOLERANCES.flank_bridge
    assert sol.circular_spline_outline().max_gap() < 1e-9
    worst, tight = _containment_and_tightness(sol)
    assert worst < UM and tight < UM


def test_a_source_that_leads_at_one_radius_only_makes_no_piece():
    """Issue 14's hanging design: four pieces of zero length were sampled as runs of repeated points,
    the sag search then never converged and the bore grew to 1.9 million vertices."""
    from hdgear.design import default_design
    from hdgear.solution import solve as _solve
    d = default_design().with_changes(
        name="hang", gear={"module": 0.7906, "z_flex": 133, "z_circ": 137},
        tooth={"ha_coef": 0.636, "hf_coef": 0.684, "rho_a": 1.0867, "rho_f": 1.3554, "delta_deg": 11.85,
               "k": 1.916}, flexspline={"d": 0.5688}, wave={"w0_coef": 1.084})
    sol = _solve(d)
    f = sol.flank
    assert all(p.t0 != p.t1 for p in f.pieces)
    for a, b in zip(f.pieces, f.pieces[1:]):                  # still one exact chain
        gap = np.linalg.norm(f.evaluate_piece(a, [a.t1])[0][0] - f.evaluate_piece(b, [b.t0])[0][0])
        assert gap < 1e-10
    P = f.polyline(2000)
    assert (np.linalg.norm(np.diff(P, axis=0), axis=1) > 0).all()
    from hdgear.analysis.assembly import Assembly
    assert len(Assembly(sol).cs_outline) < 200_000


def _psi_max_brute(P: np.ndarray, radii: np.ndarray) -> np.ndarray:
    """Largest polar angle ψ = atan2(x, y) at which the polyline P crosses each circle, −inf where none
    does: every segment that brackets a radius, interpolated linearly (written here, not the solver's)."""
    r = np.hypot(P[:, 0], P[:, 1])
    psi = np.arctan2(P[:, 0], P[:, 1])
    out = np.full(radii.size, -np.inf)
    for a, b, pa, pb in zip(r[:-1], r[1:], psi[:-1], psi[1:]):
        lo, hi = min(a, b), max(a, b)
        k = (radii >= lo) & (radii <= hi) & (hi > lo)
        if k.any():
            out[k] = np.maximum(out[k], pa + (radii[k] - a) / (b - a) * (pb - pa))
    return out


def test_a_cusp_next_to_b_closes_its_swallowtail():
    """Sweep seed 5351 (w0* = 2.08): curve 3 has a cusp 5 µm of tooth arc from B, so through B the flank
    ran out to the cusp, back to B and out again along curve 1, a loop 1.3 µm long and 50 nm wide; no
    B-spline of 40 poles came within 0.5 µm of it and the build failed (exit 4) on a design that the
    check accepts. The flank now leaves curve 3 where curve 1 crosses it, short of the cusp: every
    piece runs outward, the flank is the largest ψ of both branches at each radius there (brute force
    on dense samples), and the circular spline's profile fits."""
    from hdgear.cad.profile import circular_spline_profile
    from hdgear.design import default_design
    from hdgear.geometry.circular_spline import FlankPiece
    from hdgear.solution import solve as _solve
    d = default_design().with_changes(
        name="cusp", gear={"module": 1.3206, "z_flex": 158, "z_circ": 162},
        tooth={"ha_coef": 0.803, "hf_coef": 0.894, "rho_a": 1.8757, "rho_f": 1.9706, "delta_deg": 6.11,
               "k": 1.352}, flexspline={"d": 1.5851, "design_section": "open_end"}, wave={"w0_coef": 2.077})
    sol = _solve(d)
    f = sol.flank
    l1 = sol.tooth.l1
    p3, p1 = f.pieces[0], f.pieces[1]
    assert (p3.curve, p1.curve) == (3, 1)
    assert p3.t1 > l1 > p1.t0                       # the junction is a crossing on each side of B
    for a, b in zip(f.pieces, f.pieces[1:]):
        gap = np.linalg.norm(f.evaluate_piece(a, [a.t1])[0][0] - f.evaluate_piece(b, [b.t0])[0][0])
        assert gap < 1e-10
    for p in f.pieces:
        X, _ = f.evaluate_piece(p, np.linspace(p.t0, p.t1, 20001))
        assert (np.diff(np.hypot(X[:, 0], X[:, 1])) > -1e-12).all(), f"{p} turns back"
    # both branches around B, densely, loop and all: the flank must be their outer boundary
    near = [f.evaluate_piece(FlankPiece("envelope", 3, l1 + 0.02, l1), np.linspace(l1 + 0.02, l1, 40001))[0],
            f.evaluate_piece(FlankPiece("envelope", 1, l1, l1 - 0.02), np.linspace(l1, l1 - 0.02, 40001))[0]]
    r_b = float(np.hypot(*near[1][0]))
    radii = np.linspace(r_b - 2 * UM, r_b + 4 * UM, 601)
    outer = np.maximum(*(_psi_max_brute(P, radii) for P in near))
    flank = np.concatenate([f.evaluate_piece(p, np.linspace(p.t0, p.t1, 40001))[0] for p in (p3, p1)])
    assert np.abs(_psi_max_brute(flank, radii) - outer).max() * r_b < 1e-6       # 1 nm
    # the loop was there: curve 3 reaches farther out than where the flank leaves it
    assert np.hypot(*near[0].T).max() > np.hypot(*f.evaluate_piece(p3, [p3.t1])[0][0]) + 0.1 * UM
    prof = circular_spline_profile(sol)
    assert prof.report["max_deviation_um"] <= d.export.spline_tol * 1e3


def _analytic_branches():
    """The solver's junction evaluator on closed-form branches meeting at B (s = 1) near r = 100 mm, for the
    swallowtail logic alone: a source is (function of s, (lowest s, highest s), "envelope", curve number)."""
    from types import SimpleNamespace

    from hdgear.geometry.circular_spline import _Evaluator

    class Analytic(_Evaluator):
        def __init__(self):
            self.envelope = SimpleNamespace(tooth=SimpleNamespace(l1=1.0, l2=2.0))

        def at(self, source, u):
            return source[0](np.clip(np.atleast_1d(np.asarray(u, float)), *source[1]))

        def limits(self, source):
            return source[1]
    return Analytic()


def _cusped(c: float, up: float):
    """A branch of curve 3 (s ≥ 1) from B at s = 1 to a cusp at s = 1 + c and past it: (w³, 100 + up·w²)
    with w = s − 1 − c. ``up`` = 1: its radius falls from B to the cusp (its innermost point) and rises
    past it; −1: it rises to the cusp (its outermost point) and falls past it."""
    return lambda s: np.stack([(s - 1.0 - c) ** 3, 100.0 + up * (s - 1.0 - c) ** 2], -1)


@pytest.mark.parametrize("turning", ["arriving", "leaving"])
def test_the_swallowtail_is_closed_whichever_branch_turns(turning):
    """The cusp on the branch that arrives at B (seed 5351's case: curve 3 before curve 1, its cusp the
    outermost point) and on the branch that leaves it (found by review: its cusp is its innermost point):
    the join is where the regular branch crosses the turned one past its cusp, checked against a
    brute-force crossing of dense polylines; a pair without a cusp stays joined at B."""
    from hdgear.geometry.circular_spline import _first_crossing
    ev = _analytic_branches()
    c = 0.01
    up = 1.0 if turning == "leaving" else -1.0
    turned = (_cusped(c, up), (1.0, 2.0), "envelope", 3)
    B = turned[0](np.array([1.0]))[0]                      # (−c³, 100 ± c²)
    # curve 1 (s ≤ 1) through B, rising toward B (leaving: it arrives) or away from it (arriving: it
    # leaves), leaning so that it crosses the turned branch past its cusp
    e = lambda s: 1.0 - s                                   # noqa: E731  (distance from B along s)
    regular = (lambda s: np.stack([B[0] + 0.05 * e(s), B[1] + up * (-e(s))], -1), (0.0, 1.0), "envelope", 1)
    sa, sb = (regular, turned) if turning == "leaving" else (turned, regular)
    x = ev.swallowtail(sa, sb, 1.0)
    assert x is not None
    lo_reg, hi_reg, lo_t, hi_t = 0.94, 1.0, 1.0 + c, 1.06          # the turned branch past its cusp
    for _ in range(3):                                      # all segment pairs, zoomed in twice
        t_reg, t_turned = np.linspace(lo_reg, hi_reg, 1001), np.linspace(lo_t, hi_t, 1001)
        brute = _first_crossing(ev.at(regular, t_reg), t_reg, ev.at(turned, t_turned), t_turned)
        assert brute is not None
        w_reg, w_t = 2 * (t_reg[1] - t_reg[0]), 2 * (t_turned[1] - t_turned[0])
        lo_reg, hi_reg, lo_t, hi_t = brute[0] - w_reg, brute[0] + w_reg, brute[1] - w_t, brute[1] + w_t
    got = (x[0], x[1]) if turning == "leaving" else (x[1], x[0])
    assert np.allclose(got, brute, atol=1e-6)
    assert np.linalg.norm(ev.at(sa, [x[0]])[0] - ev.at(sb, [x[1]])[0]) < 1e-10
    # without the cusp (one straight line through B, rising along the flank): no swallowtail
    line = lambda s: np.stack([np.zeros_like(s), 100.0 + (s - 1.0)], -1)   # noqa: E731
    assert ev.swallowtail((line, (0.0, 1.0), "envelope", 1), (line, (1.0, 2.0), "envelope", 3), 1.0) is None
