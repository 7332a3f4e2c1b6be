"""The relieved flexspline tooth as B-spline surfaces, one per arc of the tooth (numpy/scipy only).

:func:`hdgear.analysis.relief.relief_of` gives the relieved tooth in a few transverse
sections, each the same K points in the same order (:attr:`Relief.base`), and the law
between them: every point's coordinates follow the PCHIP through its positions in the
sections (:meth:`Relief.tooth_at`). A :class:`FlankSurface` follows that law exactly up to
one fit:

* **across the tooth (u)**: the piece's points in a section are fitted by a clamped cubic
  B-spline with fixed parameters (chord length of the unrelieved piece) and knots common
  to every section, its end poles the end points (so neighbouring pieces share their
  boundary curves bit for bit). With the parameters fixed the fit is one linear map M,
  poles = M·points, the same in every section;
* **along the axis (v = z, mm)**: the PCHIP of the points is, on each interval between two
  sections, a cubic Hermite of their values and slopes there; M carries both onto the poles,
  so a cubic B-spline in v with double interior knots at the sections (C1) whose poles are the
  Bézier poles of those Hermite cubics is, at every z, exactly M·tooth_at(z): the least-squares
  fit of the relieved tooth at z, not of its sections only.

The number of u-poles is the smallest (from 4) for which that fit stays within the tolerance
at every section, at the midpoints and quarter points between them, both ways (each point's foot
distance to the curve, and the curve's distance to the points' polygon, so no wiggle between
points passes unseen). Poles are in the gear frame of tooth 0 (x = r_m + y_S1, y = x_S1), mm.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.interpolate import BSpline

from .fit import _basis, _chord_params, _knots, foot_distances

__all__ = ["FlankSurface", "relieved_surfaces", "to_gear_frame"]

#: Test heights per interval between relief sections besides the sections (quarter, mid, three quarters).
TEST_FRACTIONS = (0.25, 0.5, 0.75)


@dataclass(frozen=True)
class FlankSurface:
    """One arc of the relieved tooth as a bicubic B-spline surface (tooth 0, gear frame, mm).

    Attributes
    ----------
    label : str
        The tooth's piece (``"flank:concave"``, ``"tip-land"`` …).
    u_knots : ndarray (nu + 4,)
        Clamped on [0, 1], uniform interior knots.
    v_knots : ndarray (nv + 4,)
        Clamped on [z_0, z_n] (mm), double interior knots at the relief sections.
    poles : ndarray (nu, nv, 3)
        x, y, z.
    deviation : float
        Largest distance measured between the surface's section and the relieved tooth, mm.
    """

    label: str
    u_knots: np.ndarray
    v_knots: np.ndarray
    poles: np.ndarray
    deviation: float
    span: tuple[int, int]
    degree_u: int = 3
    degree_v: int = 3

    def section(self, z: float) -> BSpline:
        """The surface's curve at height z (x, y), a B-spline in u."""
        Vz = BSpline.design_matrix(np.array([float(z)]), self.v_knots, self.degree_v).toarray()[0]
        return BSpline(self.u_knots, np.einsum("j,ijk->ik", Vz, self.poles[..., :2]), self.degree_u)


def surface_pieces(pieces: list[tuple[int, int, str]]) -> list[tuple[int, int, str]]:
    """The tooth's pieces (first, last point, label) with the chord next to each tip corner A split off.

    Where the relief cuts the tip back, the relieved flank is carried on straight from its last
    moved point to the tip circle (:meth:`Relief._relieved`): the relieved boundary turns there by
    a quarter radian and more (measured on the default design), a corner no cubic across the flank
    can follow within a micrometre. That chord, a straight segment in every section, becomes its
    own surface (degree 1 across), so the corner is an edge of the part.
    """
    out = []
    for k, (a, b, label) in enumerate(pieces):
        before = k > 0 and pieces[k - 1][2] == "tip-land"
        after = k + 1 < len(pieces) and pieces[k + 1][2] == "tip-land"
        if label.startswith("flank") and after and b - a >= 2:
            out += [(a, b - 1, label), (b - 1, b, "flank:tip-chord")]
        elif label.startswith("flank") and before and b - a >= 2:
            out += [(a, a + 1, "flank:tip-chord"), (a + 1, b, label)]
        else:
            out.append((a, b, label))
    return out


def to_gear_frame(P: np.ndarray, r_m: float) -> np.ndarray:
    """S1 points (…, 2) of tooth 0 in the gear frame: the tooth's y axis along +X from the neutral circle."""
    return np.stack([P[..., 1] + r_m, P[..., 0]], -1)


def _fit_map(u: np.ndarray, n: int, degree: int) -> tuple[np.ndarray, np.ndarray]:
    """(knots, M): poles = M @ points for the least-squares fit at parameters u, end poles the end points."""
    if len(u) == 2:                                   # a chord: the line through its two points
        return np.r_[0.0, 0.0, 1.0, 1.0], np.eye(2)
    knots = _knots(n, degree)
    N = _basis(knots, degree, u)
    m = len(u)
    E = np.eye(m)
    E[:, 0] -= N[:, 0]
    E[:, -1] -= N[:, -1]
    M = np.zeros((n, m))
    M[0, 0] = M[-1, -1] = 1.0
    M[1:-1] = np.linalg.pinv(N[:, 1:-1]) @ E
    return knots, M


def _deviation(spline: BSpline, P: np.ndarray, u: np.ndarray) -> float:
    """Largest of the points' foot distances to the curve and the curve's distances to the points' polygon."""
    d_pts, _ = foot_distances(spline, P, u, iters=10)
    C = spline(np.linspace(0.0, 1.0, 8 * len(P) + 1))
    a, d = P[:-1], np.diff(P, axis=0)
    v = C[:, None, :] - a[None]
    t = np.clip(np.einsum("pki,ki->pk", v, d) / np.einsum("ki,ki->k", d, d), 0.0, 1.0)
    d_curve = np.linalg.norm(v - t[..., None] * d[None], axis=2).min(axis=1)
    return float(max(d_pts.max(), d_curve.max()))


def _hermite_poles(values: np.ndarray, slopes: np.ndarray, zs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Poles (…, 2n + 2) and full knots of the C1 cubic B-spline in z through ``values`` (…, n + 1) with
    ``slopes`` at ``zs`` (n + 1,): per interval the Bézier poles of the Hermite cubic, double knots inside."""
    h = np.diff(zs)
    out = [values[..., 0], values[..., 0] + h[0] / 3.0 * slopes[..., 0]]
    for k in range(1, len(zs) - 1):
        out += [values[..., k] - h[k - 1] / 3.0 * slopes[..., k], values[..., k] + h[k] / 3.0 * slopes[..., k]]
    out += [values[..., -1] - h[-1] / 3.0 * slopes[..., -1], values[..., -1]]
    knots = np.r_[[zs[0]] * 4, np.repeat(zs[1:-1], 2), [zs[-1]] * 4]
    return np.stack(out, -1), knots


def relieved_surfaces(relief, tol: float, degree: int = 3, max_poles: int = 60) -> list[FlankSurface]:
    """One :class:`FlankSurface` per piece of :attr:`Relief.pieces` (left root corner → right root corner)."""
    if degree != 3:
        raise ValueError("the surfaces are cubic in z (the PCHIP law); keep degree 3 across as well")
    zs = np.asarray(relief.zs, float)
    r_m = float(relief.solution.kinematics.r_m)
    values = np.stack([s.points for s in relief.sections])                       # (n+1, K, 2)
    slopes = relief._interpolant.derivative()(zs)                                 # (n+1, K, 2)
    h = np.diff(zs)
    z_test = np.sort(np.r_[zs, np.concatenate([zs[:-1] + f * h for f in TEST_FRACTIONS])])
    tests = [(float(z), relief.tooth_at(float(z))[0]) for z in z_test]
    # the gear frame is affine in S1: the map commutes with it (slopes take its linear part only)
    G_val = to_gear_frame(values, r_m)
    G_slope = np.stack([slopes[..., 1], slopes[..., 0]], -1)
    out = []
    for a, b, label in surface_pieces(relief.pieces):
        u = _chord_params(relief.base[a:b + 1])
        deg = 1 if b - a == 1 else degree
        best = None
        for n in ([2] if deg == 1 else range(degree + 1, max(degree + 1, min(max_poles, b - a + 1)) + 1)):
            knots, M = _fit_map(u, n, deg)
            dev = 0.0 if deg == 1 else max(_deviation(BSpline(knots, M @ P[a:b + 1], deg), P[a:b + 1], u)
                                           for _, P in tests)
            if best is None or dev < best[0]:
                best = (dev, n, knots, M)
            if dev <= tol:
                break
        dev, n, knots, M = best
        if dev > tol:
            # the relief's polygon turns sharply where the relief begins on the flank (a corner that
            # moves along the face from section to section): no cubic across follows it, so the
            # surface is the polygon itself, degree 1 across with a knot at every point
            deg, n, dev = 1, b - a + 1, 0.0
            knots, M = np.r_[0.0, u, 1.0], np.eye(n)
        pu = np.einsum("im,kmc->ikc", M, G_val[:, a:b + 1])                       # (nu, n+1, 2)
        du = np.einsum("im,kmc->ikc", M, G_slope[:, a:b + 1])
        xy, v_knots = _hermite_poles(np.moveaxis(pu, -1, 0), np.moveaxis(du, -1, 0), zs)   # (2, nu, nv)
        zz, _ = _hermite_poles(zs[None, :], np.ones((1, len(zs))), zs)            # z(v) = v exactly
        poles = np.concatenate([np.moveaxis(xy, 0, -1), np.broadcast_to(zz[0][None, :, None],
                                                                          (n, zz.shape[1], 1))], -1)
        out.append(FlankSurface(label, knots, v_knots, np.ascontiguousarray(poles), dev, (a, b), deg))
    return out
