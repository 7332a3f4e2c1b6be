"""3D interference of the deformed flexspline body with the circular spline's tessellation.

:func:`deformed_interference` deforms a flexspline mesh to θ (:mod:`.deformed`: every section at
its own w0, the teeth leaning with the generatrix), intersects it with the circular spline's mesh
(in its assembly place) using manifold3d, and reports each connected piece of the intersection:
the flexspline tooth it belongs to, its axial extent (z from the flexspline's open end), its
normal depth (twice the inradius of its transverse section, the way the 2D check measures an
overlap, overall and per z) and its volume. The meshes are the parts' tessellations (for a STEP
file, :func:`hdgear.cad.tessellate.step_interference` re-imports and triangulates it with OCC),
so a depth is exact to the tessellations' chords: each face lies within ``stl_linear`` of its
surface, and a depth may be off by the two chords together.
"""

from __future__ import annotations

from dataclasses import dataclass

import manifold3d as m3
import numpy as np

from ..analysis.check import flank_of
from .deformed import DeformationField, deformed_body
from .interference3d import _checked as _ok
from .interference3d import inradius as _inradius

__all__ = ["InterferencePiece", "deformed_interference", "END_CLEARANCE"]

#: How far inside a piece's axial ends its first and last depth section lie, mm.
END_CLEARANCE = 0.02


@dataclass(frozen=True)
class InterferencePiece:
    """One connected piece of the 3D intersection (mm, mm³; z from the flexspline's open end).

    Attributes
    ----------
    tooth : int
        The flexspline tooth whose deformed axis is nearest the piece in angle.
    z_min, z_max : float
        The piece's axial extent.
    depth : float
        The largest normal depth over its sections.
    volume : float
    depth_by_z : list of (z, depth)
        The depth of its transverse section at each sampled z.
    flank : str
        ``"right"`` where the piece's centre lies on the tooth's +X1 side of its axis, else ``"left"``
        (the 2D and coned checks' convention).
    """

    tooth: int
    z_min: float
    z_max: float
    depth: float
    volume: float
    depth_by_z: list
    flank: str = ""

    def to_json(self) -> dict:
        return {"tooth": self.tooth, "flank": self.flank, "z_mm": [self.z_min, self.z_max],
                "depth_um": self.depth * 1e3,
                "volume_mm3": self.volume, "depth_by_z_um": [(z, d * 1e3) for z, d in self.depth_by_z]}


def deformed_interference(solution, flexspline_mesh, circular_spline_mesh, theta: float,
                          circular_spline_z: float = 0.0, z_step: float = 0.25,
                          field: DeformationField | None = None, cuts=None) -> list[InterferencePiece]:
    """The pieces where the flexspline, deformed to θ, overlaps the circular spline, deepest first.

    Parameters
    ----------
    solution : hdgear.solution.Solution
        The flexspline's design (the deformation field's).
    flexspline_mesh, circular_spline_mesh : (vertices, faces) or trimesh.Trimesh
        The undeformed flexspline (part coordinates) and the circular spline (its own part coordinates).
    theta : float
        Wave-generator angle, rad.
    circular_spline_z : float
        Where the circular spline's part origin sits along the axis in the flexspline's coordinates
        (:func:`hdgear.dimensions.placements`).
    z_step : float
        Spacing of the transverse sections each piece's depth is measured on, mm.
    cuts : optional
        The flexspline mesh's axial cut planes (:func:`~hdgear.mesh.deformed.deformed_body`); ``()`` when
        ``flexspline_mesh`` is already refined (:func:`parts_check` refines it once for all its angles).
    circular_spline_mesh may also be the circular spline as a ``manifold3d.Manifold`` already placed
    (``circular_spline_z`` is then not applied), built once for many angles by :func:`placed_manifold`.
    """
    field = DeformationField(solution) if field is None else field
    body = deformed_body(flexspline_mesh, field, theta, cuts=cuts)
    cs = circular_spline_mesh if isinstance(circular_spline_mesh, m3.Manifold) else \
        placed_manifold(circular_spline_mesh, circular_spline_z)
    inter = _ok(body.manifold ^ cs, "intersecting the deformed flexspline with the circular spline")
    if inter.is_empty():
        return []
    tol = float(solution.design.check.interference_tol)
    O, N, _ = solution.tooth_frames(theta)
    tooth_angle = np.arctan2(O[:, 1], O[:, 0])
    out = []
    for piece in inter.decompose():
        _ok(piece, "splitting the intersection")
        lo, hi = np.asarray(piece.bounding_box()).reshape(2, 3)
        # sections inside the piece, clear of its end faces (which the tilt leaves a few µm out of plane)
        a, b = lo[2] + END_CLEARANCE, hi[2] - END_CLEARANCE
        zs = np.linspace(a, b, max(2, int(np.ceil((b - a) / z_step)) + 1)) if b > a else np.array([0.5 * (lo[2] + hi[2])])
        by_z = [(float(z), 2.0 * _inradius(piece.slice(float(z)), tol)) for z in zs]
        c = 0.5 * (lo + hi)
        gap = (tooth_angle - np.arctan2(c[1], c[0]) + np.pi) % (2.0 * np.pi) - np.pi
        i = int(np.argmin(np.abs(gap)))
        out.append(InterferencePiece(tooth=i, z_min=float(lo[2]), z_max=float(hi[2]),
                                     depth=max(d for _, d in by_z), volume=float(piece.volume()), depth_by_z=by_z,
                                     flank=flank_of(c[0], c[1], O[i], N[i])))
    return sorted(out, key=lambda p: -p.depth)


def placed_manifold(mesh, z: float) -> m3.Manifold:
    """The circular spline's mesh (vertices, faces) moved ``z`` along the axis, as a checked manifold."""
    V, F = _arrays(mesh)
    V = V + np.array([0.0, 0.0, z])
    return _ok(m3.Manifold(m3.Mesh64(np.ascontiguousarray(V), np.ascontiguousarray(F, np.uint64))),
               "the circular spline's mesh")


def _arrays(mesh):
    if hasattr(mesh, "vertices"):
        return np.asarray(mesh.vertices, float), np.asarray(mesh.faces, np.int64)
    V, F = mesh
    return np.asarray(V, float), np.asarray(F, np.int64)
