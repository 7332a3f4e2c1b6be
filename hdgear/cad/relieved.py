"""The relieved flexspline tooth as B-spline surfaces, one per arc of the tooth (numpy/scipy only).

:func:`hdgear.analysis.relief.relief_of` gives the relieved tooth in a few transverse
sections, each the same K points in the same order (:attr:`Relief.base`), and the law
between them: every point moves on the straight line between its positions in the two
neighbouring sections (:meth:`Relief.tooth_at`). A :class:`FlankSurface` follows that law
exactly up to one fit:

* **across the tooth (u)**: the piece's points in a section are fitted by a clamped cubic
  B-spline with fixed parameters (chord length of the unrelieved piece) and knots common
  to every section, its end poles the end points (so neighbouring pieces share their
  boundary curves bit for bit). With the parameters fixed the fit is one linear map M,
  poles = M·points, the same in every section;
* **along the axis (v = z, mm)**: degree 1 with a knot at every relief section (ruled between
  sections), its poles M·points of each section, so that at every z the surface's section is
  exactly M·tooth_at(z): the least-squares fit of the relieved tooth there, not of its sections
  only.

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
    """One arc of the relieved tooth as a B-spline surface, cubic (or linear) across, linear along the
    axis (tooth 0, gear frame, mm).

    Attributes
    ----------
    label : str
        The tooth's piece (``"flank:concave"``, ``"tip-land"`` …).
    u_knots : ndarray (nu + 4,)
        Clamped on [0, 1], uniform interior knots.
    v_knots : ndarray (nv + 2,)
        Clamped on [z_0, z_n] (mm), a knot at every relief section (degree 1).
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
    degree_v: int = 1

    def section(self, z: float) -> BSpline:
        """The surface's curve at height z (x, y), a B-spline in u."""
        Vz = BSpline.design_matrix(np.array([float(z)]), self.v_knots, self.degree_v).toarray()[0]
        return BSpline(self.u_knots, np.einsum("j,ijk->ik", Vz, self.poles[..., :2]), self.degree_u)


def surface_pieces(pieces: list[tuple[int, int, str]]) -> list[tuple[int, int, str]]:
    """The tooth's pieces (first, last point, label) with the tip land's first and last chords split off.

    Where the relief reaches a tip corner A, the corner moves in along the flank's normal and the
    tip land is cut back on its circle (:meth:`Relief._section`): the chord between them, a straight
    segment in every section, turns against both the flank and the tip circle by up to a quarter
    radian, corners no cubic across can follow within a micrometre. Each of the two chords becomes
    its own surface (degree 1 across), so both corners are edges of the part. (Unrelieved, the
    chord is one chord of the tip circle, within the check's sag of it.)
    """
    out = []
    for a, b, label in pieces:
        if label == "tip-land" and b - a >= 3:
            out += [(a, a + 1, "tip-chord"), (a + 1, b - 1, label), (b - 1, b, "tip-chord")]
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


def relieved_surfaces(relief, tol: float, degree: int = 3, max_poles: int = 60) -> list[FlankSurface]:
    """One :class:`FlankSurface` per piece of :func:`surface_pieces` (left root corner → right root corner)."""
    zs = np.asarray(relief.zs, float)
    r_m = float(relief.solution.kinematics.r_m)
    values = np.stack([s.points for s in relief.sections])                       # (n+1, K, 2)
    h = np.diff(zs)
    z_test = np.sort(np.r_[zs, np.concatenate([zs[:-1] + f * h for f in TEST_FRACTIONS])])
    tests = [(float(z), relief.tooth_at(float(z))[0]) for z in z_test]
    G_val = to_gear_frame(values, r_m)
    v_knots = np.r_[zs[0], zs, zs[-1]]                                          # degree 1, clamped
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
        poles = np.concatenate([pu, np.broadcast_to(zs[None, :, None], (n, len(zs), 1))], -1)
        out.append(FlankSurface(label, knots, v_knots, np.ascontiguousarray(poles), dev, (a, b), deg, 1))
    return out
