"""Whole-gear outlines as ordered segments with exact points and unit tangents.

Frame
-----
hdgear's gear frame has its origin on the gear axis, X along the wave
generator's major axis at θ = 0, and angles counter-clockwise. The paper's S2
(Y2 the axis of a circular-spline tooth space, X2 toward growing ψ) maps to it
by (x2, y2) → (y2, x2) rotated by the space's angle 2πj/Zc; this mirror turns
the paper's clockwise ψ into counter-clockwise angles. A flexspline tooth at
polar angle φ from the major axis then sits at global angle θ + φ, its axis
along θ + φ + μ(φ) (eqs. 5 and 11). The wave generator turning +θ drives the
flexspline by −θ·(Zc − Zr)/Zr with the circular spline fixed.

Segments
--------
Each :class:`Segment` is ``"arc"`` (exact circle: centre and radius given, its
points on the circle) or ``"curve"`` (exact samples of a smooth curve: an
envelope piece, a tip-corner path, a deformed root land, an offset of the
neutral ellipse). Consecutive segments share their end points exactly, so an
outline closes by construction. Every outline is counter-clockwise.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

__all__ = ["Segment", "Outline", "arc_segment", "place", "mirror_s2"]


@dataclass(frozen=True)
class Segment:
    """A smooth piece of an outline.

    Attributes
    ----------
    kind : str
        ``"arc"`` or ``"curve"``.
    points, tangents : ndarray, shape (n, 2)
        Exact points (mm) in order of travel and unit tangents along it.
    label : str
        What the piece is, e.g. ``"flank:curve3"``, ``"tip-land"``, ``"root-land"``.
    tooth : int
        Tooth (or tooth space) index, -1 where not tied to a tooth.
    center, radius : arc centre (2,) and radius, for ``kind == "arc"``.
    """

    kind: str
    points: np.ndarray
    tangents: np.ndarray
    label: str = ""
    tooth: int = -1
    center: np.ndarray | None = None
    radius: float | None = None

    @property
    def start(self) -> np.ndarray:
        return self.points[0]

    @property
    def end(self) -> np.ndarray:
        return self.points[-1]

    def reversed(self) -> "Segment":
        return Segment(self.kind, self.points[::-1].copy(), -self.tangents[::-1], self.label,
                       self.tooth, self.center, self.radius)

    def transformed(self, R: np.ndarray, t: np.ndarray) -> "Segment":
        """The segment under x → R·x + t (R orthogonal; a reflection reverses nothing here)."""
        c = None if self.center is None else R @ self.center + t
        return Segment(self.kind, self.points @ R.T + t, self.tangents @ R.T, self.label,
                       self.tooth, c, self.radius)

    def length(self) -> float:
        if self.kind == "arc":
            return self.radius * abs(self.sweep)
        return float(np.linalg.norm(np.diff(self.points, axis=0), axis=1).sum())

    @property
    def sweep(self) -> float:
        """Signed angle an arc turns through (rad, counter-clockwise positive)."""
        a0 = np.arctan2(*(self.points[0] - self.center)[::-1])
        a1 = np.arctan2(*(self.points[-1] - self.center)[::-1])
        am = np.arctan2(*(self.points[len(self.points) // 2] - self.center)[::-1])
        d01 = (a1 - a0 + np.pi) % (2 * np.pi) - np.pi
        d0m = (am - a0 + np.pi) % (2 * np.pi) - np.pi
        # the short way unless the midpoint says otherwise
        if np.sign(d0m) != np.sign(d01) and d0m != 0:
            d01 = d01 - np.sign(d01) * 2 * np.pi
        return float(d01)

    def arc_points(self, max_chord: float) -> np.ndarray:
        """An arc's points on its exact circle, chords at most ``max_chord``; ends kept exactly."""
        sw = self.sweep
        n = max(3, int(np.ceil(abs(sw) * self.radius / max_chord)) + 1)
        a0 = np.arctan2(*(self.points[0] - self.center)[::-1])
        t = a0 + np.linspace(0.0, sw, n)
        pts = self.center + self.radius * np.stack([np.cos(t), np.sin(t)], -1)
        pts[0], pts[-1] = self.points[0], self.points[-1]
        return pts

    def area_term(self) -> float:
        """∫ (x dy − y dx)/2 along the segment (exact for arcs, trapezoid-exact for curves)."""
        if self.kind == "arc":
            r, sw = self.radius, self.sweep
            p0, p1 = self.points[0], self.points[-1]
            # chord term plus the circular segment between chord and arc
            chord = 0.5 * (p0[0] * p1[1] - p1[0] * p0[1])
            return chord + 0.5 * r * r * (sw - np.sin(sw))
        p = self.points
        return float(0.5 * np.sum(p[:-1, 0] * p[1:, 1] - p[1:, 0] * p[:-1, 1]))


def arc_segment(center, radius: float, a0: float, a1: float, n: int = 5, label: str = "",
                tooth: int = -1) -> Segment:
    """Arc of a circle from angle a0 to a1 (rad; a1 > a0 is counter-clockwise)."""
    center = np.asarray(center, float)
    t = np.linspace(a0, a1, max(n, 3))
    pts = center + radius * np.stack([np.cos(t), np.sin(t)], -1)
    sgn = 1.0 if a1 >= a0 else -1.0
    tan = sgn * np.stack([-np.sin(t), np.cos(t)], -1)
    return Segment("arc", pts, tan, label, tooth, center, float(radius))


def mirror_s2(points: np.ndarray) -> np.ndarray:
    """S2 (x2, y2) → the gear frame's (y2, x2) for the tooth space at angle 0."""
    return points[..., ::-1]


def place(seg: Segment, angle: float) -> Segment:
    """Rotate a gear-frame segment about the axis by ``angle`` (rad)."""
    c, s = np.cos(angle), np.sin(angle)
    return seg.transformed(np.array([[c, -s], [s, c]]), np.zeros(2))


@dataclass
class Outline:
    """A closed, counter-clockwise chain of segments (mm, gear frame)."""

    segments: list[Segment]
    name: str = ""
    teeth: int = 0
    meta: dict = field(default_factory=dict)

    def points(self) -> np.ndarray:
        """All segment points in order, shared junctions once, shape (N, 2); not repeated at the end."""
        return np.concatenate([s.points[:-1] for s in self.segments])

    def tangents(self) -> np.ndarray:
        return np.concatenate([s.tangents[:-1] for s in self.segments])

    def polygon(self, max_chord: float = 0.01) -> np.ndarray:
        """A closed polygon (first point not repeated) with arcs subdivided to ``max_chord``."""
        parts = []
        for s in self.segments:
            parts.append((s.arc_points(max_chord) if s.kind == "arc" else s.points)[:-1])
        return np.concatenate(parts)

    def area(self) -> float:
        """Signed enclosed area, mm² (positive counter-clockwise); exact for arcs."""
        return float(sum(s.area_term() for s in self.segments))

    def max_gap(self) -> float:
        """Largest distance between one segment's end and the next one's start (closure check)."""
        ends = np.array([s.end for s in self.segments])
        starts = np.array([s.start for s in np.roll(np.array(self.segments, dtype=object), -1)])
        return float(np.linalg.norm(ends - starts, axis=1).max())

    def radii(self) -> tuple[float, float]:
        r = np.hypot(*self.polygon().T)
        return float(r.min()), float(r.max())
