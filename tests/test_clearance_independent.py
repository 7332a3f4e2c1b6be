"""Per-tooth clearance and backlash held against an independent computation with shapely, on every tooth.

:class:`~hdgear.analysis.clearance.ClearanceEngine` measures in each tooth's frame against exact
arcs, over a window of three circular-spline tooth spaces. The check here shares none of that: it
takes the assembled polygons in the gear frame (the flexspline tooth C → C, the root lands and the
circular spline's whole bore, its lands with a point every 5 µm), picks the bore near each tooth by
angle, and measures with shapely:

* a tooth's signed clearance (``total``) is the distance from its boundary to the bore, or, where
  the two overlap, minus the deepest vertex of either inside the other (a circular-spline vertex
  inside the tooth, closed below its root corners; a tooth vertex inside the circular spline's
  material); the engine's is the smallest of its flank and tip-land values;
* the per-part values (left flank, right flank, tip land) give each bore vertex to the part of the
  tooth it is nearest to, as the engine's rule states (the tip land only for vertices on a root land
  of the bore, otherwise the flank on that side of the tooth's axis, where the bore's crossing of
  the axis counts for both), and add the corners A and C of each flank. A vertex as near to two
  parts as the polygons' chord error is a tie the rule may settle either way, so each part is a
  bracket: the minimum over the vertices that are surely its, and over those that may be;
* the root land's clearance is the distance from the land's polyline to the bore;
* the play each way is the turn of the tooth about the gear axis until it touches the circular
  spline's material (a scan, then bisection), with polygons 4× closer to the curves than the
  engine's (16× and 64× where they still disagree: a tooth that barely reaches into the ring meets
  the tip corner at a grazing angle); the backlash is the two plays times the pitch radius.

All agree to 1 µm. The designs: the built-in one, the one of issue 14 where the engine reported
-2650 µm on teeth in contact, and seeded random designs over module 0.2-1.5 mm, 60-300 teeth,
Zc = Zr + 2 or + 4. The fast suite runs a handful; ``-m slow`` sweeps 120 at two angles each.
"""

from __future__ import annotations

import random

import numpy as np
import pytest
import shapely
from scipy.spatial import cKDTree

from hdgear.analysis.assembly import Assembly, mesh_period
from hdgear.analysis.clearance import ClearanceEngine
from hdgear.design import default_design
from hdgear.errors import HdgearError
from hdgear.solution import solve
from random_designs import random_design

TOL = 1e-3          # mm: 1 µm, what every tooth must agree to

#: The design of issue 14 on which `hdgear check` reported "min clearance -2650.762 µm".
ISSUE14 = dict(gear=dict(module=1.3801, z_flex=262, z_circ=264),
               tooth=dict(ha_coef=0.815, hf_coef=0.962, rho_a=2.3472, rho_f=2.0475, delta_deg=3.37, k=1.881),
               flexspline=dict(d=1.3646), wave=dict(w0_coef=1.231))


def solved_random(seed: int):
    """The first design of the seeded stream that solves (refusals are the design's, and skipped)."""
    rng = random.Random(seed)
    for _ in range(50):
        try:
            return solve(random_design(rng))
        except HdgearError:
            continue
    pytest.skip(f"no solvable design in 50 draws of seed {seed}")


# --------------------------------------------------------------------------- the independent check
class Independent:
    """Shapely measurements of one assembled state (gear frame, mm, rad)."""

    def __init__(self, asm: Assembly, state, tie: float | None = None):
        self.asm, self.st = asm, state
        self.tie = 2.0 * asm.sag if tie is None else tie      # distances closer than this are a tie
        # the bore: its flanks as the outline samples them, its tip and root lands (exact arcs, which
        # the outline carries as five points each) with a point every 5 µm
        segs = asm.cs.circular_spline_outline(asm.cs_per_mm).segments
        parts = [s.polyline(0.005) if s.kind == "arc" else s.points for s in segs]
        self.cs = np.concatenate([P[:-1] for P in parts])
        self.on_root = np.concatenate([np.full(len(P) - 1, s.label == "root-land") for s, P in zip(segs, parts)])
        cs_ang = np.arctan2(self.cs[:, 1], self.cs[:, 0])
        self.ang_order = np.argsort(cs_ang)
        self.ang_sorted = cs_ang[self.ang_order]
        big = 1.5 * asm.r_ded + 10.0
        ang = np.linspace(0.0, 2.0 * np.pi, 720, endpoint=False)
        self.material = shapely.Polygon(big * np.stack([np.cos(ang), np.sin(ang)], -1), [self.cs[::-1]])
        shapely.prepare(self.material)
        tooth = asm.fs.tooth
        self.A, self.C = np.asarray(tooth.A, float), np.asarray(tooth.C, float)
        self._near = {}

    # ---------------------------------------------------------------- helpers
    def near_bore(self, i: int, spaces: float = 1.6):
        """Indices of the bore within ``spaces`` pitches (by angle) of tooth i, and those points as lines."""
        key = (i, spaces)
        if key not in self._near:
            self._near[key] = self._near_bore(i, spaces)
        return self._near[key]

    def _near_bore(self, i: int, spaces: float):
        a = np.arctan2(self.st.origin[i, 1], self.st.origin[i, 0])
        w = spaces * self.asm.pitch_circ
        lo, hi = np.searchsorted(self.ang_sorted, [a - w, a + w])
        idx = self.ang_order[lo:hi]
        for shift in (-2.0 * np.pi, 2.0 * np.pi):        # the window across ±π
            lo, hi = np.searchsorted(self.ang_sorted, [a - w + shift, a + w + shift])
            idx = np.concatenate([idx, self.ang_order[lo:hi]])
        idx = np.unique(idx)
        runs = np.split(idx, np.nonzero(np.diff(idx) != 1)[0] + 1)
        if len(runs) > 1 and runs[0][0] == 0 and runs[-1][-1] == len(self.cs) - 1:
            runs = [np.concatenate([runs[-1], runs[0]])] + runs[1:-1]
        return idx, shapely.MultiLineString([self.cs[r] for r in runs if len(r) > 1])

    def frame(self, i: int):
        n = self.st.axis[i]
        t = np.array([-n[1], n[0]])
        return self.st.origin[i], t, n

    def to_s1(self, i: int, P: np.ndarray) -> np.ndarray:
        O, t, n = self.frame(i)
        return np.stack([(P - O) @ t, (P - O) @ n], -1)

    def corners(self, i: int):
        """Vertex indices of C_left, A_left, A_right, C_right in tooth i's polygon."""
        loc = self.to_s1(i, self.st.teeth[i])
        want = [(-self.C[0], self.C[1]), (-self.A[0], self.A[1]), tuple(self.A), tuple(self.C)]
        return [int(np.argmin(np.linalg.norm(loc - np.array(w), axis=1))) for w in want]

    def tooth_region(self, i: int) -> shapely.Polygon:
        """The tooth's material: its boundary C → C closed a module below the root corners."""
        T = self.st.teeth[i]
        _, _, n = self.frame(i)
        h = self.asm.fs.design.gear.module
        return shapely.Polygon(np.vstack([T, T[-1] - h * n, T[0] - h * n]))

    def signed_to_bore(self, P: np.ndarray, bore) -> np.ndarray:
        """Signed distance of points to the bore: negative inside the circular spline's material."""
        d = shapely.distance(shapely.points(P), bore)
        inside = shapely.contains_xy(self.material, P[:, 0], P[:, 1])
        return np.where(inside, -d, d)

    # ---------------------------------------------------------------- clearances
    def _pruned(self, i: int, P: np.ndarray, limit: float):
        """The bore near tooth i that can come within ``limit`` of the points P: its vertex indices
        (each with its neighbours, so every segment that can is whole) and those segments as lines."""
        idx, _ = self.near_bore(i)
        Lmax = np.linalg.norm(np.diff(P, axis=0), axis=1).max(initial=0.0)
        dv, _ = cKDTree(P).query(self.cs[idx])
        keep = idx[dv - 0.5 * Lmax <= limit]
        n = len(self.cs)
        keep = np.unique(np.concatenate([keep - 1, keep, keep + 1]) % n)
        keep = keep[np.isin(keep, idx)]
        runs = np.split(keep, np.nonzero(np.diff(keep) != 1)[0] + 1)
        if len(runs) > 1 and runs[0][0] == 0 and runs[-1][-1] == n - 1:
            runs = [np.concatenate([runs[-1], runs[0]])] + runs[1:-1]
        lines = [self.cs[r] for r in runs if len(r) > 1]
        return keep, (shapely.MultiLineString(lines) if lines else None)

    def tooth_clearance(self, i: int, limit: float = np.inf, limit_root: float = np.inf) -> dict:
        """Tooth i's signed clearances: ``total`` (the whole tooth), ``left``/``right``/``tip`` as
        (``*_strict``, ``*_loose``) brackets, and ``root`` (the land after it).

        Only the bore that can come within ``limit`` (``limit_root`` for the land) of the tooth is
        measured; a value beyond the limit is only known to be beyond it. A comparison with a value
        below the limit (less a tolerance) loses nothing by it.
        """
        T = self.st.teeth[i]
        idx, bore = self._pruned(i, T, limit)
        Q = self.cs[idx]
        line = shapely.LineString(T)
        region = self.tooth_region(i)
        shapely.prepare(region)
        q_in = shapely.contains_xy(region, Q[:, 0], Q[:, 1])
        t_signed = (self.signed_to_bore(T, bore) if bore is not None else np.full(len(T), np.inf))
        # the parts, by the engine's stated rule: each bore vertex to the part it is nearest to. A vertex
        # (nearly) as near to two parts, within the polygons' chord error, is the rule's tie: it may go
        # to either, so each part is bracketed by the minimum over the vertices that are surely its
        # ("strict") and over those that may be ("loose")
        cl, al, ar, cr = self.corners(i)
        pieces = [shapely.LineString(T[cl:al + 1]), shapely.LineString(T[al:ar + 1]),
                  shapely.LineString(T[ar:cr + 1])]
        # where the bore crosses the tooth's axis (x1 = 0) the rule's split of the tip land's vertices
        # off the root into left and right has its boundary: those points belong to both sides
        x1 = self.to_s1(i, Q)[:, 0]
        root = self.on_root[idx]
        k = np.nonzero((np.diff(idx) == 1) & ((x1[:-1] < 0.0) != (x1[1:] < 0.0)))[0]
        u = x1[k] / (x1[k] - x1[k + 1])
        Qx = Q[k] + u[:, None] * (Q[k + 1] - Q[k])
        Qa = np.vstack([Q, Qx])
        q_in_a = np.concatenate([q_in, shapely.contains_xy(region, Qx[:, 0], Qx[:, 1])])
        x1 = np.concatenate([x1, np.zeros(len(Qx))])
        root = np.concatenate([root, root[k]])
        pts = shapely.points(Qa)
        d = np.stack([shapely.distance(pts, p) for p in pieces])            # (3, nQ): left, tip, right
        sd = np.where(q_in_a, -1.0, 1.0) * d.min(axis=0)
        # the whole tooth: the distance between the polylines (attained at a vertex of one of them), or
        # where they overlap the deepest vertex of either inside the other
        if q_in.any() or (t_signed < 0).any():
            total = -max(d.min(axis=0)[:len(Q)][q_in].max(initial=0.0), -t_signed.min(initial=0.0))
        else:
            total = min(d.min(initial=np.inf), t_signed.min(initial=np.inf))
        eps = self.tie
        out = {"total": total}
        for margin, kind in ((-eps, "strict"), (eps, "loose")):
            near = d <= d.min(axis=0) + max(margin, 0.0)                   # candidate pieces per vertex
            if margin < 0:                                                 # strict: one piece, by a margin
                srt = np.sort(d, axis=0)
                near &= (srt[1] - srt[0] > eps)[None, :]
            side_l = (x1 < eps) if margin > 0 else ((x1 < -eps) | (x1 == 0.0))
            side_r = (x1 > -eps) if margin > 0 else ((x1 > eps) | (x1 == 0.0))
            member = {"left": near[0] | (near[1] & ~root & side_l),
                      "tip": near[1] & root,
                      "right": near[2] | (near[1] & ~root & side_r)}
            for key, m in member.items():
                out[f"{key}_{kind}"] = sd[m].min(initial=np.inf)
            out[f"left_{kind}"] = min(out[f"left_{kind}"], t_signed[cl], t_signed[al])
            out[f"right_{kind}"] = min(out[f"right_{kind}"], t_signed[ar], t_signed[cr])
        # the root land after the tooth
        L = self.st.lands[i]
        _, land_bore = self._pruned(i, L, limit_root)
        if land_bore is None:
            out["root"] = np.inf
        else:
            l_signed = self.signed_to_bore(L, land_bore)
            out["root"] = (l_signed.min() if (l_signed < 0).any()
                           else float(shapely.distance(shapely.LineString(L), land_bore)))
        return out

    # ---------------------------------------------------------------- backlash
    def play(self, i: int, sense: int, tol: float = 1e-10) -> float:
        """Rotation (rad) of tooth i about the gear axis, counter-clockwise for ``sense`` = +1, until it
        touches the circular spline; NaN if it never does within a pitch (the tooth does not reach
        into the toothed ring).

        The whole tooth turns, less the vertices of its trailing half (x1 of the other sign) that touch
        the circular spline at rest: a flank in contact overlaps it by a sliver of the polygons' chord
        error, and turning away from it frees it.
        """
        T = self.st.teeth[i]
        x1 = self.to_s1(i, T)[:, 0]
        _, bore = self.near_bore(i)
        trailing = (x1 * sense < 0.0) & (self.signed_to_bore(T, bore) < TOL)
        runs = [r for r in np.split(np.arange(len(T)), np.nonzero(np.diff(trailing.astype(int)))[0] + 1)
                if not trailing[r[0]] and len(r) > 1]
        body = [T[r] for r in runs]

        def touches(a: float) -> bool:
            c, s = np.cos(sense * a), np.sin(sense * a)
            R = np.array([[c, s], [-s, c]])
            return bool(shapely.intersects(self.material, shapely.MultiLineString([P @ R for P in body])))

        if touches(0.0):
            return 0.0
        step = self.asm.pitch_circ / 256.0        # finer than any tip land: the scan cannot step over one
        lo = 0.0
        while not touches(lo + step):
            lo += step
            if lo > self.asm.pitch_circ:
                return np.nan
        hi = lo + step
        while hi - lo > tol:
            mid = 0.5 * (lo + hi)
            lo, hi = (lo, mid) if touches(mid) else (mid, hi)
        return 0.5 * (lo + hi)


def compare(sol, thetas=(0.0,), backlash_teeth: int | None = None, seed: int = 0, ref_fineness: float = 4.0) -> dict:
    """Engine against the independent check on every tooth at each θ; the largest differences, mm."""
    asm = Assembly(sol)
    eng = ClearanceEngine(asm, sol.design.check.mesh_gap)
    # the play's reference turns polygons ``ref_fineness`` times closer to the curves than the engine's:
    # near a contact whose normal is close to radial, turning barely closes the gap, and the chord
    # error of the polygons would be most of what the comparison sees
    ref_asm = Assembly(sol, sag=asm.sag / ref_fineness)
    worst = {k: 0.0 for k in ("total", "left", "right", "tip", "root", "backlash")}
    where = {}
    rng = np.random.default_rng(seed)
    cache = {}

    def finer(theta, f):
        if f not in cache:
            cache[f] = Assembly(sol, sag=ref_asm.sag / f)
        if (theta, f) not in cache:
            cache[theta, f] = Independent(cache[f], cache[f].state(theta))
        return cache[theta, f]

    for theta in thetas:
        st = asm.state(theta)
        c = eng.evaluate(st)
        ind = Independent(asm, st)
        ind_play = Independent(ref_asm, ref_asm.state(theta))
        engine_total = np.minimum.reduce([c.left, c.right, c.tip])
        for i in range(asm.z_flex):
            # the bore further from the tooth than every value the engine gives it (and a margin) cannot
            # change the comparison: leave it out, for speed
            finite = [v for v in (c.left[i], c.right[i], c.tip[i]) if np.isfinite(v)]
            got = ind.tooth_clearance(i, limit=max(finite) + 10 * TOL, limit_root=c.root[i] + 10 * TOL)
            for k, mine in (("total", engine_total[i]), ("left", c.left[i]), ("right", c.right[i]),
                            ("tip", c.tip[i]), ("root", c.root[i])):
                lo, hi = (got[k], got[k]) if k in got else (got[f"{k}_loose"], got[f"{k}_strict"])
                if np.isfinite(mine):
                    # the engine's value within the bracket [loose, strict] (one value off a tie)
                    err = max(lo - mine, mine - hi, 0.0) if np.isfinite(lo) else np.inf
                else:      # not defined: no bore vertex is surely the part's
                    err = 0.0 if not np.isfinite(hi) else np.inf
                if err > worst[k]:
                    worst[k], where[k] = err, (float(theta), i, float(mine), float(lo), float(hi))
        teeth = np.nonzero(np.isfinite(c.backlash))[0]
        if backlash_teeth is not None and teeth.size > backlash_teeth:
            # the teeth that barely reach into the ring (the circular spline's tip corner decides their
            # play), then a random choice of the rest
            edge = teeth[np.argsort(c.depth[teeth])[:6]]
            rest = np.setdiff1d(teeth, edge)
            teeth = np.sort(np.concatenate([edge, rng.choice(rest, backlash_teeth - edge.size, replace=False)]))
        for i in teeth:
            mine = c.backlash[i]
            # where they differ by more than the tolerance, the reference is refined (4× and 16× finer
            # still): a tooth that barely reaches into the ring meets the circular spline's tip corner
            # at a grazing angle, where the polygons' chord error moves the contact far along
            for f in (1, 4, 16):
                ref_ind = ind_play if f == 1 else finer(theta, f)
                ref = (ref_ind.play(i, +1) + ref_ind.play(i, -1)) * eng.r_pitch_circ
                err = abs(ref - mine) if np.isfinite(ref) else np.inf
                if err <= TOL:
                    break
            if err > worst["backlash"]:
                worst["backlash"], where["backlash"] = err, (float(theta), int(i), float(mine), float(ref))
        # a tooth with no backlash (below the tip circle) turns through a pitch touching nothing
        for i in np.nonzero(~np.isfinite(c.backlash))[0][:5]:
            assert np.isnan(ind_play.play(i, +1)) and np.isnan(ind_play.play(i, -1)), (theta, i)
    return {"worst": worst, "where": where}


def assert_agrees(report, tol=TOL, tol_backlash=TOL):
    w = report["worst"]
    bad = {k: (v, report["where"].get(k)) for k, v in w.items()
           if v > (tol_backlash if k == "backlash" else tol)}
    assert not bad, bad


# --------------------------------------------------------------------------- the tests
@pytest.fixture(scope="module")
def issue14_solution():
    return solve(default_design().with_changes(name="issue14", **ISSUE14))


def test_default_design_every_tooth(solution):
    rep = compare(solution, thetas=(0.37 * mesh_period(162),), backlash_teeth=30)
    assert_agrees(rep)


@pytest.mark.full    # 264 teeth; the fast suite runs the default and random designs
def test_issue14_design_every_tooth(issue14_solution):
    """The engine said -2650 µm on the flank facing away from contact (teeth 125-138 and 259-5 at
    θ = 0.8949°): the concave arc's sector of the other flank reaches through the tooth, past the
    root corner C, where C was not a candidate."""
    sol = issue14_solution
    theta = np.radians(0.8949)
    rep = compare(sol, thetas=(theta,), backlash_teeth=30)
    assert_agrees(rep)
    asm = Assembly(sol)
    c = ClearanceEngine(asm, sol.design.check.mesh_gap).evaluate(asm.state(theta))
    assert c.minimum.min() > -1e-4


@pytest.mark.parametrize("seed", [4, pytest.param(7, marks=pytest.mark.full), pytest.param(31, marks=pytest.mark.full)])
def test_random_designs_every_tooth(seed):
    sol = solved_random(seed)
    rep = compare(sol, thetas=(0.0,), backlash_teeth=20)
    assert_agrees(rep)


@pytest.mark.slow
@pytest.mark.parametrize("seed", range(1000, 1120))
def test_random_designs_sweep(seed):
    sol = solved_random(seed)
    theta = random.Random(seed).uniform(0.0, mesh_period(sol.design.gear.z_circ))
    rep = compare(sol, thetas=(0.0, theta), backlash_teeth=30, seed=seed)
    assert_agrees(rep)
