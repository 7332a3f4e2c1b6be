"""Per-tooth clearance, backlash and teeth in mesh at one wave-generator angle.

Signed clearance (mm; negative is penetration) is the smallest gap between a
flexspline feature and the circular spline, measured both ways so that corners
on either side are exact:

* circular-spline points → the rigid flexspline tooth, in the tooth's own frame
  S1, where its boundary is five exact circular arcs (left concave, left
  convex, tip land, right convex, right concave) and the corners A and C: the
  distance to an arc is closed-form, so only the circular spline is sampled
  (every vertex exactly on its curve, chords limited by the sag);
* the flexspline's corners A and C and its root lands → the circular-spline
  polyline (a KD-tree over the window of three tooth spaces, refined on the two
  segments next to the nearest vertex, signed by the side);
* the circular spline's tooth-tip corners → the root lands' polylines (a corner
  facing a land between two of its points is nearer than either).

``left`` and ``right`` are the flanks facing clockwise and counter-clockwise
(the right flank is the one on the tooth's +X1 side, eq. 1); ``tip`` is the tip
land against the circular spline's root, ``root`` the root land after the tooth
against the circular spline's tooth tips.

Each circular-spline point goes to the tooth feature nearest to it, and that
feature's side: an arc counts only inside its sector and the corners cover the
rest, so the nearest feature's distance is the exact distance to the tooth's
boundary and its sign is right. The root corners C stay candidates beyond the
tooth (where the point is outside it): without them the sector of the far flank's
concave arc, which reaches through the tooth and out past C, gave its large
negative value to points beside the tooth (-2650 µm on teeth in contact, issue
14). A point nearest the tip land but off the root goes to the flank on its side
of the tooth's axis; where the circular spline crosses the axis the crossing
point is taken on both sides, so that neither side's minimum depends on the
sampling. The window gives the circular spline's root lands (exact arcs) a point
every 10 µm.

Circumferential backlash is the rotation about the gear axis that closes the
gap: for a flexspline point at radius r and angle ψ from its space's axis the
circular spline's flank is at ±ψ_cs(r) (the flank is a function of r by
construction), so the tooth can turn ψ_cs(r) − ψ counter-clockwise and ψ + ψ_cs(r)
clockwise; the smallest over the tooth's boundary is its play each way. The
boundary is the polygon's vertices, refined on the exact arcs next to the best
ones, and the exact points where its arcs cross the circular spline's tip circle
(where the circular spline's tip corner meets a tooth that barely reaches into
the ring). It is given as arc length on the circular spline's pitch circle
(m·Zc/2), summed over both directions, and is undefined (NaN) for a tooth that
does not reach into the circular spline's toothed ring (tip below the circular
spline's tip circle).

``tests/test_clearance_independent.py`` holds every tooth's numbers against an
independent computation with shapely in the gear frame.

A tooth pair is **in mesh** where the flexspline tooth reaches radially past the
circular spline's tip circle and the gap on at least one of its flanks is below
``mesh_gap`` (``design.check.mesh_gap``, default 0.01 mm).
"""

from __future__ import annotations

import threading
from dataclasses import dataclass
from functools import cached_property
from typing import TYPE_CHECKING

import numpy as np

from ..geometry.tooth import is_convex
from .assembly import Assembly, AssembledState

if TYPE_CHECKING:
    from scipy.spatial import cKDTree

#: Spacing of the grid of exact distances that gives :meth:`ClearanceEngine.signed_distance_near` its
#: lower bounds, mm (a point's bound is at most the step/√2 below its distance), unless that makes more than
#: GRID_NODES nodes: then the step grows so that it does not (the grid's area grows with the module squared).
GRID_STEP = 0.01
GRID_NODES = 40_000
#: mm: :meth:`ClearanceEngine.bounds_near` widens a searched point's bounds by this, for round-off.
BOUND_SLACK = 1e-12

__all__ = ["ToothClearance", "ClearanceEngine"]


@dataclass(frozen=True)
class ToothClearance:
    """Every tooth's numbers at one angle; arrays of shape (Zr,), mm unless stated.

    Attributes
    ----------
    theta : float
        Wave-generator angle, rad.
    phi : ndarray
        Each tooth's polar angle from the major axis, rad.
    left, right, tip, root : ndarray
        Signed clearances of the left flank, right flank, tip land and following root land.
    play_ccw, play_cw : ndarray
        Rotation each way about the axis before contact, rad (NaN: not in the toothed ring).
    backlash : ndarray
        Circumferential backlash (play_ccw + play_cw) × the circular spline's pitch radius.
    depth : ndarray
        Radial engagement: the tooth's outermost radius minus the circular spline's tip radius.
    engaged : ndarray of bool
        In mesh by the rule in the module docstring.
    """

    theta: float
    phi: np.ndarray
    left: np.ndarray
    right: np.ndarray
    tip: np.ndarray
    root: np.ndarray
    play_ccw: np.ndarray
    play_cw: np.ndarray
    backlash: np.ndarray
    depth: np.ndarray
    engaged: np.ndarray

    @property
    def minimum(self) -> np.ndarray:
        """Each tooth's smallest clearance over flanks, tip and root land."""
        return np.minimum.reduce([self.left, self.right, self.tip, self.root])

    @property
    def flank(self) -> np.ndarray:
        return np.minimum(self.left, self.right)

    def doubled(self, phi: np.ndarray) -> "ToothClearance":
        """The numbers of the first half of the teeth repeated for the second (a half-turn symmetric
        state), with the whole ring's polar angles ``phi``."""
        rep = lambda a: np.concatenate([a, a])          # noqa: E731
        return ToothClearance(theta=self.theta, phi=phi, left=rep(self.left), right=rep(self.right),
                              tip=rep(self.tip), root=rep(self.root), play_ccw=rep(self.play_ccw),
                              play_cw=rep(self.play_cw), backlash=rep(self.backlash), depth=rep(self.depth),
                              engaged=rep(self.engaged))


#: The distance grids made in this process, by window (:meth:`ClearanceEngine._grid`), the oldest dropped first.
_GRIDS: dict = {}
_GRIDS_LOCK = threading.Lock()
_GRIDS_KEPT = 4


class ClearanceEngine:
    """Clearances of an :class:`Assembly`, vectorised over all teeth of a state."""

    def __init__(self, assembly: Assembly, mesh_gap: float):
        self.asm = assembly
        self.mesh_gap = float(mesh_gap)
        tooth = assembly.fs.tooth
        flank = tooth.flank_arcs()         # A → C, exact arcs or the form's fitted ones
        r_c = assembly.kin.r_m
        A = tooth.A
        r_tip = float(np.hypot(A[0], A[1] + r_c))
        half = float(np.arctan2(A[0], A[1] + r_c))
        # (centre x, centre y, radius, start angle, sweep, +1 material inside / −1 outside, side)
        # side: 0 left flank, 1 tip, 2 right flank; for the double arc: left concave, left convex,
        # tip land, right convex, right concave
        sweep = [a.high - a.low for a in flank]
        inside = [1.0 if is_convex(a) else -1.0 for a in flank]
        self.arcs = np.array(
            [(-a.center[0], a.center[1], a.radius, np.pi - a.high, w, sgn, 0)
             for a, w, sgn in zip(flank[::-1], sweep[::-1], inside[::-1])]
            + [(0.0, -r_c, r_tip, np.pi / 2 - half, 2 * half, 1.0, 1)]
            + [(a.center[0], a.center[1], a.radius, a.low, w, sgn, 2) for a, w, sgn in zip(flank, sweep, inside)])
        C = tooth.C
        self.corners = np.array([[-C[0], C[1]], [-A[0], A[1]], [A[0], A[1]], [C[0], C[1]]])
        self.corner_side = np.array([0, 0, 2, 2])
        self.corner_is_C = np.array([True, False, False, True])
        self.y_root = tooth.y_root
        W, on_root = assembly.cs_window
        self.window = W
        self.on_root = on_root
        self.r_pitch_circ = assembly.cs.design.gear.module * assembly.z_circ / 2.0

    # ------------------------------------------------------------------ window
    @cached_property
    def _polyline(self) -> np.ndarray:
        """The window's polyline with its chords split evenly to at most 5 µm (the same curve), so that
        the segment nearest a point always ends at one of the point's nearest vertices."""
        W = self.window
        d = np.diff(W, axis=0)
        n = np.maximum(1, np.ceil(np.linalg.norm(d, axis=1) / 5e-3).astype(int))
        u = [np.arange(k) / k for k in n]
        pts = np.concatenate([W[i] + np.outer(u[i], d[i]) for i in range(len(d))] + [W[-1:]])
        return pts

    @cached_property
    def _tree(self) -> cKDTree:
        from scipy.spatial import cKDTree     # here: the 3D check's workers import this module, never use it
        return cKDTree(self._polyline)

    @cached_property
    def _segments(self):
        W = self._polyline
        d = np.diff(W, axis=0)
        L = np.linalg.norm(d, axis=1)
        nrm = np.stack([-d[:, 1], d[:, 0]], -1) / L[:, None]      # left of travel: the bore (free)
        return d, L, nrm

    def signed_distance_to_cs(self, P: np.ndarray) -> np.ndarray:
        """Signed distance of points (gear frame of space 0) to the circular spline's bore, (n,).

        Positive in the bore (free space), negative inside the circular spline. The candidates are the
        two segments at each of the point's four nearest vertices, measured together as (n, 8) arrays
        (one pass over memory instead of eight); the first nearest wins a tie.
        """
        if len(P) == 0:
            return np.zeros(0)
        W = self._polyline
        d, L, nrm = self._segments
        last = len(W) - 2
        _, near = self._tree.query(P, k=4)
        seg = np.clip(np.stack([near - 1, near], axis=2).reshape(len(P), -1), 0, last)
        Px, Py = P[:, :1], P[:, 1:]
        vx, vy = Px - W[seg, 0], Py - W[seg, 1]
        dx, dy = d[seg, 0], d[seg, 1]
        u = (vx * dx + vy * dy) / (L[seg] ** 2)
        uc = np.clip(u, 0.0, 1.0)
        ex, ey = Px - (W[seg, 0] + uc * dx), Py - (W[seg, 1] + uc * dy)      # from the foot to the point
        dist = np.sqrt(ex * ex + ey * ey)
        dist[np.isnan(dist)] = np.inf          # a segment of no length never wins (as in a strict < search)
        s = vx * nrm[seg, 0] + vy * nrm[seg, 1]
        # at a shared vertex use the two normals' bisector (the pseudo-normal)
        at_vertex = (u <= 0.0) | (u >= 1.0)
        if at_vertex.any():
            other = np.clip(np.where(u <= 0.0, seg - 1, seg + 1), 0, last)
            s = np.where(at_vertex, ex * (nrm[seg, 0] + nrm[other, 0]) + ey * (nrm[seg, 1] + nrm[other, 1]), s)
        rows = np.arange(len(P))
        k = np.argmin(dist, axis=1)
        best = dist[rows, k]
        return np.where(s[rows, k] < 0.0, -best, best)

    def signed_distance_near(self, P: np.ndarray, bound: float) -> np.ndarray:
        """:meth:`signed_distance_to_cs` for the points less than ``bound`` inside the circular spline's
        tip circle (or outside it); for the others their depth inside that circle less the sag (the
        polygon's chords dip by it), a lower bound on their distance above ``bound``: the circular
        spline has no material inside its tip circle."""
        out, near, g, r, inside = self._cheap_bounds(P, bound)
        if g is None:
            return out
        # a point whose grid bound is above ``bound`` needs no search (about half of them)
        lower = g - r
        skip = inside & (lower > bound)
        value = lower.copy()
        value[~skip] = self.signed_distance_to_cs(P[near][~skip])
        out[near] = value
        return out

    def _cheap_bounds(self, P: np.ndarray, bound: float):
        """What :meth:`signed_distance_near` ``(P, bound)`` knows before any search: (every point's depth
        inside the tip circle less the sag, a fresh array; the mask ``near`` of the points less than
        ``bound`` deep; for those, the distance at the nearest grid node, the step from it to the point,
        and whether the point lies on the grid), the last three None when no point is near. The grid
        holds exact distances, and the signed distance changes by no more than the step from a node to
        the point (it is 1-Lipschitz): the node's distance less the step is a lower bound, plus it an
        upper one."""
        below = self.asm.r_add - np.hypot(P[:, 0], P[:, 1]) - self.asm.sag
        near = below < bound
        Q = P[near]
        if len(Q) == 0:
            return below, near, None, None, None
        lo, step, shape, grid = self._grid
        ij = np.rint((Q - lo) / step).astype(int)
        inside = (ij >= 0).all(axis=1) & (ij < shape).all(axis=1)
        ij = np.clip(ij, 0, shape - 1)
        e = Q - (lo + ij * step)
        g = grid[ij[:, 0], ij[:, 1]]
        r = np.sqrt(e[:, 0] * e[:, 0] + e[:, 1] * e[:, 1])
        return below, near, g, r, inside

    def bounds_near(self, P: np.ndarray, bound: float) -> tuple[np.ndarray, np.ndarray]:
        """(lower, upper): bounds, per point, of what :meth:`signed_distance_near` ``(P, bound)`` returns,
        from its cheap parts alone (no nearest-vertex search). Where it returns a bound itself (a point
        deep inside the tip circle, or one the grid puts beyond ``bound``) both are that value; a point
        it searches gets the grid's bounds; a point off the grid gets (−inf, inf). A search for the
        smallest distance under some v can skip the points whose lower bound exceeds v."""
        lower, near, g, r, inside = self._cheap_bounds(P, bound)
        upper = lower.copy()
        if g is None:
            return lower, upper
        g_lo, g_hi = g - r, g + r
        # a searched point's distance lies within the step of its node's, but both are rounded: the
        # bounds of a searched point are widened by BOUND_SLACK (a measured pair has come 8e-16 under
        # the unwidened lower bound); a bound returned as the value is that value, bit for bit
        skip = g_lo > bound
        lower[near] = np.where(inside, np.where(skip, g_lo, g_lo - BOUND_SLACK), -np.inf)
        upper[near] = np.where(inside, np.where(skip, g_lo, g_hi + BOUND_SLACK), np.inf)
        return lower, upper

    @cached_property
    def _grid(self) -> tuple[np.ndarray, float, np.ndarray, np.ndarray]:
        """:meth:`_make_grid`, kept per window: every section of a check, the relief's engines and the design
        section share one circular spline, so its grid is made once (keyed by the window's bytes, the pitch
        and the tip radius; the values are the ones a fresh engine computes)."""
        import hashlib
        key = (hashlib.blake2b(np.ascontiguousarray(self.window).tobytes(), digest_size=16).digest(),
               self.window.shape, float(self.asm.pitch_circ), float(self.asm.r_add))
        grid = _GRIDS.get(key)
        if grid is None:
            grid = self._make_grid()
            for a in grid:
                if isinstance(a, np.ndarray):
                    a.flags.writeable = False              # shared by every engine of this window
            with _GRIDS_LOCK:                               # the relief's sections run on threads
                if key not in _GRIDS and len(_GRIDS) >= _GRIDS_KEPT:
                    _GRIDS.pop(next(iter(_GRIDS)))
                grid = _GRIDS.setdefault(key, grid)
        return grid

    def _make_grid(self) -> tuple[np.ndarray, float, np.ndarray, np.ndarray]:
        """(corner, step, shape, signed distances) of a grid over space 0 and its two tooth sides: the
        window within a pitch of +X, with a margin of 0.1 mm or a quarter pitch, the smaller. The window
        runs on half a space past that pitch each way, so no point of the grid is nearest one of its open
        ends, where the distance's sign would jump. The step is GRID_STEP, or larger to keep the grid
        within GRID_NODES nodes. The nodes' distances are :meth:`signed_distance_to_cs`'s (its four nearest
        vertices, as every other point gets)."""
        W = self.window
        W = W[np.abs(np.arctan2(W[:, 1], W[:, 0])) <= self.asm.pitch_circ]
        pad = min(0.1, 0.25 * self.asm.pitch_circ * self.asm.r_add)
        lo, hi = W.min(axis=0) - pad, W.max(axis=0) + pad
        step = max(GRID_STEP, float(np.sqrt(np.prod(hi - lo) / GRID_NODES)))
        shape = np.ceil((hi - lo) / step).astype(int) + 1
        axes = [lo[k] + step * np.arange(shape[k]) for k in range(2)]
        nodes = np.stack(np.meshgrid(*axes, indexing="ij"), -1).reshape(-1, 2)
        return lo, step, shape, self.signed_distance_to_cs(nodes).reshape(shape)

    # ------------------------------------------------------------------ one state
    def evaluate(self, state: AssembledState) -> ToothClearance:
        """Every tooth's numbers at ``state``; a state symmetric under a half turn (see
        :func:`~hdgear.analysis.check.half_turn_symmetric`) is evaluated on its first half of the
        teeth and the second half given the same numbers."""
        from .check import half_turn_symmetric
        if half_turn_symmetric(state):
            return self._evaluate(state.half()).doubled(state.phi)
        return self._evaluate(state)

    def _evaluate(self, state: AssembledState) -> ToothClearance:
        asm = self.asm
        z = len(state.origin)
        alpha = state.space * asm.pitch_circ
        ca, sa = np.cos(alpha), np.sin(alpha)
        # every tooth's points into the frame of its space: rotate by −α, (Zr, ..., 2)
        rot = lambda v: np.stack([ca.reshape((-1,) + (1,) * (v.ndim - 2)) * v[..., 0]  # noqa: E731
                                  + sa.reshape((-1,) + (1,) * (v.ndim - 2)) * v[..., 1],
                                  -sa.reshape((-1,) + (1,) * (v.ndim - 2)) * v[..., 0]
                                  + ca.reshape((-1,) + (1,) * (v.ndim - 2)) * v[..., 1]], -1)
        O, n = rot(state.origin), rot(state.axis)         # tooth frames in the frame of their space
        t = np.stack([-n[:, 1], n[:, 0]], -1)

        local = state.teeth
        if asm.tooth_polygon is not None:
            left, right, tip = self._polygon_tooth(rot, local)
        else:
            left, right, tip = self._arc_tooth(rot, local, O, n, t)

        # root lands → circular spline (each in the frame of its tooth's space)
        L = state.lands
        m = L.shape[1]
        Lr = rot(L)
        root = self.signed_distance_to_cs(Lr.reshape(-1, 2)).reshape(z, m).min(axis=1)
        # and the circular spline's tooth-tip corners → the lands: a corner facing a land between two
        # of its points is nearer than either (by up to a µm, issue 14)
        root = np.minimum(root, self._corners_to_lands(Lr))

        play_ccw, play_cw = self._play(rot, local, O, n)
        r_out = np.hypot(local[..., 0], local[..., 1]).max(axis=1)
        depth = r_out - asm.r_add
        engaged = (depth > 0.0) & (np.minimum(left, right) < self.mesh_gap)
        backlash = (play_ccw + play_cw) * self.r_pitch_circ
        return ToothClearance(theta=state.theta, phi=state.phi, left=left, right=right, tip=tip, root=root,
                              play_ccw=play_ccw, play_cw=play_cw, backlash=backlash, depth=depth,
                              engaged=engaged)

    def _polygon_tooth(self, rot, local):
        """Flank and tip clearances of a relieved tooth: its polygon's vertices → the circular spline
        (a relieved flank is no chain of arcs; its vertices lie on it, every chord within the sag).
        A tooth out of mesh gets a lower bound above ``mesh_gap`` (see below)."""
        z, k, _ = local.shape
        a, b = self.asm.tip_span
        P = rot(local).reshape(-1, 2)
        # a tooth out of mesh needs only a lower bound above mesh_gap; the vertices near the ring, a
        # quarter or so, are measured. If nothing came within mesh_gap, every vertex is measured, so the
        # smallest clearance is exact.
        # Only each part's smallest value is kept (left flank, tip land, right flank of each tooth), so a
        # vertex whose lower bound (:meth:`bounds_near`) exceeds the smallest upper bound of its part is
        # not measured: it cannot be that part's smallest, and its bound (the value it gets) cannot
        # undercut it. The parts' numbers are those of measuring every vertex.
        lower, upper = self.bounds_near(P, self.mesh_gap)
        part = np.broadcast_to(np.searchsorted([a + 1, b], np.arange(k), side="right"), (z, k))
        group = (np.arange(z)[:, None] * 3 + part).ravel()                   # (tooth, part) of each vertex
        least = np.full(3 * z, np.inf)
        np.minimum.at(least, group, upper)
        need = lower <= least[group]
        dt = lower.copy()
        dt[need] = self.signed_distance_near(P[need], self.mesh_gap)
        if not (dt < self.mesh_gap).any():
            dt = self.signed_distance_to_cs(P)
        dt = dt.reshape(z, k)
        return dt[:, :a + 1].min(axis=1), dt[:, b:].min(axis=1), dt[:, a + 1:b].min(axis=1, initial=np.inf)

    def _arc_tooth(self, rot, local, O, n, t):
        """Flank and tip clearances of the tooth form's rigid tooth (exact arcs both ways)."""
        asm = self.asm
        z = len(O)
        # circular spline → rigid tooth, in S1 of every tooth: (Zr, Nw)
        W = self.window
        rel_x = W[None, :, 0] - O[:, None, 0]
        rel_y = W[None, :, 1] - O[:, None, 1]
        X = rel_x * t[:, None, 0] + rel_y * t[:, None, 1]
        Y = rel_x * n[:, None, 0] + rel_y * n[:, None, 1]
        best_val, best_side, _ = self._nearest_feature(X, Y, np.broadcast_to(self.on_root[None, :], X.shape))
        side_best = np.stack([np.where(best_side == k, best_val, np.inf).min(axis=1) for k in range(3)])
        # a window point nearest the tip land but off the root goes to the flank on its side of the
        # tooth's axis: where the window crosses the axis, that split needs the crossing point itself
        # (on both sides), or each side's minimum is off by up to a chord of the window (issue 14)
        k_t, k_w = np.nonzero((X[:, :-1] < 0.0) != (X[:, 1:] < 0.0))
        if k_t.size:
            x0, x1 = X[k_t, k_w], X[k_t, k_w + 1]
            u = x0 / (x0 - x1)
            Yc = Y[k_t, k_w] + u * (Y[k_t, k_w + 1] - Y[k_t, k_w])
            on_root = self.on_root[k_w]
            v, _, feature = self._nearest_feature(np.zeros_like(Yc), Yc, on_root)
            on_axis = np.where((feature == 2) & ~on_root, v, np.inf)     # feature 2: the tip land
            for k in (0, 2):
                np.minimum.at(side_best[k], k_t, on_axis)

        # flexspline corners → circular spline
        idx = self._corner_index
        Pc = rot(local[:, idx])                                     # (Zr, 4, 2)
        dc = self.signed_distance_to_cs(Pc.reshape(-1, 2)).reshape(z, 4)
        left = np.minimum(side_best[0], dc[:, :2].min(axis=1))
        right = np.minimum(side_best[2], dc[:, 2:].min(axis=1))
        return left, right, side_best[1]

    def _nearest_feature(self, X, Y, on_root):
        """Signed distance of points (S1 of a tooth) to the tooth's nearest feature, its side, and which.

        Features: the five arcs (within their sectors) and the four corners; sides 0 (left flank),
        1 (tip land against a root land of the circular spline: ``on_root``), 2 (right flank).
        """
        vals, sides = [], []
        for cx, cy, R, a0, sweep, inside, side in self.arcs:
            vx, vy = X - cx, Y - cy
            # inside the arc's sector (every sweep here is below π): between its two end rays
            c0, s0, c1, s1 = np.cos(a0), np.sin(a0), np.cos(a0 + sweep), np.sin(a0 + sweep)
            inrange = (c0 * vy - s0 * vx >= 0.0) & (vx * s1 - vy * c1 >= 0.0)
            vals.append(np.where(inrange, inside * (np.hypot(vx, vy) - R), np.inf))
            if int(side) == 1:   # the tip land's clearance is to the root of the space; elsewhere its
                # ends (the corners A) meet the flanks, and count with them
                sides.append(np.where(on_root, 1, np.where(X < 0.0, 0, 2)))
            else:
                sides.append(np.full(X.shape, int(side)))
        for (cx, cy), side, is_C in zip(self.corners, self.corner_side.tolist(), self.corner_is_C.tolist()):
            dist = np.hypot(X - cx, Y - cy)
            if is_C:
                # under the tooth (below its root, between its corners C) is material: penetration.
                # Beyond C the point is outside this tooth, and C is the tooth's nearest point to it
                # (a penetration of the root land there is the land's clearance, measured from it).
                # C must stay a candidate there: the sector of the far flank's concave arc reaches
                # through the tooth and out past this C, where its signed value is a large negative
                # number that would otherwise be the nearest (issue 14)
                dist = np.where((np.abs(X) <= abs(cx)) & (Y < self.y_root), -dist, dist)
            vals.append(dist)
            sides.append(np.full(X.shape, side))
        vals = np.stack(vals)
        nearest = np.argmin(np.abs(vals), axis=0)[None]
        return (np.take_along_axis(vals, nearest, 0)[0],
                np.take_along_axis(np.stack(sides), nearest, 0)[0], nearest[0])

    def _corners_to_lands(self, lands: np.ndarray) -> np.ndarray:
        """Smallest signed distance from the window's tooth-tip corners to each land polyline, (Zr,).

        Negative inside the flexspline (left of the land, which runs counter-clockwise).
        """
        Cn = self.asm.cs_window_tips                                  # (k, 2)
        a, b = lands[:, :-1], lands[:, 1:]                            # (Zr, m-1, 2)
        d = b - a
        L2 = np.maximum(np.einsum("ijk,ijk->ij", d, d), 1e-300)
        v = Cn[None, None, :, :] - a[:, :, None, :]                   # (Zr, m-1, k, 2)
        u = np.clip(np.einsum("ijck,ijk->ijc", v, d) / L2[..., None], 0.0, 1.0)
        foot = a[:, :, None, :] + u[..., None] * d[:, :, None, :]
        dist = np.linalg.norm(Cn[None, None] - foot, axis=-1)        # (Zr, m-1, k)
        j = np.argmin(dist, axis=1)                                    # nearest segment per corner
        best = np.take_along_axis(dist, j[:, None, :], 1)[:, 0]        # (Zr, k)
        uj = np.take_along_axis(u, j[:, None, :], 1)[:, 0]            # (Zr, k)
        dj = np.take_along_axis(d, j[:, :, None].repeat(2, -1), 1)      # (Zr, k, 2)
        vj = np.take_along_axis(v, j[:, None, :, None].repeat(2, -1), 1)[:, 0]
        left = dj[..., 0] * vj[..., 1] - dj[..., 1] * vj[..., 0] > 0.0
        # a corner nearest an end of the land (a root corner C of the teeth) is the flanks' business
        end = ((j == 0) & (uj <= 0.0)) | ((j == d.shape[1] - 1) & (uj >= 1.0))
        return np.where(end, np.inf, np.where(left, -best, best)).min(axis=1)

    @cached_property
    def _corner_index(self) -> list[int]:
        """Indices of C_left, A_left, A_right, C_right in the local tooth polygon."""
        loc = self.asm.local_tooth
        return [int(np.argmin(np.linalg.norm(loc - c, axis=1))) for c in self.corners]

    def _play(self, rot, teeth, O, n):
        """Rotation each way about the axis to first contact, per tooth (rad; NaN out of the ring).

        ``O``, ``n``: the tooth frames in the frame of their space. Besides the tooth's polygon
        vertices in the toothed ring, the candidates include the exact points where the tooth's arcs
        cross the circular spline's tip circle: there the circular spline's tip corner meets the
        tooth, between vertices, which decides the play of a tooth that barely reaches into the ring
        (the vertices alone missed it by up to 14 µm of backlash, issue 14).
        """
        P = rot(teeth)
        r = np.hypot(P[..., 0], P[..., 1])
        psi = np.arctan2(P[..., 1], P[..., 0])
        half = self.asm.space_half_angle(r)
        g_ccw = np.where(np.isnan(half), np.inf, half - psi)
        g_cw = np.where(np.isnan(half), np.inf, psi + half)
        ccw, cw = g_ccw.min(axis=1), g_cw.min(axis=1)
        if self.asm.tooth_polygon is not None:          # a relieved tooth: its vertices only
            ccw[~np.isfinite(ccw)] = np.nan
            cw[~np.isfinite(cw)] = np.nan
            return ccw, cw
        # the contact lies between vertices: refine on the exact arcs next to the few best vertices
        # (near a contact whose normal is close to radial, turning barely closes the gap, and the
        # vertices alone were up to 1 µm of backlash off)
        for g, out in ((g_ccw, ccw), (g_cw, cw)):
            cand = np.argpartition(g, 3, axis=1)[:, :3]                      # (Zr, 3) vertex indices
            refined = self._refined_play(O, n, cand, ccw=g is g_ccw)
            np.minimum(out, refined, out=out)
        X, ok = self._arcs_on_circle(O, n, self.asm.flank_polar[0][0])
        if ok.any():
            psi_x = np.arctan2(X[..., 1], X[..., 0])
            half_add = self.asm.flank_polar[1][0]
            ccw = np.minimum(ccw, np.where(ok, half_add - psi_x, np.inf).min(axis=1))
            cw = np.minimum(cw, np.where(ok, psi_x + half_add, np.inf).min(axis=1))
        ccw[~np.isfinite(ccw)] = np.nan
        cw[~np.isfinite(cw)] = np.nan
        return ccw, cw

    def _refined_play(self, O, n, vertices, ccw: bool, m: int = 17) -> np.ndarray:
        """The play each tooth has at ``m`` exact points on each chord's arc next to ``vertices`` (Zr, c)."""
        chords = self.asm.local_tooth_chords
        k = np.concatenate([vertices - 1, vertices], axis=1)                # the chords on either side
        k = np.clip(k, 0, len(chords) - 1)
        ch = chords[k]                                                       # (Zr, 2c, 5)
        u = np.linspace(0.0, 1.0, m)
        ang = ch[..., 3:4] + u * (ch[..., 4:5] - ch[..., 3:4])               # (Zr, 2c, m)
        X = ch[..., 0:1] + ch[..., 2:3] * np.cos(ang)
        Y = ch[..., 1:2] + ch[..., 2:3] * np.sin(ang)
        t = np.stack([-n[:, 1], n[:, 0]], -1)
        Px = O[:, 0, None, None] + X * t[:, 0, None, None] + Y * n[:, 0, None, None]
        Py = O[:, 1, None, None] + X * t[:, 1, None, None] + Y * n[:, 1, None, None]
        r = np.hypot(Px, Py)
        psi = np.arctan2(Py, Px)
        half = self.asm.space_half_angle(r)
        g = np.where(np.isnan(half), np.inf, half - psi if ccw else psi + half)
        return g.reshape(len(O), -1).min(axis=1)

    def _arcs_on_circle(self, O, n, radius: float):
        """Where each tooth's five boundary arcs cross the circle ``radius`` about the gear axis.

        Returns the points in the frame of each tooth's space, (Zr, 10, 2), and which exist, (Zr, 10).
        """
        t = np.stack([-n[:, 1], n[:, 0]], -1)
        # the gear axis in every tooth's frame S1
        g = -np.stack([np.einsum("ij,ij->i", O, t), np.einsum("ij,ij->i", O, n)], -1)      # (Zr, 2)
        pts, oks = [], []
        for cx, cy, R, a0, sweep, _, _ in self.arcs:
            d = g - np.array([cx, cy])                      # arc centre → axis
            dist = np.linalg.norm(d, axis=1)
            # the crossing points lie at distance R from the arc's centre, radius from the axis
            a = (R * R - radius * radius + dist * dist) / (2.0 * dist)
            h2 = R * R - a * a
            exists = h2 >= 0.0
            h = np.sqrt(np.where(exists, h2, 0.0))
            u = d / dist[:, None]
            w = np.stack([-u[:, 1], u[:, 0]], -1)
            for sgn in (1.0, -1.0):
                q = a[:, None] * u + sgn * h[:, None] * w        # from the arc's centre, S1
                ang = np.arctan2(q[:, 1], q[:, 0])
                within = ((ang - a0) % (2.0 * np.pi)) <= sweep
                S1 = q + np.array([cx, cy])
                pts.append(O + S1[:, :1] * t + S1[:, 1:] * n)
                oks.append(exists & within)
        return np.stack(pts, 1), np.stack(oks, 1)
