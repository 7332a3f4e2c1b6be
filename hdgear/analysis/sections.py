"""The check across the face: every transverse section at its own deformation (docs/method.md §12).

A ring flexspline is deformed alike along its axis, so its sections all repeat
the design section's result (they are that result, not computed again). A cup's
sections each run the 2D check of :mod:`.check` with the flexspline at the
section's w0(z) (:mod:`hdgear.geometry.coning`) against the design's circular
spline, which is straight along the axis; with ``coning = "relief"`` the
flexspline tooth there is the relieved section (:mod:`.relief`), interpolated
along the axis as the part's flanks are (:meth:`.relief.Relief.tooth_at`), so a
checked section that is not one of the relief's own sections tests the loft
between them.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..geometry.coning import Coning
from ..solution import Solution
from .interference2d import Overlap
from .relief import relief_of, section_solution

__all__ = ["SectionResult", "run_sections"]


@dataclass(frozen=True)
class SectionResult:
    """The 2D check at one transverse section (mm, rad; z from the open end).

    Attributes
    ----------
    z, w0_coef : float
        The section and its radial deformation on the major axis over the module.
    design_section : bool
        This is the design section (its numbers are the main check's).
    max_penetration, min_clearance : float
        Over the checked angles and every tooth.
    engaged_teeth : int
        Teeth in mesh at θ = 0; ``engaged_range`` the fewest and most over the period.
    worst : (tooth, part, theta)
        Where the clearance is smallest.
    overlaps : list of Overlap
        Pieces deeper than the tolerance.
    lost_motion : float
        At θ = 0, rad (NaN where no tooth is in the ring).
    clearance_by_angle : ndarray
        Smallest clearance at each checked angle (for the figure).
    relief_depth : float or None
        The relieved tooth's relief thickness in this section (None: not relieved).
    relief_allowance : float or None
    tolerance : float
        The check's interference tolerance (for :attr:`in_contact`).
    """

    z: float
    w0_coef: float
    design_section: bool
    max_penetration: float
    min_clearance: float
    engaged_teeth: int
    engaged_range: tuple[int, int]
    worst: tuple[int, str, float]
    overlaps: list[Overlap]
    lost_motion: float
    clearance_by_angle: np.ndarray = field(repr=False)
    engaged_by_angle: np.ndarray = field(repr=False)
    relief_depth: float | None = None
    relief_allowance: float | None = None
    tolerance: float = 0.0

    @property
    def in_contact(self) -> bool:
        """The flanks touch here (smallest clearance within the interference tolerance): this section
        carries load first; a relieved section a few µm clear takes load only as the teeth deflect."""
        return bool(self.min_clearance <= self.tolerance)

    @property
    def interfering_teeth(self) -> list[int]:
        return sorted({o.tooth for o in self.overlaps})

    def to_json(self) -> dict:
        tooth, part, theta = self.worst
        return {"z_mm": self.z, "w0_coef": self.w0_coef, "design_section": self.design_section,
                "max_penetration_mm": self.max_penetration, "min_clearance_mm": self.min_clearance,
                "engaged_teeth": self.engaged_teeth,
                "engaged_over_period": {"min": self.engaged_range[0], "max": self.engaged_range[1]},
                "worst": {"tooth": tooth, "part": part, "theta_deg": float(np.degrees(theta))},
                "interfering_teeth": self.interfering_teeth,
                "lost_motion_arcmin": (float(np.degrees(self.lost_motion) * 60.0)
                                       if np.isfinite(self.lost_motion) else None),
                "relief_depth_mm": self.relief_depth, "relief_allowance_mm": self.relief_allowance,
                "in_contact": self.in_contact}


def from_check(result, z: float, w0_coef: float, design_section: bool, relief=None) -> SectionResult:
    """A :class:`SectionResult` from a 2D :class:`~.check.CheckResult` at that section."""
    w = result.worst_angle
    e = np.array([a.engaged for a in result.angles])
    return SectionResult(
        z=float(z), w0_coef=float(w0_coef), design_section=bool(design_section),
        max_penetration=float(max(a.depth_2d for a in result.angles)), min_clearance=result.min_clearance,
        engaged_teeth=int(result.angles[0].engaged), engaged_range=(int(e.min()), int(e.max())),
        worst=(int(w.worst_tooth), w.worst_part, float(w.theta)),
        overlaps=[o for a in result.angles for o in a.overlaps], lost_motion=float(result.angles[0].lost_motion),
        clearance_by_angle=np.array([a.min_clearance for a in result.angles]), engaged_by_angle=e,
        relief_depth=None if relief is None else relief[0], relief_allowance=None if relief is None else relief[1],
        tolerance=float(result.tolerance))


def run_sections(solution: Solution, main, n: int | None = None, angles: int | None = None,
                 sag: float | None = None, against: Solution | None = None, progress=None) -> list[SectionResult]:
    """The 2D check at ``n`` sections across the face (default ``check.sections``).

    ``main`` is the design section's 2D :class:`~.check.CheckResult` (reused there, and for every
    section of a ring). Angles and sag are the main check's; ``against`` the circular spline's
    solution when it is another design's.
    """
    from .check import run_check           # local: check calls this module
    d = solution.design
    coning = Coning.of(d)
    zs = coning.sections(d.check.sections if n is None else int(n))
    relief = relief_of(solution)
    out = []
    for k, z in enumerate(zs):
        w = float(coning.w0_coef_at(z))
        sol_z = section_solution(solution, coning, float(z))
        tooth = None
        rel = None
        if relief is not None:
            tooth, rel = relief.tooth_at(float(z))
        if sol_z is solution and (tooth is None or not rel[0]):
            out.append(from_check(main, z, w, z == coning.design_z, rel))
        else:
            r = run_check(sol_z, angles=len(main.angles) if angles is None else angles, against=against or solution,
                          with_3d=False, sag=main.sag if sag is None else sag, sections=False,
                          tooth_polygon=tooth, tip_span=None if relief is None else relief.tip_span)
            out.append(from_check(r, z, w, z == coning.design_z, rel))
        if progress is not None:
            progress("sections", k + 1, len(zs))
    return out
