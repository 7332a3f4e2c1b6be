"""The parts as native cadquery and build123d objects, from one solve and one build.

cadquery and build123d wrap the same OCP ``TopoDS_Shape`` that :mod:`hdgear.cad.parts`
builds, so nothing is re-solved or rebuilt: the wrappers share the B-rep.

cadquery::

    from hdgear import default_design
    from hdgear.solution import solve
    from hdgear.cad.ecosystems import cadquery_parts, cadquery_assembly
    sol = solve(default_design())
    wp = cadquery_parts(sol)["circular_spline"]          # cq.Workplane holding one solid
    assy = cadquery_assembly(sol)                          # cq.Assembly, parts in place, coloured

build123d::

    from hdgear.cad.ecosystems import build123d_parts, build123d_assembly
    cs = build123d_parts(sol)["circular_spline"]          # build123d.Solid, labelled, coloured
    drive = build123d_assembly(sol)                        # build123d.Compound of the three, in place

Both accept ``parts=`` (from :func:`hdgear.cad.parts.build_parts`) to share one build
between the two and the file export. Imports of cadquery / build123d happen inside the
functions, so using one does not load the other.
"""

from __future__ import annotations

from .export import COLOURS, placements
from .parts import Part, build_parts

__all__ = ["cadquery_parts", "cadquery_assembly", "build123d_parts", "build123d_assembly"]


def _parts(solution, parts: dict[str, Part] | None) -> dict[str, Part]:
    return build_parts(solution) if parts is None else parts


def cadquery_parts(solution, parts: dict[str, Part] | None = None) -> dict:
    """name → ``cq.Workplane`` with the part's solid, in the part's own frame (lowest face at z = 0)."""
    import cadquery as cq
    return {name: cq.Workplane("XY").add(cq.Solid(p.shape)) for name, p in _parts(solution, parts).items()}


def cadquery_assembly(solution, parts: dict[str, Part] | None = None, name: str = "harmonic_drive"):
    """A ``cq.Assembly`` of the three parts in place (see :func:`hdgear.cad.export.placements`)."""
    import cadquery as cq
    where = placements(solution)
    assy = cq.Assembly(name=name)
    for key, wp in cadquery_parts(solution, parts).items():
        x, y, z, rot = where[key]
        loc = cq.Location(cq.Vector(x, y, z), cq.Vector(0, 0, 1), rot * 57.29577951308232)
        assy.add(wp, name=key, loc=loc, color=cq.Color(*COLOURS[key]))
    return assy


def build123d_parts(solution, parts: dict[str, Part] | None = None) -> dict:
    """name → ``build123d.Solid`` (labelled and coloured) in the part's own frame."""
    import build123d as bd
    return {name: bd.Solid(p.shape, label=name, color=bd.Color(*COLOURS[name]))
            for name, p in _parts(solution, parts).items()}


def build123d_assembly(solution, parts: dict[str, Part] | None = None, name: str = "harmonic_drive"):
    """A ``build123d.Compound`` whose children are the three parts in place."""
    import build123d as bd
    where = placements(solution)
    children = []
    for key, solid in build123d_parts(solution, parts).items():
        x, y, z, rot = where[key]
        placed = solid.moved(bd.Location((x, y, z), (0, 0, rot * 57.29577951308232)))
        placed.label, placed.color = key, solid.color
        children.append(placed)
    return bd.Compound(label=name, children=children)
