"""The flexspline's double-circular-arc tooth in its local frame S1 (eqs. 1 and 2).

Origin O1 on the neutral layer, Y1 the tooth axis, X1 tangent to the neutral
layer. The right flank is parametrised by arc length s from the tip A:
convex arc AB for s in [0, l1], concave arc BC for s in [l1, l2].
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..design import Design

__all__ = ["DoubleArcTooth"]


@dataclass(frozen=True)
class DoubleArcTooth:
    """Right flank of the flexspline tooth; every length in mm, angle in rad."""

    rho_a: float
    rho_f: float
    Xa: float
    Ya: float
    Xf: float
    Yf: float
    alpha_a: float
    alpha_f: float
    delta: float
    l1: float
    l2: float
    y_root: float      # d/2, the root line in S1
    y_tip: float       # d/2 + hf + ha, the tip line in S1
    half_pitch: float  # π·m/2, where the root land ends

    @classmethod
    def from_design(cls, design: Design) -> "DoubleArcTooth":
        dv, t = design.derived, design.tooth
        d = design.flexspline.d
        return cls(rho_a=t.rho_a, rho_f=t.rho_f, Xa=dv.Xa, Ya=dv.Ya, Xf=dv.Xf, Yf=dv.Yf,
                   alpha_a=dv.alpha_a, alpha_f=dv.alpha_f, delta=dv.delta, l1=dv.l1, l2=dv.l2,
                   y_root=d / 2.0, y_tip=d / 2.0 + dv.hf + dv.ha, half_pitch=dv.pitch / 2.0)

    def evaluate(self, s):
        """Point, unit tangent d/ds and curvature vector d²/ds² of the right flank.

        Parameters
        ----------
        s : array_like, shape (n,)
            Arc length from the tip A, in [0, l2] mm.

        Returns
        -------
        xy, dxy, ddxy : ndarray, shape (n, 2)
        """
        s = np.atleast_1d(np.asarray(s, dtype=float))
        convex = s <= self.l1
        t_a = self.alpha_a - s / self.rho_a              # eq. (1)
        t_f = self.delta + (s - self.l1) / self.rho_f    # eq. (2) (the paper's γ is delta)
        ca, sa, cf, sf = np.cos(t_a), np.sin(t_a), np.cos(t_f), np.sin(t_f)
        x = np.where(convex, self.rho_a * ca + self.Xa, -self.rho_f * cf + self.Xf)
        y = np.where(convex, self.rho_a * sa + self.Ya, -self.rho_f * sf + self.Yf)
        dx = np.where(convex, sa, sf)
        dy = np.where(convex, -ca, -cf)
        ddx = np.where(convex, -ca / self.rho_a, cf / self.rho_f)
        ddy = np.where(convex, -sa / self.rho_a, sf / self.rho_f)
        return np.stack([x, y], -1), np.stack([dx, dy], -1), np.stack([ddx, ddy], -1)

    def point(self, s) -> np.ndarray:
        return self.evaluate(s)[0]

    @property
    def A(self) -> np.ndarray:
        """Tip corner A (right flank), S1."""
        return self.point(0.0)[0]

    @property
    def B(self) -> np.ndarray:
        return self.point(self.l1)[0]

    @property
    def C(self) -> np.ndarray:
        """Root corner C (right flank), S1."""
        return self.point(self.l2)[0]

    def arcs(self):
        """The two flank arcs as (centre, radius, start angle, end angle) in S1 (rad, from +X1)."""
        convex = ((self.Xa, self.Ya), self.rho_a, self.alpha_a, self.delta)
        concave = ((self.Xf, self.Yf), self.rho_f, np.pi + self.delta, np.pi + self.alpha_f)
        return convex, concave
