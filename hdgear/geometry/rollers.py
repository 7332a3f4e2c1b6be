"""The roller wave generator: the flexspline's wall as an elastic ring pushed out by two or four rollers.

The model (numpy/scipy only)
----------------------------
The rollers are rigid circles of radius R_r = roller_diameter/2 that touch the flexspline's bore.
Two rollers sit on the major axis (φ = 0, π); four sit in pairs at φ = ±β and π ± β
(``roller_angle_deg``). The neutral layer is an inextensible Euler–Bernoulli ring of length
2π·r_m (the thin-ring model of the flexspline; shear and the teeth's stiffness are left out):

* a rigid roller of radius R_r touches the bore at one point as long as the ring there is
  flatter than the roller (its neutral layer's curvature below 1/(R_r + d/2)); every practical
  roller is far smaller than the ring, so **each roller's load is a point force**, normal to the
  wall (the roller turns freely: no friction);
* between rollers (the **free spans**) nothing touches the wall, so its internal force F is
  constant and its bending moment M = EI·(κ − 1/r_m) changes as dM/ds = F × t: the exact
  (large-deflection) elastica. At a roller, F jumps by the roller's force; M and κ do not.
  By symmetry the shear vanishes on both axes.

The curve is integrated in the polar angle φ (state ρ, ψ the tangent's angle, κ, s the arc
length; EI drops out) over a quarter from the major axis, and the unknowns are found by
Newton's method (``scipy.optimize.root``) so that the quarter ends on the minor axis with a
horizontal tangent after exactly π·r_m/2 of arc length:

* two rollers: κ(0) and F = (F_x, 0) (with the load on the major axis, w0 is the roller's push);
* four rollers: κ(0), F = (0, F_y) between the pair, and the contact angle φ_c whose roller centre
  (the wall point moved R_r + d/2 along its inward normal) lies at the polar angle β; beyond it
  F = (F_y·tan ψ_c, 0), the roller's force normal to the wall.

w0 stays the radial deformation on the major axis (ρ(0) = r_m + w0, as for every shape); the
roller centres' radius ``roller_center_radius`` is derived from it. For a small w0 the curve
tends to the classical inextensible-ring solution, w(φ) ∝ Σ_{n even} cos nβ·cos nφ / (n² − 1)²
(a test holds it to that limit). ρ(φ) is then held as a Chebyshev series per smooth piece (the
third derivative jumps at a roller), fitted to the integrated curve at round-off.

The part that is made (the ``wave_generator`` part) is the carrier and its rollers, each a solid:

* every roller a cylinder of the running diameter with a pin bore of :data:`PIN_FRACTION` of it;
* the carrier a plate as wide as the rollers, its outline the rollers' common tangents moved in
  by a running clearance c = :data:`POCKET_CLEARANCE`·R_r and, around each roller, a pocket of
  radius R_r + c (exact lines and arcs, :meth:`RollerWave.part_curves`); the rollers stand out
  of their pockets toward the wall, which only they touch. Pins, bearings and the carrier's
  axial plates are not modelled.

The running envelope (the rollers' circles joined by their common outer tangents,
:meth:`RollerWave.contour_curves`, :meth:`RollerWave.contour`) is what the wall meets and
what the checks measure.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import lru_cache
from typing import TYPE_CHECKING, ClassVar

import numpy as np
from numpy.polynomial import chebyshev as C

from ..errors import DesignError, SolverError
from .curves import Arc, Line, chain
from .wave import SHAPES, WaveGenerator

if TYPE_CHECKING:
    from ..design import Design

__all__ = ["RollerWave", "ring_on_rollers"]

#: ODE tolerances and the closure tolerance of the shooting (mm, rad).
RTOL, ATOL = 1e-13, 1e-14
CLOSURE_TOL = 1e-10
#: the Chebyshev series' length per piece: doubled from 32 until its tail is below this (mm).
SERIES_TOL = 1e-12


def roller_count(design: "Design") -> int:
    return 2 if design.wave.roller_count is None else int(design.wave.roller_count)


#: the carrier's running clearance to each roller, as a fraction of the roller's radius
POCKET_CLEARANCE = 0.05
#: a roller's pin bore, as a fraction of its diameter
PIN_FRACTION = 0.4


def roller_diameter(design: "Design") -> float:
    """``wave.roller_diameter`` as it is built (default 0.3·D, D = m·Zr), mm; needs no derived value."""
    from ..dimensions import _round
    w = design.wave
    return _round(0.3 * design.gear.module * design.gear.z_flex) if w.roller_diameter is None else w.roller_diameter


def roller_angle(design: "Design") -> float:
    """The pairs' half-angle β about the major axis, rad (0 for two rollers; default 30° for four)."""
    if roller_count(design) == 2:
        return 0.0
    return math.radians(30.0 if design.wave.roller_angle_deg is None else design.wave.roller_angle_deg)


# ------------------------------------------------------------------------------- the elastica
def _rhs(phi, y, fx, fy):
    rho, psi, kap, _ = y
    g = psi - phi
    ds = rho / math.sin(g)
    return [rho * math.cos(g) / math.sin(g), kap * ds, (fx * math.sin(psi) - fy * math.cos(psi)) * ds, ds]


def _span(phi0, phi1, y0, fx, fy, dense=False):
    from scipy.integrate import solve_ivp
    sol = solve_ivp(_rhs, (phi0, phi1), y0, method="DOP853", rtol=RTOL, atol=ATOL, args=(fx, fy),
                    dense_output=dense, max_step=(phi1 - phi0) / 16.0)
    if not sol.success:
        raise SolverError(f"roller wave generator: the ring's elastica did not integrate ({sol.message})")
    return sol


@dataclass(frozen=True)
class RingSolution:
    """The deformed neutral layer of a ring on rollers (one quarter, φ ∈ [0, π/2])."""

    kappa0: float                   # curvature on the major axis, 1/mm
    force: tuple[float, float]      # F/EI between the pair (four rollers) or in the span (two), 1/mm²
    phi_c: float                    # the contact's polar angle (0 for two rollers)
    centre_radius: float            # the roller centres' distance from the axis, mm
    pieces: tuple                   # ((φ0, φ1, Chebyshev coefficients of ρ on [φ0, φ1]), ...)
    lengths: tuple                  # the same for the arc length s(φ) from the major axis
    closure: float                  # largest residual of the shooting (rad, mm)
    spans: tuple = field(repr=False, default=())  # the integrated spans (dense), for tests


def _shoot(x, r_m, a, Rn, count, beta, dense=False):
    """Residuals (ψ(π/2) − π, s(π/2) − π·r_m/2[, centre angle − β]) and the spans."""
    half = 0.5 * math.pi
    if count == 2:
        kap0, fx = x
        sp = _span(0.0, half, [a, half, kap0, 0.0], fx, 0.0, dense)
        end = sp.y[:, -1]
        return np.array([end[1] - math.pi, end[3] - half * r_m]), (sp,), 0.0, a - Rn
    kap0, fy, phi_c = x
    A = _span(0.0, phi_c, [a, half, kap0, 0.0], 0.0, fy, dense)
    yc = A.y[:, -1]
    psi_c = yc[1]
    P = yc[0] * np.array([math.cos(phi_c), math.sin(phi_c)])
    centre = P - Rn * np.array([math.sin(psi_c), -math.cos(psi_c)])
    B = _span(phi_c, half, yc, fy * math.tan(psi_c), 0.0, dense)
    end = B.y[:, -1]
    res = np.array([end[1] - math.pi, end[3] - half * r_m, math.atan2(centre[1], centre[0]) - beta])
    return res, (A, B), phi_c, float(np.hypot(*centre))


def _fit_piece(span, phi0, phi1, row: int):
    """Chebyshev coefficients of state ``row`` (0: ρ, 3: s) on [φ0, φ1], doubled until the tail is below
    SERIES_TOL."""
    n = 32
    while True:
        k = np.arange(n)
        x = np.cos(math.pi * (k + 0.5) / n)
        phi = 0.5 * (phi0 + phi1) + 0.5 * (phi1 - phi0) * x
        coef = C.chebfit(x, span.sol(phi)[row], n - 1)
        if np.abs(coef[-4:]).max() < SERIES_TOL or n >= 512:
            return C.chebtrim(coef, SERIES_TOL * 1e-3)
        n *= 2


@lru_cache(maxsize=64)
def ring_on_rollers(r_m: float, a: float, Rn: float, count: int, beta: float) -> RingSolution:
    """The ring of neutral radius r_m pushed to ρ(0) = a by ``count`` rollers (contact circle Rn = R_r + d/2)."""
    from scipy.optimize import root
    w0 = a - r_m
    # start from the linear answer: κ(0) ≈ 1/r_m − (w'' + w)/r_m² at φ = 0
    n = np.arange(2, 8002, 2, dtype=float)
    c = np.cos(n * beta) / (n * n - 1.0) ** 2
    lin = w0 * float(np.sum(c * (1.0 - n * n))) / float(c.sum())
    x0 = [1.0 / r_m - lin / r_m ** 2, 0.0] + ([beta] if count == 4 else [])
    sol = root(lambda x: _shoot(x, r_m, a, Rn, count, beta)[0], x0, method="hybr",
               options={"xtol": 1e-15, "maxfev": 400})
    res, spans, phi_c, centre = _shoot(sol.x, r_m, a, Rn, count, beta, dense=True)
    closure = float(np.abs(res).max())
    if closure > CLOSURE_TOL:
        raise SolverError(f"roller wave generator: the ring's elastica does not close (residual {closure:.3g}; "
                          f"{sol.message})")
    bounds = [(0.0, 0.5 * math.pi)] if count == 2 else [(0.0, phi_c), (phi_c, 0.5 * math.pi)]
    pieces = tuple((p0, p1, _fit_piece(sp, p0, p1, 0)) for sp, (p0, p1) in zip(spans, bounds))
    lengths = tuple((p0, p1, _fit_piece(sp, p0, p1, 3)) for sp, (p0, p1) in zip(spans, bounds))
    force = (float(sol.x[1]), 0.0) if count == 2 else (0.0, float(sol.x[1]))
    return RingSolution(float(sol.x[0]), force, float(phi_c), centre, pieces, lengths, closure, spans)


# ------------------------------------------------------------------------- the wave generator
@dataclass(frozen=True)
class RollerWave(WaveGenerator):
    """Two or four rollers under the flexspline's wall; see the module's docstring for the model."""

    a: float
    b: float
    r_m: float
    count: int
    beta: float                     # the pairs' half-angle, rad (0: two rollers on the major axis)
    roller_radius: float            # R_r, mm
    half_wall: float                # d/2, mm

    shape: ClassVar[str] = "rollers"
    exact_arc_length: ClassVar[bool] = True
    derived_keys: ClassVar[tuple[str, ...]] = ("roller_center_radius",)
    own_keys: ClassVar[tuple[str, ...]] = ("roller_count", "roller_diameter", "roller_angle_deg",
                                           "roller_center_radius")
    key_role: ClassVar[str] = "is a roller wave generator's key"
    derived_hint: ClassVar[tuple[str, str]] = ("it follows from w0, the roller diameter and the wall",
                                               "w0_coef or roller_diameter")
    unused_keys: ClassVar[tuple[str, ...]] = ("bearing_section",)
    part_label: ClassVar[str] = "roller carrier"
    mass_note: ClassVar[str] = ("The wave generator here is the roller carrier and its rollers (their pins and "
                                "bearings are not modelled), each of steel unless the design says otherwise.")
    body_label: ClassVar[str] = "roller"
    contour_label: ClassVar[str] = "roller-carrier"
    contour_kind: ClassVar[str] = "arcs"

    # ------------------------------------------------------------------ derived values
    @classmethod
    def axes(cls, design: "Design", r_m: float, w0: float) -> tuple[float, float]:
        ring = cls._ring(design, r_m, w0)
        return r_m + w0, float(C.chebval(1.0, ring.pieces[-1][2]))

    @staticmethod
    def _ring(design: "Design", r_m: float, w0: float) -> RingSolution:
        count = roller_count(design)
        Rr = 0.5 * roller_diameter(design)
        if count not in (2, 4):
            raise DesignError("wave.roller_count", count, "must be 2 or 4")
        if not Rr > 0.0:
            raise DesignError("wave.roller_diameter", roller_diameter(design), "must be positive")
        beta = roller_angle(design)
        if count == 4 and not 0.0 < beta < math.radians(60.0):
            raise DesignError("wave.roller_angle_deg", design.wave.roller_angle_deg,
                              "must lie between 0 and 60°: each pair's rollers sit at ±β about the major axis")
        if not w0 > 0.0:
            raise DesignError("wave.w0_coef", design.wave.w0_coef, "rollers can only push the wall out: w0 > 0")
        return ring_on_rollers(float(r_m), float(r_m + w0), float(Rr + 0.5 * design.flexspline.d), count, beta)

    @classmethod
    def from_design(cls, design: "Design") -> "RollerWave":
        dv = design.derived
        return cls(dv.a, dv.b, dv.r_m, roller_count(design), roller_angle(design), 0.5 * roller_diameter(design),
                   0.5 * design.flexspline.d)

    @classmethod
    def check_keys(cls, design: "Design") -> None:
        w = design.wave
        if w.roller_angle_deg is not None and (w.roller_count or 2) == 2:
            raise DesignError("wave.roller_angle_deg", w.roller_angle_deg,
                              "is for four rollers (two sit on the major axis); set roller_count = 4 or omit it")
        if w.bearing_section is not None:
            raise DesignError("wave.bearing_section", w.bearing_section,
                              "rollers run on the flexspline's bore directly: there is no flexible bearing")

    @classmethod
    def key_values(cls, design: "Design") -> dict:
        out = {"roller_count": roller_count(design), "roller_diameter": roller_diameter(design),
               "roller_center_radius": cls.from_design(design).centre_radius}
        if out["roller_count"] == 4:
            out["roller_angle_deg"] = math.degrees(roller_angle(design))
        return out

    @classmethod
    def default_bore(cls, design: "Design") -> float:
        from ..dimensions import _round
        return _round(0.5 * roller_diameter(design))            # the carrier is a roller wide

    @classmethod
    def check_dimensions(cls, design: "Design", wave_values: dict) -> None:
        """No plug: the carrier's own checks (:meth:`_check_contour`)."""

    def describe(self) -> str:
        return (f"{self.count} rollers of {2 * self.roller_radius:g} mm, centres {self.centre_radius:.6f} mm "
                "from the axis")

    def bodies(self) -> list[tuple[np.ndarray, float, float]]:
        return [(np.asarray(c, float), self.roller_radius, self.pin_radius) for c in self.centres()]

    def part_report(self) -> dict:
        return {"rollers": self.count, "roller_diameter": 2 * self.roller_radius,
                "roller_center_radius": self.centre_radius,
                "roller_centres": [list(map(float, c)) for c in self.centres()],
                "roller_pin_diameter": 2 * self.pin_radius, "pocket_diameter": 2 * self.pocket_radius}

    @property
    def ring(self) -> RingSolution:
        Rn = self.roller_radius + self.half_wall
        return ring_on_rollers(float(self.r_m), float(self.a), float(Rn), self.count, self.beta)

    @property
    def centre_radius(self) -> float:
        """The roller centres' distance from the axis, mm (``wave.roller_center_radius``)."""
        return self.ring.centre_radius

    def centres(self) -> np.ndarray:
        """The roller centres (count, 2), counter-clockwise from the first quadrant's (or the major axis)."""
        c, b = self.centre_radius, self.beta
        angles = [0.0, math.pi] if self.count == 2 else [b, math.pi - b, math.pi + b, -b]
        return np.array([[c * math.cos(t), c * math.sin(t)] for t in angles])

    @classmethod
    def check(cls, design: "Design") -> None:
        wg = cls.from_design(design)
        wg._check_convex(design)
        # the wall must stay outside every roller: touching at the contact only
        phi = np.linspace(0.0, 2.0 * math.pi, 4001)
        rho = wg.radius(phi, order=0)[0]
        P = np.stack([rho * np.cos(phi), rho * np.sin(phi)], -1)
        Rn = wg.roller_radius + wg.half_wall
        gap = np.linalg.norm(P[:, None, :] - wg.centres()[None], axis=2).min() - Rn
        if gap < -1e-6:
            raise DesignError("wave.roller_diameter", 2 * wg.roller_radius,
                              f"the wall would wrap the rollers (it comes {-gap * 1e3:.3g} µm inside a roller's "
                              "circle): the point-contact model needs rollers more curved than the wall; use a "
                              "smaller roller_diameter")
        if wg.count == 4 and 2.0 * wg.centre_radius * math.sin(wg.beta) <= 2.0 * wg.roller_radius:
            raise DesignError("wave.roller_angle_deg", design.wave.roller_angle_deg,
                              f"the pair's rollers overlap: their centres are "
                              f"{2 * wg.centre_radius * math.sin(wg.beta):.4g} mm apart, their diameter "
                              f"{2 * wg.roller_radius:.4g} mm; widen the angle or use smaller rollers")
        if wg.centre_radius <= wg.roller_radius * (1.0 if wg.count == 2 else 0.0):
            raise DesignError("wave.roller_diameter", 2 * wg.roller_radius,
                              f"the rollers overlap at the axis (centre radius {wg.centre_radius:.4g} mm)")

    def _check_contour(self, design: "Design") -> None:
        from ..dimensions import resolve
        bore = resolve(design)["wave"]["bore_diameter"]
        inner = min(self.contour_radii())
        if 0.5 * bore >= inner:
            raise DesignError("wave.bore_diameter", bore,
                              f"the carrier's bore does not fit inside it (the carrier is {2 * inner:.4g} mm across "
                              "its narrowest); use a smaller bore_diameter")
        Cs, P = self.centres(), self.pocket_radius
        gap = float(np.min(np.linalg.norm(Cs - np.roll(Cs, 1, axis=0), axis=1))) - 2.0 * P
        if self.count == 4 and gap <= 0.0:
            raise DesignError("wave.roller_angle_deg", design.wave.roller_angle_deg,
                              f"the carrier's pockets of the pair's rollers (radius {P:.4g} mm, the roller and "
                              f"its {POCKET_CLEARANCE:.0%} running clearance) meet: widen the angle or use "
                              "smaller rollers")
        web = self.centre_radius - P - 0.5 * bore
        if web <= 0.0:
            raise DesignError("wave.bore_diameter", bore,
                              f"the carrier's bore runs into its roller pockets (pocket radius {P:.4g} mm at "
                              f"{self.centre_radius:.4g} mm from the axis); use a smaller bore_diameter or "
                              "smaller rollers")

    # ------------------------------------------------------------------- neutral curve
    @staticmethod
    def _fold(phi):
        """φ = kπ + f, f ∈ [−π/2, π/2): (k, sign of f, |f|)."""
        phi = np.asarray(phi, float)
        k = np.floor((phi + 0.5 * math.pi) / math.pi)
        f = phi - k * math.pi
        return k, np.where(f < 0.0, -1.0, 1.0), np.minimum(np.abs(f), 0.5 * math.pi)   # round-off past π/2

    def arc_length(self, phi) -> np.ndarray:
        """s(φ): half the perimeter per half turn, the quarter's series mirrored (ρ is even about both axes)."""
        k, sign, g = self._fold(phi)
        s = np.empty_like(g)
        for j, (p0, p1, coef) in enumerate(self.ring.lengths):
            last = j == len(self.ring.lengths) - 1
            at = (g >= p0) & ((g <= p1) if last else (g < p1))
            s[at] = C.chebval((2.0 * g[at] - p0 - p1) / (p1 - p0), coef)
        return k * (math.pi * self.r_m) + sign * s

    def _series(self):
        """Per piece: (φ0, φ1, coefficients (n, 3) of ρ, dρ/dφ and d²ρ/dφ² on the piece's [−1, 1])."""
        cached = self.__dict__.get("_coefs")
        if cached is None:
            cached = []
            for p0, p1, c in self.ring.pieces:
                scale = 2.0 / (p1 - p0)
                d1 = C.chebder(c) * scale
                d2 = C.chebder(d1) * scale
                n = len(c)
                cached.append((p0, p1, np.column_stack([c, np.r_[d1, [0.0]], np.r_[d2, [0.0, 0.0]]][:n])))
            object.__setattr__(self, "_coefs", cached)
        return cached

    def radius(self, phi, order: int = 2):
        """ρ and its derivatives: the quarter's Chebyshev series, all three in one Clenshaw pass per piece.
        The last call is kept (the kinematics asks for ρ and then for ρ'/ρ at the same φ)."""
        phi = np.asarray(phi, float)
        last = self.__dict__.get("_last")
        if last is not None and last[0].shape == phi.shape and np.array_equal(last[0], phi):
            return [v.copy() for v in last[1][:order + 1]]
        _, sign, g = self._fold(phi)
        out = np.empty((3,) + g.shape)
        pieces = self._series()
        for k, (p0, p1, coef) in enumerate(pieces):
            if len(pieces) == 1:
                at = slice(None)
            else:
                at = (g >= p0) & ((g <= p1) if k == len(pieces) - 1 else (g < p1))
            x = (2.0 * g[at] - p0 - p1) / (p1 - p0)
            out[:, at] = C.chebval(x, coef, tensor=True)
        out[1] *= sign
        object.__setattr__(self, "_last", (phi.copy(), out))
        return [v.copy() for v in out[:order + 1]]

    def perimeter(self) -> float:
        """Length of the neutral curve: the arc-length integral by Gauss–Legendre on each smooth piece (an
        independent sum; the elastica's own arc length is 2π·r_m by construction)."""
        x, w = np.polynomial.legendre.leggauss(96)
        total = 0.0
        for p0, p1, _ in self.ring.pieces:
            phi = 0.5 * (p0 + p1) + 0.5 * (p1 - p0) * x
            rho, rho1 = self.radius(phi, order=1)
            total += 0.5 * (p1 - p0) * float(w @ np.hypot(rho, rho1))
        return 4.0 * total

    # ------------------------------------------------------------------------ the part
    def contour_curves(self) -> list:
        """The carrier's contour counter-clockwise as exact curves: each roller's outer arc
        (label ``"roller"``) and the common tangent to the next roller (a line)."""
        Cs, R = self.centres(), self.roller_radius
        n = len(Cs)
        lines = []
        for k in range(n):
            c0, c1 = Cs[k - 1], Cs[k]
            d = (c1 - c0) / np.linalg.norm(c1 - c0)
            nrm = np.array([d[1], -d[0]])                      # outward of the edge c0 → c1
            lines.append(Line(c0 + R * nrm, c1 + R * nrm, label=self.contour_label, tooth=2 * k))
        out = []
        for k in range(n):
            q, p = lines[k].end, lines[(k + 1) % n].start
            t0 = math.atan2(*(q - Cs[k])[::-1])
            t1 = math.atan2(*(p - Cs[k])[::-1])
            t1 = t1 if t1 > t0 else t1 + 2 * math.pi
            out += [lines[k], Arc.from_angles(Cs[k], R, t0, t1, label="roller", tooth=2 * k + 1)]
        return chain(out)

    @property
    def pocket_radius(self) -> float:
        """The carrier's pocket around each roller, R_r·(1 + POCKET_CLEARANCE), mm."""
        return self.roller_radius * (1.0 + POCKET_CLEARANCE)

    @property
    def pin_radius(self) -> float:
        """Each roller's pin bore radius, PIN_FRACTION·R_r, mm."""
        return PIN_FRACTION * self.roller_radius

    def part_curves(self) -> list:
        """The carrier plate's outline counter-clockwise, exact: the common tangents moved in by the
        clearance c (lines at R_r − c from the centres' edges) and, around each roller, the pocket
        of radius R_r + c on the carrier's side (clockwise arcs, label ``"roller-pocket"``)."""
        Cs, R = self.centres(), self.roller_radius
        c = POCKET_CLEARANCE * R
        h, P = R - c, R + c
        w = math.sqrt(P * P - h * h)          # from a tangent line's foot to where it meets the pocket
        n = len(Cs)
        d = [(Cs[k] - Cs[k - 1]) / np.linalg.norm(Cs[k] - Cs[k - 1]) for k in range(n)]   # edge k−1 → k
        nrm = [np.array([e[1], -e[0]]) for e in d]                                      # outward of it
        q = [Cs[k] + h * nrm[k] - w * d[k] for k in range(n)]                # edge k meets pocket k
        p = [Cs[k] + h * nrm[(k + 1) % n] + w * d[(k + 1) % n] for k in range(n)]   # edge k+1 leaves it
        out = []
        for k in range(n):
            out += [Line(p[k - 1], q[k], label=self.contour_label, tooth=2 * k),
                    Arc(np.asarray(Cs[k], float), P, q[k], p[k], False, label="roller-pocket", tooth=2 * k + 1)]
        return chain(out)

    def part_area(self) -> float:
        """The carrier plate's area inside its outline (bore not taken off), mm²: exact."""
        return sum(c.area_term() for c in self.part_curves())

    def roller_area(self) -> float:
        """One roller's cross-section, π(R_r² − r_pin²), mm²."""
        return math.pi * (self.roller_radius ** 2 - self.pin_radius ** 2)

    def contour(self, t):
        """The carrier's contour by polar angle t: points and unit tangents (counter-clockwise)."""
        t = np.asarray(t, float)
        u = np.stack([np.cos(t), np.sin(t)], -1)
        best = np.zeros(t.shape)
        tang = np.zeros(t.shape + (2,))
        R = self.roller_radius
        for piece in self.contour_curves():
            if piece.kind == "arc":
                c = piece.center
                uc = u @ c
                disc = uc * uc - (c @ c - R * R)
                r = np.where(disc >= 0.0, uc + np.sqrt(np.maximum(disc, 0.0)), -np.inf)
                P = np.where(np.isfinite(r), r, 0.0)[..., None] * u - c
                T = np.stack([-P[..., 1], P[..., 0]], -1) / R
            else:
                p, q = piece.start, piece.end
                d = q - p
                den = u[..., 0] * d[1] - u[..., 1] * d[0]
                with np.errstate(divide="ignore", invalid="ignore"):
                    r = (p[0] * d[1] - p[1] * d[0]) / den
                    s = (r[..., None] * u - p) @ d / (d @ d)
                r = np.where((den != 0.0) & (s >= -1e-12) & (s <= 1 + 1e-12) & (r > 0.0), r, -np.inf)
                T = np.broadcast_to(d / np.linalg.norm(d), t.shape + (2,))
            better = r > best
            best = np.where(better, r, best)
            tang = np.where(better[..., None], T, tang)
        return best[..., None] * u, tang

    def contour_area(self) -> float:
        """The centres' polygon + its perimeter × R_r + π·R_r² (the hull of equal circles; exact)."""
        Cs, R = self.centres(), self.roller_radius
        x, y = Cs[:, 0], Cs[:, 1]
        poly = 0.5 * float(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y))
        per = float(np.sum(np.linalg.norm(Cs - np.roll(Cs, -1, axis=0), axis=1)))
        return abs(poly) + per * R + math.pi * R * R

    def contour_radii(self) -> tuple[float, float]:
        r = self.contour(np.array([0.0, 0.5 * math.pi]))[0]
        return float(np.hypot(*r[0])), float(np.hypot(*r[1]))


SHAPES[RollerWave.shape] = RollerWave
