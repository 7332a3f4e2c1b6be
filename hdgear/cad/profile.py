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

import numpy as np

from ..geometry.curves import Arc, Curve, EllipseArc, Line, chain, rotation
from ..geometry.outline import mirror_s2
from ..geometry.wave import ellipse_offset_points as ellipse_offset
from ..geometry.wave import wave_generator
from .fit import fit_curve

__all__ = ["Profile", "circular_spline_profile", "flexspline_profile", "wave_generator_profile",
           "ellipse_offset"]


@dataclass
class Profile:
    """A closed counter-clockwise chain of pieces and what was measured making it."""

    pieces: list[Curve]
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


def _arc(center, radius, start, end, ccw, label, tooth=-1) -> Arc:
    return Arc(np.asarray(center, float), float(radius), np.asarray(start, float), np.asarray(end, float),
               bool(ccw), label=label, tooth=tooth)


def _polar(r: float, a: float) -> np.ndarray:
    return np.array([r * np.cos(a), r * np.sin(a)])


# ----------------------------------------------------------------- circular spline
#: mm: the shortest flank piece the circular spline's solid carries (10× OCC's confusion tolerance)
MIN_EDGE = 1e-6


def circular_spline_profile(solution, tol: float | None = None, degree: int = 3) -> Profile:
    """The circular spline's toothed bore, every flank piece fitted within ``tol`` (mm).

    ``report`` holds per-piece poles and deviations and ``max_deviation_um``.
    """
    flank = solution.flank
    z = solution.design.gear.z_circ
    tol = solution.design.export.spline_tol if tol is None else tol
    right: list[Curve] = []
    rows = []
    for piece in flank.pieces:
        label = piece.label
        ends, _ = flank.evaluate_piece(piece, [piece.t0, piece.t1])
        a, b = mirror_s2(ends[0]), mirror_s2(ends[1])
        if piece.kind == "radial":
            right.append(Line(a, b, label=label))
            rows.append({"label": label, "poles": 2, "deviation_um": 0.0})
            continue

        def evaluate(t, piece=piece):
            X, T = flank.evaluate_piece(piece, t)
            return mirror_s2(X), mirror_s2(T)

        fc = fit_curve(evaluate, piece.t0, piece.t1, tol, degree=degree)
        # the fit's end points are the exact ones; use them bit for bit
        right.append(replace(fc, label=label))
        rows.append({"label": label, "poles": len(fc.poles), "deviation_um": fc.deviation * 1e3,
                     "check_points": fc.samples})
    # a piece shorter than MIN_EDGE goes, its neighbours joined: a flank source that leads for a fraction
    # of a nanometre is exact, but as an edge a few times OCC's confusion tolerance (1e-7 mm) it leaves
    # the faces beside it meshed apart (sweep seed 5472: the tip corner's path, 0.26 nm, and a
    # circular-spline triangulation with 552 open edges). Only where the next piece is a line (the
    # radial piece, the case met): chain moves that line's start by under a nanometre, where a fitted
    # B-spline's moved start would no longer be its exact curve's (the DXF copies those by their ends),
    # and never the first or last piece, whose free ends lie on the tip and root circles
    short = [k for k in range(1, len(right) - 1) if right[k].length() < MIN_EDGE and isinstance(right[k + 1], Line)]
    for k in short:
        rows[k]["dropped"] = f"{right[k].length() * 1e6:.3g} nm long, under the {MIN_EDGE * 1e6:g} nm shortest edge"
    right = chain([c for k, c in enumerate(right) if k not in short], closed=False)   # junctions: one point each
    mirror = np.diag([1.0, -1.0])
    left = [p.transformed(mirror) for p in right]        # addendum → root, below the X axis
    pitch = 2.0 * np.pi / z
    root = _arc((0, 0), flank.r_ded, left[-1].end, right[-1].end, True, "root-land")
    down = [p.reversed() for p in reversed(right)]
    psi_add = float(np.arctan2(right[0].start[1], right[0].start[0]))
    tip = _arc((0, 0), flank.r_add, down[-1].end, rotation(pitch) @ left[0].start, True, "tip-land")
    # space j: its left flank (starting on the tip circle at angle j·pitch − psi_add) … the tip land
    # after it; the per-tooth end faces are cut along radial lines from these existing vertices
    unit = left + [root] + down + [tip]
    pieces = []
    for j in range(z):
        R = rotation(j * pitch)
        pieces.extend(p.transformed(R, tooth=j) for p in unit)
    prof = Profile(pieces, name="circular_spline", teeth=z)
    poles = sum(r["poles"] for r in rows if r["label"] != "flank:radial" and "dropped" not in r)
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
    for s in outline.segments:
        if s.kind != "arc":
            raise ValueError(f"undeformed flexspline segment {s.label} is not an arc")
    pieces = chain([_arc(s.center, s.radius, s.start, s.end, s.ccw, s.label, s.tooth) for s in outline.segments])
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
        pieces.append(replace(fc, label=wg.contour_label, tooth=q))
        rows.append({"quarter": q, "poles": len(fc.poles), "deviation_um": fc.deviation * 1e3})
    pieces = chain(pieces)            # exact closure: the quarters meet on the axes at the exact contour points
    report = {"quarters": rows, "max_deviation_um": max(r["deviation_um"] for r in rows),
              "offset_mm": offset, "a": dv.a, "b": dv.b, "spline_tol_um": tol * 1e3}
    if wg.shape != "ellipse":                    # the ellipse's report stays as it was
        report.update(shape=wg.shape, contour=wg.contour_kind)
        if wg.contour_axes() is not None:
            report.update(zip(("cam_a", "cam_b"), wg.contour_axes()))
    return Profile(pieces, name="wave_generator", teeth=0, report=report)


def _arcs_profile(wg, tol: float, dv) -> Profile:
    """The part's own exact curves (:meth:`WaveGenerator.part_curves`: a roller carrier's tangent lines
    and roller pockets; its rollers are solids of their own), counter-clockwise, nothing fitted."""
    pieces = wg.part_curves()             # exact, chained: each piece starts where the one before ends
    return Profile(pieces, name="wave_generator", teeth=0,
                   report={"kind": "exact arcs and lines", "quarters": [], "max_deviation_um": 0.0,
                           "a": dv.a, "b": dv.b, "spline_tol_um": tol * 1e3, "shape": wg.shape,
                           "contour": wg.contour_kind, **wg.part_report()})


def _ellipse_profile(wg, offset: float, tol: float, dv) -> Profile:
    """A contour that is an ellipse (the cam) as four exact elliptical quarters, nothing fitted."""
    a, b = wg.contour_axes()
    corners = [np.array([a, 0.0]), np.array([0.0, b]), np.array([-a, 0.0]), np.array([0.0, -b])]
    pieces = [EllipseArc(np.zeros(2), (a, b), corners[q], corners[(q + 1) % 4], True,
                         label=wg.contour_label, tooth=q) for q in range(4)]
    rows = [{"quarter": q, "poles": 0, "deviation_um": 0.0} for q in range(4)]
    return Profile(pieces, name="wave_generator", teeth=0,
                   report={"kind": "exact ellipse", "quarters": rows, "max_deviation_um": 0.0,
                           "offset_mm": offset, "a": dv.a, "b": dv.b, "spline_tol_um": tol * 1e3,
                           "shape": wg.shape, "contour": wg.contour_kind, "cam_a": a, "cam_b": b})

