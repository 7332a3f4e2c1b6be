"""3D interference with manifold3d: the flexspline's tooth band against the circular-spline ring.

Both solids are made by manifold3d from the exact 2D outlines (every vertex on
its curve): the circular-spline ring is the annulus between its toothed bore and
a circle outside its root, the flexspline band the deformed toothed outline
with the inner wall as its hole; each ``CrossSection`` is extruded along the
axis. The band spans the axial width both parts share (the smaller of the two
face widths); the ring is extruded a millimetre further at each end so that no
cap faces coincide (coincident caps do not change the intersection, only make
the boolean slower). The ring is built once; the band at each angle.

The intersection's volume is reported, and its thickness is measured the same
way the 2D check measures an overlap piece: the mid-height slice of the
intersection is eroded (``CrossSection.offset`` by −r, round joins); the largest
r that leaves something, doubled, is the penetration depth. ``status()`` is
checked after every operation and anything but ``NoError`` raises
:class:`~hdgear.errors.KernelError`.
"""

from __future__ import annotations

from dataclasses import dataclass

import manifold3d as m3
import numpy as np

from ..errors import KernelError

__all__ = ["Intersection3D", "ManifoldCheck"]

_MARGIN = 1.0  # mm the ring extends past the band at each end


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
        self.args = (np.asarray(bore), float(r_outer), float(width), float(tolerance))
        self.width = float(width)
        self.tolerance = float(tolerance)
        ang = np.linspace(0.0, 2.0 * np.pi, 720, endpoint=False)
        outer = r_outer * np.stack([np.cos(ang), np.sin(ang)], -1)
        section = m3.CrossSection([outer, np.ascontiguousarray(bore[::-1])], m3.FillRule.EvenOdd)
        if section.is_empty() or section.num_contour() != 2:
            raise KernelError(f"manifold3d: the circular-spline ring section has {section.num_contour()} "
                              "contours, expected 2 (outer circle and bore)")
        ring = section.extrude(self.width + 2.0 * _MARGIN).translate((0.0, 0.0, -_MARGIN))
        self.ring = _checked(ring, "extruding the circular-spline ring")
        self.ring_area = section.area()
        self.r_outer = float(r_outer)
        self._ring_half = None

    @property
    def ring_half(self) -> m3.Manifold:
        """The half of the ring with x ≥ 0 (for states symmetric under a half turn)."""
        if self._ring_half is None:
            self._ring_half = _checked(self.ring.trim_by_plane((1.0, 0.0, 0.0), 0.0), "halving the ring")
        return self._ring_half

    def band(self, outline: np.ndarray, inner_wall: np.ndarray) -> m3.Manifold:
        """The flexspline tooth band: ``outline`` (ccw) with ``inner_wall`` as its hole, extruded."""
        section = m3.CrossSection([np.ascontiguousarray(outline), np.ascontiguousarray(inner_wall[::-1])],
                                  m3.FillRule.EvenOdd)
        if section.num_contour() != 2:
            raise KernelError(f"manifold3d: the flexspline band section has {section.num_contour()} contours, "
                              "expected 2 (toothed outline and inner wall)")
        return _checked(section.extrude(self.width), "extruding the flexspline band")

    def intersect(self, theta: float, outline: np.ndarray, inner_wall: np.ndarray,
                  symmetric: bool = False) -> Intersection3D:
        """Intersect the band of this state with the ring.

        ``symmetric``: the state is unchanged by a half turn (both tooth numbers even, as with a
        two-lobe wave generator), so the half x ≥ 0 is intersected and the volume doubled. The cut
        runs within a mesh period of the minor axis, where teeth are out of mesh; if a piece of the
        intersection reaches the cut anyway, the whole ring is intersected instead.
        """
        if symmetric:
            half = self._intersect_half(theta, outline, inner_wall)
            if half is not None:
                return half
        band = self.band(outline, inner_wall)
        inter = _checked(self.ring ^ band, "intersecting the band with the ring")
        return self._measure(theta, inter, 1.0)

    def _intersect_half(self, theta, outline, inner_wall):
        R = 2.0 * self.r_outer
        section = m3.CrossSection([np.ascontiguousarray(outline), np.ascontiguousarray(inner_wall[::-1])],
                                  m3.FillRule.EvenOdd)
        section = section ^ m3.CrossSection.square((R, 2.0 * R)).translate((0.0, -R))
        band = _checked(section.extrude(self.width), "extruding the half flexspline band")
        inter = _checked(self.ring_half ^ band, "intersecting the half band with the half ring")
        if not inter.is_empty():
            lo = np.asarray(inter.bounding_box()).reshape(2, 3)[0]
            if lo[0] < 1e-6:                       # a piece reaches the cut: do the whole ring
                return None
        return self._measure(theta, inter, 2.0)

    def _measure(self, theta, inter, copies: float) -> Intersection3D:
        volume = float(inter.volume()) * copies
        if inter.is_empty() or volume <= 0.0:
            return Intersection3D(theta, 0.0, 0.0, [], 0)
        mid = inter.slice(self.width / 2.0)
        depth = 2.0 * _inradius(mid, self.tolerance)
        pieces = []
        if depth > self.tolerance:
            for piece in inter.decompose():
                _checked(piece, "splitting the intersection into pieces")
                if 2.0 * _inradius(piece.slice(self.width / 2.0), self.tolerance) > self.tolerance:
                    lo, hi = np.asarray(piece.bounding_box()).reshape(2, 3)
                    c = (lo + hi) / 2.0
                    pieces.append((float(piece.volume()), float(c[0]), float(c[1])))
                    if copies == 2.0:              # its twin a half turn away
                        pieces.append((float(piece.volume()), float(-c[0]), float(-c[1])))
        return Intersection3D(theta, volume, depth, pieces, inter.num_tri() * int(copies))


def _inradius(section: m3.CrossSection, tolerance: float) -> float:
    """Largest r for which eroding ``section`` by r leaves area (bisection to 0.1 % or tolerance/1000)."""
    if section.is_empty() or section.area() <= 0.0:
        return 0.0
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
class IntersectionPool:
    """Run :meth:`ManifoldCheck.intersect` for many angles, in worker processes when asked.

    manifold3d holds the GIL, so threads would not help, and a forked child can deadlock on a
    thread pool it inherits without its threads; the workers are therefore fresh interpreters
    (``python -m hdgear.mesh.worker``). Submit every job, then :meth:`start`: the jobs go to a
    temporary file, each of ``workers`` processes builds the ring itself and takes every
    ``workers``-th job while the caller goes on with other work; :meth:`results` collects them in
    submission order. With ``workers=0`` the jobs run in :meth:`results`. A worker that fails
    sends its exception back; one that dies raises :class:`KernelError`.
    """

    def __init__(self, check: ManifoldCheck, workers: int = 1, ring_args: tuple | None = None):
        self.check = check
        self.workers = max(0, int(workers))
        self.ring_args = ring_args
        self._jobs: list[tuple] = []
        self._procs: list = []
        self._tmp = None

    def submit(self, theta: float, outline: np.ndarray, wall: np.ndarray, symmetric: bool = False) -> None:
        self._jobs.append((theta, outline, wall, symmetric))

    def start(self) -> None:
        import pickle
        import subprocess
        import sys
        import tempfile
        if self.workers < 1 or not self._jobs or self.ring_args is None:
            return
        n = min(self.workers, len(self._jobs))
        fd, path = tempfile.mkstemp(prefix="hdgear-3d-", suffix=".pickle")
        self._tmp = path
        with open(fd, "wb") as f:
            pickle.dump({"ring": self.ring_args, "jobs": self._jobs}, f, protocol=pickle.HIGHEST_PROTOCOL)
        for k in range(n):
            self._procs.append(subprocess.Popen(
                [sys.executable, "-m", "hdgear.mesh.worker", path, str(k), str(n)],
                stdin=subprocess.DEVNULL, stdout=subprocess.PIPE, stderr=subprocess.PIPE))

    def results(self, progress=None) -> list[Intersection3D]:
        import pickle
        total = len(self._jobs)
        if not self._procs:
            out = []
            for k, job in enumerate(self._jobs):
                out.append(self.check.intersect(*job))
                if progress is not None:
                    progress("3D intersections", k + 1, total)
            return out
        out: list = [None] * total
        n = len(self._procs)
        done = 0
        for k, proc in enumerate(self._procs):
            data, err = proc.communicate()
            try:
                status, payload = pickle.loads(data)
            except Exception as exc:                       # noqa: BLE001
                raise KernelError(f"manifold3d: 3D check worker {k} ended with code {proc.returncode} "
                                  f"and no result: {err.decode(errors='replace')[-500:]}") from exc
            if status != "ok":
                raise payload if isinstance(payload, BaseException) else KernelError(str(payload))
            out[k::n] = payload
            done += len(payload)
            if progress is not None:
                progress("3D intersections", done, total)
        return out

    def close(self) -> None:
        import os
        for proc in self._procs:
            if proc.poll() is None:
                proc.kill()
                proc.wait()
            for stream in (proc.stdout, proc.stderr):
                if stream is not None:
                    stream.close()
        self._procs = []
        if self._tmp is not None:
            try:
                os.unlink(self._tmp)
            except OSError:
                pass
            self._tmp = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
        return False
