"""The 3D check on the real parts: the exported tessellations, the flexspline deformed at every angle.

``hdgear check`` and the build's check intersect a coned rim built from the deformed transverse
sections (:mod:`hdgear.mesh.interference3d`). That rim is made from the same section data as the
relieved part, but it is not the part. This check takes the parts themselves: the triangulations
``flexspline.stl`` and ``circular_spline.stl`` are written from (OCC's, of the STEP solids). At every
checked wave-generator angle it deforms the flexspline's mesh through the deformation field
(:mod:`.deformed`: each section at its own w0, the teeth leaning with the wall) and intersects it
with the circular spline's mesh in its assembly place (:func:`.deformed_interference.deformed_interference`).

What it can see is bounded by the tessellations. Each face lies within ``export.stl_linear`` of its
surface, so two surfaces in conjugate contact can show overlap slivers up to the two deflections
together. A piece counts as interference only when it is deeper than the tolerance plus that chord
bound, 2·``stl_linear``. The shallower pieces are reported, not counted. Below the chord bound, the
coned-rim check decides. This check catches what the rim cannot show: a part whose surfaces stray
from the section data (a fit, a loft, a placement), and the assembly a user opens clashing.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..analysis.assembly import mesh_period

__all__ = ["PartsCheck", "PartsCheckJob", "parts_check", "check_angles"]


@dataclass(frozen=True)
class PartsCheck:
    """The parts' intersection at every checked angle (mm, mm³, rad).

    Attributes
    ----------
    thetas : list of float
        Wave-generator angles over one mesh period.
    deepest : list of float
        Each angle's deepest piece (0 where the parts do not meet).
    pieces : list of dict
        Every piece deeper than the tolerance: ``theta_deg``, ``tooth``, ``flank``, ``z_mm`` (its axial extent
        from the flexspline's open end), ``depth_mm``, ``volume_mm3``.
    tolerance, chord_bound : float
        The interference tolerance and 2·``stl_linear``; a piece deeper than their sum is interference.
    """

    thetas: list
    deepest: list
    tolerance: float
    chord_bound: float
    pieces: list = field(default_factory=list)

    @property
    def gate(self) -> float:
        return self.tolerance + self.chord_bound

    @property
    def interference(self) -> bool:
        return any(p["depth_mm"] > self.gate for p in self.pieces)

    def to_json(self) -> dict:
        return {"angles": len(self.thetas), "tolerance_mm": self.tolerance, "chord_bound_mm": self.chord_bound,
                "gate_mm": self.gate, "max_depth_mm": float(max(self.deepest, default=0.0)),
                "interference": self.interference,
                "interfering_teeth": sorted({p["tooth"] for p in self.pieces if p["depth_mm"] > self.gate}),
                "deepest_by_angle_mm": [float(d) for d in self.deepest], "pieces": self.pieces}


def parts_check(solution, meshes: dict, placements: dict, angles: int, children: int = 0) -> PartsCheck:
    """Intersect the parts' meshes at ``angles`` wave-generator angles over one mesh period.

    Parameters
    ----------
    solution : hdgear.solution.Solution
    meshes : dict
        ``"flexspline"`` and ``"circular_spline"`` → (vertices, faces), part coordinates, mm: the
        triangulations their STLs are written from.
    placements : dict
        part name → (x, y, z, rotation about Z), as :func:`hdgear.dimensions.placements`.
    angles : int
    children : int
        Child processes to share the angles among (:class:`PartsCheckJob`); 0 checks them here.
    """
    job = PartsCheckJob(solution, meshes, placements, angles, children)
    try:
        return job.result()
    finally:
        job.close()


class PartsCheckJob:
    """:func:`parts_check` started now and collected by :meth:`result`, so that its caller (the solids
    process) writes its other files meanwhile.

    With ``children`` ≥ 1 the angles are split into that many runs of consecutive angles (at most one
    per angle), each checked in a child process (:class:`hdgear.child.ChildCall`: on Linux killed with
    its parent, everywhere by :meth:`close`); the runs are joined in order, so the result is the one a single
    process gives, piece for piece. With 0 nothing starts and :meth:`result` checks every angle here.
    """

    def __init__(self, solution, meshes: dict, placements: dict, angles: int, children: int = 0):
        self.args = (solution, {k: meshes[k] for k in ("flexspline", "circular_spline")}, placements, int(angles))
        runs = [r for r in np.array_split(np.arange(int(angles)), max(1, min(int(children), int(angles)))) if len(r)]
        self.runs = [[int(i) for i in r] for r in runs]
        self.calls = []
        if children >= 1:
            import pickle

            from ..child import ChildCall
            shared = pickle.dumps(self.args, protocol=pickle.HIGHEST_PROTOCOL)    # one copy for every child
            try:
                for run in self.runs:
                    self.calls.append(ChildCall("hdgear.mesh.parts_check:check_angles", run, shared=shared))
            except BaseException:
                self.close()
                raise

    def result(self) -> PartsCheck:
        if self.calls:
            done = [call.result() for call in self.calls]
        else:
            done = [check_angles(*self.args, run) for run in self.runs]
        solution = self.args[0]
        d = solution.design
        thetas = [t for part in done for t in part[0]]
        deepest = [v for part in done for v in part[1]]
        pieces = [p for part in done for p in part[2]]
        return PartsCheck(thetas, deepest, float(d.check.interference_tol), 2.0 * float(d.export.stl_linear), pieces)

    def close(self) -> None:
        """Kill every child still running (all of them first), then reap them."""
        from ..child import close_all
        calls, self.calls = self.calls, []
        close_all(calls)


def check_angles(solution, meshes: dict, placements: dict, angles: int, indices) -> tuple[list, list, list]:
    """(thetas, deepest, pieces) of :class:`PartsCheck` for the angles numbered ``indices`` of ``angles``."""
    from .deformed import DeformationField, axial_cuts, refine_axially
    from .deformed_interference import deformed_interference, placed_manifold
    d = solution.design
    field_ = DeformationField(solution)
    cs_z = float(placements["circular_spline"][2] - placements["flexspline"][2])
    # the same at every angle: the flexspline's mesh refined at the axial cuts, the circular spline's manifold
    flexspline = refine_axially(*meshes["flexspline"], axial_cuts(solution))
    circular_spline = placed_manifold(meshes["circular_spline"], cs_z)
    period = mesh_period(d.gear.z_circ)
    thetas = [float(t) for t in np.arange(int(angles)) * period / int(angles)]
    thetas = [thetas[i] for i in indices]
    tol = float(d.check.interference_tol)
    # each piece's depth on five sections across the face, its two ends among them (a coned cup's
    # penetration is deepest at a face end; a straight cup's hundred pieces measured every 0.25 mm
    # took 130 s)
    z_step = max(0.25, float(d.resolved_values()["flexspline"]["width"]) / 4.0)
    deepest, pieces = [], []
    for theta in thetas:
        found = deformed_interference(solution, flexspline, circular_spline, theta, field=field_, z_step=z_step,
                                      cuts=())
        deepest.append(max((p.depth for p in found), default=0.0))
        pieces += [{"theta_deg": float(np.degrees(theta)), "tooth": p.tooth, "flank": p.flank,
                    "z_mm": [p.z_min, p.z_max],
                    "depth_mm": p.depth, "volume_mm3": p.volume} for p in found if p.depth > tol]
    return thetas, deepest, pieces
