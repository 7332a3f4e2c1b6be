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

Curves
------
An outline's pieces are curves of :mod:`hdgear.geometry.curves`, hdgear's one curve
model: exact arcs (:class:`~hdgear.geometry.curves.Arc`) for the lands and the
flexspline's flank arcs, exact samples (:class:`~hdgear.geometry.curves.Samples`) for
an envelope piece, a tip-corner path, a deformed root land. Consecutive curves share
their end points exactly (:func:`~hdgear.geometry.curves.chain`), so an outline closes
by construction. Every outline is counter-clockwise.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .curves import Arc, Curve, place

__all__ = ["Outline", "arc_segment", "place", "mirror_s2"]


def arc_segment(center, radius: float, a0: float, a1: float, n: int = 5, label: str = "",
                tooth: int = -1) -> Arc:
    """Arc of a circle from angle a0 to a1 (rad; a1 > a0 is counter-clockwise), n nodes."""
    return Arc.from_angles(center, radius, a0, a1, nodes=max(n, 3), label=label, tooth=tooth)


def mirror_s2(points: np.ndarray) -> np.ndarray:
    """S2 (x2, y2) → the gear frame's (y2, x2) for the tooth space at angle 0."""
    return points[..., ::-1]


@dataclass
class Outline:
    """A closed, counter-clockwise chain of segments (mm, gear frame)."""

    segments: list[Curve]
    name: str = ""
    teeth: int = 0
    meta: dict = field(default_factory=dict)

    def points(self) -> np.ndarray:
        """All segment points in order, shared junctions once, shape (N, 2); not repeated at the end."""
        return np.concatenate([s.points[:-1] for s in self.segments])

    def tangents(self) -> np.ndarray:
        return np.concatenate([s.tangents[:-1] for s in self.segments])

    def polygon(self, max_chord: float = 0.01) -> np.ndarray:
        """A closed polygon (first point not repeated): sampled curves' nodes, arcs subdivided to ``max_chord``."""
        parts = []
        for s in self.segments:
            parts.append(s.polyline(max_chord)[:-1])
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
