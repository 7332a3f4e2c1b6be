"""The mesh check: clearance, backlash, teeth in mesh and interference over one mesh period.

:func:`run_check` places the flexspline against the circular spline at
``angles`` wave-generator angles spread evenly over one mesh period 2π/Zc (the
assembled state repeats with that period, so these cover every state the
drive passes through, to the angular step), and at each one

* measures every tooth's signed clearance on both flanks, tip and root land
  and its circumferential backlash (:mod:`.clearance`);
* counts the teeth in mesh (:mod:`.clearance` states the rule);
* intersects the two outlines as polygons (:mod:`.interference2d`) and, unless
  ``with_3d=False``, the two solids with manifold3d (:mod:`hdgear.mesh.interference3d`).

A tooth interferes where an overlap piece is thicker than the tolerance
(``design.check.interference_tol``, default 1 µm: below machining tolerance,
above the polygon sag and the B-spline fit error). The 2D and the 3D verdicts
are both reported; ``interference`` is true when either finds one.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field, replace

import numpy as np

from ..errors import DesignError
from ..solution import Solution
from .assembly import Assembly, mesh_period
from .clearance import ClearanceEngine, ToothClearance
from .interference2d import Overlap, Overlap2D
from .sections import run_sections
from ..geometry.coning import design_section_z

__all__ = ["AngleResult", "CheckResult", "run_check", "TEETH_IN_MESH_RULE"]

TEETH_IN_MESH_RULE = ("a tooth pair is in mesh where the flexspline tooth reaches radially past the circular "
                      "spline's tip circle and the signed gap on at least one of its flanks is below "
                      "check.mesh_gap (plus half the circular spline's backlash allowance)")

_PARTS = ("left flank", "right flank", "tip land", "root land")


@dataclass(frozen=True)
class AngleResult:
    """What the check found at one wave-generator angle (mm, rad)."""

    theta: float
    min_clearance: float
    worst_tooth: int
    worst_part: str
    engaged: int
    engaged_first_quadrant: int
    overlap_area: float
    depth_2d: float
    overlaps: list[Overlap]              # pieces deeper than the tolerance
    part_minima: tuple[float, float, float, float] = (np.inf,) * 4   # left, right, tip, root over all teeth
    lost_motion: float = float("nan")    # output rotation free both ways before any tooth touches, rad
    volume_3d: float | None = None
    depth_3d: float | None = None
    pieces_3d: list = field(default_factory=list)
    teeth_3d: list = field(default_factory=list)     # the flexspline tooth of each 3D piece
    flanks_3d: list = field(default_factory=list)    # and which of its sides ("left", "right") it is on


@dataclass
class CheckResult:
    """The outcome of :func:`run_check`; :meth:`to_json` is what ``hdgear check --json`` prints."""

    design: str
    against: str | None
    z_flex: int
    z_circ: int
    tolerance: float
    mesh_gap: float
    sag: float
    angles: list[AngleResult]
    at_zero: ToothClearance
    with_3d: bool
    width: float
    times: dict[str, float]
    #: the transverse sections across the face (:mod:`.sections`), each at its own deformation
    sections: list = field(default_factory=list)
    coning: str = "none"
    design_section_mm: float | None = None
    #: the check's own assembly and its state at θ = 0, for the figures (not part of the JSON)
    assembly: Assembly | None = field(default=None, repr=False, compare=False)
    state_at_zero: object = field(default=None, repr=False, compare=False)

    # ------------------------------------------------------------------ verdicts
    @property
    def interference_2d(self) -> bool:
        return any(a.depth_2d > self.tolerance for a in self.angles)

    @property
    def interference_3d(self) -> bool | None:
        if not self.with_3d:
            return None
        return any((a.depth_3d or 0.0) > self.tolerance for a in self.angles)

    @property
    def interference_sections(self) -> bool:
        """True when a transverse section other than the design section interferes in 2D."""
        return any(sec.max_penetration > self.tolerance for sec in self.sections)

    @property
    def interference(self) -> bool:
        return bool(self.interference_2d or self.interference_3d or self.interference_sections)

    @property
    def verdicts_agree(self) -> bool | None:
        return None if not self.with_3d else self.interference_2d == self.interference_3d

    @property
    def thetas(self) -> np.ndarray:
        return np.array([a.theta for a in self.angles])

    @property
    def min_clearance(self) -> float:
        return float(min(a.min_clearance for a in self.angles))

    @property
    def worst_angle(self) -> AngleResult:
        return min(self.angles, key=lambda a: a.min_clearance)

    @property
    def max_penetration(self) -> float:
        """The deepest overlap anywhere: the design section in 2D and 3D, and every other section."""
        return float(max([max(a.depth_2d, a.depth_3d or 0.0) for a in self.angles]
                         + [s.max_penetration for s in self.sections]))

    @property
    def interferences(self) -> list[Overlap]:
        return [o for a in self.angles for o in a.overlaps]

    @property
    def interfering_teeth(self) -> list[int]:
        """Every tooth that interferes in 2D or in 3D (a piece only the 3D check finds names its tooth too)."""
        teeth = {o.tooth for o in self.interferences}
        teeth |= {t for a in self.angles for t in a.teeth_3d}
        teeth |= {o.tooth for sec in self.sections for o in sec.overlaps}
        return sorted(teeth)

    @property
    def interferences_3d(self) -> list[dict]:
        """The 3D pieces deeper than the tolerance: angle, tooth, flank, volume, centre and, for a coned
        cup, the axial extent (z from the open end), the depth and the z of the deepest slice."""
        out = []
        for a in self.angles:
            for p, t, f in zip(a.pieces_3d, a.teeth_3d, a.flanks_3d or [None] * len(a.pieces_3d)):
                item = {"theta_deg": float(np.degrees(a.theta)), "tooth": int(t), "flank": f,
                        "volume_mm3": p[0], "at_mm": [p[1], p[2]]}
                if len(p) > 3:
                    item.update(z_mm=[p[3], p[4]], depth_mm=p[5], deepest_at_z_mm=p[6])
                out.append(item)
        return out

    @property
    def teeth_only_3d(self) -> list[int]:
        """Teeth the 3D check finds interfering and no 2D section does."""
        seen = {o.tooth for o in self.interferences} | {o.tooth for sec in self.sections for o in sec.overlaps}
        return sorted({t for a in self.angles for t in a.teeth_3d} - seen)

    def summary(self) -> str:
        """A few lines: the verdict, the worst case and the teeth in mesh."""
        z = self.z_flex
        w = self.worst_angle
        lines = []
        against = f" against the circular spline of {self.against}" if self.against else ""
        lines.append(f"design {self.design}{against}: {len(self.angles)} wave-generator angles over one mesh "
                     f"period ({np.degrees(mesh_period(self.z_circ)):.4f}°), tolerance {self.tolerance * 1e3:g} µm")
        if self.interference:
            deepest = max(self.interferences, key=lambda o: o.depth, default=None)
            where = [f"{sum(1 for a in self.angles if a.overlaps or a.pieces_3d)} of {len(self.angles)} angles "
                     "at the design section or in 3D"]
            bad = [sec for sec in self.sections if sec.max_penetration > self.tolerance]
            if bad:
                where.append(f"{len(bad)} of {len(self.sections)} sections across the face")
            lines.append(f"INTERFERENCE: {len(self.interfering_teeth)} teeth "
                         f"({_list(self.interfering_teeth)}) at {', '.join(where)}")
            if self.with_3d and self.teeth_only_3d:
                lines.append(f"  only the 3D check finds teeth {_list(self.teeth_only_3d)} (between the sections "
                             "checked in 2D, or from the teeth's lean)")
            if deepest is not None:
                lines.append(f"  deepest: {deepest.depth * 1e3:.2f} µm at tooth {deepest.tooth} "
                             f"(space {deepest.space}), θ = {np.degrees(deepest.theta):.4f}°, "
                             f"overlap {deepest.area * 1e3:.4g} × 10⁻³ mm²")
        else:
            lines.append(f"no interference: deepest overlap {self.max_penetration * 1e3:.3f} µm "
                         f"(contact slivers; polygon sag bound {2 * self.sag * 1e3:.2f} µm)")
        lines.append(f"  2D polygon overlap: {'interference' if self.interference_2d else 'none'}; "
                     + ("3D manifold3d: " + ('interference' if self.interference_3d else 'none')
                        + (f", max volume {max(a.volume_3d for a in self.angles):.3g} mm³" if self.angles else "")
                        if self.with_3d else "3D check skipped (--no-3d)"))
        if self.sections:
            lines.extend(self._section_lines())
        mc = self.min_clearance * 1e3
        mc_txt = f"{mc:.3f} µm" if abs(mc) >= 1e-3 else f"{mc:.1e} µm (flanks in contact)"
        lines.append(f"min clearance {mc_txt} at tooth {w.worst_tooth} ({w.worst_part}), "
                     f"θ = {np.degrees(w.theta):.4f}°")
        e = np.array([a.engaged for a in self.angles])
        lines.append(f"teeth in mesh at θ = 0: {self.angles[0].engaged} of {z} "
                     f"(first quadrant {self.angles[0].engaged_first_quadrant} of {z // 4}); "
                     f"over the period {e.min()}–{e.max()}")
        if not self.with_3d:
            pass
        elif not self.verdicts_agree:
            lines.append("WARNING: the 2D and 3D verdicts disagree (a penetration close to the tolerance?)")
        return "\n".join(lines)

    def _section_lines(self) -> list[str]:
        lines = [f"  sections across the face (z from the open end; coning {self.coning}, design section "
                 f"z = {self.design_section_mm:g} mm):"]
        for sec in self.sections:
            mark = " (design)" if sec.design_section else ""
            relief = (f", relief {sec.relief_depth * 1e3:.2f} µm" if sec.relief_depth else "")
            where = ""
            if sec.max_penetration > self.tolerance:
                where = f"  INTERFERENCE, teeth {_list(sec.interfering_teeth, 8)}"
            if sec.in_contact and sec.max_penetration <= self.tolerance:
                where = "  in contact (carries load)"
            lines.append(f"    z = {sec.z:7.3f} mm  w0* = {sec.w0_coef:.4f}{mark}: penetration "
                         f"{sec.max_penetration * 1e3:.3f} µm, min clearance {sec.min_clearance * 1e3:.3f} µm, "
                         f"{sec.engaged_teeth} teeth in mesh{relief}{where}")
        return lines

    # ------------------------------------------------------------------ JSON
    def to_json(self) -> dict:
        z0 = self.at_zero
        w = self.worst_angle
        e = np.array([a.engaged for a in self.angles])
        deepest = max(self.interferences, key=lambda o: o.depth, default=None)
        return {
            "design": self.design,
            "against": self.against,
            "interference": self.interference,
            "interference_2d": self.interference_2d,
            "interference_3d": self.interference_3d,
            "interference_sections": self.interference_sections,
            "design_section_mm": self.design_section_mm,
            "coning": self.coning,
            "sections": [sec.to_json() for sec in self.sections],
            "verdicts_agree": self.verdicts_agree,
            "tolerance_mm": self.tolerance,
            "mesh_gap_mm": self.mesh_gap,
            "polygon_sag_mm": self.sag,
            "angles_checked": len(self.angles),
            "period_deg": float(np.degrees(mesh_period(self.z_circ))),
            "max_penetration_mm": self.max_penetration,
            "max_penetration_2d_mm": float(max(a.depth_2d for a in self.angles)),
            "max_penetration_3d_mm": (float(max(a.depth_3d for a in self.angles)) if self.with_3d else None),
            "overlap_area_mm2": float(max(a.overlap_area for a in self.angles)),
            "overlap_volume_mm3": (float(max(a.volume_3d for a in self.angles)) if self.with_3d else None),
            "axial_width_mm": self.width,
            "min_clearance_mm": self.min_clearance,
            "worst": {"theta_deg": float(np.degrees(w.theta)), "tooth": w.worst_tooth, "part": w.worst_part,
                      "clearance_mm": w.min_clearance},
            "worst_interference": None if deepest is None else deepest.to_json(),
            "interfering_teeth": self.interfering_teeth,
            "teeth_only_3d": self.teeth_only_3d if self.with_3d else None,
            "interferences": [o.to_json() for o in self.interferences[:500]],
            "interferences_3d": self.interferences_3d[:500],
            "engaged_teeth": int(self.angles[0].engaged),
            "engaged_first_quadrant": int(self.angles[0].engaged_first_quadrant),
            "engaged_over_period": {"min": int(e.min()), "max": int(e.max()), "mean": float(e.mean())},
            "lost_motion_arcmin": _lost_motion_arcmin(self.angles),
            "teeth_in_mesh_rule": TEETH_IN_MESH_RULE,
            "phi_deg": _clean(np.degrees(z0.phi)),
            "clearance_mm": _clean(z0.minimum),
            "clearance_left_mm": _clean(z0.left),
            "clearance_right_mm": _clean(z0.right),
            "tip_clearance_mm": _clean(z0.tip),
            "root_clearance_mm": _clean(z0.root),
            "backlash_mm": _clean(z0.backlash),
            "engaged": [bool(x) for x in z0.engaged],
            "per_angle": [{"theta_deg": float(np.degrees(a.theta)), "min_clearance_mm": a.min_clearance,
                           "worst_tooth": a.worst_tooth, "worst_part": a.worst_part, "engaged": a.engaged,
                           "engaged_first_quadrant": a.engaged_first_quadrant,
                           "overlap_area_mm2": a.overlap_area, "depth_2d_mm": a.depth_2d,
                           "volume_3d_mm3": a.volume_3d, "depth_3d_mm": a.depth_3d,
                           "lost_motion_arcmin": (float(np.degrees(a.lost_motion) * 60.0)
                                                  if np.isfinite(a.lost_motion) else None),
                           "min_by_part_mm": dict(zip(("left", "right", "tip", "root"), _clean(a.part_minima)))}
                          for a in self.angles],
            "times_s": {k: round(v, 4) for k, v in self.times.items()},
        }


def _lost_motion_arcmin(angles: list[AngleResult]) -> dict:
    """The output's lost motion over the period, arcminutes (null where no tooth is in the ring)."""
    v = np.degrees(np.array([a.lost_motion for a in angles], float)) * 60.0
    ok = np.isfinite(v)
    if not ok.any():
        return {"min": None, "max": None, "at_zero": None}
    return {"min": float(v[ok].min()), "max": float(v[ok].max()),
            "at_zero": float(v[0]) if ok[0] else None}


def _clean(a) -> list:
    """A float array as a JSON list: NaN and ±inf become null."""
    return [float(x) if np.isfinite(x) else None for x in np.asarray(a, float)]


def _list(teeth: list[int], limit: int = 12) -> str:
    s = ", ".join(map(str, teeth[:limit]))
    return s + (f", … ({len(teeth) - limit} more)" if len(teeth) > limit else "")


def run_check(solution: Solution, angles: int | None = None, against: Solution | None = None,
              with_3d: bool = True, progress=None, workers: int | None = None,
              sag: float | None = None, while_3d=None, sections: bool = True,
              tooth_polygon: np.ndarray | None = None, tip_span: tuple[int, int] | None = None) -> CheckResult:
    """Check the mesh of ``solution`` over one mesh period.

    Parameters
    ----------
    solution : Solution
        The design whose flexspline (and, without ``against``, circular spline) is checked.
    angles : int, optional
        Wave-generator angles spread evenly over one period 2π/Zc, starting at θ = 0
        (default ``design.check.angles``).
    against : Solution, optional
        Use this solution's circular spline instead (same module and tooth numbers).
    with_3d : bool
        Also intersect the solids with manifold3d.
    progress : callable, optional
        ``progress(stage, done, total)`` after each angle.
    workers : int, optional
        Worker processes for the 3D intersections, which run while this process does the 2D
        work (default: one per core, at most 4, at least 1); 0 runs them here, after it, where
        Ctrl-C cannot interrupt manifold3d (for tests). See :mod:`hdgear.mesh.interference3d` for
        the workers' time bound and clean-up.
    sag : float, optional
        Largest chord sagitta of the polygons, mm (default: the design's ``check.interference_tol``
        / 20, so that two touching polygons can show at most a tenth of the tolerance as false overlap).
    sections : bool
        Also check ``check.sections`` transverse sections across the face, each at its own deformation
        (:mod:`.sections`); False checks the design section only.
    tooth_polygon : ndarray, optional
        A relieved flexspline tooth in S1 in place of the tooth form's (:mod:`.relief`; used by the
        section checks).
    while_3d : callable, optional
        ``while_3d(partial)`` is called once the 2D work is done, while the 3D workers still run, with
        a :class:`CheckResult` of the 2D results alone (``with_3d`` False, no 3D fields): the build
        draws its figures there instead of waiting. Called without 3D too, just before returning.

    Returns
    -------
    CheckResult
    """
    design = solution.design
    n = design.check.angles if angles is None else int(angles)
    if n < 1:
        raise DesignError("check.angles", n, "at least one wave-generator angle must be checked")
    tol = float(design.check.interference_tol)
    sag = check_sag(design) if sag is None else float(sag)
    times: dict[str, float] = {}
    t0 = time.perf_counter()
    asm = Assembly(solution, against, sag=sag, tooth_polygon=tooth_polygon, tip_span=tip_span)
    # a backlash allowance opens every flank gap by up to half of it: a tooth still in mesh is within
    # check.mesh_gap of that opened flank
    mesh_gap = float(design.check.mesh_gap) + 0.5 * float(asm.cs.design.backlash)
    engine = ClearanceEngine(asm, mesh_gap)
    overlap2d = Overlap2D(asm, tol)
    width = float(min(solution.design.resolved_values()["flexspline"]["width"],
                      asm.cs.design.resolved_values()["circular_spline"]["width"]))
    times["set-up"] = time.perf_counter() - t0
    thetas = np.arange(n) * mesh_period(asm.z_circ) / n

    pool = None
    if with_3d:
        t = time.perf_counter()
        from ..mesh.interference3d import IntersectionPool
        # One child per core (this process does the 2D work meanwhile), at least one: manifold3d's
        # calls cannot be interrupted, so they never run here unless workers=0 is asked for. The
        # pool only checks the bore's polygon; the ring is built in the workers.
        from ..child import MAX_WORKERS, usable_cores
        workers = usable_cores(MAX_WORKERS) if workers is None else workers
        coned = sections and asm.fs.design.flexspline.type == "cup"
        pool = IntersectionPool((asm.cs_outline, overlap2d.r_out, width, tol),     # the 2D check's ring
                                workers, preload=("hdgear.analysis.check",) if coned else ())
        times["3D set-up"] = time.perf_counter() - t
    results: list[AngleResult] = []
    at_zero = None

    def outcome(angles, with_3d, times) -> CheckResult:        # the 2D part for while_3d, and the whole
        return CheckResult(design=design.name, against=None if against is None else against.design.name,
                           z_flex=asm.z_flex, z_circ=asm.z_circ, tolerance=tol, mesh_gap=mesh_gap, sag=sag,
                           angles=angles, at_zero=at_zero, with_3d=with_3d, width=width, times=times,
                           sections=section_results, coning=design.coning if sections else "none",
                           design_section_mm=design_z, assembly=asm, state_at_zero=states[0])
    section_results: list = []
    design_z = design_section_z(design) if sections else None
    t_clear = t_2d = 0.0
    try:
        t = time.perf_counter()
        states = [asm.state(float(theta)) for theta in thetas]
        times["assembled states"] = time.perf_counter() - t
        if pool is not None:            # the 3D work starts in its own processes, the 2D goes on here
            t = time.perf_counter()
            # the workers build the ring while the relief is made here; a cup's coned sections are then
            # made in the workers, each angle's as its job arrives, while this process does the 2D work
            pool.start(expected=len(states))
            if coned:
                # the workers make each angle's coned sections themselves (ConedSections)
                maker = ConedSections.of(solution, asm, against)
                pool.set_sections(maker, maker.vertices)
                for state in states:
                    pool.submit(state.theta, None, None, half_turn_symmetric(state), asm.z_flex)
            else:
                for state in states:
                    pool.submit(state.theta, state.outline, state.inner_wall, half_turn_symmetric(state))
            times["3D sections"] = time.perf_counter() - t
        for k, state in enumerate(states):
            t = time.perf_counter()
            c = engine.evaluate(state)
            t_clear += time.perf_counter() - t
            if k == 0:
                at_zero = c
            t = time.perf_counter()
            pieces = overlap2d.overlaps(state)
            t_2d += time.perf_counter() - t
            results.append(_angle_result(c, state, pieces, tol))
            if progress is not None:
                progress("2D angles", k + 1, n)
        times["clearance and backlash"] = t_clear
        times["2D polygon overlap"] = t_2d
        if sections:
            t = time.perf_counter()
            section_results = run_sections(solution, outcome(list(results), with_3d=False, times={}),
                                           against=against, progress=progress)
            times["sections"] = time.perf_counter() - t
        if while_3d is not None:
            t = time.perf_counter()
            while_3d(outcome(list(results), with_3d=False, times={}))
            times["meanwhile (caller)"] = time.perf_counter() - t
        if pool is not None:
            t = time.perf_counter()
            inter = pool.results(progress)
            times["3D manifold3d (waiting)"] = time.perf_counter() - t
            results = [replace(r, volume_3d=i.volume, depth_3d=i.depth, pieces_3d=i.pieces,
                               teeth_3d=_teeth_of_pieces(i.pieces, state),
                               flanks_3d=_flanks_of_pieces(i.pieces, state))
                       for r, i, state in zip(results, inter, states)]
    finally:
        if pool is not None:
            pool.close()
    times["total"] = time.perf_counter() - t0
    return outcome(results, with_3d=with_3d, times=times)


#: The polygons' chord sag is the interference tolerance divided by this.
SAG_PER_TOLERANCE = 20.0


def check_sag(design) -> float:
    """The check's default chord sag for ``design``, mm: ``check.interference_tol`` / SAG_PER_TOLERANCE (the
    relief and the build's early look at the circular spline use the same polygons)."""
    return float(design.check.interference_tol) / SAG_PER_TOLERANCE


def coned_sections(solution: Solution, asm: Assembly, thetas, against=None):
    """The deformed transverse sections of a cup's toothed rim for the 3D check, at every angle
    (:class:`ConedSections`). Returns (outlines, walls): per angle, arrays (L, N, 3) and (L, M, 3)."""
    outlines, walls = [], []
    for outline, wall in iter_coned_sections(solution, asm, thetas, against):
        outlines.append(outline)
        walls.append(wall)
    return outlines, walls


def iter_coned_sections(solution: Solution, asm: Assembly, thetas, against=None):
    """:func:`coned_sections` one angle at a time: yields (outline (L, N, 3), wall (L, M, 3)) per θ, in order."""
    sections = ConedSections.of(solution, asm, against)
    for theta in thetas:
        yield sections.at(float(theta))


class ConedSections:
    """The deformed transverse sections of a cup's toothed rim for the 3D check, at any angle.

    Sections at the relief's sections (coning relief) or the check's (coning none), and midway between
    neighbours; each is the 2D assembled state at that section's deformation (the relieved tooth
    there), with the points of the design section's state (:class:`Assembly` ``samples``), and each
    point lifted along the axis by the teeth's lean: a point h above the neutral layer, where the
    radial deformation is w and falls to 0 at the diaphragm's plane z_p, moves by h·w / (z_p − z).

    It pickles small (the solutions without their caches, the relieved teeth, the sections' z): the
    3D check's workers receive it once and make each angle's sections themselves, from the same
    numbers by the same code, so that this process does the 2D work meanwhile.
    """

    def __init__(self, solution: Solution, against: Solution | None, zs, teeth, tip_span, samples, sag: float):
        self.solution, self.against = solution, against
        self.vertices = 0                        # the points of one angle's sections (set by of())
        self.zs = [float(z) for z in zs]
        self.teeth = teeth
        self.tip_span = tip_span
        self.samples = samples
        self.sag = float(sag)
        self._levels = None

    @classmethod
    def of(cls, solution: Solution, asm: Assembly, against: Solution | None = None) -> "ConedSections":
        from .relief import relief_of
        from ..geometry.coning import Coning
        relief = relief_of(solution)
        base = relief.zs if relief is not None else Coning.of(solution.design).sections(solution.design.check.sections)
        zs = np.sort(np.r_[base, (base[1:] + base[:-1]) / 2.0])
        teeth = [None if relief is None else relief.tooth_at(float(z))[0] for z in zs]
        # without their caches (the relief, outlines): what the sections need is made again from them
        bare = lambda s: replace(s, cache={}) if isinstance(s, Solution) else s   # noqa: E731
        tip_span = None if relief is None else relief.tip_span
        samples = (asm.land_samples, asm._wall_samples)
        made = cls(bare(solution), bare(against), zs, teeth, tip_span, samples, asm.sag)
        # L·(N + M), the points of one angle's sections (for the 3D workers' time bound): a relieved tooth
        # has more points than the tooth form's (the arcs the relief reaches are sampled finer); counted
        # on the first level built from the caller's solution, whose caches are not pickled
        first = made._level(solution, Coning.of(solution.design), made.zs[0], teeth[0])[1].state(0.0)
        made.vertices = len(zs) * (len(first.outline) + len(first.inner_wall))
        return made

    def __getstate__(self):
        state = dict(self.__dict__)
        state["_levels"] = None                  # rebuilt where it is used
        return state

    @property
    def levels(self) -> tuple[float, list]:
        """(the diaphragm's plane z_p, [(z, the section's solution, its Assembly)]), made on first use."""
        if self._levels is None:
            from ..geometry.coning import Coning
            coning = Coning.of(self.solution.design)
            levels = [(z,) + self._level(self.solution, coning, z, tooth) for z, tooth in zip(self.zs, self.teeth)]
            self._levels = (coning.pivot, levels)
        return self._levels

    def _level(self, solution: Solution, coning, z: float, tooth) -> tuple[Solution, Assembly]:
        """The section at ``z`` of ``solution``, and its Assembly with the relieved ``tooth`` there."""
        from .relief import section_solution
        sol_z = section_solution(solution, coning, z)
        return sol_z, Assembly(sol_z, self.against, sag=self.sag, tooth_polygon=tooth, samples=self.samples,
                               tip_span=self.tip_span)

    def at(self, theta: float) -> tuple[np.ndarray, np.ndarray]:
        """The sections at wave-generator angle ``theta``: (outline (L, N, 3), wall (L, M, 3))."""
        pivot, levels = self.levels
        r_m = self.solution.kinematics.r_m
        outline = wall = None
        for level, (z, sol_z, az) in enumerate(levels):
            st = az.state(float(theta))
            if outline is None:            # every section has the design section's points (``samples``)
                outline = np.empty((len(levels), len(st.outline), 3))
                wall = np.empty((len(levels), len(st.inner_wall), 3))
            for P, out in ((st.outline, outline), (st.inner_wall, wall)):
                phi = np.arctan2(P[:, 1], P[:, 0]) - theta
                rho = sol_z.kinematics.curve.radius(phi, order=0)[0]
                lift = (np.hypot(P[:, 0], P[:, 1]) - rho) * (rho - r_m) / (pivot - z)
                out[level, :, :2] = P
                out[level, :, 2] = z + lift
        return outline, wall


def _teeth_of_pieces(pieces: list, state) -> list[int]:
    """The flexspline tooth nearest in angle to each 3D piece's centre (x, y) at this state."""
    if not pieces:
        return []
    glob = np.asarray(state.theta + state.phi, float)
    out = []
    for _, x, y, *_rest in pieces:
        d = np.angle(np.exp(1j * (np.arctan2(y, x) - glob)))
        out.append(int(np.argmin(np.abs(d))))
    return out


def _flanks_of_pieces(pieces: list, state) -> list[str]:
    """Which side of its tooth's axis each 3D piece's centre lies on: "right" on the tooth's +X1 side."""
    teeth = _teeth_of_pieces(pieces, state)
    return [flank_of(p[1], p[2], state.origin[i], state.axis[i]) for p, i in zip(pieces, teeth)]


def flank_of(x: float, y: float, origin, axis) -> str:
    """Which flank of a tooth (frame ``origin``, ``axis`` n) the point (x, y) lies beside: ``"right"`` on
    its +X1 side (along t = (−n_y, n_x)), else ``"left"``."""
    side = (x - origin[0]) * -axis[1] + (y - origin[1]) * axis[0]
    return "right" if side > 0.0 else "left"


def half_turn_symmetric(state) -> bool:
    """True when the state is unchanged by a half turn about the axis: every vertex's twin half a turn
    away within 1 nm (round-off of the rotation relation's inversion is ~0.1 nm)."""
    z = state.teeth.shape[0]
    wall = state.inner_wall
    if z % 2 or len(wall) % 2:
        return False
    P = state.outline.reshape(z, -1, 2)
    ok_teeth = np.abs(P[z // 2:] + P[: z // 2]).max() < 1e-6
    ok_wall = np.abs(wall[len(wall) // 2:] + wall[: len(wall) // 2]).max() < 1e-6
    return bool(ok_teeth and ok_wall)


def _angle_result(c: ToothClearance, state, pieces: list[Overlap], tol: float) -> AngleResult:
    parts = np.stack([c.left, c.right, c.tip, c.root])
    flat = int(np.argmin(parts))
    part, tooth = divmod(flat, parts.shape[1])
    glob = (state.theta + state.phi) % (2.0 * np.pi)
    first = (glob >= 0.0) & (glob < np.pi / 2.0)
    return AngleResult(theta=state.theta, min_clearance=float(parts.min()), worst_tooth=int(tooth),
                       worst_part=_PARTS[part], engaged=int(c.engaged.sum()),
                       engaged_first_quadrant=int((c.engaged & first).sum()),
                       overlap_area=float(sum(p.area for p in pieces)),
                       depth_2d=float(max((p.depth for p in pieces), default=0.0)),
                       overlaps=[p for p in pieces if p.depth > tol],
                       part_minima=tuple(float(v) for v in parts.min(axis=1)),
                       lost_motion=lost_motion(c))


def lost_motion(c: ToothClearance) -> float:
    """The output's lost motion at one angle, rad: with the wave generator and the circular spline held,
    the flexspline turns freely counter-clockwise until its tightest tooth touches, and clockwise likewise,
    so the lost motion is the smallest play one way plus the smallest the other (over the teeth in the
    toothed ring; NaN when none is). Penetration counts as negative play."""
    ccw, cw = np.asarray(c.play_ccw, float), np.asarray(c.play_cw, float)
    ok = np.isfinite(ccw) & np.isfinite(cw)
    if not ok.any():
        return float("nan")
    return float(ccw[ok].min() + cw[ok].min())
