"""The exact rotation relation (eqs. 5 to 8, 11) on the flexspline's deformed neutral curve.

The deformed neutral layer is the curve of the design's wave generator
(:mod:`hdgear.geometry.wave`: the paper's perimeter-preserving ellipse of eqs. 3
and 4, a cosine deformation, or an elliptical cam's offset); its polar radius
rho(φ) is measured from the major axis, and each shape keeps the neutral
layer's length 2π·r_m. Nothing below depends on the shape. The arc-length
integral of eq. (6) is computed exactly: g(φ) = sqrt(rho² + rho'²) is smooth,
even and π-periodic, so its cosine series converges geometrically; the
coefficients come from an FFT (sized until its last quarter is at round-off)
and the integral is then a closed-form sine series, exact to round-off at any φ,
vectorised and cheap. Its inverse (φ1 → φ) is Newton's method on a monotonic
function whose derivative g/r_m is known.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..design import Design
from ..errors import SolverError
from ..tolerances import TOLERANCES
from .rootfind import newton
from .wave import EllipseWave, WaveGenerator, wave_generator

__all__ = ["EllipseNeutralCurve", "Kinematics", "MotionState"]


#: The paper's ellipse (eqs. 3, 4); the name kept from when it was the only neutral curve.
EllipseNeutralCurve = EllipseWave


@dataclass(frozen=True)
class MotionState:
    """Everything eq. (11) needs at a set of angles φ (arrays of one shape; rad, mm)."""

    phi: np.ndarray
    rho: np.ndarray
    mu: np.ndarray        # normal deviation, eq. (5)
    phi1: np.ndarray      # undeformed angle, eq. (6)
    phi_w: np.ndarray     # wave-generator angle, eqs. (7, 8)
    dphi: np.ndarray      # Δφ = φ - φ_w
    beta: np.ndarray      # β = Δφ + mu
    dbeta: np.ndarray     # dβ/dφ
    P: np.ndarray         # tooth origin in S2, shape (..., 2)
    dP: np.ndarray        # dP/dφ, shape (..., 2)

    def rotation(self) -> np.ndarray:
        """R(β) of eq. (11), shape (..., 2, 2): S1 vectors to S2."""
        c, s = np.cos(self.beta), np.sin(self.beta)
        return np.stack([np.stack([c, s], -1), np.stack([-s, c], -1)], -2)


class Kinematics:
    """The exact rotation relation of a design: φ ↔ φ1 ↔ φ_w and the transform M(φ)."""

    def __init__(self, design: Design):
        dv = design.derived
        self.curve: WaveGenerator = wave_generator(design)   # the neutral curve of [wave] shape
        self.r_m = dv.r_m
        self.z_flex = design.gear.z_flex
        self.z_circ = design.gear.z_circ
        self.ratio = self.z_flex / self.z_circ          # φ_w = φ1·Zr/Zc
        self._fit_series()

    # ---------------------------------------------------------- arc length
    def _g(self, phi):
        rho, rho1 = self.curve.radius(phi, order=1)
        return np.sqrt(rho * rho + rho1 * rho1)

    def _fit_series(self) -> None:
        if self.curve.exact_arc_length:        # the shape knows its arc length (its integrand is not analytic)
            self._c0 = self.curve.perimeter() / (2.0 * np.pi)
            return
        n = 32
        while True:
            t = np.arange(n) * np.pi / n
            coef = np.fft.rfft(self._g(t)).real / n
            coef[1:] *= 2.0
            if n >= 4096:
                raise SolverError("neutral curve arc length: cosine series does not converge")
            floor = 16.0 * np.finfo(float).eps * abs(coef[0])   # round-off level of the FFT
            if np.abs(coef[-(n // 4):]).max() <= floor:
                break
            n *= 2
        keep = np.nonzero(np.abs(coef) > floor)[0].max() + 1
        self._c0 = coef[0]
        self._ck = coef[1:keep]
        self._k2 = 2.0 * np.arange(1, keep)

    @property
    def perimeter(self) -> float:
        """Exact perimeter of the deformed neutral curve, mm (2π·c0)."""
        return 2.0 * np.pi * self._c0

    def phi1(self, phi) -> np.ndarray:
        """Undeformed angle φ1(φ) = (1/r_m)∫0^φ sqrt(rho² + rho'²) dφ (eq. 6)."""
        phi = np.asarray(phi, dtype=float)
        if self.curve.exact_arc_length:
            return self.curve.arc_length(phi) / self.r_m
        flat = phi.reshape(-1)
        series = (self._ck[:, None] / self._k2[:, None] * np.sin(self._k2[:, None] * flat)).sum(0)
        return ((self._c0 * flat + series) / self.r_m).reshape(phi.shape)

    def dphi1(self, phi) -> np.ndarray:
        return self._g(phi) / self.r_m

    def phi_from_phi1(self, phi1) -> np.ndarray:
        """Invert eq. (6): the deformed polar angle φ of a tooth at undeformed angle φ1."""
        phi1 = np.asarray(phi1, dtype=float)
        x0 = phi1 * self.r_m / self._c0
        return newton(self.phi1, self.dphi1, phi1, x0, what="rotation relation φ1 → φ",
                      ftol=TOLERANCES.rotation_inverse * max(1.0, float(np.abs(phi1).max(initial=0))))

    # ------------------------------------------------------------- motion
    def state(self, phi) -> MotionState:
        """The transform of eq. (11) and its φ-derivative at angles ``phi`` (rad)."""
        phi = np.asarray(phi, dtype=float)
        rho, rho1 = self.curve.radius(phi, order=1)
        q, dq = self.curve.log_slope(phi)
        mu = -np.arctan(q)                                 # eq. (5)
        dmu = -dq / (1.0 + q * q)
        phi1 = self.phi1(phi)
        g = np.sqrt(rho * rho + rho1 * rho1)
        phi_w = self.ratio * phi1                          # eqs. (7, 8)
        dphi = phi - phi_w
        ddphi = 1.0 - self.ratio * g / self.r_m
        beta = dphi + mu
        sd, cd = np.sin(dphi), np.cos(dphi)
        P = np.stack([rho * sd, rho * cd], -1)
        dP = np.stack([rho1 * sd + rho * ddphi * cd, rho1 * cd - rho * ddphi * sd], -1)
        return MotionState(phi=phi, rho=rho, mu=mu, phi1=phi1, phi_w=phi_w, dphi=dphi,
                           beta=beta, dbeta=ddphi + dmu, P=P, dP=dP)

    def to_s2(self, xy_s1: np.ndarray, phi) -> np.ndarray:
        """Points of S1 carried to S2 at angle φ (eq. 11); broadcasts (..., 2) against φ."""
        st = self.state(phi)
        R = st.rotation()
        return np.einsum("...ij,...j->...i", R, xy_s1) + st.P
