"""Coning relief: each transverse section of a cup's flexspline tooth cleared of what the circular spline sweeps there.

The circular spline is straight along the axis and conjugate to the design
section only (:mod:`hdgear.geometry.coning`). In a section at z the flexspline
runs at its own w0(z), and the circular spline's teeth, seen from the flexspline
tooth as it passes through the mesh, sweep a region that reaches into the tooth
(29 µm at the open end of the default cup). The relieved section is the tooth
minus that region grown by an allowance c(z):

* the placements: the tooth's frame in the frame of the circular-spline space it
  sits in, for every tooth near the toothed ring, at ``angles`` wave-generator
  angles over one mesh period (all teeth follow the same relative path, so these
  sample it every period/angles/Zr or so: 0.3 µm of relative motion on the default);
* d(P): the smallest signed distance of a tooth point P to the circular spline over
  the placements (positive in free space), from the exact-vertex polygons of
  :class:`~hdgear.analysis.clearance.ClearanceEngine`;
* each point of the tooth's boundary (its exact-vertex polygon in S1, every chord
  within the check's sag) moves inward along its normal by r(P) = c(z) − d(P)
  where that is positive, and d is evaluated again at the moved point until the
  moved boundary keeps c(z) from every placement to 1 nm (a few rounds: the normal
  offset is exact to first order only);
* c(z) = relief_clearance · |z − z_s| / (the larger distance from z_s to a face end):
  nothing at the design section, so the conjugate contact there stays, the full
  allowance at the farther face end.

The result is the boundary of every relieved section as the same points, in the
same order, as the unrelieved tooth (pieces by the tooth's arcs, so the CAD lofts
one surface per flank arc), and the relief removed at each point.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from ..errors import DesignError
from ..geometry.coning import Coning
from ..geometry.gears import flexspline_tooth_segments
from ..geometry.envelope import Envelope
from ..geometry.neutral import Kinematics
from ..geometry.tooth import tooth_form
from ..solution import Solution
from .assembly import Assembly, densify_arc, mesh_period

__all__ = ["RelievedSection", "Relief", "relief_of", "removed_thickness"]

#: Rounds of normal offset and re-evaluation; the residual is under a nanometre after two or three.
MAX_ROUNDS = 8
#: Stop when no point of the moved boundary is nearer the circular spline than c(z) by more than this, mm.
CONVERGED = 1e-6
#: Placements per mesh period (wave-generator angles) of the relief's swept region.
RELIEF_ANGLES = 32
#: Where the relief would cut the whole tip land away, this fraction of its half-width is kept.
MIN_TIP = 0.2
#: Points on each half of the tip land where the relief's new tip corner is first looked for.
TIP_GRID = 200
#: Chords of the arcs the relief reaches are this many times shorter than the check's (their sag a
#: REFINE² part of it).
REFINE = 3
#: The coarse pass of :meth:`_Swept.nearest` takes every STRIDE-th placement (in order of φ).
STRIDE = 8
#: Threads that make the relieved sections (at most one per usable core).
SECTION_THREADS = 2
#: Teeth whose outermost point is this far below the circular spline's tip circle (mm) are out of reach.
REACH_MARGIN = 0.05


@dataclass(frozen=True)
class RelievedSection:
    """One transverse section of the relieved flexspline tooth (S1 of the tooth, mm).

    Attributes
    ----------
    z : float
        Axial position, mm from the open end.
    w0_coef : float
        The section's radial deformation coefficient.
    allowance : float
        c(z), the clearance the relief leaves, mm.
    points : ndarray, shape (K, 2)
        The relieved boundary, left root corner C → right root corner C, point for point the
        unrelieved tooth's (:attr:`Relief.base`).
    relief : ndarray, shape (K,)
        How far each flank point moved along its normal, mm (0 where the tooth is kept, and on the
        tip land, whose points stay on its circle between the cut-back corners).
    clearance : float
        The smallest distance from the relieved boundary to the circular spline over the placements,
        mm (about c(z); negative only for a flank the relief did not reach).
    unrelieved_clearance : float
        The same for the unrelieved tooth (negative: the section interferes without relief).
    """

    z: float
    w0_coef: float
    allowance: float
    points: np.ndarray
    relief: np.ndarray
    clearance: float
    unrelieved_clearance: float
    base: np.ndarray = field(repr=False, compare=False, default=None)

    @property
    def depth(self) -> float:
        """The relief's thickness, mm: the diameter of the largest circle inside the removed material
        (between the unrelieved and the relieved boundary), the measure the 2D and 3D checks give an
        overlap's depth, so that the relief compares like with like with a ``coning = "none"``
        penetration. The normal offset :attr:`relief` can be larger where the swept region meets the
        flank obliquely."""
        if not self.relief.any():
            return 0.0
        return removed_thickness(self.base, self.points)

    @property
    def relieved_span(self) -> tuple[int, int] | None:
        """First and last point index with relief, or None."""
        k = np.nonzero(self.relief > 0.0)[0]
        return None if k.size == 0 else (int(k[0]), int(k[-1]))


class Relief:
    """The relieved tooth of a cup flexspline at ``zs`` (default: the design's relief sections).

    Parameters
    ----------
    solution : Solution
        The design (its circular spline is the one every section meets).
    zs : sequence of float, optional
        Sections, mm from the open end (default :meth:`Coning.sections` with
        ``[flexspline] relief_sections``).
    angles : int
        Wave-generator angles per mesh period of the placements.
    sag : float, optional
        Chord sag of the tooth polygon (default the check's: interference_tol / 20).
    """

    def __init__(self, solution: Solution, zs=None, angles: int = RELIEF_ANGLES, sag: float | None = None):
        from .check import check_sag                # local: check imports this module
        d = solution.design
        self.solution = solution
        self.coning = Coning.of(d)
        self.angles = int(angles)
        self.sag = check_sag(d) if sag is None else float(sag)
        self.clearance = float(d.relief_clearance)
        self.zs = np.asarray(self.coning.sections(d.flexspline.relief_sections, "flexspline.relief_sections") if zs is None else zs, float)
        self.mesh_gap = float(d.check.mesh_gap)
        self._sections = None

    # ------------------------------------------------------------------ the unrelieved tooth
    @cached_property
    def _layout(self) -> tuple[np.ndarray, list[tuple[int, int, str]]]:
        """The unrelieved tooth's points and pieces: the check's polygon, every vertex exact, with the
        chords of every arc that the relief reaches REFINE times shorter.

        A relieved flank follows the path of the circular spline's tooth tip across the tooth, which
        curves more tightly than the tooth's arcs (0.25 mm radius on a module-1 tooth): at the check's
        chord lengths its polygon would cut into that path by up to 0.3 µm. Which arcs are reached is
        found on the check's polygon at the face end farther from the design section."""
        plain = self._outline(frozenset())
        c = self.coning
        far = max(self.zs, key=lambda z: abs(z - c.design_z))
        if far == c.design_z:
            return plain
        trial = self._section(float(far), *plain)
        reached = frozenset(i for i, (a, b, _) in enumerate(plain[1]) if trial.relief[a:b + 1].any())
        return self._outline(reached) if reached else plain

    def _outline(self, refine: frozenset) -> tuple[np.ndarray, list[tuple[int, int, str]]]:
        segs = flexspline_tooth_segments(self.solution.tooth, self.solution.kinematics.r_m, 9)
        parts, pieces, k = [], [], 0
        for i, seg in enumerate(segs):
            P = densify_arc(seg, self.sag / REFINE ** 2 if i in refine else self.sag)
            parts.append(P[:-1])
            pieces.append((k, k + len(P) - 1, seg.label))
            k += len(P) - 1
        return np.concatenate(parts + [segs[-1].points[-1:]]), pieces

    @property
    def base(self) -> np.ndarray:
        """The unrelieved tooth boundary in S1 (K, 2), left root corner C to right root corner C."""
        return self._layout[0]

    @property
    def pieces(self) -> list[tuple[int, int, str]]:
        """(first, last, label) point index of each arc of the tooth in :attr:`base`, in order."""
        return self._layout[1]

    @property
    def normals(self) -> np.ndarray:
        """Outward unit normals of :attr:`base` (see :func:`_normals`)."""
        return self._geometry(*self._layout)[0]

    @property
    def tip_span(self) -> tuple[int, int]:
        """Point indices of the corners A (the tip land's ends) in :attr:`base`."""
        return self._geometry(*self._layout)[1]

    def _geometry(self, P, pieces):
        """(normals, tip span, tip circle) of a tooth polygon and its pieces.

        Normals are outward (left of travel): the mean of both sides where two flank arcs meet
        (tangent there), the flank's own at a tip corner A (the tip land is not offset). The tip
        circle is the tip land's: about the undeformed gear centre."""
        key = (id(P), len(P))
        cached = getattr(self, "_geometry_cache", None)    # one attribute: the sections' threads share it
        if cached is not None and cached[0] == key:
            return cached[1]
        N = np.zeros_like(P)
        for a, b, label in pieces:
            if label == "tip-land":
                continue
            t = np.gradient(P[a:b + 1], axis=0)
            n = np.stack([-t[:, 1], t[:, 0]], -1)
            N[a:b + 1] += n / np.linalg.norm(n, axis=1)[:, None]
        a, b, _ = next(p for p in pieces if p[2] == "tip-land")
        centre = np.array([0.0, -self.solution.kinematics.r_m])
        N[a + 1:b] = P[a + 1:b] - centre           # not used: the tip land stays on its circle
        N = N / np.linalg.norm(N, axis=1)[:, None]
        value = (N, (a, b), (centre, float(np.linalg.norm(P[a] - centre))))
        self._geometry_cache = (key, value)
        return value

    def allowance(self, z: float) -> float:
        """c(z): 0 at the design section, relief_clearance at the face end farther from it."""
        c = self.coning
        far = max(c.design_z, c.width - c.design_z)
        return 0.0 if far <= 0.0 else self.clearance * abs(z - c.design_z) / far

    # ------------------------------------------------------------------ sections
    @property
    def sections(self) -> list[RelievedSection]:
        """The relieved sections at :attr:`zs`, made on first use, two at a time on threads.

        Each section is independent of the others and much of its time is spent in numpy and shapely
        with the GIL released, so two threads make the five of the default cup in 0.6 of the time one
        takes, with the same numbers; the relief is on the check's critical path (its 3D workers wait
        for it). The layout and the tooth's normals, which every section reads, are made first.
        A failure is raised for the first section, in order of z, that fails, as one at a time would.

        Not a ``cached_property``: on Python 3.11 its lock is shared by every instance, and a first
        use reached from inside another cached property that the threads also need would wait on
        itself. The threads are :func:`hdgear.child.thread_map`'s, whose wait lets Ctrl-C through (a
        section already running then finishes first, under a second)."""
        if self._sections is None:
            self._sections = self._make_sections()
        return self._sections

    def _make_sections(self) -> list[RelievedSection]:
        from ..child import thread_map, usable_cores
        self._geometry(*self._layout)
        return thread_map(lambda z: self.section(float(z)), self.zs, min(SECTION_THREADS, usable_cores()),
                          name="hdgear-relief")

    def tooth_at(self, z: float) -> tuple[np.ndarray, tuple[float, float]]:
        """The relieved tooth at any ``z`` on the face (K, 2) in S1, and (its relief thickness, the
        allowance c(z)), mm.

        Between the relief's sections each point moves on the straight line between its positions in
        the two neighbouring sections (the flank surfaces are ruled between sections). The relief a
        point needs grows like max(0, f(z)) with f nearly linear in z: a convex function, which the
        chord between two sections never undercuts, whereas a smooth cubic through the sections
        (tried: PCHIP) fell 0.8 µm short of it where the relieved zone's edge moves along the flank.
        """
        for sec in self.sections:
            if sec.z == z:
                return sec.points, (sec.depth, sec.allowance)
        if len(self.zs) < 2 or not self.zs[0] <= z <= self.zs[-1]:
            raise ValueError(f"z = {z} mm lies off the relieved face [{self.zs[0]}, {self.zs[-1]}]")
        k = int(np.searchsorted(self.zs, z)) - 1
        u = (z - self.zs[k]) / (self.zs[k + 1] - self.zs[k])
        P = (1.0 - u) * self.sections[k].points + u * self.sections[k + 1].points
        return P, (removed_thickness(self.base, P), self.allowance(z))

    def section(self, z: float) -> RelievedSection:
        """The relieved tooth at ``z``.

        The flank points (the corners A included, the root corners C not: the root land is the wall,
        which is not relieved) move along their normals; where a corner A moves, the relieved flank
        is carried on along its tangent to the tip circle, and that point is the new corner, the tip
        land's points spread evenly between the two corners on the circle. The last round measures
        every point at every placement.
        """
        return self._section(z, *self._layout)

    def _section(self, z: float, P0: np.ndarray, pieces) -> RelievedSection:
        sol_z = section_solution(self.solution, self.coning, z)
        c = self.allowance(z)
        w = float(self.coning.w0_coef_at(z))
        N, (a, b), circle = self._geometry(P0, pieces)
        movable = np.ones(len(P0), bool)
        movable[[0, -1]] = False                   # the root corners C
        movable[a + 1:b] = False                   # the tip land's interior: placed on its circle
        sw = _Swept(self, sol_z, P0, pieces)
        d0 = sw.nearest(P0)
        r = np.where(movable, np.maximum(0.0, c - d0), 0.0)
        if z == self.coning.design_z or not r.any():
            return RelievedSection(z, w, c, P0.copy(), np.zeros(len(P0)), float(d0.min()), float(d0.min()), P0)
        ends = self._tip_ends(sw, circle, P0[a], P0[b], c)
        for _ in range(MAX_ROUNDS):
            P = self._relieved(P0, N, (a, b), circle, r, ends)
            short = c - sw.nearest(P)
            if short.max() <= CONVERGED:
                break
            r = np.where(movable & (short > 0.0), r + short, r)
        P = self._relieved(P0, N, (a, b), circle, r, ends)
        import shapely
        if not shapely.is_simple(shapely.linestrings(P)):
            raise DesignError("flexspline.coning", self.solution.design.coning,
                              f"the coning relief of the section z = {z:g} mm cuts the flexspline tooth through: "
                              "the circular spline's teeth sweep across it there (set flexspline.design_section "
                              "= \"middle\", a longer cup_length, or coning = \"none\" to see the interference)")
        final = sw.smallest(P)                  # every placement, not only the nearest ones: the check
        return RelievedSection(z, w, c, P, r, final, float(d0.min()), P0)

    def _tip_ends(self, sw, circle, A_left, A_right, c: float) -> tuple[float | None, float | None]:
        """Angles on the tip circle where the tip land, followed from the tooth's axis out to each corner
        A, first comes nearer the swept circular spline than ``c`` (None: it never does, the corner
        stays). Found on a grid, then by bisection to 1 nm."""
        centre, radius = circle
        axis = np.pi / 2.0
        out = []
        for A in (A_left, A_right):
            corner = float(np.arctan2(A[1] - centre[1], A[0] - centre[0]))
            t = np.linspace(axis, corner, TIP_GRID)
            on = lambda tt: centre + radius * np.stack([np.cos(tt), np.sin(tt)], -1)   # noqa: E731
            d = sw.nearest(on(t))
            bad = np.nonzero(d < c)[0]
            if bad.size == 0:
                out.append(None)
                continue
            if bad[0] == 0:
                # the swept circular spline covers the whole tip land: keep a stub of it (the relief
                # cannot clear this section; its check reports what is left as interference)
                out.append(float(axis + MIN_TIP * (corner - axis)))
                continue
            lo, hi = t[bad[0] - 1], t[bad[0]]                    # clear, short
            while abs(hi - lo) * radius > 1e-6:
                mid = 0.5 * (lo + hi)
                if sw.nearest(on(np.array([mid])))[0] < c:
                    hi = mid
                else:
                    lo = mid
            out.append(float(lo))
        return out[0], out[1]

    def _relieved(self, P0, N, span, circle, r: np.ndarray, ends) -> np.ndarray:
        """The boundary with the flank points moved by ``r``; the tip land's interior points spread
        evenly on its circle between its new ends ``ends`` (angles; None keeps a corner A), which become
        vertices of their own next to the moved corners."""
        P = P0 - r[:, None] * N
        a, b = span
        centre, radius = circle
        n = b - a - 1                                   # interior points of the tip land
        left = ends[0] if ends[0] is not None else float(np.arctan2(P0[a, 1] - centre[1], P0[a, 0] - centre[0]))
        right = ends[1] if ends[1] is not None else float(np.arctan2(P0[b, 1] - centre[1], P0[b, 0] - centre[0]))
        keep_l, keep_r = ends[0] is not None, ends[1] is not None
        t = np.linspace(left, right, n + (not keep_l) + (not keep_r))
        t = t[(0 if keep_l else 1): len(t) - (0 if keep_r else 1)]
        P[a + 1:b] = centre + radius * np.stack([np.cos(t), np.sin(t)], -1)
        return P


class _Swept:
    """The placements of one section and the signed distance of tooth points (S1) to the circular spline
    at them.

    A placement is a tooth's frame in the frame of the circular-spline space it sits in. It depends on
    the tooth's polar angle φ from the major axis alone, and is the same at φ and φ + π (the neutral
    curve is two-lobed and Zc − Zr even), so the teeth of one lobe over one mesh period sample the whole
    relative path; they are kept in order of φ.
    """

    def __init__(self, relief: Relief, sol_z: Solution, base: np.ndarray, pieces):
        from .clearance import ClearanceEngine
        asm = Assembly(sol_z, relief.solution, sag=relief.sag)
        self.engine = ClearanceEngine(asm, relief.mesh_gap)
        #: Distances beyond this (mm) are lower bounds (:meth:`_at`).
        self.bound = max(REACH_MARGIN, 4.0 * float(relief.solution.design.relief_clearance))
        Os, ns, phis = [], [], []
        r_reach = asm.r_add - REACH_MARGIN
        h_tip = float(base[:, 1].max())
        for theta in np.arange(relief.angles) * mesh_period(asm.z_circ) / relief.angles:
            O, n, phi = sol_z.tooth_frames(float(theta))
            space = np.rint((theta + phi) / asm.pitch_circ).astype(int) % asm.z_circ
            keep = (np.einsum("ij,ij->i", O, n) + h_tip > r_reach) & (phi >= -np.pi / 2) & (phi < np.pi / 2)
            alpha = space[keep] * asm.pitch_circ
            ca, sa = np.cos(alpha), np.sin(alpha)
            rot = lambda v: np.stack([ca * v[:, 0] + sa * v[:, 1], -sa * v[:, 0] + ca * v[:, 1]], -1)  # noqa: E731
            Os.append(rot(O[keep]))
            ns.append(rot(n[keep]))
            phis.append(phi[keep])
        order = np.argsort(np.concatenate(phis))
        self.O = np.concatenate(Os)[order]
        self.n = np.concatenate(ns)[order]

    @staticmethod
    def _placed(O, n, P) -> np.ndarray:
        """The tooth points P placed at the placements (O, n), broadcast together: (..., 2)."""
        t = np.stack([-n[..., 1], n[..., 0]], -1)
        return O + P[..., 0, None] * t + P[..., 1, None] * n

    def _at(self, O, n, P) -> np.ndarray:
        """Signed distance of the tooth points P at the placements (O, n); beyond :attr:`bound` a lower
        bound (:meth:`ClearanceEngine.signed_distance_near`): the relief and its clearances need exact
        values only below the allowance, far under the bound."""
        G = self._placed(O, n, P).reshape(-1, 2)
        return self.engine.signed_distance_near(G, self.bound).reshape(np.broadcast_shapes(O.shape, P.shape)[:-1])

    def all(self, P: np.ndarray, k: np.ndarray | None = None) -> np.ndarray:
        """Signed distance of every point at every placement (or at placements ``k``), (placements, points)."""
        k = np.arange(len(self.O)) if k is None else k
        out = np.empty((len(k), len(P)))
        step = max(1, 200_000 // max(1, len(P)))
        for a in range(0, len(k), step):
            kk = k[a:a + step]
            out[a:a + step] = self._at(self.O[kk, None, :], self.n[kk, None, :], P[None])
        return out

    def _frames(self, k: np.ndarray, P: np.ndarray) -> np.ndarray:
        """The tooth points P (K, 2) placed at placements ``k`` (any shape): shape k.shape + (K, 2)."""
        return self._placed(self.O[k][..., None, :], self.n[k][..., None, :], P)

    def _measured(self, G: np.ndarray, need: np.ndarray, lower: np.ndarray) -> np.ndarray:
        """The signed distances of the placed points G where ``need``, their lower bounds elsewhere."""
        out = lower.copy()
        out[need] = self.engine.signed_distance_near(G[need], self.bound)
        return out

    def smallest(self, P: np.ndarray) -> float:
        """The smallest signed distance of any point at any placement: ``all(P).min()``, the same number,
        with the nearest-vertex search done only where it can matter. Every pair's cheap bounds
        (:meth:`ClearanceEngine.bounds_near`) come first; the pair with the smallest upper bound is
        measured, and its distance m bounds the answer from above; then only the pairs whose lower
        bound is at most m are measured (a few per cent of them: the others' distances, and the values
        :meth:`all` gives them, lie above m)."""
        if len(self.O) == 0:
            return float("inf")
        G = self._frames(np.arange(len(self.O)), P).reshape(-1, 2)
        lower, upper = self.engine.bounds_near(G, self.bound)
        m = float(self.engine.signed_distance_near(G[[int(np.argmin(upper))]], self.bound)[0])
        return float(min(m, self._measured(G, lower <= m, lower).min()))

    def nearest(self, P: np.ndarray) -> np.ndarray:
        """Each point's smallest signed distance over the placements, (points,): every STRIDE-th placement
        first, then every placement next to each point's three best of those.

        The same numbers as measuring every one of those pairs, with fewer measured: in the coarse
        pass a pair whose lower bound (:meth:`ClearanceEngine.bounds_near`) exceeds the point's third
        smallest upper bound cannot be one of its three best, and in the fine pass a pair whose lower
        bound exceeds the point's best so far cannot lower it; neither is measured."""
        if len(self.O) == 0:
            return np.full(len(P), np.inf)
        coarse = np.arange(0, len(self.O), STRIDE)
        G = self._frames(coarse, P)                                               # (coarse, points, 2)
        lower, upper = (b.reshape(G.shape[:2]) for b in self.engine.bounds_near(G.reshape(-1, 2), self.bound))
        third = np.partition(upper, 2, axis=0)[2] if len(coarse) > 2 else np.full(len(P), np.inf)
        D = self._measured(G, lower <= third, lower)
        best = coarse[np.argsort(D, axis=0)[:3]]                                  # (3, points)
        near = (best[:, None, :] + np.arange(-STRIDE, STRIDE + 1)[None, :, None]).reshape(-1, len(P))
        near = np.clip(near, 0, len(self.O) - 1)
        so_far = D.min(axis=0)
        G = self._placed(self.O[near], self.n[near], P)                          # (near, points, 2)
        lower, _ = (b.reshape(G.shape[:2]) for b in self.engine.bounds_near(G.reshape(-1, 2), self.bound))
        return np.minimum(so_far, self._measured(G, lower <= so_far[None], lower).min(axis=0))


def section_solution(solution: Solution, coning: Coning, z: float) -> Solution:
    """The drive as the section at ``z`` sees it: the flexspline's tooth and kinematics at the section's
    w0, the design's circular spline (it is straight along the axis: the same in every section).

    The design section (and every section of a ring) is ``solution`` itself. The envelope is the
    section's own (what a circular spline conjugate there would be made from); the conjugate domain
    and the flank are the design's.
    """
    dz = coning.section_design(solution.design, z)
    if dz is solution.design:
        return solution

    def make() -> Solution:
        tooth = tooth_form(dz)
        kin = Kinematics(dz)
        return Solution(dz, tooth, kin, Envelope(tooth, kin), solution.domain, solution.flank)
    return solution.shared(("section", float(dz.wave.w0_coef)), make)


def relief_of(solution: Solution) -> Relief | None:
    """The design's relief (computed once per solution), or None where it has none (a ring, coning none)."""
    d = solution.design
    if d.flexspline.type != "cup" or d.coning != "relief":
        return None
    # a bore that crosses itself is no circular spline to relieve against: refused here, exit 3, as the
    # check refuses it (measured against such a bore the relief would fail in its own way)
    from .interference2d import check_circular_spline
    check_circular_spline(solution)
    return solution.shared("relief", lambda: Relief(solution))


def removed_thickness(base: np.ndarray, relieved: np.ndarray) -> float:
    """The thickness of the material between a tooth boundary ``base`` and its relieved form (both
    (K, 2), point for point, sharing the root corners), mm: the diameter of the largest circle inside
    any piece of the region between them, to 1 nm (0 where they coincide)."""
    import shapely
    if np.abs(relieved - base).max() <= 1e-9:
        return 0.0
    region = shapely.make_valid(shapely.Polygon(np.r_[base, relieved[::-1]]))
    parts = [g for g in shapely.get_parts(shapely.get_parts(region)) if g.geom_type == "Polygon" and g.area > 0.0]
    return float(max((2.0 * shapely.length(shapely.maximum_inscribed_circle(g, 1e-6)) for g in parts),
                     default=0.0))

