"""The involute flexspline tooth (``[tooth] profile = "involute"``) in the local frame S1 (docs/method.md §11).

The tooth is an external involute gear tooth on the undeformed flexspline: the
gear centre G = (0, −r_m) in S1 (the origin O1 is on the neutral layer, r_m
below the pitch point's radius by hf + d/2), the pitch circle r_p = m·Zr/2, the
base circle r_b = r_p·cos α, the tip circle r_a = r_p + ha and the root circle
r_f = r_p − hf = r_m + d/2 (the root line of §2). The tooth is π·m/(1 + k) thick
on the pitch circle, as the double arc is on its pitch line.

With e(θ) = (sin θ, cos θ) the unit vector at angle θ from the tooth axis
(toward +X1) and e′(θ) = (cos θ, −sin θ), the right flank's involute is, for the
roll angle t ≥ 0,

    P(t) = G + r_b·(e(θ) + t·e′(θ)),   θ = ψ_b − t,   ψ_b = π/(Zr·(1 + k)) + inv α

(inv α = tan α − α): its polar angle about G from the axis is ψ_b − inv(α_r) at
radius r = r_b·√(1 + t²). Its arc length from the base circle is r_b·t²/2, its
unit tangent toward growing t is e(θ), its normal into the tooth space e′(θ),
and its centre of curvature the base-circle point G + r_b·e(θ) (radius r_b·t).

From the tip, the right flank is

* a tip fillet of radius r_t = tip_fillet_coef·m, convex, tangent to the tip
  circle and to the involute (none when r_t = 0: A is then a sharp corner on
  the tip circle, as on the double arc);
* the involute, from roll angle t_1 down to t_2;
* a root fillet of radius r_r = root_fillet_coef·m, concave, tangent to the
  involute and to the root circle; its end on the root circle is C.

Each fillet's tangency is closed-form: the centre of a circle of radius r
tangent to the involute at t is P(t) ∓ r·e′(θ), at distance
√(r_b² + (r_b·t ∓ r)²) from G, so

    r_b·t_1 = r_t + √((r_a − r_t)² − r_b²),   r_b·t_2 = √((r_f + r_r)² − r_b²) − r_r .

By arc length s from A: the tip fillet on [0, L_t], the involute on [L_t, l1]
with t(s) = √(t_1² − 2(s − L_t)/r_b), the root fillet on [l1, l2]; l1 is where
the flank turns concave (the envelope's B). Every point is exact to round-off.

For the outlines, the analysis and the CAD layer the involute is also given as
a chain of tangent-continuous circular arcs (biarcs) within
:data:`ARC_FIT_TOLERANCE` of it, measured (:attr:`InvoluteTooth.arc_deviation`).

numpy only.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property
from typing import TYPE_CHECKING, ClassVar

import numpy as np

from ..errors import DesignError, SolverError
from .curves import Arc, Involute
from .tooth import FlankSpan, ToothForm, flank_arc

if TYPE_CHECKING:
    from ..design import Design

__all__ = ["InvoluteTooth", "DEFAULTS", "ARC_FIT_TOLERANCE", "involute_function"]

#: the involute's keys when a design leaves them out: pressure angle (deg), tip and root fillet radii (·m)
DEFAULTS = {"pressure_angle_deg": 20.0, "tip_fillet_coef": 0.0, "root_fillet_coef": 0.25}
#: the arc spline stands in for the involute to within this, mm (1 nm): far below the spline fit,
#: the interference tolerance and every machining tolerance
ARC_FIT_TOLERANCE = 1e-6


def involute_function(alpha):
    """inv α = tan α − α."""
    return np.tan(alpha) - alpha


def _e(theta):
    return np.stack([np.sin(theta), np.cos(theta)], -1)


def _e1(theta):
    return np.stack([np.cos(theta), -np.sin(theta)], -1)


@dataclass(frozen=True)
class InvoluteTooth(ToothForm):
    """An involute tooth with a tip fillet (optional) and a root fillet; see the module doc."""

    profile: ClassVar[str] = "involute"
    keys: ClassVar[tuple[str, ...]] = ("pressure_angle_deg", "tip_fillet_coef", "root_fillet_coef")
    defaults: ClassVar[dict[str, float]] = DEFAULTS
    shape_hint: ClassVar[str] = "the involute (pressure_angle_deg, ha_coef, hf_coef, k)"

    r_m: float            # neutral radius; the gear centre G is (0, -r_m)
    r_b: float            # base circle
    psi_b: float          # half angle of the tooth at the base circle, from the axis
    r_a: float            # tip circle
    r_f: float            # root circle
    r_t: float            # tip fillet radius (0: none)
    r_r: float            # root fillet radius
    t1: float             # roll angle where the involute meets the tip fillet (or the tip circle)
    t2: float             # roll angle where it meets the root fillet
    q_t: tuple[float, float]   # tip fillet centre, S1
    a_t0: float           # polar angle about q_t at A
    q_r: tuple[float, float]   # root fillet centre, S1
    a_r0: float           # angle θ of the root fillet at its start (point q_r − r_r·(cos θ, sin θ))
    L_t: float            # arc length of the tip fillet
    l1: float
    l2: float
    y_root: float
    y_tip: float
    half_pitch: float

    # ------------------------------------------------------------------ construction
    @classmethod
    def from_design(cls, design: "Design") -> "InvoluteTooth":
        t, m = design.tooth, design.gear.module
        opt = lambda key: DEFAULTS[key] if getattr(t, key) is None else getattr(t, key)  # noqa: E731
        return cls.build(module=m, z=design.gear.z_flex, ha=t.ha_coef * m, hf=t.hf_coef * m,
                         d=design.flexspline.d, k=t.k, alpha_deg=opt("pressure_angle_deg"),
                         r_t=opt("tip_fillet_coef") * m, r_r=opt("root_fillet_coef") * m)

    @classmethod
    def build(cls, module: float, z: int, ha: float, hf: float, d: float, k: float,
              alpha_deg: float, r_t: float, r_r: float) -> "InvoluteTooth":
        """The tooth from its keys (lengths mm); DesignError naming the key that makes it impossible."""
        alpha = math.radians(alpha_deg)
        r_p = module * z / 2.0
        r_b = r_p * math.cos(alpha)
        r_a, r_f = r_p + ha, r_p - hf
        r_m = r_f - d / 2.0
        psi_b = math.pi / (z * (1.0 + k)) + float(involute_function(alpha))
        # the tip: the fillet's centre must lie outside the base circle, the tooth must not come to a point
        if r_a - r_t <= r_b:
            raise DesignError("tooth.tip_fillet_coef" if r_t > 0 else "tooth.pressure_angle_deg",
                              r_t / module if r_t > 0 else alpha_deg,
                              f"the tip circle r_a = {r_a:.6g} mm less the tip fillet {r_t:.6g} mm lies inside "
                              f"the base circle r_b = r_p·cos α = {r_b:.6g} mm: no involute reaches the tip")
        t1 = (r_t + math.sqrt((r_a - r_t) ** 2 - r_b ** 2)) / r_b
        # the root: the fillet must meet the involute on or above the base circle
        reach = (r_f + r_r) ** 2 - r_b ** 2
        if reach <= r_r ** 2:
            need = (r_b ** 2 - r_f ** 2) / (2.0 * r_f * module)
            raise DesignError("tooth.root_fillet_coef", r_r / module,
                              f"undercut root: the root circle r_f = {r_f:.6g} mm lies inside the base circle "
                              f"r_b = {r_b:.6g} mm and a root fillet of {r_r:.6g} mm does not reach the "
                              f"involute; use root_fillet_coef above {need:.4g}, a smaller hf_coef or a "
                              "larger pressure_angle_deg")
        t2 = (math.sqrt(reach) - r_r) / r_b
        if t2 >= t1:
            raise DesignError("tooth.root_fillet_coef", r_r / module,
                              f"the fillets leave no involute: the root fillet meets it at roll angle "
                              f"{t2:.6g} rad, above the tip's {t1:.6g} rad; use smaller fillets or a larger "
                              "ha_coef + hf_coef")
        G = np.array([0.0, -r_m])
        th1, th2 = psi_b - t1, psi_b - t2
        P1 = G + r_b * (_e(th1) + t1 * _e1(th1))
        P2 = G + r_b * (_e(th2) + t2 * _e1(th2))
        # tip fillet: centre inside the tooth, tangent to the tip circle on the line G → centre
        q_t = P1 - r_t * _e1(th1)
        u_t = (q_t - G) / np.linalg.norm(q_t - G)
        A = G + r_a * u_t
        a_t0 = math.atan2(u_t[1], u_t[0])
        sweep_t = a_t0 - math.atan2(-math.sin(th1), math.cos(th1))      # down to the involute's normal
        if A[0] <= 0.0:
            psi_a = psi_b - float(involute_function(math.acos(r_b / r_a)))   # the involute's own half angle there
            if r_t > 0.0 and psi_a > 0.0:
                raise DesignError("tooth.tip_fillet_coef", r_t / module,
                                  f"the tip fillets of the two flanks cross before the tip circle r_a = {r_a:.6g} mm "
                                  "(the tip land would have negative width): use a smaller tip_fillet_coef")
            raise DesignError("tooth.ha_coef", ha / module,
                              f"the tooth comes to a point below the tip circle r_a = {r_a:.6g} mm (its half "
                              f"width there is {A[0]:.4g} mm): use a smaller ha_coef, a smaller k or a "
                              "smaller pressure_angle_deg")
        L_t = r_t * sweep_t
        L_inv = r_b * (t1 * t1 - t2 * t2) / 2.0
        l1 = L_t + L_inv
        # root fillet: centre in the space, tangent to the root circle on the line G → centre
        q_r = P2 + r_r * _e1(th2)
        u_r = (q_r - G) / np.linalg.norm(q_r - G)
        a_r0 = -th2                                    # (cos, sin) of it is the involute's normal e′(θ2)
        sweep_r = math.atan2(u_r[1], u_r[0]) - a_r0
        C = G + r_f * u_r
        half_pitch = math.pi * module / 2.0
        if math.atan2(C[0], C[1] - G[1]) >= math.pi / z:
            raise DesignError("tooth.root_fillet_coef", r_r / module,
                              "the root land has no width: the root fillets of neighbouring teeth cross "
                              "before the root circle; use a smaller root_fillet_coef or hf_coef, or a "
                              "larger k")
        return cls(r_m=r_m, r_b=r_b, psi_b=psi_b, r_a=r_a, r_f=r_f, r_t=r_t, r_r=r_r, t1=t1, t2=t2,
                   q_t=(float(q_t[0]), float(q_t[1])), a_t0=a_t0, q_r=(float(q_r[0]), float(q_r[1])),
                   a_r0=a_r0, L_t=L_t, l1=l1, l2=l1 + r_r * sweep_r, y_root=d / 2.0, y_tip=d / 2.0 + hf + ha,
                   half_pitch=half_pitch)

    # ------------------------------------------------------------------ the exact flank
    def roll_angle(self, s) -> np.ndarray:
        """Roll angle t of the involute at arc length s (mm from A; meaningful on [L_t, l1])."""
        s = np.asarray(s, float)
        return np.sqrt(np.maximum(self.t1 ** 2 - 2.0 * (s - self.L_t) / self.r_b, 0.0))

    def evaluate(self, s):
        s = np.atleast_1d(np.asarray(s, dtype=float))
        tip, root = s < self.L_t, s > self.l1
        # involute (tangent −e(θ) along s, toward the base circle; curvature −e′(θ)/(r_b·t))
        t = np.clip(self.roll_angle(s), self.t2, self.t1)
        th = self.psi_b - t
        e, e1 = _e(th), _e1(th)
        G = np.array([0.0, -self.r_m])
        xy = G + self.r_b * (e + t[:, None] * e1)
        dxy = -e
        ddxy = -e1 / (self.r_b * t)[:, None]
        if tip.any():           # tip fillet, convex: angle a_t0 − s/r_t about q_t
            a = self.a_t0 - s[tip] / self.r_t
            c, sn = np.cos(a), np.sin(a)
            xy[tip] = np.stack([self.q_t[0] + self.r_t * c, self.q_t[1] + self.r_t * sn], -1)
            dxy[tip] = np.stack([sn, -c], -1)
            ddxy[tip] = np.stack([-c, -sn], -1) / self.r_t
        if root.any():          # root fillet, concave: q_r − r_r·(cos θ, sin θ), θ = a_r0 + (s − l1)/r_r
            a = self.a_r0 + (s[root] - self.l1) / self.r_r
            c, sn = np.cos(a), np.sin(a)
            xy[root] = np.stack([self.q_r[0] - self.r_r * c, self.q_r[1] - self.r_r * sn], -1)
            dxy[root] = np.stack([sn, -c], -1)
            ddxy[root] = np.stack([c, sn], -1) / self.r_r
        return xy, dxy, ddxy

    def spans(self) -> tuple[FlankSpan, ...]:
        out = [FlankSpan("tip-fillet", 0.0, self.L_t)] if self.L_t > 0.0 else []
        return tuple(out + [FlankSpan("involute", self.L_t, self.l1), FlankSpan("root-fillet", self.l1, self.l2)])

    def involute(self) -> Involute:
        """The flank's involute from the tip side (roll angle t_1) to the root side (t_2), exact:
        e(θ) = (sin θ, cos θ) is the polar direction π/2 − θ, so the base angle is π/2 − ψ_b."""
        return Involute(np.array([0.0, -self.r_m]), self.r_b, math.pi / 2.0 - self.psi_b, self.t1, self.t2,
                        label="involute")

    def flank_curves(self):
        out = [] if self.L_t <= 0.0 else [self._arc_spline[0][0]]
        return tuple(out + [self.involute(), self._arc_spline[0][-1]])

    # ------------------------------------------------------------------ the arc spline
    def flank_arcs(self) -> tuple[Arc, ...]:
        return self._arc_spline[0]

    @property
    def arc_deviation(self) -> float:
        return self._arc_spline[1]

    @cached_property
    def _arc_spline(self) -> tuple[tuple[Arc, ...], float]:
        out = []
        if self.L_t > 0.0:
            out.append(flank_arc(self.q_t, self.r_t, self.a_t0, self.a_t0 - self.L_t / self.r_t, "tip-fillet"))
        arcs, dev = _biarc_spline(self, self.L_t, self.l1, ARC_FIT_TOLERANCE)
        out += arcs
        out.append(flank_arc(self.q_r, self.r_r, np.pi + self.a_r0,
                             np.pi + self.a_r0 + (self.l2 - self.l1) / self.r_r, "root-fillet"))
        return tuple(out), dev


def _arc_through(P0, T0, P1, label: str) -> Arc:
    """The arc that leaves P0 along T0 and ends at P1 (convex: turning clockwise, as the involute does)."""
    v = P1 - P0
    cross = T0[0] * v[1] - T0[1] * v[0]
    kappa = 2.0 * cross / float(v @ v)                   # signed curvature, > 0 turning counter-clockwise
    c = P0 + np.array([-T0[1], T0[0]]) / kappa
    a0 = math.atan2(P0[1] - c[1], P0[0] - c[0])
    a1 = math.atan2(P1[1] - c[1], P1[0] - c[0])
    a1 = a0 - ((a0 - a1) % (2.0 * math.pi)) if kappa < 0 else a0 + ((a1 - a0) % (2.0 * math.pi))
    return flank_arc(c, abs(1.0 / kappa), a0, a1, label)       # convex (clockwise) where kappa < 0


def _biarc(P0, T0, P1, T1) -> list[Arc]:
    """Two tangent arcs from (P0, T0) to (P1, T1), joined at the equal-tangent-length point."""
    v = P1 - P0
    t = T0 + T1
    vt, vv = float(v @ t), float(v @ v)
    d = vv / (vt + math.sqrt(vt * vt + 2.0 * (1.0 - float(T0 @ T1)) * vv))
    J = 0.5 * ((P0 + d * T0) + (P1 - d * T1))
    return [_arc_through(P0, T0, J, "involute"), _arc_through(P1, -T1, J, "involute")]


def _arc_distance(arc: Arc, P: np.ndarray) -> np.ndarray:
    """Distance of points (n, 2) from the arc (its circle within its span, else its nearer end), mm."""
    c = np.asarray(arc.center)
    ang = np.arctan2(P[:, 1] - c[1], P[:, 0] - c[0])
    inside = (ang - arc.low) % (2.0 * np.pi) <= arc.high - arc.low
    ends = np.array([arc.start, arc.end])
    to_end = np.min(np.linalg.norm(P[:, None, :] - ends[None], axis=2), axis=1)
    return np.where(inside, np.abs(np.hypot(P[:, 0] - c[0], P[:, 1] - c[1]) - arc.radius), to_end)


def _biarc_spline(tooth: InvoluteTooth, s0: float, s1: float, tol: float) -> tuple[list[Arc], float]:
    """The involute on [s0, s1] as biarcs on equal spans, doubled until every exact sample is within tol.

    Returns the arcs and the largest distance measured (17 exact points per span); SolverError if
    1024 arcs do not reach ``tol``.
    """
    n = 2
    while True:
        knots = np.linspace(s0, s1, n + 1)
        X, T, _ = tooth.evaluate(knots)
        arcs, worst = [], 0.0
        for i in range(n):
            pair = _biarc(X[i], T[i], X[i + 1], T[i + 1])
            # the second arc was built backward from P1: turn it to run P0 → P1 like the first
            pair[1] = pair[1].reversed()
            check = tooth.point(np.linspace(knots[i], knots[i + 1], 17))
            dist = np.minimum(_arc_distance(pair[0], check), _arc_distance(pair[1], check))
            worst = max(worst, float(dist.max()))
            arcs += pair
        if worst <= tol:
            return arcs, worst
        if n >= 512:
            raise SolverError(f"the involute's arc spline stays {worst * 1e6:.3g} nm from it with {2 * n} arcs "
                              f"(tolerance {tol * 1e6:.3g} nm)")
        n *= 2
