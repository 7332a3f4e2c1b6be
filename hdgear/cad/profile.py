"""Manufacturing profiles: closed chains of exact arcs, lines and fitted B-splines (numpy only).

A :class:`Profile` is what the solids, the DXF and the CSV are made from. Its
pieces are in the gear frame (mm, counter-clockwise); piece k ends exactly where
piece k + 1 starts, and the topology is by index (the kernel gives each junction
one vertex), so round-off between rotated copies never opens a gap.

* circular spline: every flank piece is fitted once (:mod:`hdgear.cad.fit`) in
  tooth space 0 and rotated onto every other space (the fit and its measured
  deviation are the same for all); the left flank is the mirror image of the
  right one; root and tip lands are exact arcs, a radial piece an exact line.
  Tooth space j's pieces start where its left flank leaves the tip circle.
* flexspline (undeformed): every piece is an arc, the tooth form's flank arcs
  (:meth:`hdgear.geometry.tooth.ToothForm.flank_arcs`: the double arc's are exact,
  the involute's a biarc spline within 1 nm of it, measured) and the tip and root
  lands; tooth i's pieces start at its left root corner C.
* wave generator: the contour of the part the design's wave generator makes
  (:meth:`hdgear.geometry.wave.WaveGenerator.contour`): for the ellipse and the
  cosine shape the plug, the neutral curve offset inward by d/2 plus the bearing
  section, as four fitted B-spline quarters (a Geom_OffsetCurve would be exact in
  OCC, but DXF and most CAM have no offset curve; the fit is measured); for the cam
  the cam plate's ellipse cam_a × cam_b, as four exact elliptical quarters.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import math

import numpy as np

from ..geometry.outline import mirror_s2
from ..geometry.wave import ellipse_offset_points as ellipse_offset
from ..geometry.wave import wave_generator
from .fit import FittedCurve, fit_curve

__all__ = ["Piece", "Profile", "circular_spline_profile", "flexspline_profile", "wave_generator_profile",
           "ellipse_offset"]


@dataclass(frozen=True)
class Piece:
    """One edge of a profile.

    Attributes
    ----------
    kind : ``"bspline"``, ``"arc"``, ``"line"`` or ``"ellipse"``
    start, end : ndarray (2,), mm
    curve : FittedCurve for a B-spline
    center, radius, ccw : the circle of an arc and its sense of travel
    axes : (semi-axis along X, semi-axis along Y) of an elliptical arc about ``center``, mm
    label : what the piece is (``"flank:envelope3"``, ``"tip-land"``, …)
    tooth : tooth or tooth-space index, -1 if none
    """

    kind: str
    start: np.ndarray
    end: np.ndarray
    curve: FittedCurve | None = None
    center: np.ndarray | None = None
    radius: float | None = None
    ccw: bool = True
    label: str = ""
    tooth: int = -1
    axes: tuple[float, float] | None = None

    def transformed(self, R: np.ndarray, tooth: int | None = None) -> "Piece":
        """Under the linear map R (rotation, or a mirror, which flips an arc's sense)."""
        flip = np.linalg.det(R) < 0
        if self.kind == "ellipse" and not np.allclose(np.abs(R), np.eye(2), rtol=0.0, atol=1e-15):
            raise ValueError("an elliptical piece keeps its axes on X and Y: only mirrors in the axes apply")
        return replace(self, start=R @ self.start, end=R @ self.end,
                       curve=None if self.curve is None else self.curve.transformed(R),
                       center=None if self.center is None else R @ self.center,
                       ccw=(not self.ccw) if flip else self.ccw,
                       tooth=self.tooth if tooth is None else tooth)

    def reversed(self) -> "Piece":
        return replace(self, start=self.end, end=self.start,
                       curve=None if self.curve is None else self.curve.reversed(), ccw=not self.ccw)

    def param(self, p) -> float:
        """The ellipse parameter t of a point p = center + (a cos t, b sin t) of an elliptical piece."""
        a, b = self.axes
        return float(np.arctan2((p[1] - self.center[1]) / b, (p[0] - self.center[0]) / a))

    @property
    def sweep(self) -> float:
        """Signed angle of an arc (of the ellipse parameter for an elliptical piece), rad."""
        if self.kind == "ellipse":
            a0, a1 = self.param(self.start), self.param(self.end)
        else:
            a0 = np.arctan2(*(self.start - self.center)[::-1])
            a1 = np.arctan2(*(self.end - self.center)[::-1])
        d = (a1 - a0) % (2.0 * np.pi)
        if d == 0.0:
            d = 2.0 * np.pi
        return d if self.ccw else d - 2.0 * np.pi

    def midpoint(self) -> np.ndarray:
        if self.kind == "arc":
            a0 = np.arctan2(*(self.start - self.center)[::-1]) + 0.5 * self.sweep
            return self.center + self.radius * np.array([np.cos(a0), np.sin(a0)])
        return self.sample(3)[1]

    def sample(self, n: int) -> np.ndarray:
        """n points from start to end (exact for arcs and lines; on the fitted spline otherwise)."""
        u = np.linspace(0.0, 1.0, n)
        if self.kind == "line":
            return self.start + u[:, None] * (self.end - self.start)
        if self.kind == "arc":
            a0 = np.arctan2(*(self.start - self.center)[::-1])
            a = a0 + u * self.sweep
            p = self.center + self.radius * np.stack([np.cos(a), np.sin(a)], -1)
            p[0], p[-1] = self.start, self.end
            return p
        if self.kind == "ellipse":
            t = self.param(self.start) + u * self.sweep
            p = self.center + np.stack([self.axes[0] * np.cos(t), self.axes[1] * np.sin(t)], -1)
            p[0], p[-1] = self.start, self.end
            return p
        return self.curve.spline(u)

    def start_tangent(self) -> np.ndarray:
        """Unit tangent at the start, in the sense of travel (not for lines and arcs)."""
        if self.kind == "ellipse":
            t = self.param(self.start)
            v = np.array([-self.axes[0] * np.sin(t), self.axes[1] * np.cos(t)]) * (1.0 if self.ccw else -1.0)
        else:
            v = self.curve.poles[1] - self.curve.poles[0]
        return v / np.hypot(*v)

    def length(self) -> float:
        if self.kind == "arc":
            return abs(self.sweep) * self.radius
        return float(np.linalg.norm(np.diff(self.sample(200), axis=0), axis=1).sum())


@dataclass
class Profile:
    """A closed counter-clockwise chain of pieces and what was measured making it."""

    pieces: list[Piece]
    name: str = ""
    teeth: int = 0
    report: dict = field(default_factory=dict)

    def polygon(self, max_chord: float = 0.005) -> np.ndarray:
        """Closed polygon (first point not repeated), mm."""
        out = []
        for p in self.pieces:
            n = max(4, int(np.ceil(p.length() / max_chord)) + 1)
            out.append(p.sample(n)[:-1])
        return np.concatenate(out)

    def max_gap(self) -> float:
        ends = np.array([p.end for p in self.pieces])
        starts = np.array([p.start for p in self.pieces[1:] + self.pieces[:1]])
        return float(np.linalg.norm(ends - starts, axis=1).max())


def _arc(center, radius, start, end, ccw, label, tooth=-1) -> Piece:
    return Piece("arc", np.asarray(start, float), np.asarray(end, float), center=np.asarray(center, float),
                 radius=float(radius), ccw=bool(ccw), label=label, tooth=tooth)


def _rot(a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s], [s, c]])


def _polar(r: float, a: float) -> np.ndarray:
    return np.array([r * np.cos(a), r * np.sin(a)])


# ----------------------------------------------------------------- circular spline
def circular_spline_profile(solution, tol: float | None = None, degree: int = 3) -> Profile:
    """The circular spline's toothed bore, every flank piece fitted within ``tol`` (mm).

    ``report`` holds per-piece poles and deviations and ``max_deviation_um``.
    """
    flank = solution.flank
    z = solution.design.gear.z_circ
    tol = solution.design.export.spline_tol if tol is None else tol
    right: list[Piece] = []
    rows = []
    for piece in flank.pieces:
        label = f"flank:{piece.kind}" + (f"{piece.curve}" if piece.kind == "envelope" else "")
        ends, _ = flank.evaluate_piece(piece, [piece.t0, piece.t1])
        a, b = mirror_s2(ends[0]), mirror_s2(ends[1])
        if piece.kind == "radial":
            right.append(Piece("line", a, b, label=label))
            rows.append({"label": label, "poles": 2, "deviation_um": 0.0})
            continue

        def evaluate(t, piece=piece):
            X, T = flank.evaluate_piece(piece, t)
            return mirror_s2(X), mirror_s2(T)

        fc = fit_curve(evaluate, piece.t0, piece.t1, tol, degree=degree)
        # the fit's end points are the exact ones; use them bit for bit
        right.append(Piece("bspline", fc.poles[0].copy(), fc.poles[-1].copy(), curve=fc, label=label))
        rows.append({"label": label, "poles": len(fc.poles), "deviation_um": fc.deviation * 1e3,
                     "check_points": fc.samples})
    for p, q in zip(right[:-1], right[1:]):              # junctions: one point each
        object.__setattr__(q, "start", p.end)
    mirror = np.diag([1.0, -1.0])
    left = [p.transformed(mirror) for p in right]        # addendum → root, below the X axis
    pitch = 2.0 * np.pi / z
    root = _arc((0, 0), flank.r_ded, left[-1].end, right[-1].end, True, "root-land")
    down = [p.reversed() for p in reversed(right)]
    psi_add = float(np.arctan2(right[0].start[1], right[0].start[0]))
    tip = _arc((0, 0), flank.r_add, down[-1].end, _rot(pitch) @ left[0].start, True, "tip-land")
    # space j: its left flank (starting on the tip circle at angle j·pitch − psi_add) … the tip land
    # after it; the per-tooth end faces are cut along radial lines from these existing vertices
    unit = left + [root] + down + [tip]
    pieces = []
    for j in range(z):
        R = _rot(j * pitch)
        pieces.extend(p.transformed(R, tooth=j) for p in unit)
    prof = Profile(pieces, name="circular_spline", teeth=z)
    poles = sum(r["poles"] for r in rows if r["label"] != "flank:radial")
    prof.report = {
        "pieces_per_flank": rows,
        "poles_per_flank": poles,
        "bspline_degree": degree,
        "max_deviation_um": max(r["deviation_um"] for r in rows),
        "spline_tol_um": tol * 1e3,
        "pieces_per_space": len(unit),
        "edges": len(pieces),
        "psi_add": psi_add,
    }
    return prof


# ---------------------------------------------------------------------- flexspline
def flexspline_profile(solution) -> Profile:
    """The undeformed flexspline's toothed outer boundary: arcs only (six per tooth for the double arc)."""
    outline = solution.flexspline_outline()
    pieces: list[Piece] = []
    for s in outline.segments:
        if s.kind != "arc":
            raise ValueError(f"undeformed flexspline segment {s.label} is not an arc")
        pieces.append(_arc(s.center, s.radius, s.start, s.end, s.sweep > 0, s.label, s.tooth))
    for p, q in zip(pieces, pieces[1:] + pieces[:1]):
        object.__setattr__(q, "start", p.end)
    deviation = solution.tooth.arc_deviation
    kind = "exact arcs" if deviation == 0.0 else f"arcs ({solution.tooth.profile} flanks fitted by biarcs)"
    return Profile(pieces, name="flexspline", teeth=solution.design.gear.z_flex,
                   report={"kind": kind, "max_deviation_um": deviation * 1e3, "edges": len(pieces)})


# ------------------------------------------------------------------ wave generator
def wave_generator_profile(solution, tol: float | None = None, degree: int = 3) -> Profile:
    """The wave-generator part's outer contour, four fitted quarters.

    The part follows ``[wave] shape``: the plug (the neutral curve offset by −(d/2 +
    bearing section); the offset of an ellipse is not an ellipse), each quarter fitted to
    the exact contour points (:meth:`~hdgear.geometry.wave.WaveGenerator.contour`) and its
    deviation measured; or the cam plate, whose contour is an ellipse (``contour_kind``):
    four exact elliptical pieces, nothing fitted.
    """
    d = solution.design
    tol = d.export.spline_tol if tol is None else tol
    dv = d.derived
    wg = wave_generator(d)
    if wg.contour_kind == "arcs":
        return _arcs_profile(wg, tol, dv)
    offset = -(d.flexspline.d / 2.0 + d.resolved_values()["wave"]["bearing_section"])
    if wg.contour_kind == "ellipse":
        return _ellipse_profile(wg, offset, tol, dv)
    pieces, rows = [], []
    for q in range(4):
        t0, t1 = q * np.pi / 2.0, (q + 1) * np.pi / 2.0
        fc = fit_curve(wg.contour, t0, t1, tol, degree=degree, fit_samples=200, check_samples=4000)
        pieces.append(Piece("bspline", fc.poles[0].copy(), fc.poles[-1].copy(), curve=fc,
                            label=wg.contour_label, tooth=q))
        rows.append({"quarter": q, "poles": len(fc.poles), "deviation_um": fc.deviation * 1e3})
    # exact closure: the quarters meet on the axes at the exact contour points
    for p, q in zip(pieces, pieces[1:] + pieces[:1]):
        object.__setattr__(q, "start", p.end)
    report = {"quarters": rows, "max_deviation_um": max(r["deviation_um"] for r in rows),
              "offset_mm": offset, "a": dv.a, "b": dv.b, "spline_tol_um": tol * 1e3}
    if wg.shape != "ellipse":                    # the ellipse's report stays as it was
        report.update(shape=wg.shape, contour=wg.contour_kind)
        if wg.contour_axes() is not None:
            report.update(zip(("cam_a", "cam_b"), wg.contour_axes()))
    return Profile(pieces, name="wave_generator", teeth=0, report=report)


def _arcs_profile(wg, tol: float, dv) -> Profile:
    """A contour of exact arcs and lines (the roller carrier: the rollers' circles and their common
    tangents), counter-clockwise, nothing fitted."""
    pieces = []
    R = wg.roller_radius
    for k, piece in enumerate(wg._hull()):
        if piece[0] == "line":
            pieces.append(Piece("line", np.asarray(piece[1], float), np.asarray(piece[2], float),
                                label=wg.contour_label, tooth=k))
        else:
            _, c, t0, t1 = piece
            c = np.asarray(c, float)
            pieces.append(Piece("arc", c + R * np.array([math.cos(t0), math.sin(t0)]),
                                c + R * np.array([math.cos(t1), math.sin(t1)]), center=c, radius=R, ccw=True,
                                label="roller", tooth=k))
    for p, q in zip(pieces, pieces[1:] + pieces[:1]):      # exact closure: each piece starts where one ends
        object.__setattr__(q, "start", p.end)
    return Profile(pieces, name="wave_generator", teeth=0,
                   report={"kind": "exact arcs and lines", "quarters": [], "max_deviation_um": 0.0,
                           "a": dv.a, "b": dv.b, "spline_tol_um": tol * 1e3, "shape": wg.shape,
                           "contour": wg.contour_kind, "rollers": wg.count, "roller_diameter": 2 * R,
                           "roller_center_radius": wg.centre_radius,
                           "roller_centres": [list(map(float, c)) for c in wg.centres()]})


def _ellipse_profile(wg, offset: float, tol: float, dv) -> Profile:
    """A contour that is an ellipse (the cam) as four exact elliptical quarters, nothing fitted."""
    a, b = wg.contour_axes()
    corners = [np.array([a, 0.0]), np.array([0.0, b]), np.array([-a, 0.0]), np.array([0.0, -b])]
    pieces = [Piece("ellipse", corners[q], corners[(q + 1) % 4], center=np.zeros(2), axes=(a, b),
                    label=wg.contour_label, tooth=q) for q in range(4)]
    rows = [{"quarter": q, "poles": 0, "deviation_um": 0.0} for q in range(4)]
    return Profile(pieces, name="wave_generator", teeth=0,
                   report={"kind": "exact ellipse", "quarters": rows, "max_deviation_um": 0.0,
                           "offset_mm": offset, "a": dv.a, "b": dv.b, "spline_tol_um": tol * 1e3,
                           "shape": wg.shape, "contour": wg.contour_kind, "cam_a": a, "cam_b": b})

