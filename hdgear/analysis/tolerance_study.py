"""How much manufacturing error a design takes before a tooth interferes (``hdgear check --tolerances``).

Each cause is applied to the real assembled state, and the 2D polygon check of
:mod:`.interference2d` (the same polygons, sag and tolerance as ``hdgear check``)
decides at the check's wave-generator angles. A bisection finds the largest
magnitude that leaves every overlap no deeper than ``check.interference_tol``:

* **flank error**: the circular spline's flanks carry extra material, a uniform
  layer of thickness δ normal to the tooth surface (its toothed ring grown by δ,
  round joins). This stands for a profile form error, or for the sum of both
  parts' errors, since a flexspline flank δ too thick acts the same way;
* **deformation error**: the wave generator deforms the flexspline by w0 ± Δ
  instead of w0 (Δ in µm of radial deformation at the major axis). Both signs are
  tried and the smaller margin counts: too little deformation interferes too;
* **centre offset**: the flexspline and wave generator sit e off the circular
  spline's axis, in the direction (of 0°, 30°, …, 330° from the major axis at
  θ = 0) where it interferes first;
* **combined**: all three at once with the same magnitude s (δ = Δ = e = s, each
  with its worst sign and direction found above).

Margins are in µm, resolved to :data:`RESOLUTION`; "at least X" means no
interference was found up to the search's end, :data:`SEARCH_LIMIT_M` × m.
The design itself must be free of interference (margins are then measured from
it); one that interferes has margin 0 for every cause.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np
import shapely

from ..solution import Solution
from .assembly import Assembly, mesh_period
from .interference2d import Overlap2D
from .check import check_sag

__all__ = ["Margin", "ToleranceStudy", "tolerance_margins", "RESOLUTION", "SEARCH_LIMIT_M"]

#: Bisection stops when the bracket is this narrow, mm (0.05 µm).
RESOLUTION = 5e-5
#: The search for an interfering magnitude stops at this many modules.
SEARCH_LIMIT_M = 0.25
_DIRECTIONS = np.radians(np.arange(0.0, 180.0, 30.0))


@dataclass(frozen=True)
class Margin:
    """The largest error of one cause that leaves the drive free of interference.

    Attributes
    ----------
    cause : str
    margin_um : float
        The margin, µm (the bracket's lower end).
    bounded : bool
        False when nothing interfered up to the search limit (the margin is at least ``margin_um``).
    worst : str
        The sign or direction that interferes first.
    evaluations : int
        Checks run by the bisection.
    """

    cause: str
    margin_um: float
    bounded: bool
    worst: str
    evaluations: int

    def to_json(self) -> dict:
        return {"cause": self.cause, "margin_um": self.margin_um, "bounded": self.bounded,
                "worst": self.worst, "evaluations": self.evaluations}

    def text(self) -> str:
        size = f"{self.margin_um:.2f} µm" if self.bounded else f"at least {self.margin_um:.1f} µm"
        return f"{self.cause:<22} {size:>18}   (first interferes: {self.worst})"


@dataclass(frozen=True)
class ToleranceStudy:
    margins: list[Margin]
    angles: int
    tolerance_mm: float
    nominal_interferes: bool
    seconds: float

    def to_json(self) -> dict:
        return {"angles": self.angles, "tolerance_mm": self.tolerance_mm,
                "nominal_interferes": self.nominal_interferes, "resolution_um": RESOLUTION * 1e3,
                "margins": [m.to_json() for m in self.margins], "seconds": round(self.seconds, 3)}

    def summary(self) -> str:
        lines = [f"tolerance study: largest error before a tooth interferes deeper than "
                 f"{self.tolerance_mm * 1e3:g} µm ({self.angles} angles, 2D check, resolved to "
                 f"{RESOLUTION * 1e3:g} µm)"]
        if self.nominal_interferes:
            lines.append("  the design interferes as it is: every margin is 0")
        lines += ["  " + m.text() for m in self.margins]
        return "\n".join(lines)


class _Probe:
    """Interference of a perturbed assembly at the study's angles."""

    def __init__(self, solution: Solution, angles: int):
        self.solution = solution
        self.design = solution.design
        self.tol = float(self.design.check.interference_tol)
        self.sag = check_sag(self.design)
        self.nominal = Assembly(solution, sag=self.sag)
        self.overlap = Overlap2D(self.nominal, self.tol)
        self.thetas = np.arange(angles) * mesh_period(self.nominal.z_circ) / angles
        self._states = {}
        self.count = 0
        # both tooth numbers even: every state is unchanged by a half turn, so the half x > -1 mm holds
        # every interference (its twin is in the other half) and the polygons are half as large
        g = self.design.gear
        self.clip = None
        if g.z_flex % 2 == 0 and g.z_circ % 2 == 0:
            R = 2.0 * self.nominal.r_ded
            self.clip = shapely.box(-1.0, -R, R, R)
        self.ring = self.overlap.ring if self.clip is None else shapely.intersection(self.overlap.ring, self.clip)

    def _bands(self, w0_delta: float):
        """The flexspline bands at every angle for a deformation w0 + w0_delta (mm)."""
        key = round(w0_delta, 12)
        if key not in self._states:
            if w0_delta == 0.0:
                asm = self.nominal
            else:
                from ..solution import solve
                w0 = self.design.wave.w0_coef + w0_delta / self.design.gear.module
                flex = solve(self.design.with_changes(wave={"w0_coef": w0}))
                asm = Assembly(flex, self.solution, sag=self.sag)
            bands = [self.overlap.band(asm.state(float(t))) for t in self.thetas]
            if self.clip is not None:
                bands = [shapely.intersection(b, self.clip) for b in bands]
            if len(self._states) > 64:
                self._states.clear()
            self._states[key] = bands
        return self._states[key]

    def interferes(self, flank: float = 0.0, w0_delta: float = 0.0, offset: float = 0.0,
                   direction: float = 0.0) -> bool:
        self.count += 1
        ring = self.ring if flank == 0.0 else self.ring.buffer(flank, quad_segs=4)
        dx, dy = offset * math.cos(direction), offset * math.sin(direction)
        for band in self._bands(w0_delta):
            if offset:
                band = shapely.affinity.translate(band, dx, dy)
            if not shapely.intersects(ring, band):
                continue
            inter = shapely.intersection(band, ring)
            parts = [g for g in shapely.get_parts(inter) if g.geom_type == "Polygon" and g.area > 0.0]
            for p in parts:
                if 2.0 * math.sqrt(p.area / math.pi) <= self.tol:      # cannot hold a disc of the tolerance
                    continue
                scale = p.area / p.length
                mic = shapely.maximum_inscribed_circle(p, tolerance=max(2e-2 * scale, 1e-10))
                if 2.0 * mic.length > self.tol:
                    return True
        return False


def _search(pred, limit: float) -> tuple[float, bool, int]:
    """Largest x in [0, limit] with pred(x) false (pred monotone): (x, bounded, evaluations)."""
    n = 0
    lo, hi = 0.0, None
    x = 1e-3
    while x <= limit:
        n += 1
        if pred(x):
            hi = x
            break
        lo, x = x, x * 2.0
    if hi is None:
        n += 1
        if not pred(limit):
            return limit, False, n
        hi = limit
    while hi - lo > RESOLUTION:
        mid = 0.5 * (lo + hi)
        n += 1
        if pred(mid):
            hi = mid
        else:
            lo = mid
    return lo, True, n


def tolerance_margins(solution: Solution, angles: int | None = None) -> ToleranceStudy:
    """The margins of every cause and of all combined (see the module docstring)."""
    t0 = time.perf_counter()
    design = solution.design
    n = int(design.check.angles if angles is None else angles)
    probe = _Probe(solution, n)
    limit = SEARCH_LIMIT_M * design.gear.module
    if probe.interferes():
        margins = [Margin(c, 0.0, True, "as designed", 1) for c in
                   ("flank error", "deformation error", "centre offset", "combined")]
        return ToleranceStudy(margins, n, probe.tol, True, time.perf_counter() - t0)
    out = []
    probe.count = 0
    x, bounded, k = _search(lambda d: probe.interferes(flank=d), limit)
    out.append(Margin("flank error", x * 1e3, bounded, "material added normal to the flanks", k))

    best = None
    for sign, label in ((+1.0, "more deformation (w0 + Δ)"), (-1.0, "less deformation (w0 − Δ)")):
        x, bounded, k = _search(lambda d, s=sign: probe.interferes(w0_delta=s * d), limit)
        if best is None or x < best[0]:
            best = (x, bounded, label, sign, k)
    out.append(Margin("deformation error", best[0] * 1e3, best[1], best[2], best[4]))
    w_sign = best[3]

    best = None
    # with the half-turn clip an offset acts on one half only: its opposite needs its own direction
    directions = _DIRECTIONS if probe.clip is None else np.concatenate([_DIRECTIONS, _DIRECTIONS + np.pi])
    for chi in directions:
        x, bounded, k = _search(lambda e, c=chi: probe.interferes(offset=e, direction=c), limit)
        if best is None or x < best[0]:
            best = (x, bounded, chi, k)
    chi = best[2]
    out.append(Margin("centre offset", best[0] * 1e3, best[1],
                      f"offset toward {math.degrees(chi):.0f}° from the major axis", best[3]))

    x, bounded, k = _search(lambda s: probe.interferes(flank=s, w0_delta=w_sign * s, offset=s, direction=chi),
                            limit)
    out.append(Margin("combined", x * 1e3, bounded, "all three at once, each at its worst", k))
    return ToleranceStudy(out, n, probe.tol, False, time.perf_counter() - t0)
