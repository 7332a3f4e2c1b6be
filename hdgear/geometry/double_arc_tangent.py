"""The double circular arc with a common tangent line (``[tooth] profile = "double-arc-tangent"``), in S1.

docs/method.md §11. The right flank runs from the tip corner A down a convex arc
of radius ρa (``rho_a``) to B1, along a straight line of length L
(``line_length``) inclined at δ (``delta_deg``) to the tooth axis to B2, and up
a concave arc of radius ρf (``rho_f``) to the root corner C; every junction is
tangent-continuous. The line's unit tangent, run from the tip toward the root,
is T = (sin δ, −cos δ), and its middle is the pitch point P0 = (s_half, d/2 + hf),
s_half = π·m/(2·(1 + k)), so the tooth takes 1/(1+k) of the pitch on the pitch
line, as the double arc does (§2). Then

    B1 = P0 − (L/2)·T,   B2 = P0 + (L/2)·T,
    (Xa, Ya) = B1 − ρa·(cos δ, sin δ),   (Xf, Yf) = B2 + ρf·(cos δ, sin δ),

and with the paper's centre offsets ((Xa, Ya) = (−x1, d/2 + hf − y1),
(Xf, Yf) = (π·m/2 + x2, d/2 + hf + y2)):

    x1 = ρa·cos δ − s_half + (L/2)·sin δ     y1 = ρa·sin δ − (L/2)·cos δ
    x2 = ρf·cos δ + s_half − π·m/2 + (L/2)·sin δ     y2 = ρf·sin δ − (L/2)·cos δ

which are §2's at L = 0: the form with a zero-length line is the paper's double arc.

By arc length s from A, with αa = arcsin((d/2 + hf + ha − Ya)/ρa) and
αf = arcsin((Yf − d/2)/ρf):

* convex arc, s ∈ [0, l1], l1 = ρa·(αa − δ): (Xa, Ya) + ρa·(cos θ, sin θ), θ = αa − s/ρa (eq. 1);
* line, s ∈ [l1, lc], lc = l1 + L: B1 + (s − l1)·T, curvature 0;
* concave arc, s ∈ [lc, l2], l2 = lc + ρf·(αf − δ):
  (Xf, Yf) − ρf·(cos θ, sin θ), θ = δ + (s − lc)/ρf (eq. 2 from B2).

l1, which the envelope takes as the end of the flank's convex part (curves 1-2 on
[0, l1], 3-4 on [l1, l2]), is B1, the start of the line: the line belongs with the
concave arc. On the line Y′ = T is constant and Y = B1 + (s − l1)·T, so the
envelope condition is linear in s there, ∂f/∂s = T × β′·J·T = −β′, the sign
∂f/∂s has on the concave arc as well; on the convex arc the curvature term
reverses it, and that is why the convex arc's two roots meet in a fold toward B
while the concave arc's run on toward C. The concave arc's roots carry on along
the line and meet in their fold there (or on the concave arc), as the domain
code expects of the part [l1, l2]; put on the convex side, the line's roots
would reappear after the convex arc's fold, which that code does not allow.

Every point is exact. For the outlines, the analysis and the CAD layer, which
draw the tooth from circular arcs (:meth:`ToothForm.flank_arcs`), the line is an
arc of radius L²/(8·:data:`LINE_SAG`) through B1 and B2, its centre on the
space's side (the tooth is at most LINE_SAG thinner there, never fatter); its
largest distance from the line is :attr:`DoubleArcTangentTooth.arc_deviation`.

numpy only.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, ClassVar

import numpy as np

from ..errors import DesignError
from .curves import Arc, Line
from .tooth import FlankSpan, ToothForm, flank_arc

if TYPE_CHECKING:
    from ..design import Design

__all__ = ["DoubleArcTangentTooth", "LINE_SAG"]

#: the arc standing in for the tangent line bows this far from it at most, mm (0.1 nm): ten times
#: below the involute's arc-spline tolerance, far below every fit, interference and machining tolerance
LINE_SAG = 1e-7


@dataclass(frozen=True)
class DoubleArcTangentTooth(ToothForm):
    """Convex arc, common tangent line, concave arc; see the module doc."""

    profile: ClassVar[str] = "double-arc-tangent"
    keys: ClassVar[tuple[str, ...]] = ("rho_a", "rho_f", "delta_deg", "line_length")
    shape_hint: ClassVar[str] = "the tooth's arcs and line (rho_a, rho_f, delta_deg, line_length)"

    rho_a: float
    rho_f: float
    Xa: float
    Ya: float
    Xf: float
    Yf: float
    alpha_a: float
    alpha_f: float
    delta: float
    line_length: float
    l1: float             # la, the convex arc's length: B1, where the line starts (the envelope's B)
    lc: float             # la + L: B2, where the concave arc starts
    l2: float
    y_root: float
    y_tip: float
    half_pitch: float

    # ------------------------------------------------------------------ construction
    @classmethod
    def from_design(cls, design: "Design") -> "DoubleArcTangentTooth":
        t, m = design.tooth, design.gear.module
        if t.line_length is None:
            raise DesignError("tooth.line_length", None,
                              "the double-arc-tangent tooth needs the length of its common tangent line, mm "
                              "(0 gives the double arc without a line, profile = 'double-arc')")
        return cls.build(module=m, ha=t.ha_coef * m, hf=t.hf_coef * m, d=design.flexspline.d, k=t.k,
                         rho_a=t.rho_a, rho_f=t.rho_f, delta_deg=t.delta_deg, line_length=t.line_length)

    @classmethod
    def build(cls, module: float, ha: float, hf: float, d: float, k: float, rho_a: float, rho_f: float,
              delta_deg: float, line_length: float) -> "DoubleArcTangentTooth":
        """The tooth from its keys (lengths mm); DesignError naming the key that makes it impossible."""
        L = line_length
        if L < 0.0:
            raise DesignError("tooth.line_length", L, "must not be negative (0 is the double arc without a line)")
        delta = math.radians(delta_deg)
        sd, cd = math.sin(delta), math.cos(delta)
        y_root, y_pitch, y_tip = d / 2.0, d / 2.0 + hf, d / 2.0 + hf + ha
        s_half = math.pi * module / (2.0 * (1.0 + k))
        half_pitch = math.pi * module / 2.0
        rise = 0.5 * L * cd                     # the line's height above (and below) the pitch line
        if rise >= ha or rise >= hf:
            side, h = ("ha", ha) if ha <= hf else ("hf", hf)
            raise DesignError("tooth.line_length", L,
                              f"the line reaches {rise:.6g} mm either side of the pitch line, past the "
                              f"{'tip' if side == 'ha' else 'root'} line ({side} = {h:.6g} mm): use a line shorter "
                              f"than {2.0 * h / cd:.6g} mm, or a larger {side}_coef")
        B1 = (s_half - 0.5 * L * sd, y_pitch + rise)
        B2 = (s_half + 0.5 * L * sd, y_pitch - rise)
        Xa, Ya = B1[0] - rho_a * cd, B1[1] - rho_a * sd
        Xf, Yf = B2[0] + rho_f * cd, B2[1] + rho_f * sd
        arg_a = (y_tip - Ya) / rho_a
        if arg_a > 1.0:
            raise DesignError("tooth.rho_a", rho_a,
                              f"the convex arc cannot reach the tip line: alpha_a = asin({arg_a:.6g}); rho_a must "
                              f"be at least (ha - L·cos(delta)/2)/(1 - sin(delta)) = "
                              f"{(ha - rise) / (1.0 - sd):.6g} mm, or use a smaller ha_coef or delta_deg")
        arg_f = (Yf - y_root) / rho_f
        if arg_f > 1.0:
            raise DesignError("tooth.rho_f", rho_f,
                              f"the concave arc cannot reach the root line: alpha_f = asin({arg_f:.6g}); rho_f must "
                              f"be at least (hf - L·cos(delta)/2)/(1 - sin(delta)) = "
                              f"{(hf - rise) / (1.0 - sd):.6g} mm, or use a smaller hf_coef or delta_deg")
        alpha_a, alpha_f = math.asin(arg_a), math.asin(arg_f)   # both exceed delta: B1, B2 lie inside the lands
        x_tip = Xa + rho_a * math.cos(alpha_a)
        if x_tip < 0.0:
            raise DesignError("tooth.rho_a", rho_a,
                              f"the tip land has negative width ({2 * x_tip:.4g} mm): the two convex arcs cross "
                              "before the tip; use a larger rho_a or a smaller ha_coef or k")
        x_root = Xf - rho_f * math.cos(alpha_f)
        if x_root > half_pitch:
            raise DesignError("tooth.rho_f", rho_f,
                              f"the root land has negative width ({2 * (half_pitch - x_root):.4g} mm): the "
                              "concave arcs of neighbouring teeth cross; use a larger rho_f or k, or a smaller "
                              "hf_coef (a larger rho_f turns the arc later and brings C nearer the tooth)")
        la = rho_a * (alpha_a - delta)                  # the convex arc's length
        return cls(rho_a=rho_a, rho_f=rho_f, Xa=Xa, Ya=Ya, Xf=Xf, Yf=Yf, alpha_a=alpha_a, alpha_f=alpha_f,
                   delta=delta, line_length=L, l1=la, lc=la + L, l2=la + L + rho_f * (alpha_f - delta),
                   y_root=y_root, y_tip=y_tip, half_pitch=half_pitch)

    # ------------------------------------------------------------------ the exact flank
    @property
    def B1(self) -> np.ndarray:
        """Where the convex arc meets the line (s = l1), S1."""
        return np.array([self.Xa + self.rho_a * math.cos(self.delta), self.Ya + self.rho_a * math.sin(self.delta)])

    @property
    def B2(self) -> np.ndarray:
        """Where the line meets the concave arc (s = lc), S1."""
        return np.array([self.Xf - self.rho_f * math.cos(self.delta), self.Yf - self.rho_f * math.sin(self.delta)])

    def evaluate(self, s):
        s = np.atleast_1d(np.asarray(s, dtype=float))
        convex, concave = s <= self.l1, s > self.lc
        T = np.array([math.sin(self.delta), -math.cos(self.delta)])
        xy = self.B1 + (s - self.l1)[:, None] * T                       # the line
        dxy = np.broadcast_to(T, xy.shape).copy()
        ddxy = np.zeros_like(xy)
        t_a = self.alpha_a - s[convex] / self.rho_a                     # eq. (1)
        ca, sa = np.cos(t_a), np.sin(t_a)
        xy[convex] = np.stack([self.Xa + self.rho_a * ca, self.Ya + self.rho_a * sa], -1)
        dxy[convex] = np.stack([sa, -ca], -1)
        ddxy[convex] = np.stack([-ca, -sa], -1) / self.rho_a
        t_f = self.delta + (s[concave] - self.lc) / self.rho_f          # eq. (2), from B2
        cf, sf = np.cos(t_f), np.sin(t_f)
        xy[concave] = np.stack([self.Xf - self.rho_f * cf, self.Yf - self.rho_f * sf], -1)
        dxy[concave] = np.stack([sf, -cf], -1)
        ddxy[concave] = np.stack([cf, sf], -1) / self.rho_f
        return xy, dxy, ddxy

    def spans(self) -> tuple[FlankSpan, ...]:
        line = [FlankSpan("line", self.l1, self.lc)] if self.line_length > 0.0 else []
        return tuple([FlankSpan("convex", 0.0, self.l1)] + line + [FlankSpan("concave", self.lc, self.l2)])

    # ------------------------------------------------------------------ the arcs
    def flank_curves(self):
        convex, *_, concave = self.flank_arcs()
        if self.line_length <= 0.0:
            return (convex, concave)
        return (convex, Line(self.B1, self.B2, label="line"), concave)

    def flank_arcs(self) -> tuple[Arc, ...]:
        d = self.delta
        convex = flank_arc((self.Xa, self.Ya), self.rho_a, self.alpha_a, d, "convex")
        concave = flank_arc((self.Xf, self.Yf), self.rho_f, math.pi + d, math.pi + self.alpha_f, "concave")
        line = self._line_arc()
        return (convex, concave) if line is None else (convex, line, concave)

    def _line_arc(self) -> Arc | None:
        """The line B1 → B2 as an arc of sagitta LINE_SAG, centred on the space's side (None for L = 0)."""
        L = self.line_length
        if L <= 0.0:
            return None
        R = L * L / (8.0 * LINE_SAG) + LINE_SAG / 2.0          # chord L, sagitta LINE_SAG
        half = math.asin(L / (2.0 * R))
        n = np.array([math.cos(self.delta), math.sin(self.delta)])   # the line's normal into the space
        mid = 0.5 * (self.B1 + self.B2)
        c = mid + (R - LINE_SAG) * n
        # seen from c, the arc's points lie toward −n (polar angle π + δ), B1 on the tip side
        a_mid = math.pi + self.delta
        return flank_arc(c, R, a_mid - half, a_mid + half, "line")

    @property
    def arc_deviation(self) -> float:
        return LINE_SAG if self.line_length > 0.0 else 0.0
