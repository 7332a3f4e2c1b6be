"""hdgear's one curve model (hdgear/geometry/curves.py), checked against what it must be.

Every kind is held to the calculus: its unit tangents are the finite differences of its points,
its curvature the turn of its tangent per unit length, its length the sum of a dense polyline's
chords, its area term the shoelace sum of that polyline. Those are computed here from points
alone, not from the formulas the module uses. The tooth forms' exact pieces
(``ToothForm.flank_curves``) must reproduce each form's own closed-form flank
(``ToothForm.evaluate``), and the outlines and the CAD profiles must carry the same objects.
"""

import math

import numpy as np
import pytest

from hdgear.cad.fit import fit_curve
from hdgear.design import default_design
from hdgear.geometry.curves import Arc, EllipseArc, Involute, Line, Samples, Spline, chain, rotation
from hdgear.geometry.tooth import is_convex, tooth_form

from test_double_arc_tangent import dat_design
from test_tooth_forms import involute_design


def _ellipse_samples():
    t = np.linspace(0.2, 1.4, 400)
    P = np.stack([3.0 * np.cos(t), 2.0 * np.sin(t)], -1)
    T = np.stack([-3.0 * np.sin(t), 2.0 * np.cos(t)], -1)
    return Samples(P, T / np.linalg.norm(T, axis=1, keepdims=True))


def _fitted_spline():
    def exact(t):
        P = np.stack([5.0 * np.cos(t), 5.0 * np.sin(t) + 0.3 * t * t], -1)
        T = np.stack([-5.0 * np.sin(t), 5.0 * np.cos(t) + 0.6 * t], -1)
        return P, T / np.linalg.norm(T, axis=1, keepdims=True)
    return fit_curve(exact, 0.0, 1.0, 1e-6, degree=5)


CURVES = {
    "line": Line(np.array([0.3, -1.0]), np.array([2.0, 1.5])),
    "arc ccw": Arc.from_angles((1.0, 2.0), 3.0, 0.3, 2.0),
    "arc cw": Arc.from_angles((1.0, 2.0), 3.0, 2.0, -0.5),
    "arc past pi": Arc.from_angles((0.0, 0.0), 2.0, 2.5, 4.0),
    "ellipse": EllipseArc(np.zeros(2), (3.0, 2.0), np.array([3.0, 0.0]), np.array([0.0, 2.0]), True),
    "ellipse cw": EllipseArc(np.array([1.0, 1.0]), (3.0, 2.0), np.array([1.0, 3.0]), np.array([4.0, 1.0]),
                             False),
    "involute": Involute(np.array([0.5, 0.1]), 10.0, 0.3, 0.1, 0.6),
    "involute back": Involute(np.array([0.5, 0.1]), 10.0, 0.3, 0.6, 0.1),
    "involute left": Involute(np.array([0.0, -30.0]), 30.0, 1.2, 0.05, 0.45, left=True),
    "spline": _fitted_spline(),
    "samples": _ellipse_samples(),
}
EXACT = [k for k in CURVES if k != "samples"]          # a sampled curve is exact at its nodes only


def _variants(curve):
    """The curve, reversed, rotated and shifted, and mirrored (the ellipse only in the axes)."""
    mirror = np.diag([1.0, -1.0])
    out = [curve, curve.reversed(), curve.transformed(mirror)]
    if curve.kind != "ellipse":
        out.append(curve.transformed(rotation(0.7), np.array([4.0, -2.0])))
    return out


@pytest.mark.parametrize("name", EXACT)
def test_tangent_curvature_length_and_area_follow_from_the_points(name):
    for c in _variants(CURVES[name]):
        L = c.length()
        s = np.linspace(0.0, L, 41)[1:-1]
        P, T = c.at(s)
        h = 1e-5 * L
        Pp, Tp = c.at(s + h)
        Pm, Tm = c.at(s - h)
        fd = (Pp - Pm) / (2 * h)                             # |dP/ds| = 1 by arc length
        assert np.abs(fd - T).max() < 1e-8
        assert np.abs(np.linalg.norm(T, axis=1) - 1).max() < 1e-12
        turn = np.arcsin(Tm[:, 0] * Tp[:, 1] - Tm[:, 1] * Tp[:, 0]) / (2 * h)
        assert np.abs(turn - c.curvature(s)).max() < 1e-6 * max(1.0, np.abs(turn).max())
        ends, _ = c.at([0.0, L])
        assert np.abs(ends[0] - c.start).max() < 1e-12 and np.abs(ends[1] - c.end).max() < 1e-12
        Q, _ = c.at(np.linspace(0.0, L, 20001))
        chords = np.linalg.norm(np.diff(Q, axis=0), axis=1)
        assert abs(chords.sum() - L) < 1e-8 * L               # chord sum undershoots by O(h²)
        assert np.abs(chords - L / 20000).max() < 1e-7 * L    # equal steps of s are equal lengths
        shoelace = 0.5 * np.sum(Q[:-1, 0] * Q[1:, 1] - Q[1:, 0] * Q[:-1, 1])
        assert abs(shoelace - c.area_term()) < 1e-6


def test_a_sampled_curve_interpolates_its_exact_nodes():
    c = CURVES["samples"]
    P, T = c.at(np.linspace(0.0, c.length(), 3001))
    t = np.arctan2(P[:, 1] / 2.0, P[:, 0] / 3.0)
    for _ in range(6):                                      # foot points on the ellipse (Newton)
        E = np.stack([3.0 * np.cos(t), 2.0 * np.sin(t)], -1)
        dE = np.stack([-3.0 * np.sin(t), 2.0 * np.cos(t)], -1)
        f = np.einsum("ij,ij->i", E - P, dE)
        df = np.einsum("ij,ij->i", dE, dE) - np.einsum("ij,ij->i", E - P, E)
        t -= f / df
    E = np.stack([3.0 * np.cos(t), 2.0 * np.sin(t)], -1)
    assert np.linalg.norm(E - P, axis=1).max() < 1e-9       # the nodes' Hermite interpolant: O(h⁴)
    dense = np.linspace(0.2, 1.4, 200001)
    exact = np.stack([3.0 * np.cos(dense), 2.0 * np.sin(dense)], -1)
    assert abs(c.length() - np.linalg.norm(np.diff(exact, axis=0), axis=1).sum()) < 1e-5   # chord sum
    k = c.curvature(np.linspace(0.1, c.length() - 0.1, 50))
    P, _ = c.at(np.linspace(0.1, c.length() - 0.1, 50))
    tt = np.arctan2(P[:, 1] / 2.0, P[:, 0] / 3.0)
    k_exact = 6.0 / (9.0 * np.sin(tt) ** 2 + 4.0 * np.cos(tt) ** 2) ** 1.5
    assert np.abs(k - k_exact).max() < 1e-3 * k_exact.max()


def test_the_involute_is_the_textbook_one():
    """r = r_b·√(1 + t²), polar angle β + t − atan t, s = r_b·t²/2, the tangent radial from the base circle."""
    c = CURVES["involute"]
    t = np.linspace(0.1, 0.6, 11)
    P, T = c.at(0.5 * 10.0 * (t * t - 0.01))
    d = P - c.center
    assert np.abs(np.hypot(*d.T) - 10.0 * np.sqrt(1 + t * t)).max() < 1e-12
    assert np.abs(np.arctan2(d[:, 1], d[:, 0]) - (0.3 + t - np.arctan(t))).max() < 1e-12
    foot = c.center + 10.0 * np.stack([np.cos(0.3 + t), np.sin(0.3 + t)], -1)
    # the normal at P is the line to its base-circle point, which it touches: tangent ⟂ (P − foot)
    assert np.abs(np.einsum("ij,ij->i", T, P - foot)).max() < 1e-12
    assert np.abs(np.linalg.norm(P - foot, axis=1) - 10.0 * t).max() < 1e-12   # the radius of curvature
    assert np.abs(c.curvature(0.5 * 10.0 * (t * t - 0.01)) - 1 / (10.0 * t)).max() < 1e-12


def test_arcs_keep_one_sense_convention():
    """Sense stored, sweep the turn in that sense: a mirror flips it, reversing flips it back."""
    a = Arc.from_angles((0.0, 0.0), 1.0, 3.0, 3.5)               # across ±π
    assert a.ccw and abs(a.sweep - 0.5) < 1e-12 and abs(a.a0 - 3.0) < 1e-15
    assert abs(a.high - 3.5) < 1e-12
    m = a.transformed(np.diag([1.0, -1.0]))
    assert not m.ccw and abs(m.sweep + 0.5) < 1e-12
    r = m.reversed()
    assert r.ccw and abs(r.sweep - 0.5) < 1e-12 and np.array_equal(r.start, m.end)
    full = Arc(np.zeros(2), 1.0, np.array([1.0, 0.0]), np.array([1.0, 0.0]), False)
    assert abs(full.sweep + 2 * math.pi) < 1e-15                # coincident ends: a full turn


def test_chain_makes_every_junction_exact():
    pieces = [Line(np.array([0.0, 0.0]), np.array([1.0, 0.0])),
              Arc.from_angles((1.0, 1.0), 1.0, -math.pi / 2, 0.0),
              Line(np.array([2.0, 1.0 + 1e-15]), np.array([0.0, 1e-16]))]
    out = chain(pieces)
    for p, q in zip(out, out[1:] + out[:1]):
        assert np.array_equal(p.end, q.start)
    assert np.array_equal(out[0].start, pieces[0].start)      # the first curve's start stays as made
    area = sum(c.area_term() for c in out)
    # the triangle (0,0), (1,0), (2,1) of area 1/2 and the circular segment r²/2·(θ − sin θ), θ = π/2
    assert abs(area - (0.5 + 0.5 * (math.pi / 2 - 1.0))) < 1e-12
    spl = CURVES["spline"]
    moved = chain([Line(np.array([9.0, 9.0]), spl.start + 1e-13), spl], closed=False)[1]
    assert isinstance(moved, Spline) and np.array_equal(moved.start, moved.poles[0])


@pytest.mark.parametrize("design", ["double-arc", "double-arc-tangent", "involute", "involute-fillets"])
def test_every_tooth_forms_exact_pieces_are_its_flank(design):
    """flank_curves by arc length are evaluate(s): points, tangents and signed curvature, to round-off."""
    d = {"double-arc": default_design, "double-arc-tangent": dat_design, "involute": involute_design,
         "involute-fillets": lambda: involute_design("f", tip_fillet_coef=0.1, root_fillet_coef=0.3)}[design]()
    tooth = tooth_form(d)
    curves, spans = tooth.flank_curves(), tooth.spans()
    assert [c.label for c in curves] == [s.name for s in spans]
    for c, sp in zip(curves, spans):
        assert abs(c.length() - (sp.s1 - sp.s0)) < 1e-12
        s = np.linspace(sp.s0, sp.s1, 201)
        X, T, K = tooth.evaluate(s)
        P, U = c.at(s - sp.s0)
        assert np.abs(P - X).max() < 1e-12 and np.abs(U - T).max() < 1e-12
        kappa = T[:, 0] * K[:, 1] - T[:, 1] * K[:, 0]
        assert np.abs(c.curvature(s - sp.s0) - kappa)[1:-1].max() < 1e-9
    for p, q in zip(curves, curves[1:]):
        assert np.linalg.norm(p.end - q.start) < 1e-12
    # the arcs the outlines use: convex exactly where the exact flank turns clockwise
    for a in tooth.flank_arcs():
        s_mid = np.clip(_arc_length_of(tooth, a.midpoint()), 0.0, tooth.l2)
        _, T, K = tooth.evaluate(s_mid)
        if a.label != "line":
            assert is_convex(a) == bool(T[0, 0] * K[0, 1] - T[0, 1] * K[0, 0] < 0)


def _arc_length_of(tooth, p):
    s = np.linspace(0.0, tooth.l2, 20001)
    return s[np.argmin(np.linalg.norm(tooth.point(s) - p, axis=1))]


def test_the_outlines_and_the_profiles_share_the_curves(solution):
    from hdgear.cad.profile import circular_spline_profile, flexspline_profile, wave_generator_profile
    fs_outline = solution.flexspline_outline()
    fs_profile = flexspline_profile(solution)
    assert all(isinstance(c, Arc) for c in fs_outline.segments + fs_profile.pieces)
    for s, p in zip(fs_outline.segments, fs_profile.pieces):
        assert s.label == p.label and s.ccw == p.ccw and abs(s.sweep - p.sweep) < 1e-12
    cs = circular_spline_profile(solution)
    kinds = {type(p).__name__ for p in cs.pieces}
    assert kinds == {"Arc", "Spline", "Line"}
    wg = wave_generator_profile(solution)
    for prof in (fs_profile, wg):
        assert prof.max_gap() == 0.0                         # chained: every junction bit for bit
    # the circular spline's spaces are rotated copies of one chained space: round-off between them
    assert cs.max_gap() < 1e-12
