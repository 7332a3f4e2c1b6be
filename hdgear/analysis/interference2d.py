"""2D interference: exact polygon overlap of the deformed flexspline and the circular spline.

At one wave-generator angle the flexspline band (deformed toothed outline
outside, inner wall inside) and the circular-spline ring (its toothed bore
inside) are intersected as polygons (shapely/GEOS). Every vertex of both lies
exactly on its curve and no chord strays more than the sag from it, so two
exactly touching flanks (conjugate contact) show at most slivers thinner than
twice the sag; real interference shows overlap pieces as thick as the
penetration.

The **penetration depth** of an overlap piece is its thickness: the diameter of
the largest circle inside it (for the lens two crossing flanks make, the
deepest normal penetration of one into the other). The 3D check measures the
same quantity on the manifold intersection by erosion, so the two verdicts
compare like with like.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass

import numpy as np
import shapely

from ..errors import SolverError
from .assembly import Assembly, AssembledState

__all__ = ["Overlap", "Overlap2D", "check_circular_spline", "circular_spline_ring"]


@dataclass(frozen=True)
class Overlap:
    """One connected piece of overlap at one angle.

    Attributes
    ----------
    theta : float
        Wave-generator angle, rad.
    area : float
        mm².
    depth : float
        Thickness (diameter of the largest inscribed circle), mm.
    tooth : int
        The flexspline tooth whose axis is nearest the piece in angle.
    space : int
        The circular-spline tooth space nearest the piece.
    where : tuple[float, float]
        A point inside the piece (gear frame, mm).
    """

    theta: float
    area: float
    depth: float
    tooth: int
    space: int
    where: tuple[float, float]

    def to_json(self) -> dict:
        return {"theta_deg": float(np.degrees(self.theta)), "area_mm2": self.area, "depth_mm": self.depth,
                "tooth": self.tooth, "space": self.space, "at_mm": list(self.where)}


def circular_spline_ring(assembly: Assembly) -> tuple[shapely.Polygon, float]:
    """The circular spline of ``assembly`` as a ring polygon (a circle of radius r_out = its root radius
    plus two modules, its toothed bore the hole) and r_out.

    Raises SolverError when the bore is not a simple polygon: a conjugate flank whose envelope branches
    cross each other has no circular spline to check or to build (sweep seed 5251, w0* = 2.24 on an
    80/84-tooth cup, had one until the solver closed the swallowtails next to B; the tests keep that
    flank as the case). The stages that meet the bore before the check does call it through
    :func:`check_circular_spline`, so that each refuses such a design as ``hdgear check`` does.
    """
    r_out = assembly.r_ded + 2.0 * assembly.cs.design.gear.module
    ang = np.linspace(0.0, 2.0 * np.pi, 720, endpoint=False)
    outer = r_out * np.stack([np.cos(ang), np.sin(ang)], -1)
    ring = shapely.Polygon(outer, [assembly.cs_outline[::-1]])
    if not ring.is_valid:
        reason = shapely.is_valid_reason(ring)
        hint = ""
        at = re.search(r"\[(\S+) (\S+)\]", reason)             # GEOS: "Self-intersection[x y]"
        if at:
            hint += f" (r = {math.hypot(float(at.group(1)), float(at.group(2))):.4f} mm)"
        d = assembly.cs.design
        tooth = getattr(assembly.cs, "tooth", None)
        # with --against the circular spline is the other design's: the hint names the file to change
        of = "" if assembly.cs is assembly.fs else f" of the circular spline's design {d.name!r}"
        if "self-intersection" in reason.lower():         # GEOS: "Self-intersection", "Ring Self-intersection"
            hint += ": its flank crosses itself or the next tooth's there, so this design has no circular spline"
        hint += (f"; change wave.w0_coef{of} (now {d.wave.w0_coef:g})"
                 + (f" or {tooth.shape_hint}" if getattr(tooth, "shape_hint", None) else ""))
        raise SolverError(f"the circular spline's outline is not a simple polygon: {reason}{hint}")
    return ring, r_out


def check_circular_spline(solution) -> None:
    """The design's circular spline, at the check's sag, is a simple polygon (:func:`circular_spline_ring`),
    or SolverError (exit 3). Checked once per solution; every stage that builds on the bore before the
    check's own look at it calls this first (the build right after the solve, the coning relief, a
    study's solids), so that each refuses a design that ``hdgear check`` refuses, with its exit code."""
    from .check import check_sag                   # local: check imports this module

    def look() -> bool:
        circular_spline_ring(Assembly(solution, sag=check_sag(solution.design)))
        return True
    solution.shared("circular spline is simple", look)


class Overlap2D:
    """Polygon overlap of an :class:`Assembly` at any angle."""

    def __init__(self, assembly: Assembly, tolerance: float):
        self.asm = assembly
        self.tolerance = float(tolerance)
        ring, r_out = circular_spline_ring(assembly)
        shapely.prepare(ring)
        self.ring = ring
        self.r_out = r_out
        half = shapely.clip_by_rect(ring, 0.0, -2.0 * r_out, 2.0 * r_out, 2.0 * r_out)
        shapely.prepare(half)
        self.ring_half = half            # x ≥ 0: for states symmetric under a half turn

    def band(self, state: AssembledState) -> shapely.Polygon:
        band = shapely.Polygon(state.outline, [state.inner_wall[::-1]])
        if not band.is_valid:
            raise SolverError(f"the deformed flexspline outline at θ = {np.degrees(state.theta):.6g}° is not "
                              f"a simple polygon: {shapely.is_valid_reason(band)}")
        return band

    def overlaps(self, state: AssembledState) -> list[Overlap]:
        """Every overlap piece at this state (empty when nothing overlaps).

        A state symmetric under a half turn (:func:`~hdgear.analysis.check.half_turn_symmetric`) is
        intersected on the half x ≥ 0 and each piece given its twin half a turn away; the cut runs
        within a mesh period of the minor axis, where the teeth are out of mesh, and if a piece
        reaches it anyway the whole ring is intersected instead."""
        from .check import half_turn_symmetric
        band = self.band(state)
        if half_turn_symmetric(state) and self.asm.z_circ % 2 == 0:
            half = shapely.clip_by_rect(band, 0.0, -2.0 * self.r_out, 2.0 * self.r_out, 2.0 * self.r_out)
            pieces = self._pieces(state, half, self.ring_half)
            if all(p.bounds_x > 1e-6 for p in pieces):
                return [q for p in pieces for q in (p.overlap, self._twin(state, p.overlap))]
        return [p.overlap for p in self._pieces(state, band, self.ring)]

    def _twin(self, state: AssembledState, o: Overlap) -> Overlap:
        z, zc = len(state.origin), self.asm.z_circ
        return Overlap(o.theta, o.area, o.depth, (o.tooth + z // 2) % z, (o.space + zc // 2) % zc,
                       (-o.where[0], -o.where[1]))

    def _pieces(self, state: AssembledState, band, ring) -> list["_Piece"]:
        if not shapely.intersects(ring, band):
            return []
        inter = shapely.intersection(band, ring)
        parts = [g for g in shapely.get_parts(inter) if g.geom_type == "Polygon" and g.area > 0.0]
        if not parts:
            return []
        parts = np.array(parts, dtype=object)
        # search to 2 % of each piece's thickness scale (area / perimeter ≈ a third of a lens's
        # thickness), i.e. to better than 1 % of its depth; pieces too small to hold a disc of the
        # tolerance's diameter (contact slivers) only to 20 %
        area = shapely.area(parts)
        scale = area / shapely.length(parts)
        could = 2.0 * np.sqrt(area / np.pi) > self.tolerance
        mic = shapely.maximum_inscribed_circle(parts, tolerance=np.maximum(np.where(could, 2e-2, 0.2) * scale, 1e-10))
        depth = 2.0 * shapely.length(mic)
        centre = shapely.get_coordinates(shapely.get_point(mic, 0))
        asm = self.asm
        ang = np.arctan2(centre[:, 1], centre[:, 0])
        tooth_ang = state.theta + state.phi
        diff = (ang[:, None] - tooth_ang[None, :] + np.pi) % (2.0 * np.pi) - np.pi
        tooth = np.argmin(np.abs(diff), axis=1)
        space = np.rint(ang / asm.pitch_circ).astype(int) % asm.z_circ
        minx = shapely.bounds(parts)[:, 0]
        return [_Piece(Overlap(state.theta, float(shapely.area(p)), float(d), int(i), int(j),
                               (float(c[0]), float(c[1]))), float(x))
                for p, d, i, j, c, x in zip(parts, depth, tooth, space, centre, minx)]


@dataclass(frozen=True)
class _Piece:
    overlap: Overlap
    bounds_x: float          # the piece's smallest x: where it comes to the half-turn cut
