"""The circular spline's tooth: the outer boundary of the conjugate curves (docs/method.md §6).

The tooth-space boundary is the boundary of the region the flexspline tooth
sweeps in S2. Its smooth parts are envelope branches (curves 1-4); where the
tooth's tip corner A leads, its trajectory X2(0, φ) is the boundary instead.
Working in polar coordinates about the gear centre (r, ψ = atan2(x2, y2)), the
right flank is ψ_max(r), the largest ψ any source reaches at radius r, between
the addendum circle r_add (the circular spline's tooth tips) and the dedendum
circle r_ded (its root). Above every source's reach the flank continues
radially to r_ded.

The result is a list of pieces, each one exact source over a parameter
interval, with junctions solved exactly (two-curve intersections to 1e-10 mm),
so the profile can be evaluated at any density with exact points and tangents.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import DesignError, SolverError
from ..tolerances import TOLERANCES
from .envelope import Branch, ConjugateDomain, Envelope
from .rootfind import bracketed_roots

__all__ = ["FlankPiece", "CircularSplineFlank", "build_flank"]


@dataclass(frozen=True)
class FlankPiece:
    """One smooth piece of the circular spline's right flank in S2.

    ``kind`` is ``"envelope"`` (curve ``curve``, parameter s in mm), ``"tip-path"``
    or ``"root-path"`` (trajectory of the tip corner A or the root corner C,
    parameter φ in rad), ``"radial"`` (parameter r in mm, at angle ``psi``) or
    ``"bridge"`` (a straight piece shorter than ``TOLERANCES.flank_bridge`` that joins
    two curves whose structure next to B is finer than that; parameter 0 → 1). ``t0`` → ``t1`` runs from the addendum circle toward
    the root.
    """

    kind: str
    curve: int
    t0: float
    t1: float
    psi: float = 0.0          # polar angle from Y2 of a radial piece, rad
    ends: tuple | None = None  # a bridge's two end points in S2 (parameter 0 → 1)

    @property
    def label(self) -> str:
        """What the piece is, as the outlines, the profiles and the files name it: ``"flank:envelope3"``,
        ``"flank:tip-path"``, ``"flank:radial"``, …"""
        return f"flank:{self.kind}" + (f"{self.curve}" if self.kind == "envelope" else "")


class CircularSplineFlank:
    """The exact right flank of one circular-spline tooth space, S2 (mm)."""

    def __init__(self, envelope: Envelope, domain: ConjugateDomain, pieces: list[FlankPiece],
                 r_add: float, r_ded: float, rotation: float = 0.0):
        self.envelope = envelope
        self.domain = domain
        self.pieces = pieces
        self.r_add = r_add
        self.r_ded = r_ded
        #: Backlash allowance: the whole flank turned by this angle about the gear axis away from the
        #: space's axis (ψ → ψ + rotation), rad. The pieces are stored as solved; every evaluation
        #: applies it, so the mirrored left flank turns the other way and each space widens by 2·rotation.
        self.rotation = float(rotation)
        self._signs: dict[int, float] = {}

    # ---------------------------------------------------------------- evaluation
    def evaluate_piece(self, piece: FlankPiece, t) -> tuple[np.ndarray, np.ndarray]:
        """Exact points and unit tangents (oriented toward the root: from ``t0`` to ``t1``) at ``t``,
        with the backlash rotation applied."""
        X, T = self._evaluate_solved(piece, t)
        T = T * self._travel_sign(piece)
        if self.rotation:
            c, s_ = np.cos(self.rotation), np.sin(self.rotation)
            R = np.array([[c, s_], [-s_, c]])              # ψ = atan2(x, y) grows by the rotation
            X, T = X @ R.T, T @ R.T
        return X, T

    def _travel_sign(self, piece: FlankPiece) -> float:
        """+1 or −1 so that the tangents point along the piece from t0 to t1. An envelope's tangent is
        ∂X/∂s, parallel to the envelope but not always along its travel (dX/ds = (1 + k·dφ/ds)·∂X/∂s)."""
        key = id(piece)
        if key not in self._signs:
            if piece.t0 == piece.t1:
                self._signs[key] = 1.0
            else:
                ends, _ = self._evaluate_solved(piece, [piece.t0, piece.t1])
                mid_t = 0.5 * (piece.t0 + piece.t1)
                _, Tm = self._evaluate_solved(piece, [mid_t])
                self._signs[key] = 1.0 if float(np.dot(Tm[0], ends[1] - ends[0])) >= 0.0 else -1.0
        return self._signs[key]

    def _evaluate_solved(self, piece: FlankPiece, t) -> tuple[np.ndarray, np.ndarray]:
        """Points and unit tangents of the flank as solved (no backlash rotation), tangents along the
        parameter's own direction."""
        t = np.atleast_1d(np.asarray(t, float))
        if piece.kind == "bridge":
            p0, p1 = (np.asarray(e, float) for e in piece.ends)
            X = p0 + t[:, None] * (p1 - p0)
            T = np.broadcast_to((p1 - p0) / np.linalg.norm(p1 - p0), X.shape).copy()
            return X, T
        if piece.kind == "radial":
            ang = piece.psi
            X = np.stack([t * np.sin(ang), t * np.cos(ang)], -1)
            T = np.broadcast_to(np.array([np.sin(ang), np.cos(ang)]), X.shape).copy()
            return X, T
        if piece.kind in ("tip-path", "root-path"):
            s_c = np.full_like(t, 0.0 if piece.kind == "tip-path" else self.envelope.tooth.l2)
            X = self.envelope.point(s_c, t)[0]
            h = 1e-4                   # central difference: truncation ~h², round-off ~1e-16/h
            T = self.envelope.point(s_c, t + h)[0] - self.envelope.point(s_c, t - h)[0]
        else:
            phi = self._branch_phi(piece.curve, t)
            X, T = self.envelope.point(t, phi)
        T = T / np.linalg.norm(T, axis=1, keepdims=True)
        return X, T

    def _branch_phi(self, curve: int, s) -> np.ndarray:
        return branch_phi(self.envelope, self.domain.branch(curve), s)

    def sample(self, per_mm: float = 2000.0, min_points: int = 16):
        """Points and tangents of every piece, ``per_mm`` samples per mm of flank.

        Returns a list of (piece, points (n, 2), tangents (n, 2)).
        """
        out = []
        for piece in self.pieces:
            coarse, _ = self.evaluate_piece(piece, np.linspace(piece.t0, piece.t1, 9))
            length = np.linalg.norm(np.diff(coarse, axis=0), axis=1).sum()
            n = max(min_points, int(np.ceil(length * per_mm)) + 1)
            t = np.linspace(piece.t0, piece.t1, n)
            X, T = self.evaluate_piece(piece, t)
            out.append((piece, X, T))
        return out

    def polyline(self, per_mm: float = 2000.0) -> np.ndarray:
        """The whole right flank as one ordered point array (addendum circle → root), S2."""
        parts = [X if i == 0 else X[1:] for i, (_, X, _) in enumerate(self.sample(per_mm))]
        return np.concatenate(parts)

    @property
    def psi_add(self) -> float:
        """Polar angle (from Y2) of the flank on the addendum circle, rad."""
        X, _ = self.evaluate_piece(self.pieces[0], [self.pieces[0].t0])
        return float(np.arctan2(X[0, 0], X[0, 1]))

    @property
    def psi_ded(self) -> float:
        X, _ = self.evaluate_piece(self.pieces[-1], [self.pieces[-1].t1])
        return float(np.arctan2(X[0, 0], X[0, 1]))


def branch_phi(envelope: Envelope, branch: Branch, s) -> np.ndarray:
    """The exact root φ on ``branch`` at arc lengths ``s`` (refined from the branch samples).

    The bracket grows geometrically about the interpolated guess until f changes
    sign *in the branch's own direction* (falling through zero on curves 1 and 3,
    rising on 2 and 4), so the neighbouring branch's root is never taken, even
    next to a fold where the two are close.
    """
    s = np.atleast_1d(np.asarray(s, float))
    guess = np.interp(s, branch.s, branch.phi)
    sense = -1.0 if branch.curve in (1, 3) else 1.0
    f0 = envelope.f(s, guess)
    # a guess already at round-off is kept: at a fold (a double root) it is the exact stored
    # fold angle, which Newton, converging only linearly there, would move by ~sqrt(eps)
    at_fold = np.abs(f0) <= TOLERANCES.envelope_residual
    if at_fold.all():
        return guess
    rest = ~at_fold
    newton_phi = _newton_on_branch(envelope, s[rest], guess[rest], sense)
    if newton_phi is not None:
        out = guess.copy()
        out[rest] = newton_phi
        return out
    lo, hi = guess.copy(), guess.copy()
    found = at_fold.copy()
    width = 1e-9
    for _ in range(40):
        todo = ~found
        if not todo.any():
            break
        cand_lo, cand_hi = guess[todo] - width, guess[todo] + width
        flo, fhi = envelope.f(s[todo], cand_lo), envelope.f(s[todo], cand_hi)
        left = (flo * sense <= 0) & (f0[todo] * sense >= 0)    # root in [g - w, g]
        right = (f0[todo] * sense <= 0) & (fhi * sense >= 0)   # root in [g, g + w]
        idx = np.nonzero(todo)[0]
        lo[idx] = np.where(left, cand_lo, np.where(right, guess[todo], lo[idx]))
        hi[idx] = np.where(left, guess[todo], np.where(right, cand_hi, hi[idx]))
        found[idx] = left | right
        width *= 3.0
    if not found.all():
        bad = s[~found][0]
        raise SolverError(f"curve {branch.curve}: no root near the branch at s = {bad!r}")
    phi = guess.copy()
    need = ~at_fold
    if need.any():
        ss = s[need]
        phi[need] = bracketed_roots(lambda p, k: envelope.f(ss[k], p), lo[need], hi[need],
                                    what=f"envelope curve {branch.curve}")
    return phi


def _newton_on_branch(envelope: Envelope, s: np.ndarray, guess: np.ndarray, sense: float):
    """Fast path: Newton in φ from the interpolated guess (one vectorised call per step).

    Accepted only where every root has converged to round-off with ∂f/∂φ of the
    branch's sign and stayed near its guess; otherwise None, and the caller
    brackets instead (this happens next to a fold, where ∂f/∂φ → 0).
    """
    h = 1e-7
    phi = guess.copy()
    n = s.size
    ss = np.concatenate([s, s, s])
    for _ in range(8):
        v = envelope.f(ss, np.concatenate([phi, phi + h, phi - h]))
        f0, fp = v[:n], (v[n:2 * n] - v[2 * n:]) / (2 * h)
        if np.any(fp * sense <= 0):
            return None
        step = f0 / fp
        phi = phi - step
        if np.all(np.abs(step) < 1e-14):
            break
    v = envelope.f(ss, np.concatenate([phi, phi + h, phi - h]))
    res, fp = v[:n], (v[n:2 * n] - v[2 * n:]) / (2 * h)
    if (np.abs(res).max() > TOLERANCES.envelope_residual or np.abs(phi - guess).max() > 1e-3
            or np.any(fp * sense <= 0)):       # converged onto the neighbouring branch's root
        return None
    return phi


def _sources(envelope: Envelope, domain: ConjugateDomain):
    """Dense (point array, parameter array, kind, curve) for every boundary candidate."""
    out = []
    for b in domain.branches:
        out.append((b.point, b.s, "envelope", b.curve))
    phi = np.radians(np.linspace(-89.9, 89.9, 7193))
    X = envelope.point(np.zeros_like(phi), phi)[0]
    out.append((X, phi, "tip-path", 0))
    # the root corner C matters only where the tip circle reaches down to the flexspline root
    X = envelope.point(np.full_like(phi, envelope.tooth.l2), phi)[0]
    out.append((X, phi, "root-path", 0))
    return out


def _psi_on_radii(P: np.ndarray, par: np.ndarray, radii: np.ndarray):
    """Largest ψ the polyline P reaches on each radius, and the parameter where it does.

    The polyline is split into runs monotonic in r; each run is interpolated
    with ``np.interp`` (O(n log n)); radii no run reaches get ψ = -inf.
    """
    r = np.hypot(P[:, 0], P[:, 1])
    psi = np.arctan2(P[:, 0], P[:, 1])
    best = np.full(radii.size, -np.inf)
    best_par = np.full(radii.size, np.nan)
    dr = np.sign(np.diff(r))
    cuts = np.nonzero(dr[1:] * dr[:-1] < 0)[0] + 1
    for lo, hi in zip(np.r_[0, cuts], np.r_[cuts, r.size - 1]):
        rr, pp, tt = r[lo:hi + 1], psi[lo:hi + 1], par[lo:hi + 1]
        if rr[-1] < rr[0]:
            rr, pp, tt = rr[::-1], pp[::-1], tt[::-1]
        inside = (radii >= rr[0]) & (radii <= rr[-1])
        if not inside.any() or rr[-1] <= rr[0]:
            continue
        cand = np.interp(radii[inside], rr, pp)
        cpar = np.interp(radii[inside], rr, tt)
        better = cand > best[inside]
        idx = np.nonzero(inside)[0][better]
        best[idx] = cand[better]
        best_par[idx] = cpar[better]
    return best, best_par


def _first_crossing(Pa, ta, Pb, tb, ia=None, ib=None, slack: float = 0.0):
    """Parameters where two polylines cross, every pair of their segments starting at the points ``ia``
    of Pa and ``ib`` of Pb tried (default: all), the pair first in Pa's order; each segment's ends count
    within ``slack`` of its length. None if they do not cross."""
    ia = np.arange(len(Pa) - 1) if ia is None else ia
    ib = np.arange(len(Pb) - 1) if ib is None else ib
    p, r = Pa[ia][:, None, :], (Pa[ia + 1] - Pa[ia])[:, None, :]
    q, s_ = Pb[ib][None, :, :], (Pb[ib + 1] - Pb[ib])[None, :, :]
    cross = lambda u, v: u[..., 0] * v[..., 1] - u[..., 1] * v[..., 0]  # noqa: E731
    den = cross(r, s_)
    with np.errstate(divide="ignore", invalid="ignore"):
        u = cross(q - p, s_) / den
        v = cross(q - p, r) / den
    ok = (den != 0) & (u >= -slack) & (u <= 1 + slack) & (v >= -slack) & (v <= 1 + slack)
    if not ok.any():
        return None
    i, j = np.argwhere(ok)[0]
    ka, kb = ia[i], ib[j]
    return (ta[ka] + u[i, j] * (ta[ka + 1] - ta[ka]), tb[kb] + v[i, j] * (tb[kb + 1] - tb[kb]))


def _polyline_crossing(Pa, ta, Pb, tb, near_a, near_b):
    """Parameters where two polylines cross, nearest to (near_a, near_b); None if they do not."""
    ia = np.nonzero(np.abs(ta - near_a) <= 4.0 * np.abs(np.diff(ta)).max(initial=0) + 1e-12)[0]
    ib = np.nonzero(np.abs(tb - near_b) <= 4.0 * np.abs(np.diff(tb)).max(initial=0) + 1e-12)[0]
    ia, ib = ia[ia < len(Pa) - 1], ib[ib < len(Pb) - 1]
    if ia.size == 0 or ib.size == 0:
        return None
    return _first_crossing(Pa, ta, Pb, tb, ia, ib, slack=1e-9)


def build_flank(envelope: Envelope, domain: ConjugateDomain, r_add: float, r_ded: float,
                half_pitch_angle: float, backlash_rotation: float = 0.0) -> CircularSplineFlank:
    """Assemble the circular spline's right flank between r_add and r_ded (see module doc).

    ``backlash_rotation`` (rad) turns the finished flank away from the space's axis: the
    conjugate flank widened into a backlash allowance (see :attr:`CircularSplineFlank.rotation`).
    """
    sources = _sources(envelope, domain)
    radii = np.linspace(r_add, r_ded, 8001)
    table = [_psi_on_radii(P, par, radii) for P, par, _, _ in sources]
    psi = np.stack([t[0] for t in table])
    winner = np.argmax(psi, axis=0)
    reached = np.isfinite(psi.max(axis=0))
    if not reached[0]:
        raise DesignError("circular_spline.addendum_clearance", _c1(envelope, r_add),
                          "no part of the flexspline tooth reaches the circular spline's tip circle; "
                          "lower addendum_clearance or raise wave.w0_coef")
    # runs of one winning source; above the last reached radius the flank is radial
    top = int(np.nonzero(reached)[0].max())
    if not reached[:top + 1].all():
        gap = radii[:top + 1][~reached[:top + 1]]
        raise SolverError(f"no part of the flexspline tooth reaches radii {gap.min():.6f} … {gap.max():.6f} mm "
                          "between the circular spline's tip and root circles: its flank is undefined there")
    runs = []
    start = 0
    for i in range(1, top + 1):
        if winner[i] != winner[i - 1]:
            runs.append((winner[start], start, i - 1))
            start = i
    runs.append((winner[start], start, top))

    def param_at(src, i_r):
        return float(table[src][1][i_r])

    evaluator = _Evaluator(envelope, domain)
    pieces: list[FlankPiece] = []
    # parameter where each run starts and ends, junctions refined exactly
    bounds = [[param_at(src, a), param_at(src, b)] for src, a, b in runs]
    # start on the addendum circle exactly
    src0 = runs[0][0]
    bounds[0][0] = evaluator.on_radius(sources[src0], bounds[0][0], r_add)
    bridges: dict[int, tuple] = {}
    k = 0
    while k < len(runs) - 1:
        sa, sb = sources[runs[k][0]], sources[runs[k + 1][0]]
        try:
            ua, ub = evaluator.intersect(sa, bounds[k][1], sb, bounds[k + 1][0])
        except SolverError:
            # next to a fold the boundary can pass through a piece of the fold's other branch
            # too short for the radius grid to see (nanometres): route the junction through it
            detour = evaluator.fold_detour(sources, sa, bounds[k][1], sb, bounds[k + 1][0])
            if detour is None:
                ua, ub, gap = evaluator.closest_approach(sa, bounds[k][1], sb, bounds[k + 1][0])
                if gap > TOLERANCES.flank_bridge:
                    raise
                bounds[k][1], bounds[k + 1][0] = ua, ub
                bridges[k] = (evaluator.at(sa, [ua])[0], evaluator.at(sb, [ub])[0])
                k += 1
                continue
            ua, i_mid, m0, m1, ub = detour
            runs.insert(k + 1, (i_mid, runs[k][2], runs[k][2]))
            bounds.insert(k + 1, [m0, m1])
            bounds[k][1], bounds[k + 2][0] = ua, ub
            k += 2
            continue
        bounds[k][1], bounds[k + 1][0] = ua, ub
        k += 1
    last = sources[runs[-1][0]]
    X_end = evaluator.at(last, np.array([bounds[-1][1]]))[0]
    r_end = float(np.hypot(*X_end))
    if r_end < r_ded - 1e-9 and top == radii.size - 1:
        bounds[-1][1] = evaluator.on_radius(last, bounds[-1][1], r_ded)
        r_end = r_ded
    elif top < radii.size - 1:
        # the source ends below r_ded: end it at its outermost point (the apex of its reach)
        bounds[-1][1] = evaluator.apex(last, bounds[-1][0], bounds[-1][1])
        X_end = evaluator.at(last, np.array([bounds[-1][1]]))[0]
        r_end = float(np.hypot(*X_end))
        # an envelope branch that peaks at the tip corner A hands over to A's own path, which
        # climbs on to its apex (often by well under the radius grid's step, so found here)
        if last[2] == "envelope" and bounds[-1][1] == 0.0:
            i_tip = next(i for i, src in enumerate(sources) if src[2] == "tip-path")
            tip = sources[i_tip]
            phi_A = float(branch_phi(envelope, domain.branch(last[3]), [0.0])[0])
            phi_top = evaluator.apex(tip, phi_A - 0.05, phi_A + 0.05)
            r_top = float(np.hypot(*evaluator.at(tip, [phi_top])[0]))
            if r_top > r_end + 1e-12:
                runs.append((i_tip, top, top))
                bounds.append([phi_A, phi_top])
                r_end = r_top
    for k, ((src, _, _), (t0, t1)) in enumerate(zip(runs, bounds)):
        _, _, kind, curve = sources[src]
        if t0 == t1 and len(runs) > 1:
            # a source that leads at one radius only (its run closed to a point): no piece; its
            # neighbours meet there exactly. Sampled, it would be repeated points (issue 14's hang).
            continue
        pieces.append(FlankPiece(kind=kind, curve=curve, t0=float(t0), t1=float(t1)))
        if k in bridges:
            p0, p1 = bridges[k]
            if np.linalg.norm(p1 - p0) > 0:
                pieces.append(FlankPiece(kind="bridge", curve=0, t0=0.0, t1=1.0,
                                         ends=(tuple(map(float, p0)), tuple(map(float, p1)))))
    flank = CircularSplineFlank(envelope, domain, pieces, r_add, r_ded)
    if r_end < r_ded - 1e-12:
        X_end = flank.evaluate_piece(pieces[-1], [pieces[-1].t1])[0][0]
        pieces.append(FlankPiece(kind="radial", curve=0, t0=r_end, t1=r_ded,
                                 psi=float(np.arctan2(X_end[0], X_end[1]))))
    if flank.psi_add >= half_pitch_angle:
        raise DesignError("circular_spline.addendum_clearance", _c1(envelope, r_add),
                          f"the circular spline's tooth has no tip land: its flanks meet at "
                          f"ψ = {np.degrees(flank.psi_add):.4f}° ≥ half pitch {np.degrees(half_pitch_angle):.4f}°; "
                          "raise addendum_clearance")
    if backlash_rotation:
        land = half_pitch_angle - flank.psi_add
        if backlash_rotation >= land:
            j = 2.0 * backlash_rotation                     # reported as the angle it takes both ways
            raise DesignError("circular_spline.backlash", None,
                              f"a backlash allowance turning each flank by {np.degrees(backlash_rotation) * 60:.3f} "
                              f"arcmin (the spaces widen by {np.degrees(j) * 60:.3f} arcmin) leaves no tip land: "
                              f"at most {np.degrees(land) * 60:.3f} arcmin a flank fits; lower the backlash")
        flank.rotation = float(backlash_rotation)
    return flank


class _Evaluator:
    """Exact evaluation of boundary sources for the junction solves."""

    def __init__(self, envelope: Envelope, domain: ConjugateDomain):
        self.envelope = envelope
        self.domain = domain

    def at(self, source, u: np.ndarray) -> np.ndarray:
        _, _, kind, curve = source
        u = np.atleast_1d(np.asarray(u, float))
        if kind == "tip-path":
            return self.envelope.point(np.zeros_like(u), u)[0]
        if kind == "root-path":
            return self.envelope.point(np.full_like(u, self.envelope.tooth.l2), u)[0]
        branch = self.domain.branch(curve)
        u = np.clip(u, branch.s.min(), branch.s.max())
        return self.envelope.point(u, branch_phi(self.envelope, branch, u))[0]

    def fold_detour(self, sources, sa, ua: float, sb, ub: float):
        """Join ``sa`` to ``sb`` through the other branch of a fold; None if no fold fits.

        Returns (u on sa, index of the middle source, its start, its end, u on sb).
        """
        def index(curve):
            return next((i for i, src in enumerate(sources) if src[2] == "envelope" and src[3] == curve), None)
        for fold in self.domain.folds:
            pair = (1, 2) if fold.arc == "convex" else (3, 4)
            for first, other in ((sb, sa), (sa, sb)):
                if first[2] != "envelope" or first[3] not in pair:
                    continue
                mid_curve = pair[1] if first[3] == pair[0] else pair[0]
                if other[2] == "envelope" and other[3] == mid_curve:
                    continue
                if index(mid_curve) is None:        # the fold's other branch does not exist
                    continue
                mid = sources[index(mid_curve)]
                try:
                    if first is sb:         # sa → mid (crossing) → fold → sb
                        u_a, u_m = self.intersect(sa, ua, mid, fold.s)
                        return u_a, index(mid_curve), u_m, fold.s, fold.s
                    u_m, u_b = self.intersect(mid, fold.s, sb, ub)   # sa → fold → mid → sb
                    return fold.s, index(mid_curve), fold.s, u_m, u_b
                except SolverError:
                    continue
        return None

    def closest_approach(self, sa, ua: float, sb, ub: float) -> tuple[float, float, float]:
        """Parameters of the closest points of two sources near (ua, ub), and their distance."""
        (la, ha), (lb, hb) = self.limits(sa), self.limits(sb)
        wa, wb = 0.05 * (ha - la), 0.05 * (hb - lb)
        for _ in range(3):          # zoom in twice around the closest pair
            ta = np.clip(np.linspace(ua - wa, ua + wa, 201), la, ha)
            tb = np.clip(np.linspace(ub - wb, ub + wb, 201), lb, hb)
            A, B = self.at(sa, ta), self.at(sb, tb)
            dist = np.linalg.norm(A[:, None, :] - B[None, :, :], axis=2)
            i, j = np.unravel_index(np.argmin(dist), dist.shape)
            ua, ub = float(ta[i]), float(tb[j])
            wa, wb = 4.0 * (ta[1] - ta[0]), 4.0 * (tb[1] - tb[0])
        return ua, ub, float(dist[i, j])

    def limits(self, source) -> tuple[float, float]:
        _, par, kind, curve = source
        if kind in ("tip-path", "root-path"):
            return float(par.min()), float(par.max())
        branch = self.domain.branch(curve)
        return float(branch.s.min()), float(branch.s.max())

    def on_radius(self, source, u_guess: float, radius: float) -> float:
        """Parameter where the source crosses ``radius``, nearest ``u_guess``.

        The crossing is bracketed on the source's own exact samples (never past
        its parameter limits) and refined by the checked solver.
        """
        P, par = source[0], source[1]
        r = np.hypot(P[:, 0], P[:, 1]) - radius
        k = np.nonzero(r[:-1] * r[1:] <= 0)[0]
        if k.size == 0:
            raise SolverError(f"{source[2]} {source[3]} never reaches radius {radius:.6f} mm "
                              f"(it spans {r.min() + radius:.6f} … {r.max() + radius:.6f} mm)")
        k = int(k[np.argmin(np.abs(par[k] - u_guess))])
        g = lambda u, idx: np.hypot(*self.at(source, u).T) - radius  # noqa: E731
        return float(bracketed_roots(g, np.array([par[k]]), np.array([par[k + 1]]),
                                     what=f"{source[2]} {source[3]} on radius {radius:.6f} mm",
                                     ftol=TOLERANCES.branch_intersection)[0])

    def apex(self, source, u0: float, u1: float) -> float:
        """Parameter of the source's outermost point near [u0, u1], within its own limits."""
        from scipy.optimize import minimize_scalar
        lo, hi = sorted((u0, u1))
        span = hi - lo
        lim_lo, lim_hi = self.limits(source)
        a, b = max(lo - 0.5 * span, lim_lo), min(hi + 0.5 * span, lim_hi)
        radius = lambda u: float(np.hypot(*self.at(source, [u])[0]))  # noqa: E731
        r = minimize_scalar(lambda u: -radius(u), bounds=(a, b), method="bounded",
                            options={"xatol": 1e-14})
        # a bounded search never returns its end points: compare them explicitly
        return float(max((r.x, a, b), key=radius))

    def intersect(self, sa, ua: float, sb, ub: float) -> tuple[float, float]:
        # an envelope branch meets the path of the corner it ends on (A at s = 0, C at s = l2)
        # tangentially, at that corner: the junction is exact there and Newton is not needed
        l2 = self.envelope.tooth.l2
        for env_src, u_env, path_src, first in ((sa, ua, sb, True), (sb, ub, sa, False)):
            if env_src[2] != "envelope" or path_src[2] not in ("tip-path", "root-path"):
                continue
            s_end = 0.0 if path_src[2] == "tip-path" else l2
            branch = self.domain.branch(env_src[3])
            if branch.s.min() <= s_end <= branch.s.max() and abs(u_env - s_end) < 0.05 * l2:
                phi_end = float(branch_phi(self.envelope, branch, [s_end])[0])
                return (s_end, phi_end) if first else (phi_end, s_end)
        # the two roots of one arc meet at its fold: that point is the junction, exactly
        if sa[2] == sb[2] == "envelope" and {sa[3], sb[3]} in ({1, 2}, {3, 4}):
            arc = "convex" if sa[3] in (1, 2) else "concave"
            fold = next((f for f in self.domain.folds if f.arc == arc), None)
            if fold is not None and abs(ua - fold.s) < 0.05 and abs(ub - fold.s) < 0.05:
                return fold.s, fold.s
        # without folds, curve 1 runs on into curve 3 (and 2 into 4) through B: one smooth
        # curve, so the two meet tangentially at s = l1 exactly
        l1 = self.envelope.tooth.l1
        if sa[2] == sb[2] == "envelope" and {sa[3], sb[3]} in ({1, 3}, {2, 4}) \
                and abs(ua - l1) < 0.05 * l2 and abs(ub - l1) < 0.05 * l2:
            pa = self.at(sa, [l1])[0]
            pb = self.at(sb, [l1])[0]
            if np.linalg.norm(pa - pb) < TOLERANCES.branch_intersection:
                closed = self.swallowtail(sa, sb, l1)
                return (l1, l1) if closed is None else closed
        guess = _polyline_crossing(sa[0], sa[1], sb[0], sb[1], ua, ub)
        if guess is not None:
            ua, ub = guess
        return self._crossing(sa, ua, sb, ub)

    def swallowtail(self, sa, sb, s_join: float) -> tuple[float, float] | None:
        """Where ``sa`` crosses ``sb`` short of a cusp next to the point s = ``s_join`` that both reach
        (B, where curve 1 runs on into curve 3, or 2 into 4); None when neither branch has such a cusp.

        Pieces run from the tip circle toward the root, so ``sa`` arrives at B with its radius rising and
        ``sb`` leaves it rising: one smooth curve. An envelope branch with a cusp next to B (a point where
        the envelope stops and turns back, the onset of undercut) arrives, or leaves, falling instead:
        through B the flank would run out to the cusp, back to B and out again along the other branch,
        a loop a few micrometres long and nanometres wide that lies inside the swept flexspline tooth
        and that no B-spline can follow (seed 5351 of the sweep: 1.35 µm). The flank is then each branch
        up to where they cross, short of the cusp (of both cusps, when both turn): a corner of a few
        milliradians. The side of B each branch lies on follows from its curve: 1-2 on the first arc
        (s < l1), 3-4 on the second.
        """
        l2 = self.envelope.tooth.l2
        side_a, side_b = (-1.0 if src[3] in (1, 2) else 1.0 for src in (sa, sb))
        step = 1e-6 * l2
        r_join = float(np.hypot(*self.at(sa, [s_join])[0]))
        a_turns = float(np.hypot(*self.at(sa, [s_join + side_a * step])[0])) > r_join    # arrives falling
        b_turns = float(np.hypot(*self.at(sb, [s_join + side_b * step])[0])) < r_join    # leaves falling
        if not (a_turns or b_turns):
            return None
        cusp_a = self._cusp(sa, s_join, side_a, outermost=True) if a_turns else None
        cusp_b = self._cusp(sb, s_join, side_b, outermost=False) if b_turns else None
        if (a_turns and cusp_a is None) or (b_turns and cusp_b is None):
            return None
        span = max(abs(c - s_join) for c in (cusp_a, cusp_b) if c is not None)

        def past(cusp, side):           # a branch past its cusp (away from B), or from B when it has none
            start = s_join if cusp is None else cusp
            return np.linspace(start, start + side * 4.0 * span, 801)
        ta, tb = past(cusp_a, side_a), past(cusp_b, side_b)
        guess = _first_crossing(self.at(sa, ta), ta, self.at(sb, tb), tb)
        if guess is None:
            return None
        try:
            x = self._crossing(sa, guess[0], sb, guess[1])
        except SolverError:
            return None
        short_of = all(c is None or side * (u - c) > 0.0 for c, side, u in ((cusp_a, side_a, x[0]), (cusp_b, side_b, x[1])))
        return x if short_of else None

    def _cusp(self, source, s_join: float, side: float, outermost: bool) -> float | None:
        """Where ``source`` turns back next to B: its outermost (or innermost) point on the side ``side`` of
        B, within 5 % of the tooth's arc length and the branch's limits, found on samples spaced
        geometrically from B (a cusp can lie a micrometre from it) and refined; None when that is the
        window's far end (the branch does not turn back there)."""
        from scipy.optimize import minimize_scalar
        lo, hi = self.limits(source)
        reach = min(0.05 * self.envelope.tooth.l2, (hi - s_join) if side > 0 else (s_join - lo))
        if reach <= 0.0:
            return None
        t = s_join + side * reach * np.r_[0.0, np.geomspace(1e-7, 1.0, 2000)]
        sign = -1.0 if outermost else 1.0
        r = sign * np.hypot(*self.at(source, t).T)
        k = int(np.argmin(r))
        if k == 0 or k == len(t) - 1:
            return None
        a, b = sorted((t[k - 1], t[k + 1]))
        res = minimize_scalar(lambda u: sign * float(np.hypot(*self.at(source, [u])[0])), bounds=(a, b),
                              method="bounded", options={"xatol": 1e-14})
        return float(res.x)

    def _crossing(self, sa, ua: float, sb, ub: float) -> tuple[float, float]:
        """Newton's method on sa(ua) = sb(ub) from the guess, within both sources' limits."""
        (la, ha), (lb, hb) = self.limits(sa), self.limits(sb)
        x = np.array([min(max(ua, la), ha), min(max(ub, lb), hb)])
        h = np.array([_scale(sa), _scale(sb)]) * 1e-4
        for _ in range(30):
            Pa = self.at(sa, [x[0], x[0] + h[0], x[0] - h[0]])
            Pb = self.at(sb, [x[1], x[1] + h[1], x[1] - h[1]])
            res = Pa[0] - Pb[0]
            if np.linalg.norm(res) < 1e-13:
                break
            J = np.column_stack([(Pa[1] - Pa[2]) / (2 * h[0]), -(Pb[1] - Pb[2]) / (2 * h[1])])
            if abs(np.linalg.det(J)) < 1e-12 * np.abs(J).max() ** 2:
                raise SolverError(f"{sa[2]} {sa[3]} and {sb[2]} {sb[3]} meet tangentially on the "
                                  "circular spline's flank; no exact junction")
            step = np.linalg.solve(J, res)
            x = x - step
        gap = float(np.linalg.norm(self.at(sa, [x[0]])[0] - self.at(sb, [x[1]])[0]))
        if gap > TOLERANCES.branch_intersection or not (la - 1e-9 <= x[0] <= ha + 1e-9
                                                        and lb - 1e-9 <= x[1] <= hb + 1e-9):
            raise SolverError(f"junction of {sa[2]} {sa[3]} and {sb[2]} {sb[3]} on the circular spline's "
                              f"flank did not converge (gap {gap:.3g} mm)")
        return float(x[0]), float(x[1])


def _scale(source) -> float:
    return 1e-3 if source[2] in ("tip-path", "root-path") else 1e-2


def _c1(envelope: Envelope, r_add: float) -> float:
    """The addendum clearance behind a tip circle, for messages (rounded off binary noise)."""
    return float(f"{r_add - envelope.kin.curve.a - envelope.tooth.y_root:.10g}")
