"""hdgear's one planar curve model: every curve the tooth, the outlines, the analysis and the CAD layer use.

Each curve is a frozen dataclass with a start and an end point (mm) and a sense of
travel, and gives by arc length s from its start (``0 <= s <= length()``):

* :meth:`Curve.at` — exact points and unit tangents;
* :meth:`Curve.curvature` — signed curvature, 1/mm, positive where the curve turns
  counter-clockwise.

=========  =================================================================  ==========================
kind       what                                                               exact
=========  =================================================================  ==========================
line       straight from ``start`` to ``end``                                 closed form
arc        circle ``center``, ``radius``, run ``ccw`` or clockwise            closed form
ellipse    ellipse about ``center``, semi-axes ``axes`` along X and Y         points and tangents closed
                                                                              form, s by quadrature
involute   involute of the circle ``center``, ``base_radius`` (a right or      closed form
           left involute, unrolled from base angle ``base_angle``)
bspline    a clamped B-spline (``poles``, ``knots``, ``degree``): the fitted   the spline itself, s by
           form of an exact curve, with the deviation the fit measured        quadrature
samples    exact points and unit tangents of a smooth curve that has no       the nodes; s by chord sum
           closed form (an envelope, a corner's path, a deformed land)
=========  =================================================================  ==========================

One convention for arcs and elliptical arcs: the sense is stored (``ccw``), and the
signed sweep is the turn from ``start`` to ``end`` in that sense (a full turn if the
two coincide). Junctions are exact by construction: :func:`chain` makes every curve of
a chain start bit for bit where the one before it ends. ``label`` says what a curve is
(``"flank:envelope3"``, ``"tip-land"``, …) and ``tooth`` the tooth or tooth space it
belongs to (-1 if none).

Each curve also lists its *nodes* (:attr:`Curve.points`, :attr:`Curve.tangents`): exact
points from start to end that the analysis samples (a sampled curve's own points, an
arc's ``nodes`` evenly spaced points). This module is numpy/scipy only.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from functools import cached_property
from typing import TYPE_CHECKING, ClassVar

import numpy as np

if TYPE_CHECKING:
    from scipy.interpolate import BSpline

__all__ = ["Curve", "Line", "Arc", "EllipseArc", "Involute", "Spline", "Samples", "chain",
           "rotation", "place"]

_GL_X, _GL_W = np.polynomial.legendre.leggauss(16)


def rotation(angle: float) -> np.ndarray:
    """The 2×2 counter-clockwise rotation by ``angle`` (rad)."""
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[c, -s], [s, c]])


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def _angle(p, c) -> float:
    return math.atan2(p[1] - c[1], p[0] - c[0])


def _turn(a0: float, a1: float, ccw: bool) -> float:
    """Signed turn from angle a0 to a1 in the given sense (a full turn if they coincide)."""
    d = (a1 - a0) % (2.0 * math.pi)
    if d == 0.0:
        return 2.0 * math.pi if ccw else -2.0 * math.pi
    return d if ccw else d - 2.0 * math.pi


@dataclass(frozen=True, eq=False)
class Curve:
    """One smooth planar curve from ``start`` to ``end`` (see the module docstring)."""

    kind: ClassVar[str]
    label: str = field(default="", kw_only=True)
    tooth: int = field(default=-1, kw_only=True)

    # -- what every curve answers -------------------------------------------------
    @property
    def start(self) -> np.ndarray:
        raise NotImplementedError

    @property
    def end(self) -> np.ndarray:
        raise NotImplementedError

    def length(self) -> float:
        return float(self._arc_table()[1][-1])

    def at(self, s) -> tuple[np.ndarray, np.ndarray]:
        """Points (n, 2) and unit tangents (n, 2) at arc lengths ``s`` (mm) from the start."""
        u = self._u_of_s(np.atleast_1d(np.asarray(s, float)))
        return self._eval(u), _unit(self._deriv(u, 1))

    def curvature(self, s) -> np.ndarray:
        """Signed curvature (1/mm, counter-clockwise positive) at arc lengths ``s``."""
        u = self._u_of_s(np.atleast_1d(np.asarray(s, float)))
        d1, d2 = self._deriv(u, 1), self._deriv(u, 2)
        return (d1[:, 0] * d2[:, 1] - d1[:, 1] * d2[:, 0]) / np.linalg.norm(d1, axis=1) ** 3

    def sample(self, n: int) -> np.ndarray:
        """n points from start to end, evenly spaced in the curve's own parameter; ends exact."""
        p = self._eval(np.linspace(0.0, 1.0, n))
        p[0], p[-1] = self.start, self.end
        return p

    def polyline(self, max_chord: float) -> np.ndarray:
        """Points from start to end with chords at most about ``max_chord`` mm; ends exact."""
        return self.sample(max(3, int(math.ceil(self.length() / max_chord)) + 1))

    def midpoint(self) -> np.ndarray:
        return self.sample(3)[1]

    def start_tangent(self) -> np.ndarray:
        return self.at(0.0)[1][0]

    def end_tangent(self) -> np.ndarray:
        return self.at(self.length())[1][0]

    def area_term(self) -> float:
        """∫ (x dy − y dx)/2 along the curve (mm²): 16-point Gauss–Legendre on 8 equal parameter intervals
        (closed forms for lines and arcs, the chord sum for samples)."""
        u = np.linspace(0.0, 1.0, 9)
        a, b = u[:-1, None], u[1:, None]
        uu = (0.5 * (b - a) * _GL_X + 0.5 * (a + b)).ravel()
        p, d = self._eval(uu), self._deriv(uu, 1)
        w = (0.5 * (b - a) * _GL_W).ravel()
        return float(0.5 * np.sum(w * (p[:, 0] * d[:, 1] - p[:, 1] * d[:, 0])))

    @cached_property
    def points(self) -> np.ndarray:
        """The curve's nodes from start to end (exact points), shape (n, 2)."""
        return self.sample(self._node_count())

    @cached_property
    def tangents(self) -> np.ndarray:
        """Unit tangents at :attr:`points`."""
        return _unit(self._deriv(np.linspace(0.0, 1.0, self._node_count()), 1))

    def seeded(self, points: np.ndarray, tangents: np.ndarray) -> "Curve":
        """This curve with its nodes filled in from values already computed (e.g. for every tooth
        at once); they must be what :attr:`points` and :attr:`tangents` would give."""
        self.__dict__["points"], self.__dict__["tangents"] = points, tangents
        return self

    # -- what a kind changes -----------------------------------------------------
    def transformed(self, R: np.ndarray, t=None, tooth: int | None = None) -> "Curve":
        """The curve under x → R·x + t, R orthogonal (a mirror reverses an arc's sense)."""
        raise NotImplementedError

    def reversed(self) -> "Curve":
        raise NotImplementedError

    def with_ends(self, start=None, end=None) -> "Curve":
        """The same curve with its end points replaced (a junction snapped onto its neighbour's)."""
        raise NotImplementedError

    def with_tooth(self, tooth: int) -> "Curve":
        return replace(self, tooth=tooth)

    # parametric core on u ∈ [0, 1]; the arc-length maps are numeric unless a kind overrides them
    def _eval(self, u: np.ndarray) -> np.ndarray:
        raise NotImplementedError

    def _deriv(self, u: np.ndarray, order: int) -> np.ndarray:
        raise NotImplementedError

    def _node_count(self) -> int:
        return 5

    def _arc_table(self) -> tuple[np.ndarray, np.ndarray]:
        cache = self.__dict__.get("_table")
        if cache is None:
            u = np.linspace(0.0, 1.0, 65)
            a, b = u[:-1, None], u[1:, None]
            uu = 0.5 * (b - a) * _GL_X + 0.5 * (a + b)
            speed = np.linalg.norm(self._deriv(uu.ravel(), 1), axis=1).reshape(uu.shape)
            seg = (0.5 * (b - a) * _GL_W * speed).sum(axis=1)
            cache = (u, np.concatenate([[0.0], np.cumsum(seg)]))
            object.__setattr__(self, "_table", cache)
        return cache

    def _u_of_s(self, s: np.ndarray) -> np.ndarray:
        u_tab, s_tab = self._arc_table()
        u = np.interp(s, s_tab, u_tab)
        for _ in range(3):                      # Newton on s(u) = s, s' = speed
            k = np.clip(np.searchsorted(u_tab, u) - 1, 0, len(u_tab) - 2)
            s_u = s_tab[k] + self._partial_length(u_tab[k], u)
            u = np.clip(u - (s_u - s) / np.linalg.norm(self._deriv(u, 1), axis=1), 0.0, 1.0)
        return u

    def _partial_length(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        uu = 0.5 * (b - a)[:, None] * _GL_X + 0.5 * (a + b)[:, None]
        speed = np.linalg.norm(self._deriv(uu.ravel(), 1), axis=1).reshape(uu.shape)
        return (0.5 * (b - a)[:, None] * _GL_W * speed).sum(axis=1)


def _with_rows(points: np.ndarray, first=None, last=None) -> np.ndarray:
    """A copy of ``points`` with its first and/or last row replaced (a spline's end poles, a sampled
    curve's end nodes: the curve's ends)."""
    p = points.copy()
    if first is not None:
        p[0] = first
    if last is not None:
        p[-1] = last
    return p


def _map(R, t, p):
    q = np.asarray(R) @ np.asarray(p, float)
    return q if t is None else q + t


@dataclass(frozen=True, eq=False)
class Line(Curve):
    """The straight line from p0 to p1."""

    kind: ClassVar[str] = "line"
    p0: np.ndarray
    p1: np.ndarray

    start = property(lambda self: self.p0)
    end = property(lambda self: self.p1)

    def length(self) -> float:
        return float(np.hypot(*(self.p1 - self.p0)))

    def at(self, s):
        s = np.atleast_1d(np.asarray(s, float))
        d = (self.p1 - self.p0) / self.length()
        return self.p0 + s[:, None] * d, np.tile(d, (len(s), 1))

    def curvature(self, s):
        return np.zeros(np.atleast_1d(s).shape)

    def area_term(self) -> float:
        return 0.5 * float(self.p0[0] * self.p1[1] - self.p1[0] * self.p0[1])

    def _eval(self, u):
        return self.p0 + u[:, None] * (self.p1 - self.p0)

    def _deriv(self, u, order):
        return np.tile(self.p1 - self.p0, (len(u), 1)) * (order == 1)

    def _node_count(self) -> int:
        return 2

    def transformed(self, R, t=None, tooth=None):
        return replace(self, p0=_map(R, t, self.p0), p1=_map(R, t, self.p1),
                       tooth=self.tooth if tooth is None else tooth)

    def reversed(self):
        return replace(self, p0=self.p1, p1=self.p0)

    def with_ends(self, start=None, end=None):
        return replace(self, p0=self.p0 if start is None else np.asarray(start, float),
                       p1=self.p1 if end is None else np.asarray(end, float))


@dataclass(frozen=True, eq=False)
class Arc(Curve):
    """An arc of the circle ``center``, ``radius`` from p0 to p1, counter-clockwise if ``ccw``.

    ``nodes`` is how many evenly spaced exact points it lists as its nodes.
    """

    kind: ClassVar[str] = "arc"
    center: np.ndarray
    radius: float
    p0: np.ndarray
    p1: np.ndarray
    ccw: bool = True
    nodes: int = field(default=5, kw_only=True)
    #: the ends' polar angles as given (unwrapped, exact to the caller's round-off; None: from the points)
    angles: tuple[float, float] | None = field(default=None, kw_only=True, repr=False)

    start = property(lambda self: self.p0)
    end = property(lambda self: self.p1)

    @classmethod
    def from_angles(cls, center, radius: float, a0: float, a1: float, **kw) -> "Arc":
        """The arc from polar angle a0 to a1 about ``center`` (counter-clockwise if a1 > a0)."""
        c = np.asarray(center, float)
        return cls(c, float(radius), c + radius * np.array([math.cos(a0), math.sin(a0)]),
                   c + radius * np.array([math.cos(a1), math.sin(a1)]), a1 >= a0, angles=(float(a0), float(a1)), **kw)

    @property
    def a0(self) -> float:
        """Polar angle of the start about the centre (rad; as given to :meth:`from_angles`, not wrapped)."""
        return _angle(self.p0, self.center) if self.angles is None else self.angles[0]

    @property
    def sweep(self) -> float:
        """Signed turn from start to end (rad, counter-clockwise positive)."""
        if self.angles is not None:
            return self.angles[1] - self.angles[0]
        return _turn(self.a0, _angle(self.p1, self.center), self.ccw)

    @property
    def a1(self) -> float:
        """Polar angle of the end, a0 + sweep."""
        return self.a0 + self.sweep if self.angles is None else self.angles[1]

    @property
    def low(self) -> float:
        """The smaller of the end angles a0, a0 + sweep."""
        return min(self.a0, self.a1)

    @property
    def high(self) -> float:
        return max(self.a0, self.a1)

    def length(self) -> float:
        return abs(self.sweep) * self.radius

    def _angles_at(self, s):
        sgn = 1.0 if self.ccw else -1.0
        return self.a0 + sgn * np.atleast_1d(np.asarray(s, float)) / self.radius, sgn

    def at(self, s):
        a, sgn = self._angles_at(s)
        cs = np.stack([np.cos(a), np.sin(a)], -1)
        return self.center + self.radius * cs, sgn * np.stack([-cs[:, 1], cs[:, 0]], -1)

    def curvature(self, s):
        return np.full(np.atleast_1d(s).shape, (1.0 if self.ccw else -1.0) / self.radius)

    def area_term(self) -> float:
        r, sw = self.radius, self.sweep
        p0, p1 = self.p0, self.p1
        chord = 0.5 * (p0[0] * p1[1] - p1[0] * p0[1])          # chord term + the segment beyond it
        return float(chord + 0.5 * r * r * (sw - math.sin(sw)))

    def polyline(self, max_chord):
        n = max(3, int(math.ceil(abs(self.sweep) * self.radius / max_chord)) + 1)
        return self.sample(n)

    def _eval(self, u):
        a = self.a0 + u * self.sweep
        return self.center + self.radius * np.stack([np.cos(a), np.sin(a)], -1)

    def _deriv(self, u, order):
        a, w = self.a0 + u * self.sweep, self.sweep
        if order == 1:
            return self.radius * w * np.stack([-np.sin(a), np.cos(a)], -1)
        return -self.radius * w * w * np.stack([np.cos(a), np.sin(a)], -1)

    def _node_count(self) -> int:
        return self.nodes

    def transformed(self, R, t=None, tooth=None):
        flip = np.linalg.det(R) < 0
        return replace(self, center=_map(R, t, self.center), p0=_map(R, t, self.p0), p1=_map(R, t, self.p1),
                       ccw=self.ccw != flip, angles=None, tooth=self.tooth if tooth is None else tooth)

    def reversed(self):
        return replace(self, p0=self.p1, p1=self.p0, ccw=not self.ccw,
                       angles=None if self.angles is None else self.angles[::-1])

    def with_ends(self, start=None, end=None):
        angles = self.angles
        if angles is not None:                          # the angles follow the moved ends, turn count kept
            new = [a if p is None else a + (_angle(p, self.center) - a + math.pi) % (2.0 * math.pi) - math.pi
                   for a, p in zip(angles, (start, end))]
            angles = (new[0], new[1])
        return replace(self, p0=self.p0 if start is None else np.asarray(start, float),
                       p1=self.p1 if end is None else np.asarray(end, float), angles=angles)


@dataclass(frozen=True, eq=False)
class EllipseArc(Curve):
    """An arc of the ellipse center + (a cos t, b sin t), ``axes`` = (a, b) along X and Y."""

    kind: ClassVar[str] = "ellipse"
    center: np.ndarray
    axes: tuple[float, float]
    p0: np.ndarray
    p1: np.ndarray
    ccw: bool = True

    start = property(lambda self: self.p0)
    end = property(lambda self: self.p1)

    def param(self, p) -> float:
        """The ellipse parameter t of a point p on it."""
        a, b = self.axes
        return math.atan2((p[1] - self.center[1]) / b, (p[0] - self.center[0]) / a)

    @property
    def sweep(self) -> float:
        """Signed turn of the ellipse parameter from start to end."""
        return _turn(self.param(self.p0), self.param(self.p1), self.ccw)

    def _eval(self, u):
        t = self.param(self.p0) + u * self.sweep
        return self.center + np.stack([self.axes[0] * np.cos(t), self.axes[1] * np.sin(t)], -1)

    def _deriv(self, u, order):
        w = self.sweep
        t = self.param(self.p0) + u * w
        a, b = self.axes
        if order == 1:
            return w * np.stack([-a * np.sin(t), b * np.cos(t)], -1)
        return -w * w * np.stack([a * np.cos(t), b * np.sin(t)], -1)

    def transformed(self, R, t=None, tooth=None):
        if not np.allclose(np.abs(R), np.eye(2), rtol=0.0, atol=1e-15):
            raise ValueError("an elliptical arc keeps its axes on X and Y: only mirrors in the axes apply")
        flip = np.linalg.det(R) < 0
        return replace(self, center=_map(R, t, self.center), p0=_map(R, t, self.p0), p1=_map(R, t, self.p1),
                       ccw=self.ccw != flip, tooth=self.tooth if tooth is None else tooth)

    def reversed(self):
        return replace(self, p0=self.p1, p1=self.p0, ccw=not self.ccw)

    def with_ends(self, start=None, end=None):
        return replace(self, p0=self.p0 if start is None else np.asarray(start, float),
                       p1=self.p1 if end is None else np.asarray(end, float))


@dataclass(frozen=True, eq=False)
class Involute(Curve):
    """The involute of the circle ``center``, ``base_radius`` r_b, between roll angles t0, t1 ≥ 0.

    With e(a) = (cos a, sin a), e'(a) = (−sin a, cos a) and a = β + g·t:
    P(t) = c + r_b·(e(a) − g·t·e'(a)), unrolled from the base point at polar angle
    β = ``base_angle``, counter-clockwise (g = +1) or, ``left=True``, clockwise (g = −1).
    dP/dt = r_b·t·e(a), so the arc length from the base point is r_b·t²/2 and the
    curvature g/(r_b·t) (signed for travel toward growing t).
    """

    kind: ClassVar[str] = "involute"
    center: np.ndarray
    base_radius: float
    base_angle: float
    t0: float
    t1: float
    left: bool = False

    @property
    def _g(self) -> float:
        return -1.0 if self.left else 1.0

    def _point(self, t):
        a = self.base_angle + self._g * t
        e = np.stack([np.cos(a), np.sin(a)], -1)
        de = np.stack([-np.sin(a), np.cos(a)], -1)
        return self.center + self.base_radius * (e - (self._g * t)[:, None] * de)

    @property
    def start(self):
        return self._point(np.array([self.t0]))[0]

    @property
    def end(self):
        return self._point(np.array([self.t1]))[0]

    def length(self) -> float:
        return 0.5 * self.base_radius * abs(self.t1 ** 2 - self.t0 ** 2)

    def _t_of_s(self, s):
        sgn = 1.0 if self.t1 >= self.t0 else -1.0
        return np.sqrt(np.maximum(self.t0 ** 2 + sgn * 2.0 * s / self.base_radius, 0.0))

    def at(self, s):
        t = self._t_of_s(np.atleast_1d(np.asarray(s, float)))
        a = self.base_angle + self._g * t
        sgn = 1.0 if self.t1 >= self.t0 else -1.0
        return self._point(t), sgn * np.stack([np.cos(a), np.sin(a)], -1)

    def curvature(self, s):
        t = self._t_of_s(np.atleast_1d(np.asarray(s, float)))
        sgn = 1.0 if self.t1 >= self.t0 else -1.0
        return sgn * self._g / (self.base_radius * t)

    def _eval(self, u):
        return self._point(self.t0 + u * (self.t1 - self.t0))

    def _deriv(self, u, order):
        w = self.t1 - self.t0
        t = self.t0 + u * w
        a = self.base_angle + self._g * t
        e = np.stack([np.cos(a), np.sin(a)], -1)
        if order == 1:
            return w * self.base_radius * t[:, None] * e
        de = np.stack([-np.sin(a), np.cos(a)], -1)
        return w * w * self.base_radius * (e + (self._g * t)[:, None] * de)

    def transformed(self, R, t=None, tooth=None):
        R = np.asarray(R)
        flip = bool(np.linalg.det(R) < 0)
        e = R @ np.array([math.cos(self.base_angle), math.sin(self.base_angle)])
        return replace(self, center=_map(R, t, self.center), base_angle=math.atan2(e[1], e[0]),
                       left=self.left != flip, tooth=self.tooth if tooth is None else tooth)

    def reversed(self):
        return replace(self, t0=self.t1, t1=self.t0)

    def with_ends(self, start=None, end=None):
        raise ValueError("an involute's ends are fixed by its roll angles")


@dataclass(frozen=True, eq=False)
class Spline(Curve):
    """A clamped planar B-spline on u ∈ [0, 1] and the deviation measured when it was fitted.

    Attributes
    ----------
    poles : ndarray, shape (n, 2)
    knots : ndarray, shape (n + degree + 1,)
    degree : int
    deviation : float
        Largest distance from the exact curve it stands for, mm, measured on ``samples`` exact points.
    """

    kind: ClassVar[str] = "bspline"
    poles: np.ndarray
    knots: np.ndarray
    degree: int
    deviation: float = 0.0
    samples: int = 0

    start = property(lambda self: self.poles[0])
    end = property(lambda self: self.poles[-1])

    @cached_property
    def spline(self) -> BSpline:
        # imported here: scipy.interpolate costs 0.3-0.6 s to import, which the 3D check's workers
        # (which import this module and never evaluate a spline) would pay each
        from scipy.interpolate import BSpline
        return BSpline(self.knots, self.poles, self.degree)

    def _eval(self, u):
        return self.spline(u)

    def _deriv(self, u, order):
        return self.spline(u, nu=order)

    def start_tangent(self) -> np.ndarray:
        v = self.poles[1] - self.poles[0]
        return v / np.hypot(*v)

    def _node_count(self) -> int:
        return len(self.poles)

    def distinct_knots(self) -> tuple[np.ndarray, np.ndarray]:
        """(knot values, multiplicities) as OCC wants them."""
        k, m = np.unique(np.round(self.knots, 15), return_counts=True)
        return k, m

    def transformed(self, R, t=None, tooth=None):
        p = self.poles @ np.asarray(R).T
        return replace(self, poles=p if t is None else p + t, tooth=self.tooth if tooth is None else tooth)

    def reversed(self):
        return replace(self, poles=self.poles[::-1].copy(), knots=(1.0 - self.knots[::-1]).copy())

    def with_ends(self, start=None, end=None):
        return replace(self, poles=_with_rows(self.poles, start, end))


@dataclass(frozen=True, eq=False)
class Samples(Curve):
    """Exact points and unit tangents of a smooth curve with no closed form, in order of travel.

    Between nodes the curve is the cubic Hermite interpolant of the nodes and their tangents
    (chord-length parameter); arc lengths are chord sums, curvature the tangent's turn per
    chord — exact at the nodes' density, which the producer chooses.
    """

    kind: ClassVar[str] = "curve"
    nodes_xy: np.ndarray
    nodes_t: np.ndarray

    start = property(lambda self: self.nodes_xy[0])
    end = property(lambda self: self.nodes_xy[-1])

    @property
    def points(self) -> np.ndarray:
        return self.nodes_xy

    @property
    def tangents(self) -> np.ndarray:
        return self.nodes_t

    @cached_property
    def _s(self) -> np.ndarray:
        return np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(self.nodes_xy, axis=0), axis=1))])

    def length(self) -> float:
        return float(self._s[-1])

    def at(self, s):
        s = np.clip(np.atleast_1d(np.asarray(s, float)), 0.0, self.length())
        k = np.clip(np.searchsorted(self._s, s, side="right") - 1, 0, len(self._s) - 2)
        h = self._s[k + 1] - self._s[k]
        u = ((s - self._s[k]) / h)[:, None]
        P0, P1 = self.nodes_xy[k], self.nodes_xy[k + 1]
        M0, M1 = self.nodes_t[k] * h[:, None], self.nodes_t[k + 1] * h[:, None]
        p = ((2 * u ** 3 - 3 * u ** 2 + 1) * P0 + (u ** 3 - 2 * u ** 2 + u) * M0
             + (-2 * u ** 3 + 3 * u ** 2) * P1 + (u ** 3 - u ** 2) * M1)
        d = ((6 * u ** 2 - 6 * u) * P0 + (3 * u ** 2 - 4 * u + 1) * M0
             + (-6 * u ** 2 + 6 * u) * P1 + (3 * u ** 2 - 2 * u) * M1)
        return p, _unit(d)

    def curvature(self, s):
        s = np.atleast_1d(np.asarray(s, float))
        ang = np.unwrap(np.arctan2(self.nodes_t[:, 1], self.nodes_t[:, 0]))
        mid = 0.5 * (self._s[1:] + self._s[:-1])
        k = np.diff(ang) / np.diff(self._s)
        return np.interp(s, mid, k)

    def sample(self, n):
        return self.at(np.linspace(0.0, self.length(), n))[0]

    def polyline(self, max_chord):
        return self.nodes_xy

    def area_term(self) -> float:
        p = self.nodes_xy
        return float(0.5 * np.sum(p[:-1, 0] * p[1:, 1] - p[1:, 0] * p[:-1, 1]))

    def transformed(self, R, t=None, tooth=None):
        R = np.asarray(R)
        p = self.nodes_xy @ R.T
        return replace(self, nodes_xy=p if t is None else p + t, nodes_t=self.nodes_t @ R.T,
                       tooth=self.tooth if tooth is None else tooth)

    def reversed(self):
        return replace(self, nodes_xy=self.nodes_xy[::-1].copy(), nodes_t=-self.nodes_t[::-1])

    def with_ends(self, start=None, end=None):
        return replace(self, nodes_xy=_with_rows(self.nodes_xy, start, end))


def chain(curves: list[Curve], closed: bool = True) -> list[Curve]:
    """The curves with every junction exact: each starts bit for bit where the one before ends.

    The ends moved are the starts (round-off apart from their neighbours' ends); a closed
    chain closes by moving the last curve's end onto the first one's start. A curve whose
    ends its parameters fix (an involute) keeps them.
    """
    out = list(curves)
    for k in range(1, len(out)):
        if not isinstance(out[k], Involute):
            out[k] = out[k].with_ends(start=out[k - 1].end)
    if closed and not isinstance(out[-1], Involute):
        out[-1] = out[-1].with_ends(end=out[0].start)   # the first curve's start stays as made
    return out


def place(curve: Curve, angle: float) -> Curve:
    """A gear-frame curve rotated about the axis by ``angle`` (rad)."""
    return curve.transformed(rotation(angle))
