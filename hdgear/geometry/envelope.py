"""The envelope condition (eq. 12) and the conjugate domain.

With X2(s, φ) = R(β)·Y(s) + P(φ) (eq. 11), the envelope condition is

    f(s, φ) = ∂x2/∂s·∂y2/∂φ − ∂x2/∂φ·∂y2/∂s = 0 .

Because R is a rotation, f is a cross product that can be taken in S1:

    f = Y'(s) × (β'(φ)·J·Y(s) + R(β)ᵀ·P'(φ)),   J·(x, y) = (y, −x),

which separates into functions of s and of φ, so f on an (s, φ) grid is three
outer products. For each s the roots φ in (−90°, 90°) are bracketed on a grid and
refined (checked) to round-off. f falls through zero at the low root (curves 1
and 3: conjugate region I) and rises through zero at the high root (curves 2 and
4: region II); that sign is the label. "Convex arc" and "concave arc" are the
flank's parts either side of B, s in [0, l1] and [l1, l2], for every tooth form
(:class:`~hdgear.geometry.tooth.ToothForm`). Near B the two roots of each part
merge in a fold; the fold points are solved exactly (f = ∂f/∂φ = 0) and end the
branches, so the inner ends of the regions do not depend on sampling.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..errors import SolverError
from ..tolerances import TOLERANCES
from .neutral import Kinematics
from .rootfind import bracketed_roots
from .tooth import ToothForm

__all__ = ["Envelope", "Branch", "Fold", "ConjugateDomain", "curve_absence"]

PHI_LIMIT = np.radians(89.9)


@dataclass(frozen=True)
class Branch:
    """One labelled curve of the conjugate domain, ordered by s.

    Attributes
    ----------
    curve : int
        1 and 2 on the convex arc (low and high root), 3 and 4 on the concave arc.
    s, phi : ndarray, shape (n,)
        Arc length on the flexspline flank (mm) and the conjugate angle (rad).
    point, tangent : ndarray, shape (n, 2)
        The envelope (circular-spline profile) point in S2 and its unit tangent,
        oriented with increasing s.
    residual : ndarray, shape (n,)
        f(s, φ) at each root, mm².
    """

    curve: int
    s: np.ndarray
    phi: np.ndarray
    point: np.ndarray
    tangent: np.ndarray
    residual: np.ndarray

    @property
    def arc(self) -> str:
        return "convex" if self.curve in (1, 2) else "concave"

    @property
    def region(self) -> str:
        return "I" if self.curve in (1, 3) else "II"

    @property
    def radius(self) -> np.ndarray:
        return np.hypot(self.point[:, 0], self.point[:, 1])


@dataclass(frozen=True)
class Fold:
    """Where the low and high roots of one arc merge (f = ∂f/∂φ = 0), next to the cusp at B."""

    arc: str
    s: float
    phi: float
    residual: float


@dataclass(frozen=True)
class ConjugateDomain:
    branches: list[Branch]
    folds: list[Fold]
    #: Each region's φ range (rad); region II counts curve 4 only outside ``r_clip``.
    regions: dict[str, tuple[float, float]] = field(default_factory=dict)
    r_clip: float = 0.0

    @property
    def curves(self) -> tuple[int, ...]:
        """The curves (1-4) that exist: a curve with no root of eq. (12) on its arc is absent."""
        return tuple(sorted(b.curve for b in self.branches))

    def get(self, curve: int) -> Branch | None:
        """Curve ``curve``, or None where it does not exist (a legitimate outcome for some designs)."""
        return next((b for b in self.branches if b.curve == curve), None)

    def branch(self, curve: int) -> Branch:
        """Curve ``curve``; a ``KeyError`` saying which curves exist if it does not (see :meth:`get`)."""
        b = self.get(curve)
        if b is None:
            raise KeyError(f"curve {curve} does not exist in this conjugate domain: "
                           f"{curve_absence(curve)} (curves present: {list(self.curves) or 'none'})")
        return b

    @property
    def region_notes(self) -> dict[str, str]:
        """For each region I, II missing from :attr:`regions`, why it is not defined."""
        out = {}
        for name, (a, b) in (("I", (1, 3)), ("II", (2, 4))):
            if name in self.regions:
                continue
            why = [curve_absence(c) for c in (a, b) if self.get(c) is None]
            if self.get(4) is not None and name == "II":
                why.append(f"curve 4 lies wholly inside the circular spline's tip circle r = {self.r_clip:.6f} mm")
            out[name] = "not defined: " + "; ".join(why)
        return out

    def to_json(self) -> dict:
        return {
            "branches": [{"curve": b.curve, "arc": b.arc, "s_mm": b.s.tolist(),
                          "phi_deg": np.degrees(b.phi).tolist()} for b in self.branches],
            "regions": {k: [float(np.degrees(lo)), float(np.degrees(hi))]
                        for k, (lo, hi) in self.regions.items()},
            "region_notes": self.region_notes,
            "folds": [{"arc": f.arc, "s_mm": f.s, "phi_deg": float(np.degrees(f.phi))}
                      for f in self.folds],
        }


class Envelope:
    """Conjugate solver for one flexspline tooth and one rotation relation."""

    def __init__(self, tooth: ToothForm, kinematics: Kinematics):
        self.tooth = tooth
        self.kin = kinematics

    # -------------------------------------------------------------- f(s, φ)
    def _s_terms(self, s):
        Y, dY, _ = self.tooth.evaluate(s)
        return (Y * dY).sum(-1), dY

    def _phi_terms(self, phi):
        st = self.kin.state(phi)
        c, sn = np.cos(st.beta), np.sin(st.beta)
        Qx = c * st.dP[..., 0] - sn * st.dP[..., 1]      # R(β)ᵀ·P'
        Qy = sn * st.dP[..., 0] + c * st.dP[..., 1]
        return st.dbeta, Qx, Qy

    def f_grid(self, s, phi) -> np.ndarray:
        """f on the grid s × φ, shape (len(s), len(phi))."""
        ydy, dY = self._s_terms(np.asarray(s, float))
        db, Qx, Qy = self._phi_terms(np.asarray(phi, float))
        return (-np.outer(ydy, db) + np.outer(dY[:, 0], Qy) - np.outer(dY[:, 1], Qx))

    def f(self, s, phi) -> np.ndarray:
        """f at paired points (s_i, φ_i)."""
        s, phi = np.broadcast_arrays(np.asarray(s, float), np.asarray(phi, float))
        ydy, dY = self._s_terms(s.ravel())
        db, Qx, Qy = self._phi_terms(phi.ravel())
        return (-ydy * db + dY[:, 0] * Qy - dY[:, 1] * Qx).reshape(s.shape)

    # ----------------------------------------------------------- positions
    def point(self, s, phi):
        """X2(s, φ) and the unit flank tangent R(β)·Y'(s) in S2, paired arrays."""
        Y, dY, _ = self.tooth.evaluate(np.asarray(s, float).ravel())
        st = self.kin.state(np.asarray(phi, float).ravel())
        R = st.rotation()
        X = np.einsum("nij,nj->ni", R, Y) + st.P
        T = np.einsum("nij,nj->ni", R, dY)
        return X, T

    # ------------------------------------------------------------- roots
    def roots_on_grid(self, s, n_phi: int = 721):
        """All roots for each s: arrays (s, φ, direction) with direction −1 (region I) or +1."""
        s = np.asarray(s, float)
        grid = np.linspace(-PHI_LIMIT, PHI_LIMIT, n_phi)
        F = self.f_grid(s, grid)
        sign = np.sign(F)
        i, j = np.nonzero(sign[:, :-1] * sign[:, 1:] < 0)
        exact_i, exact_j = np.nonzero(F == 0.0)
        direction = np.sign(F[i, j + 1] - F[i, j]).astype(int)
        ss = s[i]
        phi = bracketed_roots(lambda p, k: self.f(ss[k], p), grid[j], grid[j + 1],
                              what="envelope condition (eq. 12)")
        if exact_i.size:       # a grid node exactly on a root
            d_exact = np.sign(F[exact_i, np.minimum(exact_j + 1, n_phi - 1)]
                              - F[exact_i, np.maximum(exact_j - 1, 0)]).astype(int)
            ss = np.concatenate([ss, s[exact_i]])
            phi = np.concatenate([phi, grid[exact_j]])
            direction = np.concatenate([direction, d_exact])
        return ss, phi, direction

    def fold(self, arc: str, n_phi: int = 721) -> Fold | None:
        """Solve the fold of ``arc`` ('convex' or 'concave') exactly; None if the roots never merge."""
        t = self.tooth
        lo_s, hi_s = (0.0, t.l1) if arc == "convex" else (t.l1, t.l2)
        s = np.linspace(lo_s, hi_s, 81)
        ss, phi, direction = self.roots_on_grid(s, n_phi)
        count = np.array([np.sum((ss == v) & (direction < 0)) * np.sum((ss == v) & (direction > 0))
                          for v in s])
        has = count > 0
        if has.all() or not has.any():
            return None
        # the fold sits between the last s with both roots and the first without (toward B)
        if arc == "convex":
            k = np.nonzero(has)[0].max()
            s_in, s_out = s[k], s[k + 1]
        else:
            k = np.nonzero(has)[0].min()
            s_in, s_out = s[k], s[k - 1]
        sel = ss == s_in
        p_lo, p_hi = phi[sel & (direction < 0)].max(), phi[sel & (direction > 0)].min()
        s_fold, p_fold = self._newton_fold(s_in, 0.5 * (p_lo + p_hi), arc)
        f_fold = float(self.f(s_fold, p_fold))
        h = 1e-5
        fp = float(self.f(s_fold, p_fold + h) - self.f(s_fold, p_fold - h)) / (2 * h)
        # the scan's φ grid can miss two roots closer than its step, so the fold may sit up to
        # one s-step past the first root-free sample; f = ∂f/∂φ = 0 is what is checked
        step = abs(s_out - s_in)
        inside = min(s_in, s_out) - step <= s_fold <= max(s_in, s_out) + step
        if abs(f_fold) > TOLERANCES.envelope_residual or abs(fp) > 1e-6 or not inside:
            raise SolverError(f"fold of the {arc} arc did not converge (residual {f_fold:.3g}, "
                              f"df/dphi {fp:.3g}, s = {s_fold!r} near [{s_in!r}, {s_out!r}])")
        return Fold(arc=arc, s=float(s_fold), phi=float(p_fold), residual=float(f_fold))

    def _newton_fold(self, s0: float, p0: float, arc: str) -> tuple[float, float]:
        """Newton on (f, ∂f/∂φ) = 0 with central differences (one vectorised call per step)."""
        hs, hp = 1e-6, 1e-5
        x = np.array([s0, p0])
        lo_s, hi_s = (0.0, self.tooth.l1) if arc == "convex" else (self.tooth.l1, self.tooth.l2)
        for _ in range(40):
            ds = np.array([0, 0, 0, hs, hs, hs, -hs, -hs, -hs], float)
            dp = np.array([0, hp, -hp, 0, hp, -hp, 0, hp, -hp], float)
            v = self.f(np.clip(x[0] + ds, lo_s, hi_s), x[1] + dp).reshape(3, 3)
            f0, fp = v[0, 0], (v[0, 1] - v[0, 2]) / (2 * hp)
            fpp = (v[0, 1] - 2 * v[0, 0] + v[0, 2]) / hp ** 2
            fs = (v[1, 0] - v[2, 0]) / (2 * hs)
            fps = ((v[1, 1] - v[1, 2]) - (v[2, 1] - v[2, 2])) / (4 * hs * hp)
            J = np.array([[fs, fp], [fps, fpp]])
            step = np.linalg.solve(J, [f0, fp])
            x = x - step
            x[0] = np.clip(x[0], lo_s, hi_s)
            if abs(step[0]) < 1e-15 and abs(step[1]) < 1e-11:
                break
        return float(x[0]), float(x[1])

    def domain(self, n_s: int = 400, n_phi: int = 721, r_clip: float = 0.0) -> ConjugateDomain:
        """The conjugate domain: curves 1-4 sampled at ``n_s`` s-values per arc, ended at the folds.

        Samples cluster toward B (cosine spacing on each side of the fold) so the
        branches run up to their exact fold points, which are appended.
        """
        t = self.tooth
        folds = {a: self.fold(a, n_phi) for a in ("convex", "concave")}
        branches = []
        for arc, (s0, s1), curves in (("convex", (0.0, t.l1), (1, 2)),
                                      ("concave", (t.l1, t.l2), (3, 4))):
            fd = folds[arc]
            if fd is not None:
                s1, s0 = (fd.s, s0) if arc == "convex" else (s1, fd.s)
            if arc == "convex":
                s = s0 + (s1 - s0) * np.sin(np.linspace(0.0, np.pi / 2.0, n_s))
            else:
                s = s1 - (s1 - s0) * np.sin(np.linspace(0.0, np.pi / 2.0, n_s))[::-1]
            if fd is not None:      # keep the fold itself out of the grid; it is appended exactly
                s = s[:-1] if arc == "convex" else s[1:]
            ss, phi, direction = self.roots_on_grid(s, n_phi)
            for curve, want in zip(curves, (-1, 1)):
                sel = direction == want
                bs, bp = ss[sel], phi[sel]
                order = np.lexsort((bp, bs))
                bs, bp = bs[order], bp[order]
                # one root per s: where several share a direction keep the lowest φ (no design in a
                # sweep of 500 has shown a second root of one direction at one s)
                keep = np.ones(bs.size, bool)
                dup = np.nonzero(np.diff(bs) == 0)[0]
                keep[dup + 1] = False
                bs, bp = bs[keep], bp[keep]
                if fd is not None:
                    at = bs.size if arc == "convex" else 0
                    bs = np.insert(bs, at, fd.s)
                    bp = np.insert(bp, at, fd.phi)
                if bs.size == 0:
                    continue
                X, T = self.point(bs, bp)
                branches.append(Branch(curve=curve, s=bs, phi=bp, point=X, tangent=T,
                                       residual=self.f(bs, bp)))
        regions = _regions(branches, r_clip)
        return ConjugateDomain(branches=branches, folds=[f for f in folds.values() if f is not None],
                               regions=regions, r_clip=r_clip)


def curve_absence(curve: int) -> str:
    """Why curve ``curve`` can be absent: eq. (12) has no root of its direction on its arc."""
    arc = "convex arc AB" if curve in (1, 2) else "concave arc BC"
    kind = "falling (low) root" if curve in (1, 3) else "rising (high) root"
    return (f"curve {curve} does not exist (the envelope condition, eq. 12, has no {kind} "
            f"for φ in (-89.9°, 89.9°) anywhere on the {arc})")


def _regions(branches: list[Branch], r_clip: float) -> dict[str, tuple[float, float]]:
    out: dict[str, tuple[float, float]] = {}
    for region, curves in (("I", (1, 3)), ("II", (2, 4))):
        vals = []
        for b in branches:
            if b.curve not in curves:
                continue
            keep = np.ones(b.phi.size, bool) if b.curve != 4 else b.radius >= r_clip
            vals.append(b.phi[keep])
        vals = np.concatenate(vals) if vals else np.empty(0)
        if vals.size:
            out[region] = (float(vals.min()), float(vals.max()))
    return out
