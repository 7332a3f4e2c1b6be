"""Files: STEP per part and for the assembly, STL, DXF, CSV, and the measured facts.

:func:`export_all` is the entry point the ``hdgear build`` pipeline calls. Every
file is written to a hidden temporary name in the target folder and moved into
place with ``os.replace`` once complete, so a failed or interrupted build never
leaves a partial file under a real name.

Files written (all mm):

==========================  ================================================================
``flexspline.step`` …       one named, coloured solid per file (AP214, via XCAF)
``assembly.step``           the three parts in place, named and coloured (XCAF): coaxial, mid-planes aligned,
                            flexspline shown as manufactured (undeformed)
``*.stl``                   binary STL, chord ``export.stl_linear``, angle ``export.stl_angular_deg``
``*.dxf``                   R2010 DXF of the 2D outlines (see :func:`write_dxf`)
``profiles.csv``            exact profile points of all three outlines (see :func:`write_csv`)
``cad_report.json``         what was measured: fit deviation, poles, volumes, triangles, times
==========================  ================================================================
"""

from __future__ import annotations

import csv
import json
import math
import time
from pathlib import Path
from typing import Callable

import numpy as np
from OCP.BRepMesh import BRepMesh_IncrementalMesh
from OCP.gp import gp_Trsf, gp_Vec
from OCP.Interface import Interface_Static
from OCP.Message import Message, Message_Gravity
from OCP.Quantity import Quantity_Color, Quantity_TOC_RGB
from OCP.STEPCAFControl import STEPCAFControl_Writer
from OCP.STEPControl import STEPControl_AsIs
from OCP.StlAPI import StlAPI_Writer
from OCP.TCollection import TCollection_ExtendedString
from OCP.TDataStd import TDataStd_Name
from OCP.TDocStd import TDocStd_Document
from OCP.TopLoc import TopLoc_Location
from OCP.XCAFApp import XCAFApp_Application
from OCP.XCAFDoc import XCAFDoc_ColorType, XCAFDoc_DocumentTool

from ..fileio import atomic_write
from ..errors import KernelError, OutputError
from .parts import Part
from .profile import Profile

__all__ = ["export_all", "write_step", "write_assembly_step", "write_stl", "write_dxf", "write_csv",
           "placements", "COLOURS"]

for _printer in Message.DefaultMessenger_s().Printers():      # OCC's transfer statistics to stdout
    _printer.SetTraceLevel(Message_Gravity.Message_Fail)

#: RGB colours of the parts in STEP files and the ecosystems' assemblies.
COLOURS = {"flexspline": (0.80, 0.55, 0.20), "circular_spline": (0.55, 0.60, 0.68),
           "wave_generator": (0.25, 0.45, 0.75)}

Progress = Callable[[str, int, int], None] | None


# ------------------------------------------------------------------------- atomic
_atomic = atomic_write


# --------------------------------------------------------------------------- STEP
def _document():
    app = XCAFApp_Application.GetApplication_s()
    doc = TDocStd_Document(TCollection_ExtendedString("XmlXCAF"))
    app.InitDocument(doc)
    tool = XCAFDoc_DocumentTool.ShapeTool_s(doc.Main())
    tool.SetAutoNaming_s(False)
    return doc, tool, XCAFDoc_DocumentTool.ColorTool_s(doc.Main())


def _name(label, name: str) -> None:
    TDataStd_Name.Set_s(label, TCollection_ExtendedString(name))


def _colour(ctool, label, rgb) -> None:
    ctool.SetColor(label, Quantity_Color(*rgb, Quantity_TOC_RGB), XCAFDoc_ColorType.XCAFDoc_ColorSurf)


def _step_settings() -> None:
    Interface_Static.SetCVal_s("write.step.unit", "MM")
    Interface_Static.SetCVal_s("write.step.schema", "AP214IS")
    # no p-curves: a third of the size and 40 % faster to write; readers (OCC included) rebuild them
    Interface_Static.SetIVal_s("write.surfacecurve.mode", 0)


def _write_doc(doc, path: Path) -> None:
    writer = STEPCAFControl_Writer()
    writer.SetColorMode(True)
    writer.SetNameMode(True)
    _step_settings()
    if not writer.Transfer(doc, STEPControl_AsIs):
        raise KernelError(f"OCC could not translate {path.name} to STEP")
    status = writer.Write(str(path))
    if int(status) != 1:                                     # IFSelect_RetDone
        raise OutputError(f"OCC's STEP writer failed on {path} (status {status})")


def write_step(part: Part, path: Path) -> Path:
    """One part as one named, coloured solid (AP214, mm).

    Through an XCAF document: the plain STEP writer is a fifth faster but can only
    name the product "<name> <counter>".
    """
    def write(tmp: Path) -> None:
        doc, tool, ctool = _document()
        label = tool.AddShape(part.shape, False)
        _name(label, part.name)
        _colour(ctool, label, COLOURS.get(part.name, (0.7, 0.7, 0.7)))
        _write_doc(doc, tmp)
    return _atomic(path, write)


def placements(solution) -> dict[str, tuple[float, float, float, float]]:
    """Where each part sits in the assembly: (x, y, z, rotation about Z in rad).

    The toothed mid-planes coincide at z = width_flexspline/2; the circular
    spline's tooth space 0 and the wave generator's major axis are on +X; the
    flexspline (undeformed, as manufactured) has tooth 0 on +X.
    """
    v = solution.design.resolved_values()
    mid = 0.5 * v["flexspline"]["width"]
    return {"flexspline": (0.0, 0.0, 0.0, 0.0),
            "circular_spline": (0.0, 0.0, mid - 0.5 * v["circular_spline"]["width"], 0.0),
            "wave_generator": (0.0, 0.0, mid - 0.5 * v["wave"]["width"], 0.0)}


def _location(place) -> TopLoc_Location:
    x, y, z, rot = place
    t = gp_Trsf()
    t.SetTranslation(gp_Vec(x, y, z))
    if rot:
        from OCP.gp import gp_Ax1, gp_Dir, gp_Pnt
        r = gp_Trsf()
        r.SetRotation(gp_Ax1(gp_Pnt(0, 0, 0), gp_Dir(0, 0, 1)), rot)
        t = t.Multiplied(r)
    return TopLoc_Location(t)


def write_assembly_step(parts: dict[str, Part], solution, path: Path, name: str = "harmonic_drive") -> Path:
    """The three parts in place as an assembly of named, coloured components."""
    where = placements(solution)

    def write(tmp: Path) -> None:
        doc, tool, ctool = _document()
        top = tool.NewShape()
        _name(top, name)
        for key, part in parts.items():
            label = tool.AddShape(part.shape, False)
            _name(label, part.name)
            _colour(ctool, label, COLOURS.get(part.name, (0.7, 0.7, 0.7)))
            comp = tool.AddComponent(top, label, _location(where[key]))
            _name(comp, part.name)
        tool.UpdateAssemblies()
        _write_doc(doc, tmp)
    return _atomic(path, write)


# ---------------------------------------------------------------------------- STL
def mesh(part: Part, linear: float, angular_deg: float) -> int:
    """Triangulate a part in place (both cores); returns the triangle count.

    Every face of these parts is a plane or ruled along Z (prisms of the profiles),
    so a triangulation between the edges' discretisations is within the chord
    tolerance of the surface: the mesher's extra surface-deflection control is
    switched off (a fifth fewer triangles and ~10 % faster, the same volume).
    """
    from OCP.BRep import BRep_Tool
    from OCP.IMeshTools import IMeshTools_Parameters
    from OCP.TopAbs import TopAbs_FACE
    from OCP.TopExp import TopExp_Explorer
    from OCP.TopoDS import TopoDS
    params = IMeshTools_Parameters()
    params.Deflection = float(linear)
    params.Angle = math.radians(angular_deg)
    params.InParallel = True
    params.ControlSurfaceDeflection = False
    m = BRepMesh_IncrementalMesh(part.shape, params)
    if not m.IsDone():
        raise KernelError(f"{part.name}: OCC's mesher failed; try a larger export.stl_linear")
    n = 0
    exp = TopExp_Explorer(part.shape, TopAbs_FACE)
    while exp.More():
        loc = TopLoc_Location()
        tri = BRep_Tool.Triangulation_s(TopoDS.Face_s(exp.Current()), loc)
        if tri is None:
            raise KernelError(f"{part.name}: a face was left without triangles; try a larger export.stl_linear")
        n += tri.NbTriangles()
        exp.Next()
    return n


def write_stl(part: Part, path: Path, linear: float, angular_deg: float) -> tuple[Path, int]:
    """Binary STL of a part; returns the path and the triangle count."""
    n = mesh(part, linear, angular_deg)

    def write(tmp: Path) -> None:
        w = StlAPI_Writer()
        w.ASCIIMode = False
        if not w.Write(part.shape, str(tmp)):
            raise OutputError(f"OCC's STL writer failed on {tmp}")
    return _atomic(path, write), n


# ---------------------------------------------------------------------------- DXF
def _dxf_profile(msp, profile: Profile, layer: str) -> None:
    """The profile in order of travel: runs of lines and arcs as LWPOLYLINEs (bulges carry the arcs,
    either sense), fitted B-splines as SPLINEs; each entity starts where the previous one ends."""
    attribs = {"layer": layer}
    pieces = profile.pieces
    if all(p.kind in ("line", "arc") for p in pieces):
        msp.add_lwpolyline([(*p.start, 0.0, 0.0, _bulge(p)) for p in pieces], format="xyseb", close=True,
                           dxfattribs=attribs)
        return
    run: list = []

    def flush():
        if run:
            pts = [(*p.start, 0.0, 0.0, _bulge(p)) for p in run] + [(*run[-1].end, 0.0, 0.0, 0.0)]
            msp.add_lwpolyline(pts, format="xyseb", dxfattribs=attribs)
            run.clear()

    for piece in pieces:
        if piece.kind in ("line", "arc"):
            run.append(piece)
            continue
        flush()
        fc = piece.curve
        msp.add_open_spline([tuple(p) for p in fc.poles], degree=fc.degree, knots=list(fc.knots),
                            dxfattribs=attribs)
    flush()


def _bulge(piece) -> float:
    """DXF bulge of a polyline segment: tan(sweep/4), positive counter-clockwise; 0 for a line."""
    return 0.0 if piece.kind == "line" else math.tan(piece.sweep / 4.0)


def write_dxf(path: Path, profile: Profile, circles: list[tuple[tuple[float, float], float, str]]) -> Path:
    """A profile as one closed chain of LWPOLYLINE / SPLINE entities on layer ``PROFILE``, plus circles.

    Lines and arcs are polylines with bulges (exact arcs, in the sense of travel;
    an all-arc profile such as the flexspline's is one closed polyline); splines
    are the same fitted B-splines as in the STEP (control points, knots, degree),
    so the DXF deviates from the exact profile by the measured fit deviation.
    Consecutive entities run head to tail in the profile's order. Units: mm
    ($INSUNITS = 4). ``circles``: (centre, radius, layer) for the outer rim,
    bores and bolt holes.
    """
    import ezdxf
    from ezdxf import units

    def write(tmp: Path) -> None:
        doc = ezdxf.new("R2010", setup=False)
        doc.units = units.MM
        doc.header["$MEASUREMENT"] = 1
        for layer, colour in (("PROFILE", 1), ("OUTER", 3), ("HOLES", 5)):
            doc.layers.add(layer, color=colour)
        msp = doc.modelspace()
        _dxf_profile(msp, profile, "PROFILE")
        for centre, radius, layer in circles:
            msp.add_circle(centre, radius, dxfattribs={"layer": layer})
        doc.saveas(tmp)
    return _atomic(path, write)


def _dxf_circles(solution, name: str) -> list:
    v = solution.design.resolved_values()
    out = []
    if name == "circular_spline":
        c = v["circular_spline"]
        out.append(((0.0, 0.0), 0.5 * c["outer_diameter"], "OUTER"))
        out += _bolt_circles(c, math.pi / solution.design.gear.z_circ)
    elif name == "flexspline":
        out.append(((0.0, 0.0), solution.design.derived.r_inner_flex, "OUTER"))
    else:
        out.append(((0.0, 0.0), 0.5 * v["wave"]["bore_diameter"], "HOLES"))
    return out


def _bolt_circles(dims: dict, phase: float) -> list:
    n = dims["bolt_count"]
    r = 0.5 * dims["bolt_circle_diameter"]
    return [((r * math.cos(phase + 2 * math.pi * k / n), r * math.sin(phase + 2 * math.pi * k / n)),
             0.5 * dims["bolt_diameter"], "HOLES") for k in range(n)]


# ---------------------------------------------------------------------------- CSV
def write_csv(path: Path, solution, per_mm: float = 200.0, max_chord: float = 0.005) -> Path:
    """Exact profile points of the three outlines in one table (gear frame, mm).

    Columns: ``part, segment, tooth, label, x_mm, y_mm``. The circular spline's
    flank points are the solver's exact points (``per_mm`` per mm of flank), arcs
    are sampled on the exact circle every ``max_chord`` mm at most, the wave
    generator's contour is the exact offset ellipse. A segment's last point is the
    next one's first (listed once, with the earlier segment).
    """
    from .profile import ellipse_offset

    def rows():
        for outline in (solution.circular_spline_outline(per_mm), solution.flexspline_outline()):
            for k, seg in enumerate(outline.segments):
                pts = seg.points if seg.kind == "curve" else seg.arc_points(max_chord)
                for x, y in pts[:-1]:
                    yield outline.name, k, seg.tooth, seg.label, x, y
        d = solution.design
        off = -(d.flexspline.d / 2.0 + d.resolved_values()["wave"]["bearing_section"])
        n = int(math.ceil(2 * math.pi * d.derived.a / max_chord))
        t = np.linspace(0.0, 2.0 * np.pi, n, endpoint=False)
        for x, y in ellipse_offset(d.derived.a, d.derived.b, off, t)[0]:
            yield "wave_generator", 0, -1, "plug", x, y

    def write(tmp: Path) -> None:
        with open(tmp, "w", newline="", encoding="utf-8") as fh:
            w = csv.writer(fh)
            w.writerow(["part", "segment", "tooth", "label", "x_mm", "y_mm"])
            for part, k, tooth, label, x, y in rows():
                w.writerow([part, k, tooth, label, f"{x:.9f}", f"{y:.9f}"])
    return _atomic(path, write)


# ---------------------------------------------------------------------- all files
def export_all(solution, out_dir: Path, progress: Progress = None) -> dict[str, Path]:
    """Build the three parts and write every file into ``out_dir``; returns name → path.

    Also writes ``cad_report.json`` (returned as ``"cad_report.json"``) with what
    was measured: fit deviation and poles per flank, exact and OCC volumes,
    triangle counts, file sizes and the time of each stage.

    Parameters
    ----------
    solution : hdgear.solution.Solution
    out_dir : pathlib.Path
        Existing folder (created if missing).
    progress : callable, optional
        ``progress(stage, done, total)`` after each part and each file.

    Raises
    ------
    KernelError
        A solid that fails OCC's check or its exact volume, a mesher failure.
    OutputError
        A file that cannot be written (no partial file is left).
    """
    out_dir = Path(out_dir)
    try:
        out_dir.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise OutputError(f"cannot create {out_dir}: {err}") from err
    ex = solution.design.export
    total = 3 + 4 + 3 + 3 + 1 + 1
    done = 0
    times: dict[str, float] = {}

    def step(stage: str, t0: float) -> None:
        nonlocal done
        times[stage] = time.perf_counter() - t0
        done += 1
        if progress is not None:
            progress(stage, done, total)

    from .parts import circular_spline_solid, flexspline_solid, wave_generator_solid
    parts: dict[str, Part] = {}
    for name, build in (("flexspline", flexspline_solid), ("circular_spline", circular_spline_solid),
                        ("wave_generator", wave_generator_solid)):
        t0 = time.perf_counter()
        parts[name] = build(solution)
        step(f"solid {name}", t0)
    files: dict[str, Path] = {}
    for name, part in parts.items():
        t0 = time.perf_counter()
        files[f"{name}.step"] = write_step(part, out_dir / f"{name}.step")
        step(f"STEP {name}", t0)
    t0 = time.perf_counter()
    files["assembly.step"] = write_assembly_step(parts, solution, out_dir / "assembly.step")
    step("STEP assembly", t0)
    triangles = {}
    for name, part in parts.items():
        t0 = time.perf_counter()
        files[f"{name}.stl"], triangles[name] = write_stl(part, out_dir / f"{name}.stl", ex.stl_linear,
                                                          ex.stl_angular_deg)
        step(f"STL {name}", t0)
    for name, part in parts.items():
        t0 = time.perf_counter()
        files[f"{name}.dxf"] = write_dxf(out_dir / f"{name}.dxf", part.profile, _dxf_circles(solution, name))
        step(f"DXF {name}", t0)
    t0 = time.perf_counter()
    files["profiles.csv"] = write_csv(out_dir / "profiles.csv", solution)
    step("CSV profiles", t0)
    t0 = time.perf_counter()
    report = cad_report(solution, parts, triangles, files, times)
    files["cad_report.json"] = _atomic(out_dir / "cad_report.json",
                                       lambda p: p.write_text(json.dumps(report, indent=2), encoding="utf-8"))
    step("CAD report", t0)
    return files


def cad_report(solution, parts: dict[str, Part], triangles: dict[str, int], files: dict[str, Path],
               times: dict[str, float]) -> dict:
    """The measured facts as a JSON-ready dict (what ``cad_report.json`` holds)."""
    ex = solution.design.export
    out = {"design": solution.design.name,
           "export": {"spline_tol_um": ex.spline_tol * 1e3, "stl_linear_mm": ex.stl_linear,
                      "stl_angular_deg": ex.stl_angular_deg},
           "parts": {}, "files": {}, "times_s": {k: round(v, 4) for k, v in times.items()}}
    for name, p in parts.items():
        rep = {k: v for k, v in p.profile.report.items() if k != "pieces_per_flank"}
        if "pieces_per_flank" in p.profile.report:
            rep["flank_pieces"] = p.profile.report["pieces_per_flank"]
        out["parts"][name] = {
            "volume_mm3": p.volume, "exact_volume_mm3": p.exact_volume,
            "volume_rel_error": p.volume / p.exact_volume - 1.0,
            "faces": p.report.get("faces"), "triangles": triangles.get(name),
            "times_s": {k[:-2]: round(v, 4) for k, v in p.report.items() if k.endswith("_s")},
            "profile": rep,
        }
    for key, path in files.items():
        out["files"][key] = {"bytes": path.stat().st_size}
    return out
