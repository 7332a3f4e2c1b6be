"""Profiles to OCC edges: exact circles and lines, B-splines from the measured fits.

Every junction of a profile becomes one ``TopoDS_Vertex`` shared by the two
edges that meet there (topology by index, see :mod:`hdgear.cad.profile`), so a
closed chain needs no sewing and no tolerance-based joining.
"""

from __future__ import annotations

import numpy as np
from OCP.BRepBuilderAPI import BRepBuilderAPI_MakeEdge, BRepBuilderAPI_MakeVertex
from OCP.Geom import Geom_BSplineCurve, Geom_Circle
from OCP.gp import gp_Ax2, gp_Circ, gp_Dir, gp_Elips, gp_Pnt
from OCP.TColgp import TColgp_Array1OfPnt
from OCP.TColStd import TColStd_Array1OfInteger, TColStd_Array1OfReal
from OCP.TopoDS import TopoDS_Edge, TopoDS_Vertex

from ..errors import KernelError
from ..geometry.curves import Curve, Spline
from .profile import Profile

__all__ = ["vertex", "bspline_curve", "piece_edge", "line_edge", "circle_edge", "ellipse_edge", "profile_edges"]

_Z = gp_Dir(0.0, 0.0, 1.0)


def vertex(p, z: float = 0.0) -> TopoDS_Vertex:
    return BRepBuilderAPI_MakeVertex(gp_Pnt(float(p[0]), float(p[1]), float(z))).Vertex()


def bspline_curve(fc: Spline, z: float = 0.0) -> Geom_BSplineCurve:
    """The fit as a ``Geom_BSplineCurve`` in the plane at height ``z``."""
    poles = TColgp_Array1OfPnt(1, len(fc.poles))
    for i, (x, y) in enumerate(fc.poles, start=1):
        poles.SetValue(i, gp_Pnt(float(x), float(y), float(z)))
    k, m = fc.distinct_knots()
    knots = TColStd_Array1OfReal(1, len(k))
    mults = TColStd_Array1OfInteger(1, len(k))
    for i, (kv, mv) in enumerate(zip(k, m), start=1):
        knots.SetValue(i, float(kv))
        mults.SetValue(i, int(mv))
    return Geom_BSplineCurve(poles, knots, mults, fc.degree)


def _checked(maker, what: str) -> TopoDS_Edge:
    if not maker.IsDone():
        raise KernelError(f"OCC could not make the edge of {what} (error {maker.Error()}); "
                          "the profile's junctions may not lie on its curves")
    return maker.Edge()


def line_edge(v0: TopoDS_Vertex, v1: TopoDS_Vertex, what: str = "a line") -> TopoDS_Edge:
    return _checked(BRepBuilderAPI_MakeEdge(v0, v1), what)


def circle_edge(center, radius: float, v0: TopoDS_Vertex, v1: TopoDS_Vertex, ccw: bool = True,
                z: float = 0.0, what: str = "an arc") -> TopoDS_Edge:
    """Arc of the circle about ``center`` at height ``z`` from v0 to v1 (v0 is v1 for a full circle)."""
    axis = gp_Ax2(gp_Pnt(float(center[0]), float(center[1]), float(z)), _Z if ccw else gp_Dir(0, 0, -1),
                  gp_Dir(1.0, 0.0, 0.0))            # parameter 0 on the +X side of the centre
    circ = gp_Circ(axis, float(radius))
    if v0.IsSame(v1):
        return _checked(BRepBuilderAPI_MakeEdge(Geom_Circle(circ), v0, v1, 0.0, 2.0 * np.pi), what)
    return _checked(BRepBuilderAPI_MakeEdge(circ, v0, v1), what)


def ellipse_edge(center, axes: tuple[float, float], v0: TopoDS_Vertex, v1: TopoDS_Vertex, ccw: bool = True,
                 z: float = 0.0, what: str = "an elliptical arc") -> TopoDS_Edge:
    """Arc of the exact ellipse about ``center`` with semi-axes ``axes`` along X and Y, from v0 to v1."""
    ax, ay = float(axes[0]), float(axes[1])
    major = gp_Dir(1.0, 0.0, 0.0) if ax >= ay else gp_Dir(0.0, 1.0, 0.0)   # OCC wants the major radius first
    frame = gp_Ax2(gp_Pnt(float(center[0]), float(center[1]), float(z)), _Z if ccw else gp_Dir(0, 0, -1), major)
    return _checked(BRepBuilderAPI_MakeEdge(gp_Elips(frame, max(ax, ay), min(ax, ay)), v0, v1), what)


def piece_edge(piece: Curve, v0: TopoDS_Vertex, v1: TopoDS_Vertex, z: float = 0.0) -> TopoDS_Edge:
    """The edge of one profile piece between two existing vertices."""
    what = piece.label or piece.kind
    if piece.kind == "line":
        return line_edge(v0, v1, what)
    if piece.kind == "arc":
        return circle_edge(piece.center, piece.radius, v0, v1, piece.ccw, z, what)
    if piece.kind == "bspline":
        return _checked(BRepBuilderAPI_MakeEdge(bspline_curve(piece, z), v0, v1, 0.0, 1.0), what)
    if piece.kind == "ellipse":
        return ellipse_edge(piece.center, piece.axes, v0, v1, piece.ccw, z, what)
    raise KernelError(f"unknown profile piece kind {piece.kind!r}")


def profile_edges(profile: Profile, z: float = 0.0) -> tuple[list[TopoDS_Vertex], list[TopoDS_Edge]]:
    """Vertices (vertex k starts piece k) and edges of a closed profile at height ``z``."""
    verts = [vertex(p.start, z) for p in profile.pieces]
    n = len(verts)
    edges = [piece_edge(p, verts[k], verts[(k + 1) % n], z) for k, p in enumerate(profile.pieces)]
    return verts, edges
