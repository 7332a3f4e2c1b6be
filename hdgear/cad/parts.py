"""The three solids, built face by face (see :mod:`hdgear.cad.topo` for the conventions).

All parts stand on the gear axis (Z) with their lowest face at z = 0, mm:

* circular spline: internal-toothed ring z ∈ [0, width], outer cylinder, bolt holes;
* flexspline, cup type: toothed rim z ∈ [0, width] at the open end (relieved where the design's
  coning relief applies: one lofted B-spline face per tooth arc, :mod:`hdgear.cad.relieved` and
  :mod:`hdgear.cad.rim`; else the prism of the design section's profile), the cup wall
  (thickness ``wall`` < d, flush with the rim's bore) up to z = cup_length, the
  diaphragm z ∈ [cup_length − diaphragm_thickness, cup_length], and the hub boss
  inside the cup with its bore and bolt holes; ring type: the toothed rim alone;
* wave generator: the plug (shapes ellipse, cosine) or the cam plate (shape cam; its
  flexible bearing is a bought part, not modelled) z ∈ [0, width] with its bore, major axis on X.

End faces next to teeth are split per tooth into sector faces (radial lines from
a corner of each tooth to a split circle) plus one annulus: one
plane face carrying every tooth is what makes meshing slow (docs/cad.md §4).
Every volume is checked against the exact one (:mod:`hdgear.cad.exact`).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

from OCP.TopAbs import TopAbs_FACE
from OCP.TopoDS import TopoDS_Shape

from ..errors import KernelError
from . import exact
from .profile import Profile, circular_spline_profile, flexspline_profile, wave_generator_profile
from ..geometry.wave import wave_generator
from .topo import Loop, Prism, ShellBuilder, check_solid, compound, count, planar_face, reverse_loop
from .wires import circle_edge, line_edge, profile_edges, vertex

__all__ = ["Part", "circular_spline_solid", "flexspline_solid", "wave_generator_solid", "build_parts"]


@dataclass
class Part:
    """A built solid with what was measured building it.

    Attributes
    ----------
    name : str
    shape : TopoDS_Solid
    profile : Profile the toothed (or plug) outline it was made from
    volume : float, mm³ (OCC, adaptive integration)
    exact_volume : float, mm³ (from the exact profile; see :mod:`hdgear.cad.exact`)
    report : dict (faces, times, …)
    """

    name: str
    shape: TopoDS_Shape
    profile: Profile
    volume: float
    exact_volume: float
    report: dict = field(default_factory=dict)


# ------------------------------------------------------------------ shared pieces
def _circle_loop(center, radius: float, z: float, ccw: bool) -> Loop:
    """A full circle as a one-edge loop, its seam vertex on the +X side of its centre."""
    v = vertex((center[0] + radius, center[1]), z)
    return [(circle_edge(center, radius, v, v, ccw, z, "a circle"), True)]


def _bolt_loops(count_: int, circle_d: float, hole_d: float, z: float, phase: float) -> list[Loop]:
    out = []
    for k in range(count_):
        a = phase + 2.0 * math.pi * k / count_
        c = (0.5 * circle_d * math.cos(a), 0.5 * circle_d * math.sin(a))
        out.append(_circle_loop(c, 0.5 * hole_d, z, ccw=False))
    return out


#: Relative error of the adaptive volume of a relieved flexspline (its exact volume is met to < 1e-6, measured).
RELIEVED_VOLUME_EPS = 1e-6

#: Teeth per sector of an end face (measured: see docs/cad.md); the last sector may hold fewer.
TEETH_PER_SECTOR = 1


class _ToothedLayer:
    """End faces of a toothed band at one height: sectors of a few teeth each, and the split circle.

    ``verts``/``edges`` are the toothed loop at this height (counter-clockwise,
    ``per`` pieces per tooth, tooth j starting at vertex j·per). Radial lines run
    from each sector's first vertex to the split circle of radius ``r_split``.
    """

    def __init__(self, verts, edges, per: int, z: float, r_split: float, toothed_inside: bool,
                 teeth_per_sector: int | None = None):
        from OCP.BRep import BRep_Tool
        k = TEETH_PER_SECTOR if teeth_per_sector is None else teeth_per_sector
        n_teeth = len(edges) // per
        starts = [j * per for j in range(0, n_teeth, k)]
        n = len(starts)
        self.z = z
        ang = []
        for i in starts:
            p = BRep_Tool.Pnt_s(verts[i])
            ang.append(math.atan2(p.Y(), p.X()))
        self.split_verts = [vertex((r_split * math.cos(a), r_split * math.sin(a)), z) for a in ang]
        self.radials = [line_edge(verts[i], self.split_verts[j], "a sector line") for j, i in enumerate(starts)]
        self.arcs = [circle_edge((0.0, 0.0), r_split, self.split_verts[j], self.split_verts[(j + 1) % n],
                                 True, z, "the split circle") for j in range(n)]
        self.sectors = []
        ends = starts[1:] + [len(edges)]
        for j in range(n):
            nxt = (j + 1) % n
            teeth = [(edges[i], True) for i in range(starts[j], ends[j])]
            if toothed_inside:      # split circle outside the teeth: teeth backwards, arc forwards
                loop = ([(self.arcs[j], True), (self.radials[nxt], False)] + reverse_loop(teeth)
                        + [(self.radials[j], True)])
            else:                   # split circle inside: teeth forwards, arc backwards
                loop = teeth + [(self.radials[nxt], True), (self.arcs[j], False), (self.radials[j], False)]
            self.sectors.append(planar_face(z, loop))

    def split_loop(self, ccw: bool = True) -> Loop:
        loop = [(a, True) for a in self.arcs]
        return loop if ccw else reverse_loop(loop)


def _split_radius(inner: float, outer: float) -> float:
    return 0.5 * (inner + outer)


# ----------------------------------------------------------------- circular spline
def circular_spline_solid(solution, profile: Profile | None = None) -> Part:
    """The circular spline: toothed bore, outer cylinder, bolt holes; z ∈ [0, width]."""
    t0 = time.perf_counter()
    prof = circular_spline_profile(solution) if profile is None else profile
    t_fit = time.perf_counter() - t0
    dims = solution.design.resolved_values()["circular_spline"]
    w, R = dims["width"], 0.5 * dims["outer_diameter"]
    n_bolts = dims["bolt_count"]
    r_ded = solution.flank.r_ded
    r_bolt_in = 0.5 * (dims["bolt_circle_diameter"] - dims["bolt_diameter"]) if n_bolts else R
    r_split = _split_radius(r_ded, r_bolt_in)
    per = prof.report["pieces_per_space"]
    phase = math.pi / solution.design.gear.z_circ if n_bolts else 0.0

    verts, edges = profile_edges(prof, 0.0)
    teeth_loop = [(e, True) for e in edges]
    shell = ShellBuilder()
    # walls, each with the material on its left
    bore = Prism(reverse_loop(teeth_loop), w)
    outer = Prism(_circle_loop((0, 0), R, 0.0, True), w)
    holes = [Prism(h, w) for h in _bolt_loops(n_bolts, dims["bolt_circle_diameter"], dims["bolt_diameter"],
                                                0.0, phase)]
    for p in [bore, outer, *holes]:
        shell.add_all(p.faces())
    # end faces: per-space sectors and an annulus with the bolt holes, bottom (reversed) and top
    top_verts, top_edges = _swept(bore, verts, edges)
    for z, vs, es, out_loop, hole_loops, rev in (
            (0.0, verts, edges, outer.loop, [h.loop for h in holes], True),
            (w, top_verts, top_edges, outer.top_loop(), [h.top_loop() for h in holes], False)):
        layer = _ToothedLayer(vs, es, per, z, r_split, toothed_inside=True)
        shell.add_all(layer.sectors, reverse=rev)
        shell.add(planar_face(z, out_loop, [layer.split_loop(ccw=False)] + hole_loops), reverse=rev)
    solid = shell.solid()
    t_build = time.perf_counter() - t0 - t_fit
    v_exact = exact.circular_spline_volume(solution)
    v = check_solid(solid, "circular spline", v_exact)
    return Part("circular_spline", solid, prof, v, v_exact,
                {"faces": count(solid, TopAbs_FACE), "fit_s": t_fit, "build_s": t_build,
                 "check_s": time.perf_counter() - t0 - t_fit - t_build, "split_radius": r_split})


def _swept(prism: Prism, verts, edges):
    """Top copies of a loop's vertices and edges, each edge oriented as its bottom original."""
    from OCP.TopAbs import TopAbs_FORWARD
    from OCP.TopExp import TopExp
    from OCP.TopoDS import TopoDS
    top_v = [TopoDS.Vertex_s(prism.maker.LastShape(v)) for v in verts]
    top_e = []
    for k, e in enumerate(edges):
        t = TopoDS.Edge_s(prism.top(e).Oriented(TopAbs_FORWARD))
        if not TopExp.FirstVertex_s(t, True).IsSame(top_v[k]):
            raise KernelError("a swept edge runs against its original; the wall's topology is inconsistent")
        top_e.append(t)
    return top_v, top_e


# ---------------------------------------------------------------------- flexspline
def flexspline_solid(solution, profile: Profile | None = None) -> Part:
    """The flexspline as manufactured (undeformed): cup or ring per ``flexspline.type``."""
    t0 = time.perf_counter()
    d = solution.design
    prof = flexspline_profile(solution) if profile is None else profile
    t_fit = time.perf_counter() - t0
    v = d.resolved_values()["flexspline"]
    w = v["width"]
    r_i = d.derived.r_inner_flex
    r_o = r_i + v["wall"]                      # the cup wall's outer radius, also the split circle
    per = len(prof.pieces) // d.gear.z_flex     # a tooth's flank arcs and tip land from its left root
    # corner C, then its root land: 6 for the double arc, more for a form whose flank is an arc chain
    cup = d.flexspline.type == "cup"
    L, t = v["cup_length"], v["diaphragm_thickness"]

    relieved = _relieved_rim(solution, prof, w)
    shell = ShellBuilder()
    if relieved is None:                       # the prism rim: every section the design section's
        verts, edges = profile_edges(prof, 0.0)
        teeth = Prism([(e, True) for e in edges], w)
        shell.add_all(teeth.faces())
    else:
        rim, rim_report = relieved
        shell.add_all(rim.faces)
        (verts, edges), (top_verts, top_edges) = rim.bottom, rim.top
        per = rim.per
    inner = Prism(_circle_loop((0, 0), r_i, 0.0, ccw=False), (L - t) if cup else w)
    shell.add_all(inner.faces())
    if relieved is None:
        top_verts, top_edges = _swept(teeth, verts, edges)
    bottom = _ToothedLayer(verts, edges, per, 0.0, r_o, toothed_inside=False)
    top = _ToothedLayer(top_verts, top_edges, per, w, r_o, toothed_inside=False)
    shell.add_all(bottom.sectors, reverse=True)
    shell.add(planar_face(0.0, bottom.split_loop(), [inner.loop]), reverse=True)
    shell.add_all(top.sectors)
    if not cup:
        shell.add(planar_face(w, top.split_loop(), [inner.top_loop()]))
    else:
        _cup_body(shell, d, v, top, inner, r_o)
    solid = shell.solid()
    t_build = time.perf_counter() - t0 - t_fit
    v_exact = exact.flexspline_volume(solution)
    vol = check_solid(solid, f"flexspline ({d.flexspline.type})", v_exact,
                      adaptive_eps=None if relieved is None else RELIEVED_VOLUME_EPS)
    report = {"type": d.flexspline.type, "faces": count(solid, TopAbs_FACE), "fit_s": t_fit,
              "build_s": t_build, "check_s": time.perf_counter() - t0 - t_fit - t_build}
    if relieved is not None:
        report["relieved"] = rim_report
    return Part("flexspline", solid, prof, vol, v_exact, report)


def _relieved_rim(solution, prof: Profile, width: float):
    """The relieved rim (:class:`~hdgear.cad.rim.RelievedRim`) and what was measured making it, or None
    where the flexspline has no relief (a ring, ``coning = "none"``)."""
    from ..analysis.relief import relief_of
    relief = relief_of(solution)
    if relief is None:
        return None
    from .relieved import relieved_surfaces
    from .rim import RelievedRim
    t0 = time.perf_counter()
    surfaces = relieved_surfaces(relief, solution.design.export.spline_tol)
    t_fit = time.perf_counter() - t0
    root = next(p for p in prof.pieces if p.label == "root-land")
    rim = RelievedRim(surfaces, solution.design.gear.z_flex, root.radius, width)
    return rim, {"sections_mm": [float(z) for z in relief.zs],
                 "depth_um": [s.depth * 1e3 for s in relief.sections],
                 "surfaces": [{"label": s.label, "poles_u": int(s.poles.shape[0]), "poles_v": int(s.poles.shape[1]),
                               "degree_u": s.degree_u, "deviation_um": s.deviation * 1e3} for s in surfaces],
                 "max_deviation_um": max(s.deviation for s in surfaces) * 1e3,
                 "times_s": {"fit": t_fit, "faces": time.perf_counter() - t0 - t_fit}}


def _cup_body(shell: ShellBuilder, d, v: dict, rim_top: _ToothedLayer, inner: Prism, r_o: float) -> None:
    """Wall, diaphragm and hub behind the toothed rim, sharing the rim's top split circle and bore."""
    w, L, t, h = v["width"], v["cup_length"], v["diaphragm_thickness"], v["hub_length"]
    r_hub, r_bore = 0.5 * v["hub_diameter"], 0.5 * v["bore_diameter"]
    z_hub = L - t - h                                    # the hub's free end face
    wall = Prism(rim_top.split_loop(ccw=True), L - w)    # material inside: counter-clockwise
    hub = Prism(_circle_loop((0, 0), r_hub, z_hub, ccw=True), h)
    bore = Prism(_circle_loop((0, 0), r_bore, z_hub, ccw=False), t + h)
    n = v["bolt_count"]
    phase = math.pi / n if n else 0.0
    bolts = [Prism(b, t + h) for b in _bolt_loops(n, v["bolt_circle_diameter"], v["bolt_diameter"], z_hub, phase)]
    for p in [wall, hub, bore, *bolts]:
        shell.add_all(p.faces())
    # the diaphragm's inside face (facing the open end) between the hub and the wall's bore
    shell.add(planar_face(L - t, reverse_loop(inner.top_loop()), [reverse_loop(hub.top_loop())]), reverse=True)
    # the hub's end face with the bore and the bolt holes
    shell.add(planar_face(z_hub, hub.loop, [bore.loop] + [b.loop for b in bolts]), reverse=True)
    # the closed end's outer face
    shell.add(planar_face(L, wall.top_loop(), [bore.top_loop()] + [b.top_loop() for b in bolts]))


# ------------------------------------------------------------------ wave generator
def wave_generator_solid(solution, profile: Profile | None = None) -> Part:
    """The wave generator's plug or cam plate with its bore, z ∈ [0, width], major axis on X."""
    t0 = time.perf_counter()
    d = solution.design
    prof = wave_generator_profile(solution) if profile is None else profile
    t_fit = time.perf_counter() - t0
    v = d.resolved_values()["wave"]
    verts, edges = profile_edges(prof, 0.0)
    solid = _holed_plate([(e, True) for e in edges], _circle_loop((0, 0), 0.5 * v["bore_diameter"], 0.0, ccw=False),
                         v["width"])
    wg = wave_generator(d)
    if wg.bodies():
        return _with_bodies(solution, wg, solid, prof, v["width"], t0, t_fit)
    t_build = time.perf_counter() - t0 - t_fit
    v_exact = exact.wave_generator_volume(solution)
    vol = check_solid(solid, "wave generator", v_exact)
    return Part("wave_generator", solid, prof, vol, v_exact,
                {"faces": count(solid, TopAbs_FACE), "fit_s": t_fit, "build_s": t_build,
                 "check_s": time.perf_counter() - t0 - t_fit - t_build})


def _holed_plate(outer_loop: Loop, hole_loop: Loop, width: float):
    """A prism of ``width`` on a counter-clockwise outer loop with one clockwise hole (a plug, a cam plate,
    a carrier with its bore, a roller with its pin bore)."""
    outer, hole = Prism(outer_loop, width), Prism(hole_loop, width)
    shell = ShellBuilder()
    shell.add_all(outer.faces())
    shell.add_all(hole.faces())
    shell.add(planar_face(0.0, outer.loop, [hole.loop]), reverse=True)
    shell.add(planar_face(width, outer.top_loop(), [hole.top_loop()]))
    return shell.solid()


def _with_bodies(solution, wg, carrier, prof: Profile, width: float, t0: float, t_fit: float) -> Part:
    """The main body and the wave generator's further solids (:meth:`WaveGenerator.bodies`: a roller
    carrier's rollers), each a solid checked against its exact volume, as one compound part."""
    rollers = [_holed_plate(_circle_loop(c, r_out, 0.0, ccw=True), _circle_loop(c, r_in, 0.0, ccw=False), width)
               for c, r_out, r_in in wg.bodies()]
    t_build = time.perf_counter() - t0 - t_fit
    v_carrier, v_bodies = exact.wave_generator_volumes(solution)
    vol = check_solid(carrier, f"wave generator ({wg.part_label})", v_carrier)
    vol += sum(check_solid(r, f"wave generator ({wg.body_label} {k})", vb)
               for k, (r, vb) in enumerate(zip(rollers, v_bodies)))
    shape = compound([carrier] + rollers)
    return Part("wave_generator", shape, prof, vol, v_carrier + sum(v_bodies),
                {"faces": count(shape, TopAbs_FACE), "solids": 1 + len(rollers), "fit_s": t_fit,
                 "build_s": t_build, "check_s": time.perf_counter() - t0 - t_fit - t_build})


def build_parts(solution) -> dict[str, Part]:
    """The three parts, keyed ``flexspline``, ``circular_spline``, ``wave_generator``."""
    return {"flexspline": flexspline_solid(solution), "circular_spline": circular_spline_solid(solution),
            "wave_generator": wave_generator_solid(solution)}
