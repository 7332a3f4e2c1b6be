"""The assembled state: every flexspline tooth against the fixed circular spline (docs/method.md §7).

An :class:`Assembly` pairs the flexspline of one solution with the circular
spline of the same or of another solution (the ``--against`` case) and builds,
at any wave-generator angle θ, the :class:`AssembledState`: the tooth frames,
the tooth-space each tooth sits in, and the deformed flexspline outline as a
dense polygon. The outline is the one :func:`hdgear.geometry.gears.flexspline_outline`
builds (rigid double-arc teeth carried by the neutral curve, root lands on the
neutral curve offset by d/2, blended onto the teeth's root corners), computed
here for all teeth at once so that a check over many angles stays fast; a test
holds the two equal to round-off.

Polygons are sampled so that no chord lies further than ``sag`` from the exact
curve (every vertex lies on it), which bounds the false overlap two touching
polygons can show by twice the sag.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from ..errors import DesignError
from ..geometry.gears import deformed_root_land_points, flexspline_tooth_segments
from ..geometry.curves import Arc
from ..solution import Solution
from ..tolerances import TOLERANCES

__all__ = ["Assembly", "AssembledState", "chord_for_sag", "mesh_period"]

#: Default chord sag of every polygon the checks use, mm (1/20 of the interference tolerance).
DEFAULT_SAG = TOLERANCES.interference / 20.0

#: Longest chord of the circular spline's root lands in the clearance window, mm.
LAND_CHORD = 0.01


def chord_for_sag(radius: float, sag: float) -> float:
    """Longest chord of a circle of ``radius`` whose sagitta is at most ``sag`` (mm)."""
    return float(np.sqrt(8.0 * radius * sag))


def mesh_period(z_circ: int) -> float:
    """The assembled state repeats every 2π/Zc of the wave-generator angle (rad)."""
    return 2.0 * np.pi / z_circ


def densify_arc(seg: Arc, sag: float) -> np.ndarray:
    """Points of an arc segment, first to last, chords no longer than the sag allows."""
    return seg.polyline(chord_for_sag(seg.radius, sag))


@dataclass(frozen=True)
class AssembledState:
    """The assembly at one wave-generator angle (gear frame, mm, rad).

    Attributes
    ----------
    theta : float
        Wave-generator angle.
    origin, axis : ndarray, shape (Zr, 2)
        Each flexspline tooth's origin on the neutral curve and its outward unit axis.
    phi : ndarray, shape (Zr,)
        Polar angle of each tooth from the wave generator's major axis, in (−π, π].
    space : ndarray of int, shape (Zr,)
        Index j of the circular-spline tooth space each tooth sits in (nearest space axis).
    teeth : ndarray, shape (Zr, K, 2)
        Each tooth's boundary, left root corner C to right root corner C.
    lands : ndarray, shape (Zr, L, 2)
        Root land i runs from tooth i's right corner to tooth i+1's left corner.
    inner_wall : ndarray, shape (M, 2)
        The flexspline's inner wall (neutral curve offset by −d/2), counter-clockwise.
    """

    theta: float
    origin: np.ndarray
    axis: np.ndarray
    phi: np.ndarray
    space: np.ndarray
    teeth: np.ndarray
    lands: np.ndarray
    inner_wall: np.ndarray

    def half(self) -> "AssembledState":
        """The first half of the teeth (their lands, frames and spaces); the inner wall whole."""
        h = len(self.origin) // 2
        return AssembledState(self.theta, self.origin[:h], self.axis[:h], self.phi[:h], self.space[:h],
                              self.teeth[:h], self.lands[:h], self.inner_wall)

    @property
    def outline(self) -> np.ndarray:
        """The closed deformed outline polygon, counter-clockwise, first point not repeated, (N, 2)."""
        z, k, _ = self.teeth.shape
        both = np.concatenate([self.teeth[:, :-1], self.lands[:, :-1]], axis=1)
        return both.reshape(-1, 2)



class Assembly:
    """The flexspline of ``flexspline`` meshing with the circular spline of ``circular_spline``.

    Parameters
    ----------
    flexspline : Solution
        Supplies the flexspline tooth and the wave generator (the kinematics).
    circular_spline : Solution, optional
        Supplies the circular spline (default: the same solution). Module and
        tooth numbers must match.
    sag : float
        Largest chord sagitta of the polygons built here, mm.
    """

    def __init__(self, flexspline: Solution, circular_spline: Solution | None = None,
                 sag: float = DEFAULT_SAG, tooth_polygon: np.ndarray | None = None,
                 samples: tuple[int, int] | None = None, tip_span: tuple[int, int] | None = None):
        self.fs = flexspline
        self.cs = circular_spline if circular_spline is not None else flexspline
        self.sag = float(sag)
        #: a relieved tooth (:mod:`.relief`) in place of the tooth form's, with the indices of its tip
        #: corners (``tip_span``); its chords are not on the form's arcs
        self.tooth_polygon = None if tooth_polygon is None else np.asarray(tooth_polygon, float)
        if self.tooth_polygon is not None:
            if tip_span is None:
                raise ValueError("a tooth polygon needs its tip_span")
            self.tip_span = tuple(tip_span)
        #: (points per root land, points of the inner wall), to give the sections of a coned cup the
        #: same points (default: enough for the sag on this section's curvature)
        self.samples = samples
        g1, g2 = self.fs.design.gear, self.cs.design.gear
        for name in ("module", "z_flex", "z_circ"):
            if getattr(g1, name) != getattr(g2, name):
                raise DesignError(f"gear.{name}", getattr(g2, name),
                                  f"the circular spline checked against ({self.cs.design.name}) has "
                                  f"gear.{name} = {getattr(g2, name)!r}, the flexspline's design "
                                  f"({self.fs.design.name}) has {getattr(g1, name)!r}: they cannot mesh")
        self.z_flex = g1.z_flex
        self.z_circ = g1.z_circ
        self.kin = self.fs.kinematics
        self.pitch_circ = 2.0 * np.pi / self.z_circ
        self.r_add = float(self.cs.flank.r_add)
        self.r_ded = float(self.cs.flank.r_ded)

    # ------------------------------------------------------------------ flexspline
    @cached_property
    def local_tooth(self) -> np.ndarray:
        """The rigid flexspline tooth in S1, left C → right C, sag-limited chords, (K, 2)."""
        return self._local_tooth[0]

    @cached_property
    def local_tooth_chords(self) -> np.ndarray:
        """The exact arc under each chord of :attr:`local_tooth`, (K − 1, 5): centre x, y (S1), radius,
        and the angles about the centre of the chord's first and last point."""
        return self._local_tooth[1]

    @cached_property
    def tip_span(self) -> tuple[int, int]:
        """Index of the first and the last point of the tip land in :attr:`local_tooth` (the corners A)."""
        segs = flexspline_tooth_segments(self.fs.tooth, self.kin.r_m, 9)
        k = 0
        for seg in segs:
            n = len(densify_arc(seg, self.sag)) - 1
            if seg.label == "tip-land":
                return k, k + n
            k += n
        raise AssertionError("the tooth has no tip land")

    @cached_property
    def _local_tooth(self):
        if self.tooth_polygon is not None:
            return self.tooth_polygon, None
        segs = flexspline_tooth_segments(self.fs.tooth, self.kin.r_m, 9)
        parts = [densify_arc(s, self.sag) for s in segs]
        chords = []
        for seg, P in zip(segs, parts):
            ang = np.unwrap(np.arctan2(P[:, 1] - seg.center[1], P[:, 0] - seg.center[0]))
            chords.append(np.column_stack([np.full((len(P) - 1, 2), seg.center), np.full(len(P) - 1, seg.radius),
                                           ang[:-1], ang[1:]]))
        return np.concatenate([p[:-1] for p in parts] + [parts[-1][-1:]]), np.concatenate(chords)

    @cached_property
    def land_samples(self) -> int:
        """Points per deformed root land, enough for the sag on the wall's curvature."""
        if self.samples is not None:
            return int(self.samples[0])
        t = self.fs.tooth
        span = 2.0 * np.pi * self.kin.r_m / self.z_flex
        r_small = self.kin.curve.b ** 2 / self.kin.curve.a + t.y_root   # smallest radius of curvature, roughly
        return max(9, int(np.ceil(span / chord_for_sag(r_small, self.sag))) + 1)

    def state(self, theta: float) -> AssembledState:
        """The assembled state at wave-generator angle ``theta`` (rad)."""
        O, n, phi = self.fs.tooth_frames(theta)
        t = np.stack([-n[:, 1], n[:, 0]], -1)
        loc = self.local_tooth
        teeth = O[:, None, :] + loc[None, :, 0, None] * t[:, None, :] + loc[None, :, 1, None] * n[:, None, :]
        lands = self._root_lands(theta, phi, teeth[:, -1], np.roll(teeth[:, 0], -1, axis=0))
        space = np.rint((theta + phi) / self.pitch_circ).astype(int) % self.z_circ
        wall = self.fs.neutral_offset(theta, -self.fs.tooth.y_root, n=self._wall_samples)
        return AssembledState(float(theta), O, n, phi, space, teeth, lands, wall)

    @cached_property
    def _wall_samples(self) -> int:
        if self.samples is not None:
            return int(self.samples[1])
        r = self.kin.r_m - self.fs.tooth.y_root
        n = int(np.ceil(2.0 * np.pi * r / chord_for_sag(self.kin.curve.b ** 2 / self.kin.curve.a - 1.0, self.sag)))
        return n + n % 2          # even: the wall's samples come in pairs half a turn apart

    def _root_lands(self, theta, phi, Ca, Cb) -> np.ndarray:
        """Every deformed root land at once (the solver's own construction, points only)."""
        pts, _ = deformed_root_land_points(self.kin, theta, self.fs.tooth.y_root, phi, np.roll(phi, -1),
                                           Ca, Cb, self.land_samples, tangents=False)
        return pts

    # -------------------------------------------------------------- circular spline
    @cached_property
    def cs_per_mm(self) -> float:
        """Flank samples per mm for the circular spline's polygon, raised until the sag holds (found once
        per circular spline and sag: every section of a cup meets the same one)."""
        shared = getattr(self.cs, "shared", None)          # a Solution; another circular spline (a
        if shared is None:                                  # textbook internal gear) has no cache
            return self._cs_per_mm()
        return shared(("cs_per_mm", float(self.sag)), self._cs_per_mm)

    def _cs_per_mm(self) -> float:
        dense = self.cs.flank.polyline(20000.0)
        per_mm = 25.0
        while True:
            coarse = self.cs.flank.polyline(per_mm)
            if _max_deviation(dense, coarse) <= self.sag or per_mm >= 4000:
                return per_mm
            per_mm *= 1.5

    @cached_property
    def cs_outline(self) -> np.ndarray:
        """The circular spline's toothed bore, counter-clockwise, (N, 2).

        Its tip and root lands (exact arcs, which the outline carries as five points each: chords
        up to half a µm off the arc on a large gear) are sampled for the sag like every other curve.
        """
        segs = self.cs.circular_spline_outline(self.cs_per_mm).segments
        return np.concatenate([self._land_points(s)[:-1] for s in segs])

    def _land_points(self, seg, max_chord: float | None = None) -> np.ndarray:
        """A segment's points; an arc's (a tip or root land) on its exact circle, chords within the sag
        (and ``max_chord``)."""
        if seg.kind != "arc":
            return seg.points
        chord = chord_for_sag(seg.radius, self.sag)
        return seg.polyline(chord if max_chord is None else min(chord, max_chord))

    @cached_property
    def cs_window(self) -> tuple[np.ndarray, np.ndarray]:
        """Spaces −1, 0, 1 of the circular-spline bore with the tip lands around them, in the frame
        of space 0 (on +X), in the outline's counter-clockwise order.

        Returns the points (N, 2) and, per point, whether it lies on a root land (the bottom of a
        tooth space, where the flexspline's tip land has its radial clearance).
        """
        chain = self._window_chain
        # the root lands are exact arcs, which the outline carries as five points only: the tip land's
        # clearance is the smallest over the window's points on a root land nearest to it, and where
        # that part of the land ends (off the tip land's ends) a tooth's distance varies along it by up
        # to a µm between points a tenth of a millimetre apart (issue 14), so here they get a point
        # every LAND_CHORD
        parts = [self._land_points(s, LAND_CHORD if s.label == "root-land" else None) for s in chain]
        pts = np.concatenate([P[:-1] for P in parts] + [parts[-1][-1:]])
        root = np.concatenate([np.full(len(P) - 1, s.label == "root-land") for s, P in zip(chain, parts)]
                              + [[False]])
        return pts, root

    @cached_property
    def _window_chain(self):
        outline = self.cs.circular_spline_outline(self.cs_per_mm)
        z = self.z_circ
        groups = {j: [s for s in outline.segments if s.tooth == j % z] for j in (-2, -1, 0, 1)}
        return [s for s in groups[-2] if s.label == "tip-land"] + groups[-1] + groups[0] + groups[1]

    @cached_property
    def cs_window_tips(self) -> np.ndarray:
        """The circular spline's tooth-tip corners (the ends of its tip lands) in :attr:`cs_window`, (k, 2)."""
        return np.array([P for s in self._window_chain if s.label == "tip-land" for P in (s.start, s.end)])

    @cached_property
    def flank_polar(self) -> tuple[np.ndarray, np.ndarray]:
        """The circular spline's right flank as ψ(r): radii (increasing) and half-space angles (rad)."""
        X = self.cs.flank.polyline(max(self.cs_per_mm, 2000.0))
        r = np.hypot(X[:, 0], X[:, 1])
        psi = np.arctan2(X[:, 0], X[:, 1])
        keep = np.r_[True, np.diff(r) > 0]
        if np.diff(r).min() < -1e-9:
            import logging
            logging.getLogger("hdgear").warning(
                "the circular spline's flank turns back in radius by %.3g mm; circumferential backlash "
                "uses its outermost branch only", -np.diff(r).min())
        return r[keep], psi[keep]

    def space_half_angle(self, r: np.ndarray) -> np.ndarray:
        """Half the angular width of a circular-spline tooth space at radius r (nan outside [r_add, r_ded])."""
        rr, psi = self.flank_polar
        out = np.interp(r, rr, psi)
        return np.where((r >= rr[0]) & (r <= rr[-1]), out, np.nan)


def _max_deviation(dense: np.ndarray, coarse: np.ndarray) -> float:
    """Largest distance from the dense points to the coarse polyline (both ordered along one curve)."""
    from scipy.spatial import cKDTree
    _, k = cKDTree(coarse).query(dense)
    best = np.full(len(dense), np.inf)
    for a in (k - 1, k):
        a = np.clip(a, 0, len(coarse) - 2)
        p, q = coarse[a], coarse[a + 1]
        d = q - p
        u = np.clip(np.einsum("ij,ij->i", dense - p, d) / np.einsum("ij,ij->i", d, d), 0.0, 1.0)
        best = np.minimum(best, np.linalg.norm(dense - (p + u[:, None] * d), axis=1))
    return float(best.max())
