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
    """

    def __init__(self, surfaces: list[FlankSurface], z_teeth: int, r_root: float, width: float):
        self.per = len(surfaces) + 1
        self.faces: list[TopoDS_Face] = []
        n = z_teeth
        z0, z1 = float(surfaces[0].v_knots[0]), float(surfaces[0].v_knots[-1])
        if abs(z0) > 1e-12 or abs(z1 - width) > 1e-9:
            raise KernelError(f"the relief's sections span [{z0:g}, {z1:g}] mm, not the rim's [0, {width:g}] mm")
        cyl = Geom_CylindricalSurface(gp_Ax3(gp_Pnt(0, 0, 0), gp_Dir(0, 0, 1), gp_Dir(1, 0, 0)), float(r_root))
        bottom_v, bottom_e, top_v, top_e = [], [], [], []
        teeth = []
        for j in range(n):
            R = _rot(2.0 * math.pi * j / n)
            poles = [s.poles @ R.T for s in surfaces]
            # the piece boundaries: vertices at both ends and the vertical edge between them
            cols = [p[0] for p in poles] + [poles[-1][-1]]                  # (nv, 3) each
            vb = [vertex(c[0, :2], 0.0) for c in cols]
            vt = [vertex(c[-1, :2], width) for c in cols]
            vk = surfaces[0].v_knots
            dv = surfaces[0].degree_v
            sides = [_edge(_curve(c, vk, dv), vb[k], vt[k], z0, z1, "a flank boundary") for k, c in enumerate(cols)]
            bot, top = [], []
            for k, (s, p) in enumerate(zip(surfaces, poles)):
                eb = _edge(_curve(p[:, 0], s.u_knots, s.degree_u), vb[k], vb[k + 1], 0.0, 1.0, s.label)
                et = _edge(_curve(p[:, -1], s.u_knots, s.degree_u), vt[k], vt[k + 1], 0.0, 1.0, s.label)
                loop = [(eb, True, _line2d((0.0, z0), (1.0, 0.0))),
                        (sides[k + 1], True, _line2d((1.0, 0.0), (0.0, 1.0))),
                        (et, False, _line2d((0.0, z1), (1.0, 0.0))),
                        (sides[k], False, _line2d((0.0, 0.0), (0.0, 1.0)))]
                self.faces.append(_face(_surface(p, s), loop))
                bot.append(eb)
                top.append(et)
            teeth.append((vb, vt, sides, bot, top))
        for j in range(n):                        # the root lands, right corner C of j → left C of j + 1
            vb, vt, sides, bot, top = teeth[j]
            nb, nt, nsides, _, _ = teeth[(j + 1) % n]
            ab = circle_edge((0.0, 0.0), r_root, vb[-1], nb[0], True, 0.0, "a root land")
            at = circle_edge((0.0, 0.0), r_root, vt[-1], nt[0], True, width, "a root land")
            t0, t1 = BRep_Tool.Range_s(ab)
            loop = [(ab, True, _line2d((0.0, 0.0), (1.0, 0.0))),
                    (nsides[0], True, _line2d((t1, 0.0), (0.0, 1.0))),
                    (at, False, _line2d((0.0, z1), (1.0, 0.0))),
                    (sides[-1], False, _line2d((t0, 0.0), (0.0, 1.0)))]
            self.faces.append(_face(cyl, loop))
            bottom_v += vb
            top_v += vt
            bottom_e += bot + [ab]
            top_e += top + [at]
        self.bottom = (bottom_v, bottom_e)
        self.top = (top_v, top_e)
