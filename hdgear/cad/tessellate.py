"""A shape's OCC triangulation as numpy arrays (the triangles an STL of it holds), and a STEP file's.

The mesh package does not import OCC: it is handed (vertices, faces) from here.
:func:`triangulation` reads the triangulation :func:`hdgear.cad.export.mesh` left on a
shape (the one ``write_stl`` writes), orients every triangle outward (a reversed face's
triangles are flipped, as OCC's STL writer does) and merges the nodes the faces share
along their edges (the same edge discretisation gives the same points; they are merged on
a 1e-9 mm grid).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..errors import KernelError

__all__ = ["triangulation", "step_triangulation", "read_step_shape", "step_interference"]

_GRID = 1e-9    # mm: nodes closer than this (on the grid) are one vertex


def triangulation(shape, what: str = "shape") -> tuple[np.ndarray, np.ndarray]:
    """(vertices (V, 3) float64, faces (F, 3) int64) of the triangulation already on ``shape``."""
    from OCP.BRep import BRep_Tool
    from OCP.TopAbs import TopAbs_FACE, TopAbs_REVERSED
    from OCP.TopExp import TopExp_Explorer
    from OCP.TopLoc import TopLoc_Location
    from OCP.TopoDS import TopoDS
    verts, faces, base = [], [], 0
    exp = TopExp_Explorer(shape, TopAbs_FACE)
    while exp.More():
        face = TopoDS.Face_s(exp.Current())
        loc = TopLoc_Location()
        tri = BRep_Tool.Triangulation_s(face, loc)
        if tri is None:
            raise KernelError(f"{what}: a face has no triangulation (mesh the shape first)")
        trsf = loc.Transformation()
        P = np.empty((tri.NbNodes(), 3))
        for k in range(tri.NbNodes()):
            p = tri.Node(k + 1).Transformed(trsf)
            P[k] = (p.X(), p.Y(), p.Z())
        T = np.empty((tri.NbTriangles(), 3), np.int64)
        for k in range(tri.NbTriangles()):
            T[k] = tri.Triangle(k + 1).Get()
        T -= 1
        if face.Orientation() == TopAbs_REVERSED:
            T = T[:, ::-1]
        verts.append(P)
        faces.append(T + base)
        base += len(P)
        exp.Next()
    V = np.concatenate(verts)
    F = np.concatenate(faces)
    key = np.round(V / _GRID).astype(np.int64)
    _, first, inv = np.unique(key, axis=0, return_index=True, return_inverse=True)
    F = inv.ravel()[F]
    F = F[(F[:, 0] != F[:, 1]) & (F[:, 1] != F[:, 2]) & (F[:, 2] != F[:, 0])]     # slivers merged away
    return V[first], F


def read_step_shape(path: Path):
    """The one shape of a STEP file, read with OCC's STEP reader."""
    from OCP.IFSelect import IFSelect_RetDone
    from OCP.STEPControl import STEPControl_Reader
    reader = STEPControl_Reader()
    if reader.ReadFile(str(path)) != IFSelect_RetDone:
        raise KernelError(f"OCC could not read {Path(path).name}")
    reader.TransferRoots()
    return reader.OneShape()


def step_triangulation(path: Path, linear: float, angular_deg: float) -> tuple[np.ndarray, np.ndarray]:
    """A STEP file re-imported with OCC and triangulated as ``write_stl`` does (chord ``linear`` mm, angle
    ``angular_deg``): (vertices, faces)."""
    from .export import mesh
    from .parts import Part
    shape = read_step_shape(path)
    mesh(Part(Path(path).stem, shape, None, 0.0, 0.0, {}), linear, angular_deg)
    return triangulation(shape, Path(path).name)


def step_interference(solution, flexspline_step: Path, circular_spline_step: Path, theta: float, **kwargs):
    """:func:`hdgear.mesh.deformed_interference.deformed_interference` of two STEP files (re-imported with OCC and
    triangulated with the design's ``export.stl_linear`` and ``stl_angular_deg``), the circular spline in its
    assembly place."""
    from ..dimensions import placements
    from ..mesh.deformed_interference import deformed_interference
    ex = solution.design.export
    fs = step_triangulation(flexspline_step, ex.stl_linear, ex.stl_angular_deg)
    cs = step_triangulation(circular_spline_step, ex.stl_linear, ex.stl_angular_deg)
    return deformed_interference(solution, fs, cs, theta, placements(solution)["circular_spline"][2], **kwargs)
