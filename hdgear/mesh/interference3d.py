"""3D interference with manifold3d: the flexspline's tooth band against the circular-spline ring.

Both solids are made by manifold3d from the exact 2D outlines (every vertex on
its curve): the circular-spline ring is the annulus between its toothed bore and
a circle outside its root, the flexspline band the deformed toothed outline
with the inner wall as its hole; each ``CrossSection`` is extruded along the
axis. The band spans the axial width both parts share (the smaller of the two
face widths); the ring is extruded a millimetre further at each end so that no
cap faces coincide (coincident caps do not change the intersection, only make
the boolean slower). The ring is built once; the band at each angle.

Every contour is checked before manifold3d sees it (:func:`clean_contour`):
finite, counter-clockwise with positive area, not crossing itself, at most
:data:`MAX_VERTICES` vertices; points that repeat their predecessor are
dropped. A contour that fails raises :class:`~hdgear.errors.KernelError`
naming it, instead of handing manifold3d a polygon it would triangulate for
hours (extrusion time grows with the square of the vertex count: 1 s at
30 000 vertices, 23 s at 240 000, 62 s at 480 000 on one core).

The intersection's volume is reported, and its thickness is measured the same
way the 2D check measures an overlap piece: the mid-height slice of the
intersection is eroded (``CrossSection.offset`` by −r, round joins); the largest
r that leaves something, doubled, is the penetration depth. ``status()`` is
checked after every operation and anything but ``NoError`` raises
:class:`~hdgear.errors.KernelError`.

Worker processes (:class:`IntersectionPool`)
--------------------------------------------
manifold3d's calls are native and do not return to Python until they finish,
so a process running one cannot be interrupted. With ``workers > 0`` the
calling process therefore never calls manifold3d: fresh interpreters build the
ring and intersect the bands, and the caller only waits for them, waking at
least every half second, so that Ctrl-C (or SIGTERM turned into
KeyboardInterrupt) ends the wait and :meth:`IntersectionPool.close` kills them.

* **Start-up.** ``python -c BOOTSTRAP`` rather than ``python -m``: the
  bootstrap first drops the current directory (and every other relative entry)
  from ``sys.path``, then loads the caller's own ``hdgear`` package from its
  directory, so a ``manifold3d.py``, ``numpy.py`` or ``hdgear/`` in the user's
  working directory is never imported, while ``PYTHONPATH``, user and editable
  installs work as they do for the caller.
* **Jobs** go to each worker through its stdin pipe and results come back,
  one framed pickle per angle, through its stdout: no temporary file, nothing
  left behind whatever kills whom. The workers may be started before the jobs
  exist (``start(expected=n)``): each builds the ring while the caller computes
  the first angles' bands, and takes each job as it is submitted.
* **Death of the caller.** On Linux each worker asks the kernel for SIGKILL
  when its parent dies (``prctl(PR_SET_PDEATHSIG)``); on other POSIX systems it
  checks between angles that it has not been re-parented; everywhere, a caller
  that dies leaves it reading end-of-file or writing into a closed pipe, which
  ends it.
* **Time bound.** Building the ring may take ``120 s + 60 s × (V / 100 000)²``
  (:func:`time_bound`) for its V vertices, and each angle the same with V the
  ring's and the band's vertices together: 2 minutes for the paper's design,
  about 100 times what it takes; 25 minutes at :data:`MAX_VERTICES`, 20 times
  the measured 62 s. A worker over its bound is stopped and
  :class:`~hdgear.errors.KernelError` names the angle (or the ring).
"""

from __future__ import annotations

import os
import pickle
import time
from dataclasses import dataclass

import manifold3d as m3
import numpy as np

from ..child import Inbox, child_command, feed, pump
from ..errors import KernelError

__all__ = ["Intersection3D", "ManifoldCheck", "IntersectionPool", "clean_contour", "MAX_VERTICES",
           "time_bound"]

_MARGIN = 1.0  # mm the ring extends past the band at each end
#: The largest pieces of a coned band's intersection are measured at every slice height in their extent;
#: the others (a straight cup far from its design section: a hundred teeth at an angle) at its two ends,
#: where the penetration of a coned cup is deepest (it grows away from the design section)
FULL_PIECES = 12
_OUTER_SAMPLES = 720

#: Most vertices a contour handed to manifold3d may have (the paper's ring bore has 29 000).
MAX_VERTICES = 500_000
_SAME_POINT = 1e-9   # mm: a point this close to its predecessor repeats it


def time_bound(vertices: int) -> float:
    """Seconds a worker may take to build the ring, or one angle, for this many vertices (see module doc)."""
    return 120.0 + 60.0 * (vertices / 1e5) ** 2


def clean_contour(points, what: str) -> np.ndarray:
    """``points`` as a closed counter-clockwise contour manifold3d can take, or :class:`KernelError`.

    Points that repeat their predecessor (within 1 pm, cyclically) are dropped; a contour
    that is not finite, has fewer than 3 points, more than :data:`MAX_VERTICES`, no area or
    the clockwise sense, or crosses itself is refused with a message naming ``what``.
    """
    P = np.asarray(points, dtype=float)
    if P.ndim != 2 or P.shape[1] != 2:
        raise KernelError(f"manifold3d: {what} is not a list of 2D points (array of shape {P.shape})")
    bad = ~np.isfinite(P).all(axis=1)
    if bad.any():
        raise KernelError(f"manifold3d: {what} has {int(bad.sum())} non-finite points (the first at index "
                          f"{int(np.argmax(bad))}); report the design")
    step = np.abs(P - np.roll(P, 1, axis=0)).max(axis=1) if len(P) > 1 else np.ones(len(P))
    repeated = step <= _SAME_POINT
    if repeated.all():
        repeated[0] = False
    dups = int(repeated.sum())
    if dups:
        P = P[~repeated]
    if len(P) > MAX_VERTICES:
        why = (f"; {dups:,} of its points repeat their predecessor, a sign that its sampling went wrong"
               if dups else "")
        raise KernelError(f"manifold3d: {what} has {len(P):,} vertices, more than the 3D check's limit of "
                          f"{MAX_VERTICES:,} (the paper's design has 29,000; triangulating grows with the "
                          f"square of the count){why}: report the design, or check it with --no-3d")
    if len(P) < 3:
        raise KernelError(f"manifold3d: {what} has {len(P)} distinct points, a contour needs 3")
    x, y = P[:, 0], P[:, 1]
    area = 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1)))
    if not area > 0.0:
        raise KernelError(f"manifold3d: {what} encloses a signed area of {area:.6g} mm²; a counter-clockwise "
                          "contour with positive area is expected")
    import shapely
    if not shapely.is_simple(shapely.linearrings(P)):
        reason = shapely.is_valid_reason(shapely.polygons(P))
        raise KernelError(f"manifold3d: {what} crosses itself ({reason}); report the design")
    return np.ascontiguousarray(P)


def _checked(solid: m3.Manifold, what: str) -> m3.Manifold:
    status = solid.status()
    if status != m3.Error.NoError:
        raise KernelError(f"manifold3d: {what} failed with status {status.name}; "
                          "try a finer or coarser sampling (check.interference_tol) or report the design")
    return solid
@dataclass(frozen=True)
class Intersection3D:
    """The intersection at one angle.

    Attributes
    ----------
    theta : float
        Wave-generator angle, rad.
    volume : float
        Intersection volume, mm³.
    depth : float
        Thickness of the thickest piece (diameter of the largest disc the mid-height
        slice holds), mm; 0 when there is no intersection.
    pieces : list of (volume mm³, x mm, y mm)
        Connected pieces deeper than the tolerance: volume and the centre of the bounding box.
    triangles : int
        Triangles of the intersection mesh.
    """

    theta: float
    volume: float
    depth: float
    pieces: list
    triangles: int


class ManifoldCheck:
    """The circular-spline ring as a manifold, intersected with flexspline bands on request.

    Parameters
    ----------
    bore : ndarray, shape (N, 2)
        The circular spline's toothed bore, counter-clockwise, mm.
    r_outer : float
        Radius of the ring's outer circle (any radius outside the root works), mm.
    width : float
        Common axial width of the two parts, mm.
    tolerance : float
        Penetration depth that counts as interference, mm.
    """

    def __init__(self, bore: np.ndarray, r_outer: float, width: float, tolerance: float):
        bore = clean_contour(bore, "the circular-spline bore")
        self.width = float(width)
        self.tolerance = float(tolerance)
        self.r_outer = float(r_outer)
        ang = np.linspace(0.0, 2.0 * np.pi, _OUTER_SAMPLES, endpoint=False)
        outer = self.r_outer * np.stack([np.cos(ang), np.sin(ang)], -1)
        section = m3.CrossSection([outer, np.ascontiguousarray(bore[::-1])], m3.FillRule.EvenOdd)
        if section.is_empty() or section.num_contour() != 2:
            raise KernelError(f"manifold3d: the circular-spline ring section has {section.num_contour()} "
                              "contours, expected 2 (outer circle and bore)")
        ring = section.extrude(self.width + 2.0 * _MARGIN).translate((0.0, 0.0, -_MARGIN))
        self.ring = _checked(ring, "extruding the circular-spline ring")
        self.ring_area = section.area()
        self.r_tip = float(np.hypot(bore[:, 0], bore[:, 1]).min())   # no ring material inside it
        self._ring_half = None

    @property
    def ring_half(self) -> m3.Manifold:
        """The half of the ring with x ≥ 0 (for states symmetric under a half turn)."""
        if self._ring_half is None:
            self._ring_half = _checked(self.ring.trim_by_plane((1.0, 0.0, 0.0), 0.0), "halving the ring")
        return self._ring_half

    @staticmethod
    def _band_section(outline: np.ndarray, inner_wall: np.ndarray) -> m3.CrossSection:
        outline = clean_contour(outline, "the flexspline's deformed outline")
        wall = clean_contour(inner_wall, "the flexspline's inner wall")
        section = m3.CrossSection([outline, np.ascontiguousarray(wall[::-1])], m3.FillRule.EvenOdd)
        if section.num_contour() != 2:
            raise KernelError(f"manifold3d: the flexspline band section has {section.num_contour()} contours, "
                              "expected 2 (toothed outline and inner wall)")
        return section

    def band(self, outline: np.ndarray, inner_wall: np.ndarray) -> m3.Manifold:
        """The flexspline tooth band: ``outline`` (ccw) with ``inner_wall`` as its hole, extruded."""
        return _checked(self._band_section(outline, inner_wall).extrude(self.width),
                        "extruding the flexspline band")

    def layered_band(self, outlines: np.ndarray, walls: np.ndarray) -> m3.Manifold:
        """The flexspline band of a cup that cones: transverse sections (L, N, 3) of the toothed outline
        and (L, M, 3) of the inner wall, each point with its own z (the teeth lean with the wall), joined
        section to section by ruled quads, the first and last sections capped.

        Every section has the same points in the same order (the same material points at other z);
        each is checked as a contour (:func:`clean_contour`, without dropping points)."""
        outlines = np.asarray(outlines, float)
        walls = np.asarray(walls, float)
        return _checked(m3.Manifold(_ruled_mesh([((outlines, "deformed outline"),
                                                   [(walls, "deformed inner wall")])])),
                        "building the coned flexspline band")

    def reach_windows(self, outlines: np.ndarray, walls: np.ndarray, teeth: int,
                      symmetric: bool) -> tuple[list[tuple[np.ndarray, np.ndarray]], float] | None:
        """The parts of a coned band that can meet the ring: ([(outline indices, wall indices)], copies),
        or None for the whole band.

        The ring has no material inside its tip circle, the smallest radius of its bore. A tooth whose
        points all lie inside that circle, less the tolerance, in every section cannot touch it, and
        neither can its chords, the ruled quads between sections or the rim below it (a disc is
        convex). The teeth that reach it form runs around the major axis; each run, padded by one tooth
        on either side, becomes a C-shaped section (its outline points, then the inner wall beneath
        them, back), closed by a radial edge through the padding tooth's land at each end, out of
        reach. ``symmetric`` (a state unchanged by a half turn): of two runs half a turn apart one is
        kept and counted twice.
        """
        L, N, _ = outlines.shape
        if teeth < 4 or N % teeth:
            return None
        per = N // teeth
        r = np.hypot(outlines[..., 0], outlines[..., 1]).reshape(L, teeth, per).max(axis=(0, 2))
        reach = r > self.r_tip - self.tolerance
        found = _reach_runs(reach, teeth, symmetric)
        if found is None or not found[0]:
            return None if found is None else ([], 1.0)
        runs, copies = found
        wall_angle = np.arctan2(walls[0, :, 1], walls[0, :, 0])
        out = []
        for run in runs:
            o = (np.asarray(run)[:, None] * per + np.arange(per)[None]).ravel()
            first, last = outlines[0, o[0], :2], outlines[0, o[-1], :2]
            a0 = np.arctan2(first[1], first[0])
            span = (np.arctan2(last[1], last[0]) - a0) % (2.0 * np.pi)
            rel = (wall_angle - a0) % (2.0 * np.pi)
            w = np.nonzero((rel > 1e-9) & (rel < span - 1e-9))[0]
            if w.size < 2:
                return None
            out.append((o, w[np.argsort(rel[w])]))
        return out, copies

    def tooth_caps(self, outlines: np.ndarray, teeth: int, symmetric: bool) -> tuple[list[np.ndarray], float] | None:
        """The tops of the teeth of a coned band that can reach the ring: ([outline indices per tooth],
        copies), or None when a tooth's top cannot be cut off (then :meth:`reach_windows` is used).

        A tooth reaches the ring when one of its points lies outside the ring's tip circle less the
        tolerance in some section (as in :meth:`reach_windows`). Its top is its run of outline points
        outside that circle less twice the tolerance in some section, with one more point at each end:
        those two lie inside it in every section, and so does the straight edge that closes the top
        between them, and the ruled quads of that edge between sections (a disc is convex), where the
        ring has no material. Only the top can meet the ring; it holds about half of the C-shaped
        window's points, and manifold3d builds and intersects it in about half the time.
        ``symmetric``: of two runs of teeth half a turn apart, the one :func:`_reach_runs` keeps (the
        lobe :meth:`reach_windows` keeps too) is cut and counted twice.
        """
        L, N, _ = outlines.shape
        if teeth < 4 or N % teeth:
            return None
        per = N // teeth
        r = np.hypot(outlines[..., 0], outlines[..., 1]).reshape(L, teeth, per).max(axis=0)   # (teeth, per)
        reach = r.max(axis=1) > self.r_tip - self.tolerance
        found = _reach_runs(reach, teeth, symmetric)
        copies = 1.0
        if found is not None:                       # the lobe the windows keep (None: every tooth)
            runs, copies = found
            kept = np.zeros(teeth, bool)
            kept[[i for run in runs for i in run]] = True
            reach &= kept
        above = r > self.r_tip - 2.0 * self.tolerance
        caps = []
        for i in np.nonzero(reach)[0]:
            k = np.nonzero(above[i])[0]
            a, b = int(k[0]) - 1, int(k[-1]) + 1
            if a < 0 or b >= per:
                return None
            caps.append(i * per + np.arange(a, b + 1))
        return caps, copies

    def capped_band(self, outlines: np.ndarray, caps) -> m3.Manifold:
        """The tops of the teeth (:meth:`tooth_caps`), each joined section to section by ruled quads and
        capped at both ends, as one manifold."""
        return _checked(m3.Manifold(_ruled_mesh([((outlines[:, o], "tooth top"), []) for o in caps])),
                        "building the coned flexspline band's tooth tops")

    def windowed_band(self, outlines: np.ndarray, walls: np.ndarray, windows) -> m3.Manifold:
        """The C-shaped pieces of a coned band (:meth:`reach_windows`), each joined section to section
        by ruled quads and capped at both ends, as one manifold."""
        pieces = [((np.concatenate([outlines[:, o], walls[:, w[::-1]]], axis=1), "coned band"), [])
                  for o, w in windows]                                             # each (L, S, 3), ccw
        return _checked(m3.Manifold(_ruled_mesh(pieces)), "building the coned flexspline band's reach")

    def intersect(self, theta: float, outline: np.ndarray, inner_wall: np.ndarray,
                  symmetric: bool = False, teeth: int = 0) -> Intersection3D:
        """Intersect the band of this state with the ring.

        ``symmetric``: the state is unchanged by a half turn (both tooth numbers even, as with a
        two-lobe wave generator), so the half x ≥ 0 is intersected and the volume doubled. The cut
        runs within a mesh period of the minor axis, where teeth are out of mesh; if a piece of the
        intersection reaches the cut anyway, the whole ring is intersected instead.

        A coned band (``outline`` (L, N, 3), sections of a cup) with ``teeth`` (the flexspline's tooth
        count, each tooth N/teeth points) is cut to the teeth that can reach the ring
        (:meth:`reach_windows`); ``teeth=0`` intersects it whole.
        """
        if np.ndim(outline) == 3:                  # sections of a coned cup (layered_band)
            outline, inner_wall = np.asarray(outline, float), np.asarray(inner_wall, float)
            levels = _levels(outline[..., 2])
            cut = self.tooth_caps(outline, int(teeth), bool(symmetric)) if teeth else None
            band = None
            if cut is not None:
                if not cut[0]:
                    return Intersection3D(theta, 0.0, 0.0, [], 0)
                try:
                    band = self.capped_band(outline, cut[0])
                except KernelError:                 # a top that is no simple contour: the windows instead
                    band = None
            if band is None:
                cut = self.reach_windows(outline, inner_wall, int(teeth), bool(symmetric)) if teeth else None
                if cut is not None and not cut[0]:
                    return Intersection3D(theta, 0.0, 0.0, [], 0)
                band = self.layered_band(outline, inner_wall) if cut is None else self.windowed_band(
                    outline, inner_wall, cut[0])
            inter = _checked(self.ring ^ band, "intersecting the coned band with the ring")
            return self._measure(theta, inter, 1.0 if cut is None else cut[1], levels=levels)
        if symmetric:
            half = self._intersect_half(theta, outline, inner_wall)
            if half is not None:
                return half
        band = self.band(outline, inner_wall)
        inter = _checked(self.ring ^ band, "intersecting the band with the ring")
        return self._measure(theta, inter, 1.0)

    def _intersect_half(self, theta, outline, inner_wall):
        R = 2.0 * self.r_outer
        section = self._band_section(outline, inner_wall)
        section = section ^ m3.CrossSection.square((R, 2.0 * R)).translate((0.0, -R))
        band = _checked(section.extrude(self.width), "extruding the half flexspline band")
        inter = _checked(self.ring_half ^ band, "intersecting the half band with the half ring")
        if not inter.is_empty():
            lo = np.asarray(inter.bounding_box()).reshape(2, 3)[0]
            if lo[0] < 1e-6:                       # a piece reaches the cut: do the whole ring
                return None
        return self._measure(theta, inter, 2.0)

    def _measure(self, theta, inter, copies: float, levels=None) -> Intersection3D:
        """Volume, depth and pieces of an intersection. A prism's is the same at every z: its mid-height
        slice tells. A coned band's is sliced at ``levels`` (its sections and the heights between them)
        and the deepest slice counts; each piece reports (volume, x, y, z_low, z_high, depth, z of its
        deepest slice)."""
        volume = float(inter.volume()) * copies
        if inter.is_empty() or volume <= 0.0:
            return Intersection3D(theta, 0.0, 0.0, [], 0)
        zs = [self.width / 2.0] if levels is None else list(levels)

        def deepest(solid, levels):
            best = (0.0, levels[0])
            for z in levels:
                d = 2.0 * inradius(solid.slice(z), self.tolerance)
                if d > best[0]:
                    best = (d, z)
            return best
        depth, _ = deepest(inter, zs)
        pieces = []
        if depth > self.tolerance:
            parts = sorted(inter.decompose(), key=lambda q: -q.volume())
            for k, piece in enumerate(parts):
                _checked(piece, "splitting the intersection into pieces")
                lo, hi = np.asarray(piece.bounding_box()).reshape(2, 3)
                inside = [z for z in zs if lo[2] <= z <= hi[2]] or [0.5 * (lo[2] + hi[2])]
                if k >= FULL_PIECES and len(inside) > 2:    # beyond the largest few: the ends of its extent
                    inside = [inside[0], inside[-1]]
                d, zd = deepest(piece, inside)
                if d > self.tolerance:
                    c = (lo + hi) / 2.0
                    extra = (float(lo[2]), float(hi[2]), float(d), float(zd))
                    pieces.append((float(piece.volume()), float(c[0]), float(c[1])) + extra)
                    if copies == 2.0:              # its twin a half turn away
                        pieces.append((float(piece.volume()), float(-c[0]), float(-c[1])) + extra)
        return Intersection3D(theta, volume, depth, pieces, inter.num_tri() * int(copies))



def _reach_runs(reach: np.ndarray, teeth: int, symmetric: bool) -> tuple[list[list[int]], float] | None:
    """The runs of teeth that reach the ring (``reach``, per tooth), each padded by one tooth on either
    side, in order from a tooth out of reach: (runs, copies), ([], 1.0) when none reaches, None when the
    padded runs close the ring. ``symmetric``: of two runs half a turn apart the first is kept, counted
    twice (both :meth:`ManifoldCheck.reach_windows` and :meth:`ManifoldCheck.tooth_caps` keep that one,
    so both measure the same lobe)."""
    padded = reach | np.roll(reach, 1) | np.roll(reach, -1)
    if padded.all() or not padded.any():
        return None if padded.all() else ([], 1.0)
    start = int(np.nonzero(~padded)[0][0])             # runs, followed from a tooth out of reach
    runs, cur = [], []
    for k in range(1, teeth + 1):
        i = (start + k) % teeth
        if padded[i]:
            cur.append(i)
        elif cur:
            runs.append(cur)
            cur = []
    copies = 1.0
    if symmetric and teeth % 2 == 0:
        keys = [frozenset(run) for run in runs]
        twins = [frozenset((i + teeth // 2) % teeth for i in run) for run in runs]
        if all(t in keys and t != k for k, t in zip(keys, twins)):
            kept, seen = [], set()
            for run, k, t in zip(runs, keys, twins):
                if t not in seen:
                    kept.append(run)
                    seen.add(k)
            runs, copies = kept, 2.0
    return runs, copies


def _ruled_mesh(pieces) -> m3.Mesh64:
    """A closed mesh of solids lofted through transverse sections.

    ``pieces``: per solid, ((outer (L, S, 3), name), [(hole (L, M, 3), name), ...]), every contour
    counter-clockwise seen from +z and with the same points in the same order in each of its L
    sections (each checked by :func:`clean_contour`, which must drop none). Section k of a piece is
    its outer contour then its holes; neighbouring sections are joined by ruled quads (an outer
    contour's faces point out of it, a hole's into the hole), the first and last sections capped.
    """
    _check_sections(pieces)
    verts, tris, base = [], [], 0
    for outer, holes in pieces:
        contours = [outer] + list(holes)
        L = outer[0].shape[0]
        sizes = [P.shape[1] for P, _ in contours]
        S = sum(sizes)                                          # vertices per section
        starts = np.cumsum([0] + sizes[:-1])
        # the ruled quads of every pair of neighbouring sections at once, in the order section pair k,
        # then contour, then the quads' first and second triangles
        k = np.arange(L - 1)[:, None]
        strips = []
        for (P, _), n0, outside in zip(contours, starts, [True] + [False] * len(holes)):
            i = np.arange(P.shape[1])[None, :]
            j = (i + 1) % P.shape[1]
            a, b = base + k * S + n0, base + (k + 1) * S + n0
            if outside:                     # ccw seen from +z: outward is right of travel
                first, second = np.stack([a + i, a + j, b + j], -1), np.stack([a + i, b + j, b + i], -1)
            else:                           # a hole, ccw too: the material is outside it
                first, second = np.stack([a + i, b + j, a + j], -1), np.stack([a + i, b + i, b + j], -1)
            strips.append(np.concatenate([first, second], axis=1))             # (L − 1, 2n, 3)
        if L > 1:
            tris.append(np.concatenate(strips, axis=1).reshape(-1, 3))
        # triangulate indexes the outer contour, then each hole reversed
        loops = [outer[0][0, :, :2]] + [P[0, ::-1, :2] for P, _ in holes]
        cap = np.asarray(m3.triangulate([np.ascontiguousarray(q) for q in loops]), dtype=np.int64)
        ids = np.concatenate([np.arange(sizes[0])]
                             + [n0 + np.arange(n)[::-1] for n, n0 in zip(sizes[1:], starts[1:])])
        cap = base + ids[cap]
        tris.append(cap[:, ::-1])                               # bottom: facing −z
        tris.append(cap + (L - 1) * S)                          # top: facing +z
        verts.append(np.concatenate([np.concatenate([P[k] for P, _ in contours]) for k in range(L)]))
        base += L * S
    return m3.Mesh64(np.ascontiguousarray(np.concatenate(verts)),
                     np.ascontiguousarray(np.concatenate(tris), dtype=np.uint64))


def _check_sections(pieces) -> None:
    """Every section contour of :func:`_ruled_mesh`'s ``pieces`` checked as :func:`clean_contour` checks it,
    none allowed to drop a point: all contours at once (a coned band's tooth tops are thousands of small
    contours), and contour by contour, in order, only to name the first that fails."""
    import shapely
    rings = [(P[k, :, :2], P[k, 0, 2], what) for outer, holes in pieces for P, what in [outer, *holes]
             for k in range(P.shape[0])]
    if not rings:
        return
    sizes = np.array([len(q) for q, _, _ in rings])
    ok = bool((sizes >= 3).all() and sizes.max() <= MAX_VERTICES)
    if ok:
        P = np.concatenate([q for q, _, _ in rings]).astype(float)
        ends = np.cumsum(sizes)
        starts = ends - sizes
        prev = np.arange(len(P)) - 1
        prev[starts] = ends - 1                                    # each contour's predecessor, cyclically
        step = np.abs(P - P[prev]).max(axis=1)
        cross = P[prev, 0] * P[:, 1] - P[:, 0] * P[prev, 1]
        area = 0.5 * np.add.reduceat(cross, starts)
        ring_of = np.repeat(np.arange(len(rings)), sizes)
        ok = bool(np.isfinite(P).all() and (step > _SAME_POINT).all() and (area > 0.0).all()
                  and shapely.is_simple(shapely.linearrings(P, indices=ring_of)).all())
    if ok:
        return
    for q, z, what in rings:                       # the first one that fails raises, as it always did
        where = f"the flexspline's {what} at z = {z:.4g} mm"
        if len(clean_contour(q, where)) != len(q):
            raise KernelError(f"manifold3d: {where} repeats a point; report the design")
    # (every contour passed on its own: the batch's area, summed in another order, was at round-off)


def _levels(z: np.ndarray) -> list[float]:
    """Slice heights of a coned band whose sections' points have heights ``z`` (L, N): each section at
    its mean height, the end ones just inside the band (past the highest point of the first section's
    leaning end face, below the lowest of the last's), and the middle between neighbours."""
    mid = z.mean(axis=1)
    lo, hi = float(z[0].max()) + 1e-6, float(z[-1].min()) - 1e-6
    inner = np.clip(mid, lo, hi)
    return sorted(set(inner.tolist()) | set(((mid[1:] + mid[:-1]) / 2.0).tolist()))


#: :func:`inradius` first simplifies the slice (manifold3d: the vertices within this fraction of the
#: tolerance of the line through their neighbours dropped, 0.1 nm at the default 1 µm): the slices of a
#: ruled band cut through thousands of nearly collinear triangle edges, and each erosion costs in
#: proportion to the vertices. The boundary moves by about that distance (up to 1.2 times it, measured),
#: a tenth of the bisection's finest step; the result can still move by one final step where a
#: comparison lands that close. manifold3d's simplify also drops contours of less area than that
#: distance times their size, so a slice whose contour count it changes is measured unsimplified.
SIMPLIFY = 1e-4


def inradius(section: m3.CrossSection, tolerance: float) -> float:
    """Largest r for which eroding ``section`` by r leaves area (bisection to 0.1 % or tolerance/1000)."""
    if section.is_empty() or section.area() <= 0.0:
        return 0.0
    simple = section.simplify(SIMPLIFY * tolerance)
    if simple.num_contour() == section.num_contour():    # else it filled a slit or dropped a sliver
        section = simple
    lo, hi = 0.0, None
    r = tolerance / 2.0
    # bracket: grow until the erosion empties the section
    while True:
        if section.offset(-r, m3.JoinType.Round).area() > 0.0:
            lo = r
            r *= 4.0
        else:
            hi = r
            break
    while hi - lo > max(1e-3 * hi, tolerance * 1e-3):
        mid = 0.5 * (lo + hi)
        if section.offset(-mid, m3.JoinType.Round).area() > 0.0:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


# ---------------------------------------------------------------- several angles, several processes
# ---------------------------------------------------------------- several angles, several processes
# Each worker is a fresh interpreter started by hdgear.child (current directory off sys.path, tied
# to this process's thread, frames on its stdout).
_WAKE = 0.5      # s: the longest the caller waits for a worker without checking signals and bounds


def with_sections(job: tuple, sections) -> tuple:
    """A job of :class:`IntersectionPool` with its sections made by ``sections`` if it carries none."""
    theta, outline, wall, symmetric, teeth = job
    if outline is None:
        outline, wall = sections.at(theta)
    return theta, outline, wall, symmetric, teeth


def _worker_command(parent: int, label: int) -> list[str]:
    return child_command("hdgear.mesh.worker", parent, label)


def _deliver(inbox, label: int, body: bytes | None) -> None:
    inbox.put((label, time.monotonic(), body))


class IntersectionPool:
    """Run :meth:`ManifoldCheck.intersect` for many angles, in worker processes when asked.

    manifold3d holds the GIL, so threads would not help, and a forked child can deadlock on a
    thread pool it inherits without its threads; the workers are therefore fresh interpreters
    (see the module doc for how they are started, bounded in time and tied to this process).
    Submit every job, then :meth:`start`; or :meth:`start` with the number of jobs ``expected``,
    then submit them as they are made. Each of ``workers`` processes receives the ring's arguments
    and every ``workers``-th job, builds the ring itself and sends each result as it is done, while
    the caller goes on with other work; :meth:`results` (called once every job is submitted)
    collects them in submission order. :meth:`close` (or leaving the ``with`` block) kills whatever
    still runs.

    With ``workers=0`` nothing is started and the jobs run in :meth:`results`, in this process,
    where manifold3d's calls cannot be interrupted: for tests and single-process debugging.

    Parameters
    ----------
    ring_args : tuple
        ``(bore, r_outer, width, tolerance)`` of :class:`ManifoldCheck`; the bore is checked
        here (:func:`clean_contour`), before any process starts.
    workers : int
        Worker processes (at most one per job).
    time_scale : float
        Multiplies :func:`time_bound`.
    preload : tuple of str
        Modules each worker imports once its ring is built, while it waits for its first job (what
        :meth:`set_sections`'s object needs, imported while the caller prepares it).

    Notes
    -----
    On Linux a worker is killed when the *thread* that started it ends: call :meth:`start`
    from a thread that outlives the pool (the calling thread, as :func:`run_check` does).
    """

    def __init__(self, ring_args: tuple, workers: int = 1, time_scale: float = 1.0, preload: tuple = ()):
        bore, r_outer, width, tolerance = ring_args
        bore = clean_contour(bore, "the circular-spline bore")
        self.ring_args = (bore, float(r_outer), float(width), float(tolerance))
        self.ring_vertices = len(bore) + _OUTER_SAMPLES
        self.workers = max(0, int(workers))
        self.time_scale = float(time_scale)
        self.preload = tuple(preload)
        self._jobs: list[tuple] = []
        self._procs: list = []
        self._threads: list = []
        self._errs: list = []
        self._share: list[list[int]] = []
        self._inbox = None
        self._started_at: float | None = None
        self._feeds: list = []           # per worker: the queue of pickles its feeder thread writes
        self._feeders: list = []
        self._submitted: list[float] = []  # per job: when it was handed over (a worker cannot start it before)
        self._sections = None              # what makes a job's sections when it carries none (set_sections)
        self._section_vertices = 0

    def set_sections(self, sections, vertices: int) -> None:
        """What makes the sections of the jobs submitted without them: ``sections.at(theta)`` returns
        (outline, wall), as :meth:`submit` takes them (a picklable object, such as
        :class:`hdgear.analysis.check.ConedSections`); each worker receives it once, before the jobs that
        follow, and calls it for each such job, so that the caller need not make and send them.
        ``vertices``: the points of one job's sections (for the time bound)."""
        self._sections = sections
        self._section_vertices = int(vertices)
        self._sections_body = pickle.dumps(("sections", sections), protocol=pickle.HIGHEST_PROTOCOL)
        for q in self._feeds:                     # started: to each worker now (else start() sends it)
            q.put(self._sections_body)

    def submit(self, theta: float, outline: np.ndarray | None, wall: np.ndarray | None, symmetric: bool = False,
               teeth: int = 0) -> None:
        """Add a job; after :meth:`start` with ``expected`` it goes to its worker at once. ``outline`` and
        ``wall`` None: the worker makes them (:meth:`set_sections`, called before).

        Raises
        ------
        RuntimeError
            The workers were started with every job already (plain :meth:`start`), or :meth:`results` has
            been called: this job would never reach a worker.
        """
        if self._procs and not self._feeds:
            raise RuntimeError("IntersectionPool.submit after the workers were told that no job follows")
        if outline is None and self._sections is None:
            raise RuntimeError("IntersectionPool.submit without sections before set_sections")
        job = (float(theta), None if outline is None else np.asarray(outline),
               None if wall is None else np.asarray(wall), bool(symmetric), int(teeth))
        index = len(self._jobs)
        self._jobs.append(job)
        self._submitted.append(time.monotonic())
        if self._feeds:
            self._hand_over(index)

    def _hand_over(self, index: int) -> None:
        """Job ``index`` to its worker (every n-th job to the same one): its share, and its feed."""
        k = index % len(self._feeds)
        self._share[k].append(index)
        self._feeds[k].put(pickle.dumps((index, self._jobs[index]), protocol=pickle.HIGHEST_PROTOCOL))

    @property
    def pids(self) -> list[int]:
        """Process ids of the workers started and not yet closed."""
        return [p.pid for p in self._procs]

    def start(self, expected: int | None = None) -> None:
        """Start the workers (nothing with ``workers=0``, or no jobs submitted and none ``expected``).

        ``expected``: the number of jobs there will be, submitted after this call (the workers are then
        started at once, one per job at most, and each job is sent as it is submitted); by default every
        job is already submitted.
        """
        import functools
        import queue
        import subprocess
        import tempfile
        import threading
        total = len(self._jobs) if expected is None else max(int(expected), len(self._jobs))
        if self.workers < 1 or not total or self._procs:
            return
        n = min(self.workers, total)
        self._inbox = Inbox()
        self._share = [[] for _ in range(n)]
        # SimpleQueue: its put takes no Python-level lock, which a Ctrl-C in submit() could leave held (and
        # close()'s own put would then wait on forever)
        self._feeds = [queue.SimpleQueue() for _ in range(n)]
        self._started_at = time.monotonic()
        ring = pickle.dumps(self.ring_args, protocol=pickle.HIGHEST_PROTOCOL)
        preload = pickle.dumps(("preload", self.preload), protocol=pickle.HIGHEST_PROTOCOL) if self.preload else None
        for q in self._feeds:
            q.put(ring)
            if preload is not None:
                q.put(preload)
            if self._sections is not None:
                q.put(self._sections_body)
        for index in range(len(self._jobs)):                     # the jobs submitted before the start
            self._hand_over(index)
        for k in range(n):
            err = tempfile.TemporaryFile(prefix="hdgear-3d-")   # nameless on Linux, removed on close
            self._errs.append(err)
            self._procs.append(subprocess.Popen(_worker_command(os.getpid(), k), stdin=subprocess.PIPE,
                                                stdout=subprocess.PIPE, stderr=err, bufsize=0, close_fds=True))
            proc = self._procs[-1]
            f = threading.Thread(target=feed, args=(proc, self._feeds[k]), name=f"hdgear-3d-feed-{k}", daemon=True)
            f.start()                         # recorded once started: close() joins only started threads
            self._feeders.append(f)
            t = threading.Thread(target=pump, args=(proc, None, functools.partial(_deliver, self._inbox, k)),
                                 name=f"hdgear-3d-worker-{k}", daemon=True)
            t.start()
            self._threads.append(t)
        if expected is None:
            self._end_feeds()

    def _end_feeds(self) -> None:
        """Tell every worker that no job follows (its stdin is closed after the last one)."""
        feeds, self._feeds = self._feeds, []
        for q in feeds:
            q.put(None)

    def _bound(self, job: int | None) -> float:
        v = self.ring_vertices if job is None else self.ring_vertices + self._job_vertices(job)
        return self.time_scale * time_bound(v)

    def _job_vertices(self, job: int) -> int:
        outline, wall = self._jobs[job][1], self._jobs[job][2]
        if outline is None:
            return self._section_vertices
        return int(np.prod(outline.shape[:-1]) + np.prod(wall.shape[:-1]))

    def results(self, progress=None) -> list[Intersection3D]:
        """Every job's :class:`Intersection3D`, in submission order (raises the first failure)."""
        import queue
        total = len(self._jobs)
        if self.workers >= 1 and self._jobs and not self._procs and self._inbox is None:
            self.start()                       # never fall back to running manifold3d here
        self._end_feeds()
        if not self._procs:
            check = ManifoldCheck(*self.ring_args)
            out = []
            for k, job in enumerate(self._jobs):
                out.append(check.intersect(*with_sections(job, self._sections)))
                if progress is not None:
                    progress("3D intersections", k + 1, total)
            return out
        out: list = [None] * total
        todo = {k: list(share) for k, share in enumerate(self._share)}
        current: dict[int, int | None] = {k: None for k in todo}      # None: building the ring
        since = {k: self._started_at for k in todo}                   # when that began
        done = 0

        def next_job(k: int, arrived: float) -> tuple[float, int | None]:
            # worker k's next job, and when its clock starts: not before the job was handed over
            if not todo[k]:
                return arrived, None
            return max(arrived, self._submitted[todo[k][0]]), todo[k][0]

        def take(item) -> None:
            nonlocal done
            k, arrived, body = item
            if body is None:                   # the worker closed its stdout: it has ended
                if todo[k]:
                    raise self._died(k, todo[k][0])
                return
            try:
                msg = pickle.loads(body)
            except Exception as exc:                       # noqa: BLE001
                raise KernelError(f"manifold3d: 3D check worker {k} sent an unreadable reply") from exc
            if msg[0] == "ready":
                since[k], current[k] = next_job(k, arrived)
            elif msg[0] == "result":
                _, index, res = msg
                out[index] = res
                todo[k].remove(index)
                done += 1
                since[k], current[k] = next_job(k, arrived)
                if progress is not None:
                    progress("3D intersections", done, total)
            else:               # ("error", index, exception or text); index None: the ring, −1: reading a job
                _, index, payload = msg
                if isinstance(payload, KernelError) and index is not None and index >= 0:
                    raise KernelError(f"{payload} (at θ = {self._deg(index)})") from payload
                if isinstance(payload, BaseException):
                    raise payload
                where = ("building the ring" if index is None else "reading its next job" if index < 0
                         else f"at θ = {self._deg(index)}")
                raise KernelError(f"manifold3d: 3D check worker {k} failed {where}: {payload}")

        wait = 0.0
        while any(todo.values()):
            try:                               # a timed wait: signals (Ctrl-C) are handled meanwhile
                take(self._inbox.get(timeout=wait))
            except queue.Empty:
                pass
            while True:                        # everything that has arrived, before judging the clocks
                try:
                    take(self._inbox.get_nowait())
                except queue.Empty:
                    break
            now = time.monotonic()
            wait = _WAKE
            for k, left in todo.items():
                if left:
                    bound = self._bound(current[k])
                    if now - since[k] > bound:
                        raise self._overdue(current[k], bound)
                    wait = min(wait, max(0.01, since[k] + bound - now))
        return out

    def _deg(self, index: int) -> str:
        return f"{np.degrees(self._jobs[index][0]):.4f}°"

    def _overdue(self, job: int | None, bound: float) -> KernelError:
        v = self.ring_vertices if job is None else self.ring_vertices + self._job_vertices(job)
        what = ("building the circular-spline ring" if job is None
                else f"the 3D intersection at θ = {self._deg(job)} (angle {job + 1} of {len(self._jobs)})")
        return KernelError(f"manifold3d: {what} did not finish within {bound:.0f} s, the bound for {v:,} "
                           "vertices (120 s + 60 s × (vertices / 100,000)²); its worker was stopped. Check the "
                           "design with --no-3d, or report it")

    def _died(self, k: int, job: int) -> KernelError:
        proc = self._procs[k]
        try:
            code = proc.wait(timeout=5.0)
        except Exception:                                  # noqa: BLE001
            code = None
        tail = ""
        try:
            err = self._errs[k]
            err.seek(0)
            tail = err.read()[-1500:].decode(errors="replace").strip()
        except (OSError, ValueError):
            pass
        how = (f"was killed by signal {-code}" if code is not None and code < 0
               else f"ended with code {code}")
        return KernelError(f"manifold3d: 3D check worker {k} {how} before the angle θ = {self._deg(job)}"
                           + (f": {tail}" if tail else ""))

    def close(self) -> None:
        """Kill the workers still running and release their pipes; safe to call twice, or on an interrupt."""
        procs, self._procs = self._procs, []
        threads, self._threads = self._threads, []
        feeders, self._feeders = self._feeders, []
        errs, self._errs = self._errs, []
        pending = None
        for proc in procs:                                 # first every kill: it does not block
            try:
                if proc.poll() is None:
                    proc.kill()
            except OSError:
                pass
        try:
            self._end_feeds()                              # a feeder waiting for a job ends
        except BaseException as exc:                       # a second Ctrl-C: finish cleaning, then raise it
            pending = exc
        pad = lambda ts: ts + [None] * (len(procs) - len(ts))   # noqa: E731 - a start cut short
        for proc, thread, feeder in zip(procs, pad(threads), pad(feeders)):
            try:
                try:
                    proc.wait(timeout=10.0)
                except Exception:                          # noqa: BLE001 - an unkillable worker: leave it
                    pass
                # a stream is closed here only once its thread is done with it (the feeder closes stdin
                # itself; closing it under a write could hand its descriptor to another file)
                for stream, user in ((proc.stdin, feeder), (proc.stdout, thread)):
                    if user is not None:
                        user.join(timeout=2.0)
                    if stream is not None and (user is None or not user.is_alive()):
                        stream.close()
            except BaseException as exc:                   # a second Ctrl-C: finish cleaning, then raise it
                pending = pending or exc
        for err in errs:
            try:
                err.close()
            except OSError:
                pass
        if pending is not None:
            raise pending

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
        return False
