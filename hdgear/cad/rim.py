"""The relieved toothed rim of a cup flexspline: its side faces from :mod:`hdgear.cad.relieved`'s surfaces.

Per tooth: one B-spline face per surface piece (the flank arcs, the chords at the tip corners,
the tip land), one cylindrical face per root land (the root corners C never move). Every face is
made on its surface with its boundary edges and their exact pcurves (the boundaries are iso-lines:
u = 0, 1 and v = 0, width on a flank surface; the vertical lines at the root corners and the
root-land arcs on the cylinder), so neighbours share edges by identity and nothing is sewn.
The bottom (z = 0) and top (z = width) loops hand the end faces the same edges.
"""

from __future__ import annotations

import math

import numpy as np
from OCP.BRep import BRep_Builder, BRep_Tool
from OCP.BRepBuilderAPI import BRepBuilderAPI_MakeEdge
from OCP.Geom import Geom_BSplineCurve, Geom_BSplineSurface, Geom_CylindricalSurface
from OCP.Geom2d import Geom2d_Line
from OCP.gp import gp_Ax3, gp_Dir, gp_Dir2d, gp_Pnt, gp_Pnt2d
from OCP.TColgp import TColgp_Array1OfPnt, TColgp_Array2OfPnt
from OCP.TColStd import TColStd_Array1OfInteger, TColStd_Array1OfReal
from OCP.TopoDS import TopoDS_Face

from ..errors import KernelError
from .relieved import FlankSurface
from .topo import make_wire
from .wires import circle_edge, vertex

__all__ = ["RelievedRim"]

#: Tolerance given to the faces and pcurves (the pcurves are exact iso-lines), mm.
TOL = 1e-7


def _knots(full: np.ndarray):
    k, m = np.unique(np.round(full, 12), return_counts=True)
    kn = TColStd_Array1OfReal(1, len(k))
    mu = TColStd_Array1OfInteger(1, len(k))
    for i, (a, b) in enumerate(zip(k, m), start=1):
        kn.SetValue(i, float(a))
        mu.SetValue(i, int(b))
    return kn, mu


def _curve(poles: np.ndarray, full_knots: np.ndarray, degree: int) -> Geom_BSplineCurve:
    arr = TColgp_Array1OfPnt(1, len(poles))
    for i, p in enumerate(poles, start=1):
        arr.SetValue(i, gp_Pnt(*map(float, p)))
    return Geom_BSplineCurve(arr, *_knots(full_knots), degree)


def _surface(poles: np.ndarray, s: FlankSurface) -> Geom_BSplineSurface:
    nu, nv, _ = poles.shape
    arr = TColgp_Array2OfPnt(1, nu, 1, nv)
    for i in range(nu):
        for j in range(nv):
            arr.SetValue(i + 1, j + 1, gp_Pnt(*map(float, poles[i, j])))
    uk, um = _knots(s.u_knots)
    vk, vm = _knots(s.v_knots)
    return Geom_BSplineSurface(arr, uk, vk, um, vm, s.degree_u, s.degree_v)


def _edge(curve, v0, v1, t0: float, t1: float, what: str):
    mk = BRepBuilderAPI_MakeEdge(curve, v0, v1, t0, t1)
    if not mk.IsDone():
        raise KernelError(f"OCC could not make the edge of {what} of the relieved rim (error {mk.Error()})")
    return mk.Edge()


def _line2d(origin, direction) -> Geom2d_Line:
    return Geom2d_Line(gp_Pnt2d(*origin), gp_Dir2d(*direction))


def _face(surface, loop) -> TopoDS_Face:
    """A face on ``surface`` bounded by ``loop``: (edge, forward, pcurve) counter-clockwise in (u, v)."""
    b = BRep_Builder()
    f = TopoDS_Face()
    b.MakeFace(f, surface, TOL)
    for e, _, pc in loop:
        b.UpdateEdge(e, pc, f, TOL)
    b.Add(f, make_wire([(e, fwd) for e, fwd, _ in loop]))
    return f


def _rot(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


class RelievedRim:
    """The relieved rim's side faces and its bottom and top loops (counter-clockwise from +Z).

    ``bottom`` / ``top``: (vertices, edges), vertex k starting edge k, ``per`` edges per tooth
    (the surface pieces, then the root land), tooth j starting at vertex j·per on its left root corner.

    Each flank surface is split at the relief's sections into one face per interval between
    neighbouring sections (the surface there is ruled between two exact section curves): the section
    curves become edges, so a mesher's triangulation has a row of vertices on every relief section
    instead of spanning the face width with single triangles (which, with the mesher's surface
    deflection control off, left the STL up to 66 µm from the relief law on the coarse test design).
    The geometry is unchanged: each face's surface is its interval of the whole surface, bit for bit.
    """

    def __init__(self, surfaces: list[FlankSurface], z_teeth: int, r_root: float, width: float):
        self.per = len(surfaces) + 1
        self.faces: list[TopoDS_Face] = []
        n = z_teeth
        zs = np.unique(np.round(np.asarray(surfaces[0].v_knots, float), 12))       # the relief sections
        if abs(zs[0]) > 1e-12 or abs(zs[-1] - width) > 1e-9:
            raise KernelError(f"the relief's sections span [{zs[0]:g}, {zs[-1]:g}] mm, not the rim's [0, {width:g}] mm")
        if any(s.degree_v != 1 or len(s.v_knots) != len(zs) + 2 for s in surfaces):
            raise KernelError("the relieved surfaces are not ruled between the relief sections (degree 1 along z)")
        zs[0], zs[-1] = 0.0, float(width)
        m = len(zs) - 1                                              # intervals
        cyl = Geom_CylindricalSurface(gp_Ax3(gp_Pnt(0, 0, 0), gp_Dir(0, 0, 1), gp_Dir(1, 0, 0)), float(r_root))
        bottom_v, bottom_e, top_v, top_e = [], [], [], []
        teeth = []
        for j in range(n):
            R = _rot(2.0 * math.pi * j / n)
            poles = [s.poles @ R.T for s in surfaces]                # (nu, m + 1, 3) each
            # the piece boundaries (columns): a vertex on every section, a straight edge between sections
            cols = [p[0] for p in poles] + [poles[-1][-1]]           # (m + 1, 3) each
            verts = [[vertex(c[i, :2], zs[i]) for i in range(m + 1)] for c in cols]
            sides = [[_edge(_curve(c[i:i + 2], np.r_[zs[i], zs[i], zs[i + 1], zs[i + 1]], 1), vs[i], vs[i + 1],
                            zs[i], zs[i + 1], "a flank boundary") for i in range(m)] for c, vs in zip(cols, verts)]
            rows = [[_edge(_curve(p[:, i], s.u_knots, s.degree_u), verts[k][i], verts[k + 1][i], 0.0, 1.0, s.label)
                     for i in range(m + 1)] for k, (s, p) in enumerate(zip(surfaces, poles))]
            for k, (s, p) in enumerate(zip(surfaces, poles)):
                for i in range(m):
                    loop = [(rows[k][i], True, _line2d((0.0, zs[i]), (1.0, 0.0))),
                            (sides[k + 1][i], True, _line2d((1.0, 0.0), (0.0, 1.0))),
                            (rows[k][i + 1], False, _line2d((0.0, zs[i + 1]), (1.0, 0.0))),
                            (sides[k][i], False, _line2d((0.0, 0.0), (0.0, 1.0)))]
                    strip = FlankSurface(s.label, s.u_knots, np.r_[zs[i], zs[i], zs[i + 1], zs[i + 1]],
                                         p[:, i:i + 2], s.deviation, s.span, s.degree_u, 1)
                    self.faces.append(_face(_surface(strip.poles, strip), loop))
            teeth.append(([v[0] for v in verts], [v[-1] for v in verts], sides,
                          [r[0] for r in rows], [r[-1] for r in rows]))
        for j in range(n):                        # the root lands, right corner C of j → left C of j + 1
            vb, vt, sides, bot, top = teeth[j]
            nb, nt, nsides, _, _ = teeth[(j + 1) % n]
            ab = circle_edge((0.0, 0.0), r_root, vb[-1], nb[0], True, 0.0, "a root land")
            at = circle_edge((0.0, 0.0), r_root, vt[-1], nt[0], True, width, "a root land")
            t0, t1 = BRep_Tool.Range_s(ab)
            loop = ([(ab, True, _line2d((0.0, 0.0), (1.0, 0.0)))]
                    + [(e, True, _line2d((t1, 0.0), (0.0, 1.0))) for e in nsides[0]]
                    + [(at, False, _line2d((0.0, float(width)), (1.0, 0.0)))]
                    + [(e, False, _line2d((t0, 0.0), (0.0, 1.0))) for e in reversed(sides[-1])])
            self.faces.append(_face(cyl, loop))
            bottom_v += vb
            top_v += vt
            bottom_e += bot + [ab]
            top_e += top + [at]
        self.bottom = (bottom_v, bottom_e)
        self.top = (top_v, top_e)
