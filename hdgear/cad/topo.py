"""Small, explicit B-rep assembly: wires from oriented edges, planar faces, prisms, shells.

Solids are put together face by face from edges that are shared by identity
(never by tolerance), so no sewing and no boolean operation is needed and the
kernel's validity check runs once on the finished solid. Conventions:

* a *loop* is a list of ``(edge, forward)``; a planar face is built on the
  plane ``z = const`` with its outer loop counter-clockwise seen from +Z and
  its holes clockwise, so its natural normal is +Z (bottom faces are added
  reversed);
* side walls are prisms of a loop travelled with the material on its *left*
  (seen from +Z), like a face's boundary; OCC's prism points its faces' normals
  to the left of the loop (measured), so :meth:`Prism.faces` hands them out
  reversed, pointing away from the material as a closed shell needs;
* surfaces of linear extrusion of B-splines are converted to ruled B-spline
  surfaces of the same parameterisation (``ShapeCustom.ConvertToBSpline``):
  they mesh to a hundred triangles instead of thousands (docs/cad.md §5).
"""

from __future__ import annotations

from OCP.BRep import BRep_Builder
from OCP.BRepBuilderAPI import BRepBuilderAPI_MakeFace
from OCP.BRepCheck import BRepCheck_Analyzer
from OCP.BRepGProp import BRepGProp
from OCP.BRepPrimAPI import BRepPrimAPI_MakePrism
from OCP.GProp import GProp_GProps
from OCP.gp import gp_Dir, gp_Pln, gp_Pnt, gp_Vec
from OCP.ShapeCustom import ShapeCustom
from OCP.TopAbs import TopAbs_FACE, TopAbs_SOLID
from OCP.TopExp import TopExp_Explorer
from OCP.TopoDS import (TopoDS, TopoDS_Compound, TopoDS_Edge, TopoDS_Face, TopoDS_Shape, TopoDS_Shell, TopoDS_Solid,
                        TopoDS_Wire)

from ..errors import KernelError

__all__ = ["Loop", "make_wire", "planar_face", "Prism", "ShellBuilder", "volume", "check_solid", "count", "compound"]

Loop = list[tuple[TopoDS_Edge, bool]]


def make_wire(loop: Loop) -> TopoDS_Wire:
    """A closed wire from oriented edges that already share their vertices."""
    b = BRep_Builder()
    w = TopoDS_Wire()
    b.MakeWire(w)
    for e, fwd in loop:
        b.Add(w, e if fwd else e.Reversed())
    w.Closed(True)
    return w


def reverse_loop(loop: Loop) -> Loop:
    return [(e, not f) for e, f in reversed(loop)]


def planar_face(z: float, outer: Loop, holes: list[Loop] = ()) -> TopoDS_Face:
    """Face on the plane z = const: outer loop counter-clockwise, holes clockwise; normal +Z."""
    mk = BRepBuilderAPI_MakeFace(gp_Pln(gp_Pnt(0.0, 0.0, z), gp_Dir(0.0, 0.0, 1.0)), make_wire(outer), True)
    for h in holes:
        mk.Add(make_wire(h))
    if not mk.IsDone():
        raise KernelError(f"OCC could not make a planar face at z = {z:g} mm (error {mk.Error()})")
    return mk.Face()


class Prism:
    """A wall swept from a loop (material on its left) by ``height`` along +Z."""

    def __init__(self, loop: Loop, height: float):
        self.loop = loop
        self.maker = BRepPrimAPI_MakePrism(make_wire(loop), gp_Vec(0.0, 0.0, float(height)), False, True)
        self.maker.Build()
        if not self.maker.IsDone():
            raise KernelError("OCC could not sweep a wall (prism) from a profile; check the profile closes")

    def top(self, edge: TopoDS_Edge) -> TopoDS_Edge:
        """The swept copy of a bottom edge."""
        return TopoDS.Edge_s(self.maker.LastShape(edge))

    def top_loop(self) -> Loop:
        return [(self.top(e), f) for e, f in self.loop]

    def faces(self) -> list[TopoDS_Face]:
        """The wall's faces, oriented with their normals away from the material."""
        out = []
        exp = TopExp_Explorer(self.maker.Shape(), TopAbs_FACE)
        while exp.More():
            out.append(TopoDS.Face_s(exp.Current().Reversed()))
            exp.Next()
        return out


class ShellBuilder:
    """Collects oriented faces into one closed shell and one solid."""

    def __init__(self):
        self.builder = BRep_Builder()
        self.shell = TopoDS_Shell()
        self.builder.MakeShell(self.shell)
        self.n_faces = 0

    def add(self, face: TopoDS_Shape, reverse: bool = False) -> None:
        self.builder.Add(self.shell, face.Reversed() if reverse else face)
        self.n_faces += 1

    def add_all(self, faces, reverse: bool = False) -> None:
        for f in faces:
            self.add(f, reverse)

    def solid(self, ruled: bool = True) -> TopoDS_Solid:
        self.shell.Closed(True)
        solid = TopoDS_Solid()
        self.builder.MakeSolid(solid)
        self.builder.Add(solid, self.shell)
        if ruled:
            shape = ShapeCustom.ConvertToBSpline_s(solid, True, False, False, False)
            exp = TopExp_Explorer(shape, TopAbs_SOLID)
            solid = TopoDS.Solid_s(exp.Current())
        return solid


def volume(shape: TopoDS_Shape, eps: float | None = 1e-7) -> float:
    """Volume, mm³: adaptive Gauss integration to relative error ``eps`` per face (docs/cad.md §7),
    or OCC's fixed-order Gauss rule with ``eps=None`` (three to four times faster)."""
    props = GProp_GProps()
    if eps is None:
        BRepGProp.VolumeProperties_s(shape, props, True)
    else:
        BRepGProp.VolumeProperties_s(shape, props, eps, True)
    return float(props.Mass())


def compound(shapes) -> TopoDS_Compound:
    """The shapes as one compound (a part made of several solids: the roller wave generator)."""
    out = TopoDS_Compound()
    builder = BRep_Builder()
    builder.MakeCompound(out)
    for s in shapes:
        builder.Add(out, s)
    return out


def count(shape: TopoDS_Shape, kind) -> int:
    n = 0
    exp = TopExp_Explorer(shape, kind)
    while exp.More():
        n += 1
        exp.Next()
    return n


def check_solid(shape: TopoDS_Shape, name: str, expected_volume: float | None = None,
                rel_tol: float = 1e-4, adaptive_eps: float | None = None) -> float:
    """OCC's validity check once, one solid, positive volume (and near ``expected_volume``); returns the volume.

    The volume is first taken with OCC's fixed Gauss rule; only if that misses
    ``expected_volume`` by more than ``rel_tol`` is it recomputed adaptively (docs/cad.md §7
    warns the fixed rule can be wrong on many-pole B-spline faces) before it is refused.
    With ``adaptive_eps`` the fixed rule is skipped and the adaptive one runs to that relative
    error: on surfaces with many knot spans both ways (the relieved flexspline's flanks) the
    fixed rule is the slower one (13 s against 1.3 s at 1e-6 on the default cup, measured).
    """
    if shape.IsNull():
        raise KernelError(f"{name}: OCC returned an empty shape")
    n = count(shape, TopAbs_SOLID)
    if n != 1:
        raise KernelError(f"{name}: {n} solids where one was built")
    if not BRepCheck_Analyzer(shape, True, True).IsValid():       # geometry checks, in parallel
        raise KernelError(f"{name}: OCC's validity check failed; try a coarser export.spline_tol or report "
                          "the design (hdgear init) as a bug")
    # the fast rule first; where it disagrees with the exact volume, the adaptive one decides
    v = volume(shape, None) if adaptive_eps is None else volume(shape, adaptive_eps)
    if adaptive_eps is None and (expected_volume is None or abs(v - expected_volume) > rel_tol * expected_volume):
        v = volume(shape)
    if not v > 0.0:
        raise KernelError(f"{name}: volume {v:.6g} mm³ is not positive (faces oriented inside out)")
    if expected_volume is not None and abs(v - expected_volume) > rel_tol * expected_volume:
        raise KernelError(f"{name}: volume {v:.8g} mm³ differs from the exact {expected_volume:.8g} mm³ "
                          f"by {abs(v / expected_volume - 1) * 100:.3g} %")
    return v
