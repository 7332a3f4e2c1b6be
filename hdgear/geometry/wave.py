"""Wave generators: the deformed neutral curve each shape makes, and the contour of the part that is made.

A wave generator gives the rest of the solver one thing, the flexspline's deformed
neutral curve as a polar radius rho(φ) with φ measured from the major axis, and gives
the CAD layer another, the contour of the part that is machined. Every shape keeps
the neutral layer's length 2π·r_m exactly (the rotation relation of eq. 6 needs a
closed, inextensible neutral layer); how each one does it is in docs/method.md,
"Wave-generator shapes".

===========  =====================================================  ==========================
shape        neutral curve                                          part that is made
===========  =====================================================  ==========================
ellipse      the paper's ellipse a × b, b from eq. (4)              the plug: the neutral curve
                                                                    offset inward by d/2 + bearing
cosine       rho = r0 + w·cos 2φ, r0 + w = r_m + w0, r0 solved      the plug, as for the ellipse
             so the perimeter is 2π·r_m
cam          the cam ellipse cam_a × cam_b offset outward by        the cam plate: the ellipse
             q = bearing_section + d/2, cam_b solved from           cam_a × cam_b itself (the
             4·cam_a·E(e) + 2π·q = 2π·r_m                           bearing is a bought part)
rollers      the wall as an inextensible elastic ring on two or     the carrier: the rollers'
             four point contacts (the exact elastica between        circles joined by their
             rollers; :mod:`hdgear.geometry.rollers`)               common tangents
===========  =====================================================  ==========================

To add a shape: one subclass of :class:`WaveGenerator` with ``shape``, ``axes`` (the
neutral curve's major and minor radii from r_m, w0 and q), ``from_design``, ``radius``,
the contour methods and, if the shape has limits of its own, ``check``; register it in
:data:`SHAPES` and add its name to ``WaveParams.shape``'s choices.

Everything here is numpy/scipy only.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import TYPE_CHECKING, ClassVar

import numpy as np

from ..errors import DesignError, SolverError
from ..tolerances import TOLERANCES
from .rootfind import bracketed_roots, newton

if TYPE_CHECKING:
    from ..design import Design

__all__ = ["WaveGenerator", "EllipseWave", "CosineWave", "CamWave", "SHAPES", "wave_generator",
           "ellipse_offset_points", "periodic_mean"]


# ---------------------------------------------------------------------------- helpers
def ellipse_offset_points(a: float, b: float, offset: float, t) -> tuple[np.ndarray, np.ndarray]:
    """Points and unit tangents of the ellipse (a cos t, b sin t) offset by ``offset`` along its outward normal.

    Returns arrays of shape (n, 2) for ``t`` of shape (n,); the tangent points counter-clockwise.
    """
    t = np.asarray(t, float)
    P = np.stack([a * np.cos(t), b * np.sin(t)], -1)
    D = np.stack([-a * np.sin(t), b * np.cos(t)], -1)
    D /= np.linalg.norm(D, axis=1, keepdims=True)
    N = np.stack([D[:, 1], -D[:, 0]], -1)
    return P + offset * N, D


def periodic_mean(f, period: float, what: str) -> float:
    """Mean of a smooth ``period``-periodic function, by the trapezoid rule at doubling sizes.

    The rule converges geometrically for analytic periodic functions; the size doubles
    until two successive means agree to round-off (8 ulp), else :class:`SolverError`.
    """
    n = 64
    prev = float(np.mean(f(np.arange(n) * (period / n))))
    while n < 65536:
        n *= 2
        cur = float(np.mean(f(np.arange(n) * (period / n))))
        if abs(cur - prev) <= 8.0 * np.finfo(float).eps * abs(cur):
            return cur
        prev = cur
    raise SolverError(f"{what}: the trapezoid rule does not converge")


def _polar_curvature_numerator(rho, rho1, rho2):
    """rho² + 2·rho'² − rho·rho'': the sign of a polar curve's curvature."""
    return rho * rho + 2.0 * rho1 * rho1 - rho * rho2


# ------------------------------------------------------------------------- interface
class WaveGenerator(ABC):
    """One wave-generator shape: its neutral curve rho(φ) and the contour of the part that is made.

    Attributes
    ----------
    a, b : float
        The neutral curve's radius on the major axis (φ = 0, always r_m + w0) and on the
        minor axis (φ = π/2), mm. Both are symmetric about both axes.
    r_m : float
        The undeformed neutral radius; every shape's neutral curve is 2π·r_m long.
    """

    shape: ClassVar[str]
    #: True for a shape that gives its own arc length s(φ) (:meth:`arc_length`); else the kinematics
    #: expands the arc-length integrand in a cosine series, which converges at round-off only where
    #: the neutral curve is analytic (the ellipse, the cosine, the cam's offset)
    exact_arc_length: ClassVar[bool] = False
    #: True when rho at one φ does not depend on the other φ asked for with it (the same numbers for any
    #: batch: the deformation field may then split its points over threads); the cam's Newton runs until
    #: the whole batch has converged, so its last bits depend on the batch
    pointwise: ClassVar[bool] = True
    #: ``[wave]`` keys derived from w0 (written to a resolved design, checked if given): a transverse
    #: section of a cup at its own w0 derives them again
    derived_keys: ClassVar[tuple[str, ...]] = ()
    #: this shape's own ``[wave]`` keys: given for any other shape they are refused (Design.validate)
    own_keys: ClassVar[tuple[str, ...]] = ()
    #: what one of its own keys is, for that refusal ("is a cam's semi-axis")
    key_role: ClassVar[str] = ""
    #: how its derived keys follow from the others, and what to change instead, for a disagreeing one
    derived_hint: ClassVar[tuple[str, str]] = ("", "")
    #: ``[wave]`` keys this shape has no use for: left out of its resolved design
    unused_keys: ClassVar[tuple[str, ...]] = ()
    #: the part's name in the report
    part_label: ClassVar[str] = "plug"
    #: what the report says of the part's mass
    mass_note: ClassVar[str] = ("The wave generator is one solid here (plug and bearing section together), so "
                                "its mass is that of a steel part of its volume.")
    #: the name of the part's further solids (:meth:`bodies`), in the DXF's layers and the CSV
    body_label: ClassVar[str] = ""
    #: the part's label in profiles, DXF and CSV
    contour_label: ClassVar[str] = "plug"
    #: what the contour is exactly, for the CAD layer: "ellipse" (a conic, made exactly: contour_axes
    #: gives its semi-axes), "offset-ellipse" or "offset-polar" (offsets of the neutral curve, no closed
    #: form in CAD: fitted, and the fit measured)
    contour_kind: ClassVar[str]
    a: float
    b: float
    r_m: float

    # ----------------------------------------------------------- derived values
    @classmethod
    @abstractmethod
    def axes(cls, design: "Design", r_m: float, w0: float) -> tuple[float, float]:
        """The neutral curve's (major, minor) radii, mm, from r_m and w0 (and the design's other keys).

        Called by ``Design.derived``, so it must not use the derived values. Raises
        :class:`~hdgear.errors.DesignError` when the shape cannot keep the neutral layer's length.
        """

    @classmethod
    @abstractmethod
    def from_design(cls, design: "Design") -> "WaveGenerator":
        """The wave generator of a validated design."""

    @classmethod
    def check(cls, design: "Design") -> None:
        """Refuse a neutral curve this shape cannot make (DesignError naming the key); run by Design.validate."""
        cls.from_design(design)._check_convex(design)

    @classmethod
    def check_keys(cls, design: "Design") -> None:
        """Refuse this shape's own keys where they cannot work together (before any geometry); nothing
        by default. Keys of other shapes and disagreeing derived keys are refused by Design.validate."""

    @classmethod
    def key_values(cls, design: "Design") -> dict:
        """This shape's own keys as built (defaults filled in, derived keys computed) for the resolved
        design; called on a validated design, or to check a derived key. {} by default."""
        return {}

    @classmethod
    def default_bore(cls, design: "Design") -> float:
        """The part's bore diameter when the design gives none, mm (a quarter of m·Zr by default)."""
        from ..dimensions import _round
        return _round(0.25 * design.gear.module * design.gear.z_flex)

    @classmethod
    def check_dimensions(cls, design: "Design", wave_values: dict) -> None:
        """Refuse part dimensions that leave no part (the plug or cam inside the flexspline and its bearing,
        the bore inside that); run with the other part dimensions' checks."""
        dv = design.derived
        r_plug = dv.b - design.flexspline.d / 2.0 - wave_values["bearing_section"]
        if r_plug <= 0.0:
            raise DesignError("wave.bearing_section", wave_values["bearing_section"],
                              "leaves no wave-generator plug inside the flexspline")
        if wave_values["bore_diameter"] / 2.0 >= r_plug - 0.5:
            raise DesignError("wave.bore_diameter", wave_values["bore_diameter"],
                              f"leaves less than 0.5 mm of plug on the minor axis (plug radius {r_plug:.4g} mm)")

    def describe(self) -> str:
        """What ``hdgear conjugate`` adds about the shape's own values ("" for none)."""
        return ""

    @classmethod
    def check_part(cls, design: "Design") -> None:
        """Refuse a part this shape cannot make; run by Design.validate after the part dimensions' checks."""
        cls.from_design(design)._check_contour(design)

    # ------------------------------------------------------------- neutral curve
    @abstractmethod
    def radius(self, phi, order: int = 2) -> list[np.ndarray]:
        """rho and its first ``order`` derivatives with respect to φ (rad), each shaped like ``phi``, mm."""

    def arc_length(self, phi) -> np.ndarray:
        """The neutral curve's arc length from the major axis to φ, mm (for ``exact_arc_length`` shapes)."""
        raise NotImplementedError(f"the {self.shape} wave generator has no closed arc length")

    def log_slope(self, phi) -> tuple[np.ndarray, np.ndarray]:
        """q = rho'/rho and dq/dφ (for the normal deviation mu of eq. 5)."""
        rho, rho1, rho2 = self.radius(phi, order=2)
        q = rho1 / rho
        return q, rho2 / rho - q * q

    def curvature(self, phi) -> np.ndarray:
        """Signed curvature of the neutral curve at φ, 1/mm (positive: convex)."""
        rho, rho1, rho2 = self.radius(phi, order=2)
        return _polar_curvature_numerator(rho, rho1, rho2) / (rho * rho + rho1 * rho1) ** 1.5

    def perimeter(self) -> float:
        """Length of the neutral curve, mm (trapezoid rule on the periodic arc-length integrand)."""
        def g(phi):
            rho, rho1 = self.radius(phi, order=1)
            return np.hypot(rho, rho1)
        return 2.0 * np.pi * periodic_mean(g, np.pi, f"{self.shape} neutral curve perimeter")

    def _check_convex(self, design: "Design") -> None:
        phi = np.linspace(0.0, np.pi / 2.0, 2001)      # symmetric about both axes: a quarter is all
        k = self.curvature(phi)
        if k.min() <= 0.0:
            at = float(np.degrees(phi[np.argmin(k)]))
            raise DesignError("wave.w0_coef", design.wave.w0_coef,
                              f"the {self.shape} neutral curve is not convex (curvature "
                              f"{k.min():.4g} 1/mm at φ = {at:.1f}°): the deformation is too large; "
                              "lower w0_coef")

    # ---------------------------------------------------------------- the part
    @abstractmethod
    def contour(self, t) -> tuple[np.ndarray, np.ndarray]:
        """Points (n, 2) and unit tangents (n, 2) of the part's outer contour at parameters ``t`` (n,), mm.

        Counter-clockwise, 2π-periodic, symmetric about both axes; t = 0 on the major axis (+X) and
        t = kπ/2 on an axis, so each quarter [kπ/2, (k+1)π/2] is a mirror image of the first.
        """

    @abstractmethod
    def contour_area(self) -> float:
        """Area inside the outer contour (before the bore), mm², exact to round-off."""

    @abstractmethod
    def contour_radii(self) -> tuple[float, float]:
        """The contour's radius on the major and on the minor axis, mm."""

    def contour_axes(self) -> tuple[float, float] | None:
        """(semi-major, semi-minor) when ``contour_kind == "ellipse"``, else None."""
        return None

    def _check_contour(self, design: "Design") -> None:
        """Refuse a part contour that cannot be made (DesignError naming the key); nothing by default."""

    def part_curves(self) -> list | None:
        """The part's main body's outline as exact curves (for ``contour_kind == "arcs"``), else None:
        then the CAD layer makes it from :meth:`contour`."""
        return None

    def part_area(self) -> float:
        """The main body's area inside its outline (before the bore), mm², exact."""
        return self.contour_area()

    def bodies(self) -> list[tuple[np.ndarray, float, float]]:
        """Further solids of the part, each an annulus (centre, outer radius, inner radius) as wide as
        the part (the rollers of a roller carrier); none by default."""
        return []

    def part_report(self) -> dict:
        """What the CAD report adds about the part; {} by default."""
        return {}


# --------------------------------------------------------------------- neutral plugs
class _PlugWave(WaveGenerator):
    """A shape whose part is the plug: the neutral curve offset inward by ``plug_offset`` = d/2 + bearing."""

    plug_offset: float

    def _check_contour(self, design: "Design") -> None:
        """The plug, an inward offset, must stay free of cusps: the offset below the least radius of curvature."""
        r_min = self._least_curvature_radius()
        if self.plug_offset >= r_min:
            raise DesignError("wave.bearing_section", _bearing(design),
                              f"the plug's contour, the neutral curve offset inward by d/2 + bearing_section "
                              f"= {self.plug_offset:.4g} mm, would have cusps (the neutral curve's smallest "
                              f"radius of curvature is {r_min:.4g} mm); use a smaller bearing_section")

    def _least_curvature_radius(self) -> float:
        phi = np.linspace(0.0, np.pi / 2.0, 2001)      # symmetric about both axes: a quarter is all
        return float(1.0 / self.curvature(phi).max())

    def _offset_points(self, t) -> tuple[np.ndarray, np.ndarray]:
        """The neutral curve at φ = t offset inward by plug_offset: points and unit tangents."""
        t = np.asarray(t, float)
        rho, rho1 = self.radius(t, order=1)
        c, s = np.cos(t), np.sin(t)
        T = np.stack([rho1 * c - rho * s, rho1 * s + rho * c], -1)
        T /= np.linalg.norm(T, axis=-1, keepdims=True)
        N = np.stack([T[..., 1], -T[..., 0]], -1)                 # outward normal
        return np.stack([rho * c, rho * s], -1) - self.plug_offset * N, T

    def contour_radii(self) -> tuple[float, float]:
        return self.a - self.plug_offset, self.b - self.plug_offset


def _bearing(design: "Design") -> float:
    """``wave.bearing_section`` as it is used (its default as the part dimensions resolve it), mm."""
    from ..dimensions import bearing_section
    return bearing_section(design)


def _plug_offset(design: "Design") -> float:
    """d/2 + bearing_section, mm."""
    return design.flexspline.d / 2.0 + _bearing(design)


@dataclass(frozen=True)
class EllipseWave(_PlugWave):
    """The paper's perimeter-preserving ellipse (eqs. 3, 4): rho = a·b / sqrt(a²·sin²φ + b²·cos²φ)."""

    a: float
    b: float
    r_m: float = float("nan")
    plug_offset: float = 0.0

    shape: ClassVar[str] = "ellipse"
    contour_kind: ClassVar[str] = "offset-ellipse"

    @classmethod
    def axes(cls, design: "Design", r_m: float, w0: float) -> tuple[float, float]:
        a = r_m + w0
        root = 3.0 * r_m - 2.0 * a
        if root < 0.0:
            raise DesignError("wave.w0_coef", design.wave.w0_coef,
                              "deformation too large for the perimeter-preserving ellipse (eq. 4)")
        b = (12.0 * r_m - 7.0 * a + 4.0 * math.sqrt(a * root)) / 9.0  # eq. (4)
        return a, b

    @classmethod
    def from_design(cls, design: "Design") -> "EllipseWave":
        dv = design.derived
        return cls(dv.a, dv.b, dv.r_m, _plug_offset(design))

    @classmethod
    def check(cls, design: "Design") -> None:
        dv = design.derived
        if 3.0 * dv.r_m - 2.0 * dv.a <= 0.0 or dv.b <= 0.0:
            raise DesignError("wave.w0_coef", design.wave.w0_coef,
                              "deformation too large for the perimeter-preserving ellipse (eq. 4)")
        # an ellipse is convex; its plug may not be (check_part)

    def _least_curvature_radius(self) -> float:
        return self.b * self.b / self.a                        # at the ends of the major axis

    def radius(self, phi, order: int = 2):
        phi = np.asarray(phi, dtype=float)
        k = self.a * self.a - self.b * self.b
        D = self.b * self.b + k * np.sin(phi) ** 2
        ab = self.a * self.b
        rho = ab / np.sqrt(D)
        out = [rho]
        if order >= 1:                      # the double angle's sine and cosine only when asked for
            D1 = k * np.sin(2.0 * phi)
            out.append(-0.5 * ab * D ** -1.5 * D1)
        if order >= 2:
            D2 = 2.0 * k * np.cos(2.0 * phi)
            out.append(ab * (0.75 * D ** -2.5 * D1 * D1 - 0.5 * D ** -1.5 * D2))
        return out

    def log_slope(self, phi):
        """q = rho'/rho and dq/dφ, in closed form."""
        phi = np.asarray(phi, dtype=float)
        k = self.a * self.a - self.b * self.b
        D = self.b * self.b + k * np.sin(phi) ** 2
        D1 = k * np.sin(2.0 * phi)
        D2 = 2.0 * k * np.cos(2.0 * phi)
        q = -0.5 * D1 / D
        dq = -0.5 * (D2 * D - D1 * D1) / (D * D)
        return q, dq

    def contour(self, t):
        return ellipse_offset_points(self.a, self.b, -self.plug_offset, t)

    def contour_area(self) -> float:
        """A − P·δ + π·δ² (P = 4a·E(e) the exact perimeter), valid for δ ≤ b²/a."""
        from scipy.special import ellipe
        a, b, delta = self.a, self.b, self.plug_offset
        if delta > b * b / a:
            raise ValueError("offset beyond the smallest radius of curvature: the offset curve has cusps")
        perimeter = 4.0 * a * ellipe(1.0 - (b / a) ** 2)
        return math.pi * a * b - perimeter * delta + math.pi * delta * delta


@dataclass(frozen=True)
class CosineWave(_PlugWave):
    """A radial deformation w·cos 2φ of a circle: rho = r0 + w·cos 2φ (a = r0 + w, b = r0 − w).

    r0 + w = r_m + w0 (the major-axis deformation w0, as for the ellipse); r0 is solved so
    that the curve is exactly 2π·r_m long. Its length is 2π·(r0 + w²/r0) to second order,
    so r0 sits about w0²/r_m below r_m and w the same above w0.
    """

    a: float
    b: float
    r_m: float = float("nan")
    plug_offset: float = 0.0

    shape: ClassVar[str] = "cosine"
    contour_kind: ClassVar[str] = "offset-polar"

    @property
    def r0(self) -> float:
        return 0.5 * (self.a + self.b)

    @property
    def w(self) -> float:
        return 0.5 * (self.a - self.b)

    @staticmethod
    def _length(a: float, b: float) -> tuple[float, float]:
        """Perimeter of rho = r0 + w cos 2φ with r0 = (a+b)/2, w = (a−b)/2, and its derivative in b."""
        r0, w = 0.5 * (a + b), 0.5 * (a - b)

        def g(phi):
            c, s = np.cos(2.0 * phi), np.sin(2.0 * phi)
            return np.hypot(r0 + w * c, -2.0 * w * s)

        def dg(phi):
            c, s = np.cos(2.0 * phi), np.sin(2.0 * phi)
            rho, rho1 = r0 + w * c, -2.0 * w * s
            return (rho * 0.5 * (1.0 - c) + rho1 * s) / np.hypot(rho, rho1)
        return (2.0 * np.pi * periodic_mean(g, np.pi, "cosine neutral curve perimeter"),
                2.0 * np.pi * periodic_mean(dg, np.pi, "cosine neutral curve perimeter"))

    @classmethod
    def axes(cls, design: "Design", r_m: float, w0: float) -> tuple[float, float]:
        a = r_m + w0
        target = 2.0 * np.pi * r_m
        b0 = 2.0 * (r_m - w0 * w0 / r_m) - a           # second-order estimate, r0 = r_m − w²/r_m
        b = newton(lambda x: np.array([CosineWave._length(a, float(x[0]))[0]]),
                   lambda x: np.array([CosineWave._length(a, float(x[0]))[1]]),
                   np.array([target]), np.array([b0]), what="cosine wave generator: perimeter 2π·r_m",
                   ftol=64.0 * np.finfo(float).eps * target)
        return a, float(b[0])

    @classmethod
    def from_design(cls, design: "Design") -> "CosineWave":
        dv = design.derived
        return cls(dv.a, dv.b, dv.r_m, _plug_offset(design))

    @classmethod
    def check(cls, design: "Design") -> None:
        wg = cls.from_design(design)
        # curvature of r0 + w cos 2φ has the sign of (r0 − w)(r0 − 5w) at its least (the minor axis)
        if wg.r0 <= 5.0 * wg.w:
            raise DesignError("wave.w0_coef", design.wave.w0_coef,
                              f"the cosine neutral curve is not convex at the minor axis: its amplitude "
                              f"w = {wg.w:.4g} mm must stay below r0/5 = {wg.r0 / 5:.4g} mm (r0 its mean "
                              f"radius); lower w0_coef")

    def radius(self, phi, order: int = 2):
        phi = np.asarray(phi, dtype=float)
        r0, w = self.r0, self.w
        out = [r0 + w * np.cos(2.0 * phi)]
        if order >= 1:
            out.append(-2.0 * w * np.sin(2.0 * phi))
        if order >= 2:
            out.append(-4.0 * w * np.cos(2.0 * phi))
        return out

    def contour(self, t):
        return self._offset_points(t)

    def contour_area(self) -> float:
        """A − L·δ + π·δ²: A = π·(r0² + w²/2) (½∮rho² dφ), L the exact perimeter 2π·r_m."""
        delta = self.plug_offset
        return math.pi * (self.r0 ** 2 + 0.5 * self.w ** 2) - self.perimeter() * delta + math.pi * delta * delta


# --------------------------------------------------------------------------- the cam
@dataclass(frozen=True)
class CamWave(WaveGenerator):
    """An elliptical cam cam_a × cam_b under a flexible ball bearing.

    The neutral curve is the cam offset outward by q = bearing_section + d/2 (the bearing's
    radial section and half the flexspline's wall). cam_a = r_m + w0 − q; cam_b solves
    4·cam_a·E(e) + 2π·q = 2π·r_m (the offset of a convex curve by q is longer by 2π·q).
    The polar radius rho(φ) of the offset curve has no closed form: for each φ the
    ellipse parameter t is solved by Newton's method, then rho and its derivatives
    follow from P(t) by the chain rule.
    """

    cam_a: float
    cam_b: float
    offset: float                      # q = bearing_section + d/2
    r_m: float = float("nan")

    shape: ClassVar[str] = "cam"
    pointwise: ClassVar[bool] = False
    derived_keys: ClassVar[tuple[str, ...]] = ("cam_a", "cam_b")
    own_keys: ClassVar[tuple[str, ...]] = ("cam_a", "cam_b")
    key_role: ClassVar[str] = "is a cam's semi-axis"
    derived_hint: ClassVar[tuple[str, str]] = (
        "cam_a = r_m + w0 - (bearing_section + d/2); cam_b keeps the neutral layer's length",
        "w0_coef, bearing_section or flexspline.d instead")
    part_label: ClassVar[str] = "cam"
    mass_note: ClassVar[str] = "The wave generator here is the cam plate alone (the flexible bearing is a bought part)."
    contour_label: ClassVar[str] = "cam"
    contour_kind: ClassVar[str] = "ellipse"

    @property
    def a(self) -> float:
        return self.cam_a + self.offset

    @property
    def b(self) -> float:
        return self.cam_b + self.offset

    @staticmethod
    def cam_length(cam_a: float, cam_b: float, q: float) -> float:
        """4·cam_a·E(e) + 2π·q: the length of the cam's outward offset by q, mm."""
        from scipy.special import ellipe
        return 4.0 * cam_a * float(ellipe(1.0 - (cam_b / cam_a) ** 2)) + 2.0 * math.pi * q

    @classmethod
    def axes(cls, design: "Design", r_m: float, w0: float) -> tuple[float, float]:
        q = _plug_offset(design)
        bearing = _bearing(design)
        cam_a = r_m + w0 - q
        if cam_a <= 0.0:
            raise DesignError("wave.bearing_section", bearing,
                              f"the cam's semi-major axis r_m + w0 − q = {cam_a:.4g} mm is not positive")
        target = 2.0 * math.pi * r_m
        # length − target rises with cam_b: 2π·w0 > 0 at cam_b = cam_a, 4·cam_a + 2π·q − target at cam_b → 0
        if 4.0 * cam_a + 2.0 * math.pi * q >= target:
            raise DesignError("wave.bearing_section", bearing,
                              f"no cam keeps the neutral layer's length: with q = bearing_section + d/2 = "
                              f"{q:.4g} mm even a flat cam (cam_b → 0) gives 4·cam_a + 2π·q = "
                              f"{4 * cam_a + 2 * math.pi * q:.6g} mm ≥ 2π·r_m = {target:.6g} mm; "
                              "use a smaller bearing_section")

        def f(x, idx):
            return np.array([CamWave.cam_length(cam_a, float(v), q) for v in x]) - target
        cam_b = bracketed_roots(f, [1e-9 * cam_a], [cam_a], what="cam: perimeter 2π·r_m",
                                ftol=64.0 * np.finfo(float).eps * target)
        return cam_a + q, float(cam_b[0]) + q

    @classmethod
    def from_design(cls, design: "Design") -> "CamWave":
        dv = design.derived
        q = _plug_offset(design)
        return cls(dv.a - q, dv.b - q, q, dv.r_m)

    @classmethod
    def key_values(cls, design: "Design") -> dict:
        wg = cls.from_design(design)
        return {"cam_a": wg.cam_a, "cam_b": wg.cam_b}

    def describe(self) -> str:
        return f"cam_a = {self.cam_a:.6f}, cam_b = {self.cam_b:.6f} mm"

    @classmethod
    def check(cls, design: "Design") -> None:
        wg = cls.from_design(design)
        if wg.cam_b <= 0.0:
            raise DesignError("wave.bearing_section", _bearing(design),
                              f"leaves no cam: cam_b = {wg.cam_b:.4g} mm")
        # the outward offset of an ellipse is convex for every q ≥ 0 (curvature κ/(1 + q·κ)); checked anyway
        wg._check_convex(design)

    # ---- the offset curve P(t) = E(t) + q·N(t) and its t-derivatives
    def _point(self, t):
        A, B, q = self.cam_a, self.cam_b, self.offset
        c, s = np.cos(t), np.sin(t)
        sig = np.sqrt(A * A * s * s + B * B * c * c)          # |E'(t)|
        kap = A * B / sig ** 3                                 # the ellipse's curvature
        f = 1.0 + q * kap
        x = A * c + q * B * c / sig
        y = B * s + q * A * s / sig
        x1, y1 = -A * s * f, B * c * f                         # P' = E'·(1 + q·κ)
        dsig = (A * A - B * B) * s * c / sig
        dkap = -3.0 * kap * dsig / sig
        x2 = -A * c * f - A * s * q * dkap                     # P'' = E''·(1 + q·κ) + E'·q·κ'
        y2 = -B * s * f + B * c * q * dkap
        return x, y, x1, y1, x2, y2

    def _angle_and_rate(self, t):
        """The polar angle of P(t), continuous in t (P lies within 90° of the direction t), and dφ/dt."""
        x, y, x1, y1 = self._point(t)[:4]
        c, s = np.cos(t), np.sin(t)
        return t + np.arctan2(-x * s + y * c, x * c + y * s), (x * y1 - y * x1) / (x * x + y * y)

    def parameter(self, phi) -> np.ndarray:
        """The ellipse parameter t whose offset point lies at polar angle φ (Newton's method, checked).

        The last call's answer is kept: the kinematics asks for rho and for q = rho'/rho at the same φ.
        """
        phi = np.asarray(phi, dtype=float)
        cached = self.__dict__.get("_last")
        if cached is not None and cached[0].shape == phi.shape and np.array_equal(cached[0], phi):
            return cached[1]
        flat = phi.reshape(-1)
        A, B = self.cam_a, self.cam_b
        c, s = np.cos(flat), np.sin(flat)
        t = flat + np.arctan2((A - B) * s * c, B * c * c + A * s * s)   # the cam ellipse's own t(φ)
        ftol = 4.0 * np.finfo(float).eps * max(1.0, float(np.abs(flat).max(initial=0.0)))
        for _ in range(30):
            angle, rate = self._angle_and_rate(t)
            r = angle - flat
            t = t - r / rate
            if np.all(np.abs(r) <= 1e-9):      # quadratic: the step just taken brought r to round-off
                break
        angle, _ = self._angle_and_rate(t)
        worst = float(np.abs(angle - flat).max(initial=0.0))
        if worst > ftol:
            raise SolverError(f"cam neutral curve: the parameter of φ did not converge (|residual| {worst:.3g} rad)")
        t = t.reshape(phi.shape)
        object.__setattr__(self, "_last", (phi.copy(), t))
        return t

    def radius(self, phi, order: int = 2):
        t = self.parameter(phi)
        x, y, x1, y1, x2, y2 = self._point(t)
        rho = np.hypot(x, y)
        out = [rho]
        if order >= 1:
            S, C = x * x1 + y * y1, x * y1 - y * x1
            qs = S / C                                        # rho'/rho = (P·P') / (P × P')
            out.append(rho * qs)
            if order >= 2:
                dS, dC = x1 * x1 + y1 * y1 + x * x2 + y * y2, x * y2 - y * x2
                dq = (dS * C - S * dC) / (C * C) / (C / (rho * rho))   # dq/dt ÷ dφ/dt
                out.append(rho * (qs * qs + dq))
        return out

    def contour(self, t):
        return ellipse_offset_points(self.cam_a, self.cam_b, 0.0, t)

    def contour_area(self) -> float:
        return math.pi * self.cam_a * self.cam_b

    def contour_radii(self) -> tuple[float, float]:
        return self.cam_a, self.cam_b

    def contour_axes(self) -> tuple[float, float]:
        return self.cam_a, self.cam_b


#: Every wave-generator shape by its ``[wave] shape`` name.
SHAPES: dict[str, type[WaveGenerator]] = {cls.shape: cls for cls in (EllipseWave, CosineWave, CamWave)}

from . import rollers  # noqa: E402,F401  (it builds on WaveGenerator above and registers "rollers" in SHAPES)


def wave_generator(design: "Design") -> WaveGenerator:
    """The wave generator ``design.wave.shape`` names, for a validated design."""
    try:
        cls = SHAPES[design.wave.shape]
    except KeyError:        # validated already; a shape without a class is a programming error
        raise SolverError(f"wave.shape {design.wave.shape!r} has no wave-generator class") from None
    return cls.from_design(design)
