"""``assembly.step`` composed from the parts' own STEP files, without translating the parts again.

OCC's STEP writer spends most of its time translating the B-rep (every face, edge and B-spline
becomes entities); writing the assembly through it translated the three parts a second time (about
a fifth of the solids stage). The part files already hold those translations, so the assembly is
put together from them as text (ISO 10303-21):

* each part's DATA section is copied, the largest part's as it is and the others' with their entity
  numbers shifted past the previous part's (one regular-expression pass over the text); the
  application context and protocol (#1, #2 in every file OCC writes) are shared, as in an assembly
  OCC writes itself;
* the assembly's own product is added, with a shape representation holding one axis placement per
  component, and for each component the chain OCC uses: NEXT_ASSEMBLY_USAGE_OCCURRENCE (the parent
  and child product definitions), ITEM_DEFINED_TRANSFORMATION (the part's origin axis to its place),
  REPRESENTATION_RELATIONSHIP_WITH_TRANSFORMATION and CONTEXT_DEPENDENT_SHAPE_REPRESENTATION.

The parts keep their names and colours (they are in the copied entities). The result reads back
through OCC's STEPCAFControl_Reader as an assembly of the three named, coloured solids in place;
``tests/test_step_assembly.py`` compares it with the assembly OCC translates itself. This module
imports no CAD kernel: it only reads and writes text.
"""

from __future__ import annotations

import math
import re
from pathlib import Path

__all__ = ["compose_assembly"]

_REF = re.compile(r"#(\d+)")
#: the first two entities of every file OCC's AP214 writer makes: shared by all parts of the assembly
_CONTEXTS = re.compile(r"#1 = APPLICATION_PROTOCOL_DEFINITION\(.*?\);\s*#2 = APPLICATION_CONTEXT\(.*?\);\s*", re.S)
_STATEMENT = re.compile(r"#(\d+) = ([A-Z_0-9]+)\((.*?)\);", re.S)


class StepFormatError(ValueError):
    """A part file is not the single-product AP214 file :func:`hdgear.cad.export.write_step` writes."""


def _data(text: str, key: str) -> str:
    """The entities of a part file, from ``#1 =`` to just before ``ENDSEC;``."""
    _, sep, rest = text.partition("\nDATA;\n")
    end = rest.find("ENDSEC;")
    if not sep or end < 0:
        raise StepFormatError(f"{key}: no DATA section")
    body = rest[:end]
    if not _CONTEXTS.match(body):
        raise StepFormatError(f"{key}: the file does not open with its application protocol and context")
    return body


def _statement(body: str, kind: str, key: str) -> tuple[int, str]:
    """(id, arguments) of the one entity of type ``kind`` in ``body`` (plain string search: the files
    are megabytes, and a regular expression anchored at every line would scan them several times)."""
    tag = f" = {kind}("
    if body.count(tag) != 1:
        raise StepFormatError(f"{key}: {body.count(tag)} {kind} entities, expected one")
    at = body.rfind("\n", 0, body.index(tag)) + 1
    m = _STATEMENT.match(body, at)
    if m is None or m.group(2) != kind:
        raise StepFormatError(f"{key}: cannot read its {kind} entity")
    return int(m.group(1)), m.group(3)


def _last_id(body: str, key: str) -> int:
    """The largest entity number: OCC writes the entities in ascending order, so the last one's."""
    m = _STATEMENT.match(body, body.rstrip().rfind("\n#") + 1)
    if m is None:
        raise StepFormatError(f"{key}: cannot read its last entity")
    return int(m.group(1))


def _real(x: float) -> str:
    """A STEP REAL: always with a decimal point (repr gives the shortest exact digits)."""
    if x == 0.0:
        return "0."
    s = repr(float(x)).upper()
    if "E" in s:
        mant, exp = s.split("E")
        return (mant if "." in mant else mant + ".") + "E" + exp
    return s if "." in s else s + "."


def _quote(s: str) -> str:
    return "'" + s.replace("'", "''") + "'"


def compose_assembly(part_files: dict[str, Path], places: dict[str, tuple[float, float, float, float]],
                     path: Path, name: str = "harmonic_drive") -> Path:
    """Write ``path``: the parts of ``part_files`` (name → STEP file) at ``places`` (name → x, y, z, rot).

    The largest part keeps its entity numbers (its contexts #1 and #2 become the shared ones); the
    others are shifted past it, and the assembly's own entities come last. Components are listed
    in the order of ``part_files``.

    Raises
    ------
    StepFormatError
        A part file is not a single-product file (then the caller translates the assembly instead).
    """
    texts = {k: Path(p).read_text(encoding="utf-8") for k, p in part_files.items()}
    bodies = {k: _data(t, k) for k, t in texts.items()}
    header = next(iter(texts.values())).partition("\nDATA;\n")[0]
    chunks: list[str] = []
    comps: dict[str, tuple[int, int, int, int]] = {}   # name → product definition, B-rep, its axis, context
    top = 0                                             # the largest id used so far
    by_size = sorted(bodies, key=lambda k: -len(bodies[k]))     # the largest first: it keeps its numbers
    for key in by_size:
        body = bodies[key]
        pd, _ = _statement(body, "PRODUCT_DEFINITION", key)
        brep, args = _statement(body, "ADVANCED_BREP_SHAPE_REPRESENTATION", key)
        refs = [int(r) for r in _REF.findall(args)]          # (axis, solids...), context
        last = _last_id(body, key)
        if top == 0:
            chunks.append(body)
            shift = 0
        else:
            shift = top - 2            # its #3 follows the previous part's last entity

            def renumber(m, shift=shift):
                i = int(m.group(1))
                return m.group(0) if i <= 2 else f"#{i + shift}"
            chunks.append(_REF.sub(renumber, body[_CONTEXTS.match(body).end():]))
        comps[key] = (pd + shift, brep + shift, refs[0] + shift, refs[-1] + shift)
        top = last + shift

    lines: list[str] = []
    nxt = [top + 1]

    def add(body: str) -> int:
        i = nxt[0]
        lines.append(f"#{i} = {body};")
        nxt[0] += 1
        return i

    origin = _axis(add, (0.0, 0.0, 0.0, 0.0))
    axes = {k: _axis(add, places[k]) for k in part_files}
    context = comps[by_size[0]][3]
    sr = add("SHAPE_REPRESENTATION('',(" + ",".join(f"#{a}" for a in [origin, *axes.values()]) + f"),#{context})")
    pctx = add("PRODUCT_CONTEXT('',#2,'mechanical')")
    prod = add(f"PRODUCT({_quote(name)},{_quote(name)},'',(#{pctx}))")
    pdf = add(f"PRODUCT_DEFINITION_FORMATION('','',#{prod})")
    pdctx = add("PRODUCT_DEFINITION_CONTEXT('part definition',#2,'design')")
    pd = add(f"PRODUCT_DEFINITION('design','',#{pdf},#{pdctx})")
    pds = add(f"PRODUCT_DEFINITION_SHAPE('','',#{pd})")
    add(f"SHAPE_DEFINITION_REPRESENTATION(#{pds},#{sr})")
    add(f"PRODUCT_RELATED_PRODUCT_CATEGORY('part',$,(#{prod}))")
    for k, key in enumerate(part_files, 1):
        child_pd, brep, axis, _ = comps[key]
        nauo = add(f"NEXT_ASSEMBLY_USAGE_OCCURRENCE('{k}',{_quote(key)},'',#{pd},#{child_pd},$)")
        ppds = add(f"PRODUCT_DEFINITION_SHAPE('Placement','Placement of an item',#{nauo})")
        idt = add(f"ITEM_DEFINED_TRANSFORMATION('','',#{axis},#{axes[key]})")
        rel = add(f"( REPRESENTATION_RELATIONSHIP('','',#{brep},#{sr})\n"
                  f"REPRESENTATION_RELATIONSHIP_WITH_TRANSFORMATION(#{idt})\nSHAPE_REPRESENTATION_RELATIONSHIP() )")
        add(f"CONTEXT_DEPENDENT_SHAPE_REPRESENTATION(#{rel},#{ppds})")
    with open(path, "w", encoding="utf-8") as f:
        f.write(header + "\nDATA;\n")
        f.writelines(chunks)
        f.write("\n".join(lines) + "\nENDSEC;\nEND-ISO-10303-21;\n")
    return Path(path)


def _axis(add, place) -> int:
    """An AXIS2_PLACEMENT_3D at (x, y, z), turned by ``rot`` about Z; returns its id."""
    x, y, z, rot = place
    p = add(f"CARTESIAN_POINT('',({_real(x)},{_real(y)},{_real(z)}))")
    dz = add("DIRECTION('',(0.,0.,1.))")
    dx = add(f"DIRECTION('',({_real(math.cos(rot))},{_real(math.sin(rot))},0.))")
    return add(f"AXIS2_PLACEMENT_3D('',#{p},#{dz},#{dx})")
