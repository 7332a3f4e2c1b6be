"""Inspection dimensions of both gears: pins, diameters and tooth thickness (numpy/scipy only).

A shop inspects a gear's tooth thickness by measuring *over* two pins (balls)
laid in opposite tooth spaces of an external gear, or *between* them in an
internal gear. Everything here is computed from the solved profiles, exactly:

* **circular spline** (internal gear, ``z_circ`` teeth): the right flank of one
  tooth space is :attr:`hdgear.solution.Solution.flank`, a chain of exact pieces
  (envelope curves, the flexspline tip corner's path, a radial piece) in the
  paper's frame S2, whose Y2 axis is the space's axis; the left flank is its
  mirror image;
* **flexspline** (external, undeformed, ``z_flex`` teeth): the tooth form's flank
  arcs (:meth:`hdgear.geometry.tooth.ToothForm.flank_arcs`: the double arc's two
  exact arcs, or the involute's biarc chain within 1 nm of it) on the neutral circle
  r_m, worked in tooth 0's frame S1 with the gear centre at G = (0, −r_m); the space
  between tooth 0 and tooth 1 has its axis at π/z_flex from tooth 0's.

Pin centre
----------
A pin of radius r_p = dp/2 lying in a tooth space touches both (mirror-image)
flanks, so its centre C lies on the space's axis, at the pin-centre radius R_c
from the gear axis. At the contact point P of a smooth flank with unit tangent
T, the flank normal passes through C and |P − C| = r_p. With the axis as the
line x = 0 (S2: x2 across the space, y2 along it) that is

    C = (0, R),  R = P_y + P_x·T_x/T_y,  r_p = P_x / T_y   (T oriented toward the root),

so the contact point is the root t of ρ(t) − r_p, ρ(t) = P_x(t)/T_y(t), found by
dense exact evaluation of every flank piece, then Brent's method on the exact
piece (points and analytic tangents, never a polyline). On the flexspline the
flanks are circular arcs and the same condition is closed-form: the centre
lies on the space axis at |C − Q| = ρ + r_p from a convex arc's centre Q
(ρ − r_p from a concave arc's). The corners of the profile (tip corner,
root corner, junctions of pieces) and the root land are candidates too. The
pin is dropped into the space along its axis (outward from the bore in the
internal gear, inward from outside on the external one) and rests at the
*first* candidate at which it does not overlap the profile anywhere: the
minimum distance from C to the whole boundary of the space (both flanks, root
land, neighbouring tip lands; dense exact samples refined by a bounded
minimisation, arcs in closed form) must be r_p to 1e-9 mm. The result says
whether the contact is a smooth tangency on the flank strictly between the tip
and root circles (:attr:`PinMeasurement.on_active_flank`) and gives the
tangency residual max(| |P − C| − r_p |, |(P − C)·T|), checked below 1e-9 mm.

Dimension over / between pins
-----------------------------
Space j lies at angle 2πj/z from space 0. For an even tooth count the pins sit
in spaces 0 and z/2, diametrically opposite; for an odd count in spaces 0 and
(z − 1)/2, as nearly opposite as the gear allows, whose centres are the chord
2·R_c·cos(90°/z) apart. The dimension is measured along the line through the
two pin centres:

    external (flexspline, over pins):      M = 2·R_c·cos(90°/z) + dp
    internal (circular spline, between):   M = 2·R_c·cos(90°/z) − dp

with cos(90°/z) replaced by 1 for even z (the usual even- and odd-count
definitions, as in DIN 3960 and ANSI/AGMA 2002).

Pin diameter (the shop's rule)
------------------------------
The pin should touch the flank at the pitch (reference) circle d = m·z, where
the tooth thickness is specified; for involute spur gears that is what Van
Keuren's standard wire sizes 1.728·m (external) and 1.44·m (internal)
approximate. This profile is no involute, so the ideal diameter is computed
from it: the flank point P on the pitch circle, its normal's intersection with
the space axis gives C, and dp_ideal = 2·|P − C|. It is then rounded to the
nearest ``pin_step`` (default 0.001 mm, the step in which single metric gauge
pins are sold; 0.01 mm for a common pin set), and the dimension is computed
for the rounded pin, whose contact then lies within the rounding of the pitch
circle. The usual second condition, that the pin stand out of the tip circle
so flat anvils can touch it, is reported (``protrusion_mm``, and the smallest
such pin, ``pin_flush_diameter_mm``) and can be imposed with
``inspection_data(..., min_protrusion=…)``; a recessed pin is measured with
ball-ended probes.

Diameters and thickness
-----------------------
Tip and root diameters are those of the profile as built: the circular
spline's tip (addendum) and root (dedendum) circles, 2·r_add and 2·r_ded; the
flexspline's tip land and root land arcs about the gear axis, through the
corners A and C, 2·hypot(x_A, r_m + y_A) and 2·hypot(x_C, r_m + d/2), slightly
above the nominal 2·(r_m + d/2 + hf + ha) and 2·(r_m + d/2) (by 0.7 µm and
5.2 µm for the default design). At the pitch circle of
radius r (m·z/2), a tooth subtending the angle 2θ has arc thickness s = 2·r·θ
and chordal thickness s_c = 2·r·sin θ; the chordal height (tip to chord, what
a gear-tooth vernier is set to) is h_c = r_a − r·cos θ on the flexspline and
h_c = r·cos θ − r_a on the internal circular spline. The space width e and
e_c are the same for the space's angle.

Nothing here imports a CAD kernel.
"""

from __future__ import annotations

import csv
import io
import math
from dataclasses import dataclass, fields
from decimal import ROUND_CEILING, ROUND_HALF_UP, Decimal
from pathlib import Path

import numpy as np
from scipy.optimize import brentq, minimize_scalar

from ..errors import SolverError
from ..geometry.tooth import is_convex
from ..fileio import atomic_text

__all__ = ["PinMeasurement", "GearInspection", "InspectionData", "pin_circular_spline",
           "pin_flexspline", "ideal_pin_circular_spline", "ideal_pin_flexspline",
           "flush_pin_circular_spline", "flush_pin_flexspline",
           "round_pin", "inspection_data", "inspection_dict", "write_drawing_data", "drawing_rows",
           "PIN_STEP", "TANGENCY_TOL"]

#: Default rounding step of the chosen pin diameter, mm (single metric gauge pins).
PIN_STEP = 1e-3
#: Accepted tangency residual and overlap of a placed pin, mm.
TANGENCY_TOL = 1e-9
_SAMPLES = 2001          # exact samples per flank piece for bracketing


# ================================================================== results
@dataclass(frozen=True)
class PinMeasurement:
    """One gear's pin measurement (every length in mm).

    Attributes
    ----------
    pin_diameter_mm : float
        dp, the pin's diameter.
    pin_centre_radius_mm : float
        R_c, the distance of the pin centre from the gear axis.
    centre_distance_mm : float
        Distance between the two pins' centres: 2·R_c (even z) or 2·R_c·cos(90°/z) (odd z).
    dimension_mm : float
        M = centre distance + dp (external, over pins) or − dp (internal, between pins).
    spaces : tuple of int
        The two tooth spaces the pins lie in (0 and z/2, or 0 and (z − 1)/2).
    contact_radius_mm : float
        Distance of the pin's contact point from the gear axis.
    contact : str
        What the pin touches: a flank piece (``"envelope curve 3"``, ``"convex arc"`` …) or a corner.
    on_active_flank : bool
        The contact is a smooth tangency on the flank strictly between the tip and root circles.
    tangency_residual_mm : float
        max(| |P − C| − r_p |, |(P − C)·T|) at a smooth contact P with unit tangent T;
        | |Q − C| − r_p | at a corner Q.
    overlap_mm : float
        r_p minus the smallest distance from the pin centre to the whole space boundary;
        at most 1e-9 mm when the pin cuts the profile nowhere.
    protrusion_mm : float
        How far the pin stands out of the teeth, where the measuring anvils touch it:
        beyond the tip circle into the bore (internal) or outside the tip circle (external).
        Positive where flat measuring anvils can touch the pins; a recessed pin (≤ 0) needs
        ball-ended probes.
    """

    pin_diameter_mm: float
    pin_centre_radius_mm: float
    centre_distance_mm: float
    dimension_mm: float
    spaces: tuple[int, int]
    contact_radius_mm: float
    contact: str
    on_active_flank: bool
    tangency_residual_mm: float
    overlap_mm: float
    protrusion_mm: float


@dataclass(frozen=True)
class GearInspection:
    """Drawing data of one gear (every length in mm, measured on the gear as built).

    ``internal`` is True for the circular spline; thickness and space width are taken on
    the pitch circle ``pitch_diameter_mm`` = m·z. ``pin_ideal_diameter_mm`` is the exact pin
    that touches the flank on the pitch circle, ``pin`` the measurement with that pin
    rounded to ``pin_step_mm`` (``pin_rule`` says how the pin was chosen).
    ``pin_flush_diameter_mm`` is the smallest pin that reaches the tip circle: a measurement
    with flat anvils needs a larger pin (one that stands out of the teeth,
    :attr:`PinMeasurement.protrusion_mm` > 0); ball-ended probes do not.
    """

    gear: str
    internal: bool
    teeth: int
    module_mm: float
    pitch_diameter_mm: float
    tip_diameter_mm: float
    root_diameter_mm: float
    tooth_thickness_arc_mm: float
    tooth_thickness_chord_mm: float
    chordal_height_mm: float
    space_width_arc_mm: float
    space_width_chord_mm: float
    pin_ideal_diameter_mm: float
    pin_step_mm: float
    pin_flush_diameter_mm: float
    pin_rule: str
    pin: PinMeasurement


@dataclass(frozen=True)
class InspectionData:
    """Inspection dimensions of a design's two toothed parts."""

    design: str
    circular_spline: GearInspection
    flexspline: GearInspection


# ============================================================ small geometry
def _arc_distance(p: np.ndarray, centre, radius: float, a0: float, a1: float) -> float:
    """Distance from point ``p`` to the arc of the circle (centre, radius) from angle a0 ccw to a1."""
    v = np.asarray(p, float) - np.asarray(centre, float)
    ang = math.atan2(v[1], v[0])
    sweep = (a1 - a0) % (2.0 * math.pi)
    if (ang - a0) % (2.0 * math.pi) <= sweep:
        return abs(math.hypot(*v) - radius)
    ends = [np.asarray(centre) + radius * np.array([math.cos(a), math.sin(a)]) for a in (a0, a1)]
    return min(float(np.linalg.norm(np.asarray(p) - e)) for e in ends)


def _pair(z: int, r_c: float) -> tuple[tuple[int, int], float]:
    """The two spaces the pins lie in and the distance between their centres."""
    if z % 2 == 0:
        return (0, z // 2), 2.0 * float(r_c)
    return (0, (z - 1) // 2), 2.0 * float(r_c) * math.cos(math.pi / (2.0 * z))


def round_pin(dp: float, step: float = PIN_STEP, up: bool = False) -> float:
    """``dp`` rounded to the nearest multiple of ``step`` (mm), halves up (decimal, as written);
    with ``up`` to the next multiple at or above ``dp``."""
    if not step > 0:
        raise ValueError(f"pin step must be positive, got {step!r}")
    q = Decimal(repr(float(step)))
    n = (Decimal(repr(float(dp))) / q).quantize(Decimal(1), rounding=ROUND_CEILING if up else ROUND_HALF_UP)
    return float(n * q)


# ============================================================ circular spline
class _CSFlank:
    """The circular spline's right flank in S2, exact points and analytic unit tangents.

    Tangents are oriented from the addendum circle toward the root (as the flank's own
    pieces); the tip- and root-corner paths get the analytic derivative of eq. (11) here
    rather than the flank's finite difference.
    """

    def __init__(self, solution):
        self.flank = solution.flank
        self.env = solution.envelope
        self.pieces = list(self.flank.pieces)
        self.r_add = float(self.flank.r_add)
        self.r_ded = float(self.flank.r_ded)
        self.z = int(solution.design.gear.z_circ)
        self.half_pitch = math.pi / self.z
        self.psi_add = float(self.flank.psi_add)
        self.psi_ded = float(self.flank.psi_ded)
        self.samples = []
        for i, pc in enumerate(self.pieces):
            t = np.linspace(pc.t0, pc.t1, _SAMPLES)
            X, T = self.eval(i, t)
            self.samples.append((t, X, T))

    def label(self, i: int) -> str:
        pc = self.pieces[i]
        return f"envelope curve {pc.curve}" if pc.kind == "envelope" else pc.kind

    def eval(self, i: int, t) -> tuple[np.ndarray, np.ndarray]:
        pc = self.pieces[i]
        t = np.atleast_1d(np.asarray(t, float))
        if pc.kind not in ("tip-path", "root-path"):
            return self.flank.evaluate_piece(pc, t)
        s_c = 0.0 if pc.kind == "tip-path" else self.env.tooth.l2
        Y, _, _ = self.env.tooth.evaluate(np.full_like(t, s_c))
        st = self.env.kin.state(t)
        R = st.rotation()
        c, s = np.cos(st.beta), np.sin(st.beta)
        dR = np.stack([np.stack([-s, c], -1), np.stack([-c, -s], -1)], -2)      # dR/dβ
        X = np.einsum("nij,nj->ni", R, Y) + st.P
        D = st.dbeta[:, None] * np.einsum("nij,nj->ni", dR, Y) + st.dP
        D = D / np.linalg.norm(D, axis=1, keepdims=True)
        sign = 1.0 if pc.t1 >= pc.t0 else -1.0
        return X, D * sign

    def point(self, i: int, t: float) -> tuple[np.ndarray, np.ndarray]:
        X, T = self.eval(i, [t])
        return X[0], T[0]

    # ---------------------------------------------------------------- distance
    def distance(self, C: np.ndarray) -> tuple[float, int, float]:
        """Smallest distance from C to the half boundary (right flank, root and tip land halves).

        Returns (distance, piece index or -1 for a land, parameter). By the space's mirror
        symmetry this is the distance to the whole space for C on the axis.
        """
        best = (_arc_distance(C, (0.0, 0.0), self.r_ded, math.pi / 2 - self.psi_ded, math.pi / 2), -1, 0.0)
        d_tip = _arc_distance(C, (0.0, 0.0), self.r_add, math.pi / 2 - self.half_pitch,
                              math.pi / 2 - self.psi_add)
        if d_tip < best[0]:
            best = (d_tip, -2, 0.0)
        for i, (t, X, _) in enumerate(self.samples):
            d = np.linalg.norm(X - C, axis=1)
            # refine around every sampled local minimum within reach of the best
            loc = np.nonzero((d <= np.r_[np.inf, d[:-1]]) & (d <= np.r_[d[1:], np.inf]))[0]
            for k in loc:
                if d[k] > best[0] + 1e-3:
                    continue
                lo, hi = t[max(k - 1, 0)], t[min(k + 1, t.size - 1)]
                a, b = min(lo, hi), max(lo, hi)
                f = lambda u, i=i: float(np.linalg.norm(self.point(i, u)[0] - C))  # noqa: E731
                r = minimize_scalar(f, bounds=(a, b), method="bounded",
                                    options={"xatol": 1e-15 + 1e-13 * abs(b - a)})
                for u, du in ((r.x, f(r.x)), (a, f(a)), (b, f(b))):
                    if du < best[0]:
                        best = (du, i, float(u))
        return best

    # ------------------------------------------------------------- candidates
    def smooth_contacts(self, r_p: float):
        """Every (R, piece, t) where a pin of radius r_p centred on the axis is tangent to the flank."""
        out = []
        for i, (t, X, T) in enumerate(self.samples):
            with np.errstate(divide="ignore", invalid="ignore"):
                rho = np.where((T[:, 1] > 0) & (X[:, 0] > 0), X[:, 0] / T[:, 1], np.nan)
            g = rho - r_p
            ok = np.isfinite(g[:-1]) & np.isfinite(g[1:]) & (g[:-1] * g[1:] <= 0)
            for k in np.nonzero(ok)[0]:
                if g[k] == 0.0:
                    u = float(t[k])
                elif g[k + 1] == 0.0:
                    continue        # taken as the next bracket's left end
                else:
                    def h(u, i=i):
                        P, Tu = self.point(i, u)
                        return P[0] / Tu[1] - r_p
                    u = brentq(h, t[k], t[k + 1], xtol=1e-16, rtol=4 * np.finfo(float).eps, maxiter=200)
                P, Tu = self.point(i, u)
                out.append((float(P[1] + P[0] * Tu[0] / Tu[1]), i, float(u)))
        return out

    def corners(self):
        """Points where the boundary's tangent jumps: piece ends (tip and root corners, junctions)."""
        pts = []
        for i, pc in enumerate(self.pieces):
            what = ("tip corner (flank meets the tip circle)" if i == 0
                    else f"junction of {self.label(i - 1)} and {self.label(i)}")
            pts.append((self.point(i, pc.t0)[0], what))
        pts.append((self.point(len(self.pieces) - 1, self.pieces[-1].t1)[0],
                    "root corner (flank meets the root circle)"))
        return pts

    def pitch_point(self, r: float) -> tuple[int, float]:
        """The flank piece and parameter where the flank crosses the circle of radius r."""
        for i, (t, X, _) in enumerate(self.samples):
            g = np.hypot(X[:, 0], X[:, 1]) - r
            k = np.nonzero(g[:-1] * g[1:] <= 0)[0]
            if k.size:
                k = int(k[0])
                if g[k] == 0.0:
                    return i, float(t[k])
                f = lambda u, i=i: float(np.hypot(*self.point(i, u)[0]) - r)  # noqa: E731
                return i, float(brentq(f, t[k], t[k + 1], xtol=1e-16, rtol=4 * np.finfo(float).eps))
        raise SolverError(f"the circular spline's flank does not cross the circle r = {r:.6f} mm")


def _cs_flank(solution) -> _CSFlank:
    cache = solution.__dict__.setdefault("_inspection_cache", {})
    key = id(solution.flank)
    if key not in cache:
        cache[key] = _CSFlank(solution)
    return cache[key]


def pin_circular_spline(solution, dp: float) -> PinMeasurement:
    """Dimension between two pins of diameter ``dp`` (mm) in the circular spline's spaces."""
    F = _cs_flank(solution)
    r_p = 0.5 * float(dp)
    if not r_p > 0:
        raise ValueError(f"pin diameter must be positive, got {dp!r}")
    cands = [(R, "smooth", i, u, None) for R, i, u in F.smooth_contacts(r_p)]
    for Q, what in F.corners():
        if abs(Q[0]) <= r_p:
            h = math.sqrt(r_p * r_p - Q[0] * Q[0])
            cands += [(Q[1] - h, what, -1, 0.0, Q), (Q[1] + h, what, -1, 0.0, Q)]
    cands.append((F.r_ded - r_p, "root land", -1, 0.0, np.array([0.0, F.r_ded])))
    # drop the pin in from the bore: the first candidate where it overlaps nothing
    for R, what, i, u, Q in sorted(cands, key=lambda c: c[0]):
        C = np.array([0.0, R])
        dist = F.distance(C)[0]
        if dist >= r_p - TANGENCY_TOL:
            break
    else:
        raise SolverError(f"a pin of diameter {dp:.6g} mm finds no resting place in the circular spline's space")
    if what == "smooth":
        P, T = F.point(i, u)
        res = max(abs(float(np.linalg.norm(P - C)) - r_p), abs(float(np.dot(P - C, T))))
        contact = F.label(i)
    else:
        P, res, contact = Q, abs(float(np.linalg.norm(Q - C)) - r_p), what
    r_contact = float(np.hypot(*P))
    active = what == "smooth" and F.r_add < r_contact < F.r_ded
    spaces, chord = _pair(F.z, R)
    return PinMeasurement(
        pin_diameter_mm=float(dp), pin_centre_radius_mm=float(R), centre_distance_mm=chord,
        dimension_mm=chord - float(dp), spaces=spaces, contact_radius_mm=r_contact, contact=contact,
        on_active_flank=bool(active), tangency_residual_mm=res, overlap_mm=float(r_p - dist),
        protrusion_mm=float(F.r_add - (R - r_p)))


def ideal_pin_circular_spline(solution) -> float:
    """The pin diameter (mm) that touches the circular spline's flank on its pitch circle m·z/2."""
    F = _cs_flank(solution)
    d = solution.design
    i, u = F.pitch_point(0.5 * d.gear.module * d.gear.z_circ)
    P, T = F.point(i, u)
    if not T[1] > 0:
        raise SolverError("the circular spline's flank normal on the pitch circle misses the space axis")
    return float(2.0 * P[0] / T[1])


def flush_pin_circular_spline(solution, protrusion: float = 0.0) -> float:
    """The smallest pin diameter (mm) standing ``protrusion`` mm out of the circular spline's
    tip circle into the bore (0: flush with it).

    Along the flank a tangent pin has radius ρ(t) and centre radius R(t); its inner edge is
    ``protrusion`` inside the tip circle where r_add − (R(t) − ρ(t)) = protrusion. Solved on the
    exact flank, then checked by placing that pin (it must rest tangent there, cutting nothing).
    NaN where no such pin exists.
    """
    F = _cs_flank(solution)
    found = []
    for i, (t, X, T) in enumerate(F.samples):
        with np.errstate(divide="ignore", invalid="ignore"):
            ok = (T[:, 1] > 0) & (X[:, 0] > 0)
            rho = X[:, 0] / T[:, 1]
            q = np.where(ok, F.r_add - (X[:, 1] + X[:, 0] * T[:, 0] / T[:, 1]) + rho - protrusion, np.nan)
        br = np.isfinite(q[:-1]) & np.isfinite(q[1:]) & (q[:-1] * q[1:] <= 0)
        for k in np.nonzero(br)[0]:
            def h(u, i=i):
                P, Tu = F.point(i, u)
                return F.r_add - (P[1] + P[0] * Tu[0] / Tu[1]) + P[0] / Tu[1] - protrusion
            u = t[k] if q[k] == 0 else brentq(h, t[k], t[k + 1], xtol=1e-16, rtol=4 * np.finfo(float).eps)
            P, Tu = F.point(i, u)
            found.append(float(2.0 * P[0] / Tu[1]))
    for dp in sorted(found):
        pin = pin_circular_spline(solution, dp)
        if pin.on_active_flank and abs(pin.protrusion_mm - protrusion) <= 1e-9 and pin.overlap_mm <= TANGENCY_TOL:
            return dp
    return float("nan")


# ================================================================= flexspline
class _FSTooth:
    """The undeformed flexspline's tooth 0 and the space after it, in S1 (G = gear centre)."""

    def __init__(self, solution):
        tooth, d = solution.tooth, solution.design
        self.tooth = tooth
        self.z = int(d.gear.z_flex)
        self.r_m = float(solution.kinematics.r_m)
        self.G = np.array([0.0, -self.r_m])
        self.u = np.array([math.sin(math.pi / self.z), math.cos(math.pi / self.z)])   # space axis
        # right flank, A → C: for the double arc the convex arc's angles [δ, α_a] about its centre,
        # the concave arc's [π + δ, π + α_f]; another form's arcs as it gives them (fitted, for the involute)
        self.arcs = [(f"{a.label} arc", np.asarray(a.center, float), float(a.radius), float(a.low), float(a.high),
                      +1 if is_convex(a) else -1) for a in tooth.flank_arcs()]
        self.A, self.C = np.asarray(tooth.A, float), np.asarray(tooth.C, float)
        self.r_tip = float(np.linalg.norm(self.A - self.G))
        self.r_root = float(np.linalg.norm(self.C - self.G))
        ang = lambda p: math.atan2(p[1] - self.G[1], p[0] - self.G[0])  # noqa: E731
        self.ang_A, self.ang_C = ang(self.A), ang(self.C)
        self.ang_axis = math.atan2(self.u[1], self.u[0])

    def distance(self, P: np.ndarray) -> float:
        """Distance from P to tooth 0's right half and the space's half root land (mirror: the rest)."""
        ds = [_arc_distance(P, self.G, self.r_tip, self.ang_A, math.pi / 2),
              _arc_distance(P, self.G, self.r_root, self.ang_axis, self.ang_C)]
        ds += [_arc_distance(P, c, r, a0, a1) for _, c, r, a0, a1, _ in self.arcs]
        return min(ds)

    def on_axis(self, R: float) -> np.ndarray:
        return self.G + R * self.u

    def radius(self, p) -> float:
        return float(np.linalg.norm(np.asarray(p) - self.G))


def _fs_tooth(solution) -> _FSTooth:
    cache = solution.__dict__.setdefault("_inspection_cache", {})
    key = ("fs", id(solution.tooth))
    if key not in cache:
        cache[key] = _FSTooth(solution)
    return cache[key]


def _line_circle(G, u, Q, s) -> list[float]:
    """Parameters R of the points G + R·u at distance s from Q."""
    w = G - Q
    b = float(np.dot(u, w))
    disc = b * b - float(np.dot(w, w)) + s * s
    if disc < 0:
        return []
    h = math.sqrt(disc)
    return [-b - h, -b + h]


def pin_flexspline(solution, dp: float) -> PinMeasurement:
    """Dimension over two pins of diameter ``dp`` (mm) in the undeformed flexspline's spaces."""
    F = _fs_tooth(solution)
    r_p = 0.5 * float(dp)
    if not r_p > 0:
        raise ValueError(f"pin diameter must be positive, got {dp!r}")
    cands = []
    for name, Q, rad, a0, a1, convex in F.arcs:
        s = rad + r_p if convex > 0 else rad - r_p
        if s <= 0:
            continue
        for R in _line_circle(F.G, F.u, Q, s):
            C = F.on_axis(R)
            v = (C - Q) / np.linalg.norm(C - Q)
            ang = math.atan2(v[1], v[0])
            if (ang - a0) % (2 * math.pi) <= (a1 - a0) % (2 * math.pi):
                cands.append((R, name, Q, rad, convex))
    for Q, what in ((F.A, "tip corner A"), (F.C, "root corner C")):
        cands += [(R, what, Q, 0.0, 0) for R in _line_circle(F.G, F.u, Q, r_p)]
    cands.append((F.r_root + r_p, "root land", F.G, F.r_root, 0))
    # drop the pin in from outside: the first (outermost) candidate where it overlaps nothing
    for R, what, Q, rad, convex in sorted(cands, key=lambda c: -c[0]):
        C = F.on_axis(R)
        dist = F.distance(C)
        if dist >= r_p - TANGENCY_TOL:
            break
    else:
        raise SolverError(f"a pin of diameter {dp:.6g} mm finds no resting place in the flexspline's space")
    if convex:
        n = (C - Q) / np.linalg.norm(C - Q)
        P = Q + rad * n
        T = np.array([-n[1], n[0]])
        res = max(abs(float(np.linalg.norm(P - C)) - r_p), abs(float(np.dot(P - C, T))))
    elif what == "root land":
        P = F.G + F.r_root * F.u
        res = abs(float(np.linalg.norm(P - C)) - r_p)
    else:
        P = Q
        res = abs(float(np.linalg.norm(P - C)) - r_p)
    r_contact = F.radius(P)
    active = bool(convex) and F.r_root < r_contact < F.r_tip
    spaces, chord = _pair(F.z, R)
    return PinMeasurement(
        pin_diameter_mm=float(dp), pin_centre_radius_mm=float(R), centre_distance_mm=chord,
        dimension_mm=chord + float(dp), spaces=spaces, contact_radius_mm=r_contact, contact=what,
        on_active_flank=active, tangency_residual_mm=res, overlap_mm=float(r_p - dist),
        protrusion_mm=float(R + r_p - F.r_tip))


def _fs_pitch_point(F: _FSTooth, r: float):
    """(point, arc centre, convex sign) where the flexspline's right flank crosses radius r about G."""
    for name, Q, rad, a0, a1, convex in F.arcs:
        w = Q - F.G
        dq = float(np.linalg.norm(w))
        a = (r * r - rad * rad + dq * dq) / (2 * dq)       # circle-circle intersection
        h2 = r * r - a * a
        if h2 < 0:
            continue
        e = w / dq
        for sgn in (1.0, -1.0):
            P = F.G + a * e + sgn * math.sqrt(h2) * np.array([-e[1], e[0]])
            ang = math.atan2(P[1] - Q[1], P[0] - Q[0])
            if P[0] > 0 and (ang - a0) % (2 * math.pi) <= (a1 - a0) % (2 * math.pi):
                return P, Q, convex
    raise SolverError(f"the flexspline's flank does not cross the circle r = {r:.6f} mm")


def ideal_pin_flexspline(solution) -> float:
    """The pin diameter (mm) that touches the flexspline's flank on its pitch circle m·z/2."""
    F = _fs_tooth(solution)
    d = solution.design
    P, Q, convex = _fs_pitch_point(F, 0.5 * d.gear.module * d.gear.z_flex)
    n = (P - Q) if convex > 0 else (Q - P)
    n = n / np.linalg.norm(n)                      # from P into the space
    # P + λ·n = G + R·u
    lam, _ = np.linalg.solve(np.column_stack([n, -F.u]), F.G - P)
    if not lam > 0:
        raise SolverError("the flexspline's flank normal on the pitch circle misses the space axis")
    return float(2.0 * lam)


def flush_pin_flexspline(solution, protrusion: float = 0.0) -> float:
    """The smallest pin diameter (mm) standing ``protrusion`` mm out of the flexspline's tip
    circle (0: flush with it); NaN where no pin does."""
    prot = lambda dp: pin_flexspline(solution, dp).protrusion_mm - protrusion  # noqa: E731
    hi = ideal_pin_flexspline(solution)
    lo = hi
    for _ in range(60):
        if prot(hi) > 0:
            break
        hi *= 1.5
    for _ in range(60):
        if prot(lo) < 0:
            break
        lo /= 1.5
    if not (prot(lo) < 0 < prot(hi)):
        return float("nan")
    return float(brentq(prot, lo, hi, xtol=1e-15, rtol=4 * np.finfo(float).eps))


# ================================================================= assembly
def _choose_pin(solution, ideal: float, place, flush, pin_step: float, min_protrusion):
    """(pin measurement, rule) for the shop's pin: the pitch-circle pin rounded to the step;
    with ``min_protrusion`` the next step up from the pin standing that far out, if larger."""
    dp = round_pin(ideal, pin_step)
    pin = place(solution, dp)
    rule = f"touches the pitch circle, rounded to {pin_step:g} mm"
    if min_protrusion is not None and pin.protrusion_mm < min_protrusion:
        need = flush(solution, min_protrusion)
        if not math.isfinite(need):
            raise SolverError(f"no pin stands {min_protrusion:g} mm out of the teeth while resting on the flanks")
        pin = place(solution, round_pin(need, pin_step, up=True))
        rule = (f"stands at least {min_protrusion:g} mm out of the tip circle, rounded up to {pin_step:g} mm "
                f"(the pitch-circle pin stands {place(solution, dp).protrusion_mm:.4g} mm)")
    return pin, rule


def _circular_spline_data(solution, pin_step: float, min_protrusion=None) -> GearInspection:
    d = solution.design
    F = _cs_flank(solution)
    m, z = d.gear.module, d.gear.z_circ
    r = 0.5 * m * z
    i, u = F.pitch_point(r)
    P = F.point(i, u)[0]
    psi = math.atan2(P[0], P[1])                    # half space angle
    th = math.pi / z - psi                          # half tooth angle
    ideal = ideal_pin_circular_spline(solution)
    pin, rule = _choose_pin(solution, ideal, pin_circular_spline, flush_pin_circular_spline,
                            pin_step, min_protrusion)
    return GearInspection(
        gear="circular_spline", internal=True, teeth=z, module_mm=m, pitch_diameter_mm=2 * r,
        tip_diameter_mm=2 * F.r_add, root_diameter_mm=2 * F.r_ded,
        tooth_thickness_arc_mm=2 * r * th, tooth_thickness_chord_mm=2 * r * math.sin(th),
        chordal_height_mm=r * math.cos(th) - F.r_add,
        space_width_arc_mm=2 * r * psi, space_width_chord_mm=2 * r * math.sin(psi),
        pin_ideal_diameter_mm=ideal, pin_step_mm=pin_step,
        pin_flush_diameter_mm=flush_pin_circular_spline(solution), pin_rule=rule, pin=pin)


def _flexspline_data(solution, pin_step: float, min_protrusion=None) -> GearInspection:
    d = solution.design
    F = _fs_tooth(solution)
    m, z = d.gear.module, d.gear.z_flex
    r = 0.5 * m * z
    P, _, _ = _fs_pitch_point(F, r)
    th = math.atan2(P[0] - F.G[0], P[1] - F.G[1])   # half tooth angle from the tooth axis
    e = math.pi / z - th                            # half space angle
    ideal = ideal_pin_flexspline(solution)
    pin, rule = _choose_pin(solution, ideal, pin_flexspline, flush_pin_flexspline, pin_step, min_protrusion)
    return GearInspection(
        gear="flexspline", internal=False, teeth=z, module_mm=m, pitch_diameter_mm=2 * r,
        tip_diameter_mm=2 * F.r_tip, root_diameter_mm=2 * F.r_root,
        tooth_thickness_arc_mm=2 * r * th, tooth_thickness_chord_mm=2 * r * math.sin(th),
        chordal_height_mm=F.r_tip - r * math.cos(th),
        space_width_arc_mm=2 * r * e, space_width_chord_mm=2 * r * math.sin(e),
        pin_ideal_diameter_mm=ideal, pin_step_mm=pin_step,
        pin_flush_diameter_mm=flush_pin_flexspline(solution), pin_rule=rule, pin=pin)


def inspection_data(solution, pin_step: float = PIN_STEP, min_protrusion: float | None = None) -> InspectionData:
    """Every inspection dimension of both gears, pins chosen by the pitch-circle rule.

    ``pin_step`` (mm) is the rounding of the chosen pin. With ``min_protrusion`` (mm) a pin
    that would not stand that far out of the teeth (for flat measuring anvils) is replaced
    by the next size up that does; by default the pitch-circle pin is kept, recessed or not.

    Raises :class:`SolverError` when a chosen pin does not rest on the active flanks
    (tangent, cutting nothing, between the tip and root circles). A pin that does not stand
    out of the teeth (``protrusion_mm`` ≤ 0) is kept: it is measured with ball-ended probes.
    """
    out = InspectionData(design=solution.design.name,
                         circular_spline=_circular_spline_data(solution, pin_step, min_protrusion),
                         flexspline=_flexspline_data(solution, pin_step, min_protrusion))
    for g in (out.circular_spline, out.flexspline):
        p = g.pin
        if not (p.on_active_flank and p.tangency_residual_mm <= TANGENCY_TOL
                and p.overlap_mm <= TANGENCY_TOL):
            raise SolverError(f"{g.gear}: the {p.pin_diameter_mm:g} mm pin does not measure the flanks "
                              f"(contact {p.contact} at r = {p.contact_radius_mm:.6f} mm, tangency residual "
                              f"{p.tangency_residual_mm:.3g} mm, overlap {p.overlap_mm:.3g} mm, "
                              f"protrusion {p.protrusion_mm:.4g} mm)")
    return out


# ================================================================= drawing data
def drawing_rows(data: InspectionData) -> list[tuple[str, str, str, str, str]]:
    """(gear, quantity, symbol, value, unit) rows of the gear data table."""
    rows = []
    for g in (data.circular_spline, data.flexspline):
        p = g.pin
        odd = g.teeth % 2 == 1
        over = "between" if g.internal else "over"
        sign = "−" if g.internal else "+"
        chord = "2·R_c·cos(90°/z)" if odd else "2·R_c"
        mm = lambda v: f"{v:.6f}"  # noqa: E731
        rows += [
            (g.gear, "number of teeth", "z", str(g.teeth), ""),
            (g.gear, "module", "m", mm(g.module_mm), "mm"),
            (g.gear, "gear type", "", "internal" if g.internal else "external", ""),
            (g.gear, "pitch (reference) diameter m·z", "d", mm(g.pitch_diameter_mm), "mm"),
            (g.gear, "tip diameter", "d_a", mm(g.tip_diameter_mm), "mm"),
            (g.gear, "root diameter", "d_f", mm(g.root_diameter_mm), "mm"),
            (g.gear, "tooth thickness on the pitch circle, arc", "s", mm(g.tooth_thickness_arc_mm), "mm"),
            (g.gear, "tooth thickness on the pitch circle, chordal", "s_c", mm(g.tooth_thickness_chord_mm), "mm"),
            (g.gear, "chordal height (tip circle to the chord s_c)", "h_c", mm(g.chordal_height_mm), "mm"),
            (g.gear, "space width on the pitch circle, arc", "e", mm(g.space_width_arc_mm), "mm"),
            (g.gear, "space width on the pitch circle, chordal", "e_c", mm(g.space_width_chord_mm), "mm"),
            (g.gear, "pin diameter touching on the pitch circle (exact)", "D_M,ideal",
             mm(g.pin_ideal_diameter_mm), "mm"),
            (g.gear, f"pin diameter ({g.pin_rule})", "D_M", mm(p.pin_diameter_mm), "mm"),
            (g.gear, "tooth spaces holding the pins (space j at 360°·j/z; "
             + ("odd z: as nearly opposite as possible)" if odd else "diametrically opposite)"),
             "", f"{p.spaces[0]} and {p.spaces[1]}", ""),
            (g.gear, "pin-centre diameter", "2·R_c", mm(2 * p.pin_centre_radius_mm), "mm"),
            (g.gear, "pin contact diameter", "d_M", mm(2 * p.contact_radius_mm), "mm"),
            (g.gear, "pin protrusion beyond the tip circle", "", mm(p.protrusion_mm), "mm"),
            (g.gear, "smallest pin reaching the tip circle", "D_M,flush", mm(g.pin_flush_diameter_mm), "mm"),
            (g.gear, f"dimension {over} two pins, M = {chord} {sign} D_M", "M", mm(p.dimension_mm), "mm"),
        ]
    return rows


def write_drawing_data(path, data: InspectionData) -> Path:
    """Write ``drawing_data.csv`` (gear, quantity, symbol, value, unit) atomically; returns the path."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(["gear", "quantity", "symbol", "value", "unit"])
    w.writerows(drawing_rows(data))
    return atomic_text(Path(path), buf.getvalue())


def inspection_dict(obj) -> dict:
    """Nested plain dict of an :class:`InspectionData` (or any result here), ready for JSON."""
    out = {}
    for f in fields(obj):
        v = getattr(obj, f.name)
        out[f.name] = (inspection_dict(v) if hasattr(v, "__dataclass_fields__")
                       else list(v) if isinstance(v, tuple) else v)
    return out
