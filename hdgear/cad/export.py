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
``flexspline_deformed.stl``  the flexspline in the assembled state at θ = 0, ``assembly_deformed.3mf`` the three
                            parts with it (:mod:`hdgear.mesh.deformed_files`)
``*.dxf``                   R2010 DXF of the 2D outlines: LINE/ARC (``export.dxf = "arcs"``) or
                            LWPOLYLINE/SPLINE (``"splines"``), see :func:`write_dxf`; a relieved
                            flexspline's is its design section (no 2D wire cuts a relieved flank)
``profiles.csv``            exact profile points of all three outlines (see :func:`write_csv`)
``cad_report.json``         what was measured: fit deviation, poles, volumes, triangles, times
==========================  ================================================================
"""

from __future__ import annotations

import csv
import io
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
from ..dimensions import placements
from ..errors import KernelError, OutputError
from ..geometry.curves import Arc
from ..geometry.wave import wave_generator
from ..mesh.stl import drop_collapsed
from .parts import Part
from .profile import Profile

__all__ = ["export_all", "write_step", "write_assembly_step", "write_stl", "write_dxf", "dxf_outline",
           "exact_curves", "write_csv", "placements", "COLOURS"]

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


def write_assembly_step(parts: dict[str, Part], solution, path: Path, name: str = "harmonic_drive",
                        part_files: dict[str, Path] | None = None) -> Path:
    """The three parts in place as an assembly of named, coloured components.

    With ``part_files`` (name → the part's STEP file, as :func:`write_step` wrote it) the assembly is
    composed from those files' translations (:mod:`.step_assembly`) instead of translating the parts
    again; without, or if a file is not in the expected form, OCC translates the assembly itself.
    """
    where = placements(solution)
    if part_files is not None:
        from .step_assembly import StepFormatError, compose_assembly
        try:
            return _atomic(path, lambda tmp: compose_assembly({k: part_files[k] for k in parts}, where, tmp, name))
        except StepFormatError as err:
            from ..progress import logger
            logger.warning("assembly.step translated again: a part file is not in the expected form (%s)", err)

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

    Most faces of these parts are planes or ruled along Z (prisms of the profiles), so a
    triangulation between the edges' discretisations is within the chord tolerance of the
    surface: for them the mesher's extra surface-deflection control is switched off (a fifth
    fewer triangles and ~10 % faster, the same volume). A relieved flexspline's flanks are not
    ruled along Z: they are ruled only between relief sections, and twist between them. Split at
    the sections (:class:`~hdgear.cad.rim.RelievedRim`) but meshed without the control, the
    triangles that cross a strip diagonally left its STL up to 6 µm from the relief law on the
    coarse test design (2 µm chords); with it, 1.8 µm. So the control is on for a part with
    relieved faces, its interior angle criterion off (below).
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
    relieved = "relieved" in part.report
    params.ControlSurfaceDeflection = relieved
    if relieved:
        # the interior angular criterion cannot be met across the kinks inside a relieved flank face (a
        # polygon surface is C0 at every knot): left on, it refined one 274-tooth cup to 3.2 million
        # triangles (a 16-minute build); off, 0.74 million. The chord deflection still bounds every triangle
        params.AngleInterior = math.pi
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
    """Binary STL of a part; returns the path and the triangle count the file holds.

    The triangles that float32 collapses to no area are left out (:func:`hdgear.mesh.stl.drop_collapsed`).
    """
    n = mesh(part, linear, angular_deg)
    dropped = 0

    def write(tmp: Path) -> None:
        nonlocal dropped
        w = StlAPI_Writer()
        w.ASCIIMode = False
        if not w.Write(part.shape, str(tmp)):
            raise OutputError(f"OCC's STL writer failed on {tmp}")
        data, dropped = drop_collapsed(tmp.read_bytes())
        if dropped:
            tmp.write_bytes(data)
    return _atomic(path, write), n - dropped


# ---------------------------------------------------------------------------- DXF
def _dxf_profile(msp, profile: Profile, layer: str) -> None:
    """``dxf = "splines"``: the profile in order of travel: runs of lines and arcs as LWPOLYLINEs (bulges
    carry the arcs, either sense), fitted B-splines as SPLINEs; each entity starts where the previous one ends."""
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
        if piece.kind == "ellipse":                 # DXF ellipses run counter-clockwise, as arcs do
            a, b = piece.axes
            t0, t1 = piece.param(piece.start), piece.param(piece.end)
            if not piece.ccw:
                t0, t1 = t1, t0
            major, ratio = ((a, 0.0, 0.0), b / a) if a >= b else ((0.0, b, 0.0), a / b)
            shift = 0.0 if a >= b else -0.5 * math.pi      # the parameter is measured from the major axis
            msp.add_ellipse((*map(float, piece.center), 0.0), major_axis=major, ratio=ratio,
                            start_param=t0 + shift, end_param=t1 + shift, dxfattribs=attribs)
            continue
        fc = piece
        msp.add_open_spline([tuple(p) for p in fc.poles], degree=fc.degree, knots=list(fc.knots),
                            dxfattribs=attribs)
    flush()


def _bulge(piece) -> float:
    """DXF bulge of a polyline segment: tan(sweep/4), positive counter-clockwise; 0 for a line."""
    return 0.0 if piece.kind == "line" else math.tan(piece.sweep / 4.0)


def exact_curves(solution, name: str) -> list:
    """The exact smooth curves a part's fitted B-spline pieces copy (:class:`hdgear.cad.biarc.ExactCurve`).

    Circular spline: every non-radial piece of the right flank of tooth space 0,
    in the gear frame (the profile's other flank pieces are its mirror images and
    rotations, matched by :func:`_exact_copy`); wave generator: the first quarter of
    its part's contour (the plug or the cam; the other three are its mirror images);
    flexspline: none (its pieces are exact arcs).
    """
    from ..geometry.outline import mirror_s2
    from ..geometry.wave import wave_generator
    from .biarc import ExactCurve
    out = []
    if name == "circular_spline":
        flank = solution.flank
        for piece in flank.pieces:
            if piece.kind == "radial":
                continue
            label = piece.label

            def evaluate(t, piece=piece):
                X, T = flank.evaluate_piece(piece, t)
                return mirror_s2(X), mirror_s2(T)
            out.append(ExactCurve(label, evaluate, piece.t0, piece.t1))
    elif name == "wave_generator":
        wg = wave_generator(solution.design)
        # the contour is symmetric about both axes: quarter 0 is the exact curve of all four
        out.append(ExactCurve(wg.contour_label, wg.contour, 0.0, math.pi / 2))
    return out


def _orthogonal_maps(S: np.ndarray, P: np.ndarray) -> list[np.ndarray]:
    """The rotation and the mirror (about lines through the origin) that take S to P (|S| = |P|)."""
    a = math.atan2(S[0] * P[1] - S[1] * P[0], S @ P)
    rot = np.array([[math.cos(a), -math.sin(a)], [math.sin(a), math.cos(a)]])
    phi = math.atan2(S[1], S[0]) + math.atan2(P[1], P[0])      # twice the mirror line's angle
    mir = np.array([[math.cos(phi), math.sin(phi)], [math.sin(phi), -math.cos(phi)]])
    return [rot, mir]


def _exact_copy(piece, fits: list) -> tuple:
    """Which exact curve a fitted B-spline piece copies, and how: (fit, R, reversed).

    ``fits``: (ExactCurve, BiarcFit) pairs. The piece is matched by label, end points
    (1e-7 mm) and start tangent (the B-spline's end tangents are the exact ones)
    under a rotation or a mirror about the axis, run forward or reversed.
    """
    tp = piece.start_tangent()
    for curve, fit in fits:
        if curve.label != piece.label:
            continue
        S0, S1 = fit.arcs[0].start, fit.arcs[-1].end
        for reverse in (False, True):
            src, other, ts = (S1, S0, -fit.arcs[-1].end_tangent) if reverse else (S0, S1, fit.arcs[0].tangent)
            for R in _orthogonal_maps(src, piece.start):
                q = R @ ts
                if (math.hypot(*(R @ src - piece.start)) <= 1e-7 and math.hypot(*(R @ other - piece.end)) <= 1e-7
                        and abs(q[0] * tp[1] - q[1] * tp[0]) <= 1e-6 and q @ tp > 0):
                    return fit, R, reverse
    raise KernelError(f"DXF arcs: no exact curve found for the fitted piece {piece.label!r} "
                      f"(tooth {piece.tooth}); write dxf = \"splines\"")


def _chain_arrays(fit) -> tuple:
    """A fitted chain as arrays: starts, ends, centres (NaN for lines) (m, 2), radii, ccw (m,)."""
    arcs = fit.arcs
    S = np.array([a.start for a in arcs])
    E = np.array([a.end for a in arcs])
    line = np.array([a.is_line for a in arcs])
    C = np.array([np.full(2, np.nan) if a.is_line else a.center for a in arcs])
    r = np.array([a.radius for a in arcs])
    ccw = np.array([a.ccw for a in arcs])
    return S, E, C, r, ccw, line


def _chain_entities(arrays, R, reverse: bool, start, end) -> list[tuple]:
    """LINE/ARC entities of a chain moved by R (reversed if asked) onto a piece from ``start`` to ``end``.

    The first entity starts at ``start`` and the last ends at ``end`` bit for bit (the
    piece's own junctions, which its neighbours share), so the chain closes where the
    profile does.
    """
    S, E, C, r, ccw, line = arrays
    S, E, C = S @ R.T, E @ R.T, C @ R.T
    if np.linalg.det(R) < 0:
        ccw = ~ccw
    if reverse:
        S, E, C, r, ccw, line = E[::-1], S[::-1], C[::-1], r[::-1], ~ccw[::-1], line[::-1]
    S[0], E[-1] = start, end
    a0 = np.degrees(np.arctan2(S[:, 1] - C[:, 1], S[:, 0] - C[:, 0]))
    a1 = np.degrees(np.arctan2(E[:, 1] - C[:, 1], E[:, 0] - C[:, 0]))
    out = []
    for i in range(len(S)):
        if line[i]:
            out.append(("LINE", (float(S[i, 0]), float(S[i, 1])), (float(E[i, 0]), float(E[i, 1]))))
        else:
            angles = (float(a0[i]), float(a1[i])) if ccw[i] else (float(a1[i]), float(a0[i]))
            out.append(("ARC", (float(C[i, 0]), float(C[i, 1])), float(r[i]), *angles))
    return out


def _arc_entity(center, radius, start, end, ccw) -> tuple:
    """("ARC", centre, radius, start°, end°) of an exact arc: DXF arcs run counter-clockwise, so an arc the
    path runs clockwise is written from its end to its start."""
    a0 = math.degrees(math.atan2(start[1] - center[1], start[0] - center[0]))
    a1 = math.degrees(math.atan2(end[1] - center[1], end[0] - center[0]))
    return ("ARC", (float(center[0]), float(center[1])), float(radius), *((a0, a1) if ccw else (a1, a0)))


def dxf_outline(profile: Profile, mode: str = "arcs", exact: list | None = None,
                tol: float | None = None) -> tuple[list[tuple], dict]:
    """The PROFILE entities of a DXF, in order of travel, and what was measured making them.

    ``mode = "arcs"``: lines → LINE, exact arcs → ARC, and every fitted B-spline piece
    replaced by biarcs (:mod:`hdgear.cad.biarc`) of the exact curve it copies
    (``exact``, see :func:`exact_curves`), within ``tol`` mm (default
    ``TOLERANCES.spline_fit``, 0.5 µm): LINE and ARC entities only. Each exact
    curve is fitted once and its chain moved (rotated, mirrored, reversed) onto
    every piece that copies it. ``mode = "splines"``: the profile's own entities
    (LWPOLYLINE with bulges, SPLINE), as :func:`_dxf_profile` writes them.

    The report: ``mode``, ``entities`` (PROFILE entities per type), and for
    ``"arcs"`` the deviation from the exact curves measured both ways on exact
    check points (``exact_to_dxf_um``, ``dxf_to_exact_um``, their maximum
    ``max_deviation_um``), the largest tangent angle at the biarc joints, the
    smallest and largest radius, the shortest entity, and one row per fitted curve.

    Returns (entities, report). An entity is ``("LINE", start, end)``,
    ``("ARC", centre, radius, start°, end°)`` (counter-clockwise, as DXF has it),
    or ``("SPLINES",)`` standing for the whole ``"splines"`` outline.

    Raises
    ------
    KernelError
        A fitted piece with no exact curve, or biarcs that miss ``tol``.
    ValueError
        An unknown mode.
    """
    if mode == "splines":
        curves = ("bspline", "ellipse")
        n_spline = sum(p.kind == "bspline" for p in profile.pieces)
        n_ellipse = sum(p.kind == "ellipse" for p in profile.pieces)
        runs = 1 if n_spline + n_ellipse == 0 else sum(
            1 for k, p in enumerate(profile.pieces)
            if p.kind not in curves and (k == 0 or profile.pieces[k - 1].kind in curves))
        counts = {k: n for k, n in (("LWPOLYLINE", runs), ("SPLINE", n_spline), ("ELLIPSE", n_ellipse)) if n}
        return [("SPLINES",)], {"mode": "splines", "entities": counts,
                                "max_deviation_um": float(profile.report.get("max_deviation_um", 0.0))}
    if mode != "arcs":
        raise ValueError(f"export.dxf must be 'arcs' or 'splines', not {mode!r}")
    if tol is None:
        from ..tolerances import TOLERANCES
        tol = TOLERANCES.spline_fit
    need = {p.label for p in profile.pieces if p.kind in ("bspline", "ellipse")}
    fits = [(c, c.fit(tol)) for c in (exact or []) if c.label in need]
    arrays = {id(f): _chain_arrays(f) for _, f in fits}
    entities: list[tuple] = []
    for piece in profile.pieces:
        if piece.kind == "line":
            entities.append(("LINE", tuple(map(float, piece.start)), tuple(map(float, piece.end))))
        elif piece.kind == "arc":
            entities.append(_arc_entity(piece.center, piece.radius, piece.start, piece.end, piece.ccw))
        else:
            fit, R, reverse = _exact_copy(piece, fits)
            entities.extend(_chain_entities(arrays[id(fit)], R, reverse, piece.start, piece.end))
    radii = [e[2] for e in entities if e[0] == "ARC"]
    lengths = [math.dist(e[1], e[2]) if e[0] == "LINE" else e[2] * math.radians((e[4] - e[3]) % 360.0)
               for e in entities]
    rows = [{"label": c.label, "t0": c.t0, "t1": c.t1, "arcs": len(f.arcs) - f.lines, "lines": int(f.lines),
             "deviation_um": f.deviation * 1e3, "exact_to_dxf_um": f.exact_to_chain * 1e3,
             "dxf_to_exact_um": f.chain_to_exact * 1e3, "check_points": f.samples} for c, f in fits]
    report = {
        "mode": "arcs",
        "entities": {"LINE": sum(e[0] == "LINE" for e in entities), "ARC": len(radii)},
        "max_deviation_um": max((r["deviation_um"] for r in rows), default=0.0),
        "exact_to_dxf_um": max((r["exact_to_dxf_um"] for r in rows), default=0.0),
        "dxf_to_exact_um": max((r["dxf_to_exact_um"] for r in rows), default=0.0),
        "tol_um": tol * 1e3,
        "max_inner_kink_rad": max((f.kink for _, f in fits), default=0.0),
        "min_radius_mm": min(radii, default=None),
        "max_radius_mm": max(radii, default=None),
        "min_entity_length_mm": min(lengths, default=None),
        "fitted_curves": rows,
    }
    return entities, report


def write_dxf(path: Path, profile: Profile, circles: list[tuple[tuple[float, float], float, str]],
              mode: str = "arcs", exact: list | None = None, tol: float | None = None,
              outline: tuple[list[tuple], dict] | None = None) -> Path:
    """A profile as one closed chain on layer ``PROFILE``, plus circles (R2010, mm, $INSUNITS = 4).

    ``mode = "arcs"`` (``export.dxf``'s default): LINE and ARC entities only, one per
    exact line or arc of the profile, and tangent-continuous biarcs within ``tol``
    of the exact curve for every fitted flank or plug piece (see :func:`dxf_outline`;
    ``exact`` from :func:`exact_curves`, or a precomputed ``outline``). Entities
    follow the profile's order of travel and each one starts where the previous one
    ends, except that an ARC is counter-clockwise by definition: an arc the path
    runs clockwise is stored from its end to its start (plain arcs, extrusion +Z;
    no mirrored coordinate systems, which many CAM readers misplace).

    ``mode = "splines"``: lines and arcs are polylines with bulges (exact arcs, in the
    sense of travel; an all-arc profile such as the flexspline's is one closed
    polyline); splines are the same fitted B-splines as in the STEP (control points,
    knots, degree), so the DXF deviates from the exact profile by the measured fit
    deviation; consecutive entities run head to tail.

    ``circles``: (centre, radius, layer) for the outer rim, bores and bolt holes.
    """
    import ezdxf
    from ezdxf import units
    entities, _ = dxf_outline(profile, mode, exact, tol) if outline is None else outline

    def write(tmp: Path) -> None:
        doc = ezdxf.new("R2010", setup=False)
        doc.units = units.MM
        doc.header["$MEASUREMENT"] = 1
        for layer, colour in (("PROFILE", 1), ("OUTER", 3), ("HOLES", 5)):
            doc.layers.add(layer, color=colour)
        for layer in sorted({c[2] for c in circles} - {"PROFILE", "OUTER", "HOLES"}):   # a carrier's ROLLERS
            doc.layers.add(layer, color=4)
        msp = doc.modelspace()
        attribs = {"layer": "PROFILE"}
        for e in entities:
            if e[0] == "SPLINES":
                _dxf_profile(msp, profile, "PROFILE")
            elif e[0] == "LINE":
                msp.add_line(e[1], e[2], dxfattribs=attribs)
            else:
                msp.add_arc(e[1], e[2], e[3], e[4], dxfattribs=attribs)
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
        wg = wave_generator(solution.design)
        for c, r_out, r_in in wg.bodies():      # each further solid (a roller): its outline and its bore
            out += [(tuple(map(float, c)), r_out, wg.body_label.upper() + "S"),
                    (tuple(map(float, c)), r_in, "HOLES")]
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
    generator's contour is its part's exact contour (the plug, or the cam's ellipse).
    A segment's last point is the next one's first (listed once, with the earlier segment).
    """
    from ..geometry.wave import wave_generator

    def blocks():
        for outline in (solution.circular_spline_outline(per_mm), solution.flexspline_outline()):
            for k, seg in enumerate(outline.segments):
                yield (outline.name, k, seg.tooth, seg.label), seg.polyline(max_chord)[:-1]   # samples: their nodes
        d = solution.design
        wg = wave_generator(d)
        pieces = wg.part_curves()
        if pieces is not None:                      # exact curves, then each further solid's outline
            for k, piece in enumerate(pieces):
                yield ("wave_generator", k, piece.tooth, piece.label), piece.polyline(max_chord)[:-1]
            for j, (c, r_out, _) in enumerate(wg.bodies()):
                start = c + np.array([r_out, 0.0])
                circle = Arc(c, r_out, start, start, True)
                yield ("wave_generator", len(pieces) + j, j, wg.body_label), circle.polyline(max_chord)[:-1]
            return
        n = int(math.ceil(2 * math.pi * d.derived.a / max_chord))
        t = np.linspace(0.0, 2.0 * np.pi, n, endpoint=False)
        yield ("wave_generator", 0, -1, wg.contour_label), wg.contour(t)[0]

    def write(tmp: Path) -> None:
        # A segment's rows share their first four fields: those are quoted once by the csv module (as
        # a row-by-row csv.writer would), and the coordinates of the whole segment are formatted by one
        # %-operation ("%.9f" is f"{x:.9f}"): the same file, byte for byte, in a third of the time.
        head = io.StringIO()
        w = csv.writer(head)
        with open(tmp, "w", newline="", encoding="utf-8") as fh:
            w.writerow(["part", "segment", "tooth", "label", "x_mm", "y_mm"])
            fh.write(head.getvalue())
            for fields, pts in blocks():
                head.seek(0)
                head.truncate()
                w.writerow(fields)
                row = head.getvalue()[:-len(w.dialect.lineterminator)].replace("%", "%%") + ",%.9f,%.9f"
                fh.write((row + w.dialect.lineterminator) * len(pts) % tuple(np.asarray(pts, float).ravel()))
    return _atomic(path, write)


# ---------------------------------------------------------------------- all files
def export_all(solution, out_dir: Path, progress: Progress = None, check_angles: int | None = None) -> dict[str, Path]:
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
    check_angles : int, optional
        Also intersect the parts' own tessellations, the flexspline deformed, at this many
        wave-generator angles (:mod:`hdgear.mesh.parts_check`); the result goes into
        ``cad_report.json`` as ``"parts_check"``. None skips it (``--no-3d``).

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
    total = 3 + 4 + 3 + 1 + 3 + 1 + 1 + (check_angles is not None)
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
    files["assembly.step"] = write_assembly_step(parts, solution, out_dir / "assembly.step",
                                                 part_files={k: files[f"{k}.step"] for k in parts})
    step("STEP assembly", t0)
    triangles = {}
    for name, part in parts.items():
        t0 = time.perf_counter()
        files[f"{name}.stl"], triangles[name] = write_stl(part, out_dir / f"{name}.stl", ex.stl_linear,
                                                          ex.stl_angular_deg)
        step(f"STL {name}", t0)
    t0 = time.perf_counter()
    from .tessellate import triangulation
    meshes = {k: triangulation(p.shape, k) for k, p in parts.items()}
    checked = job = None
    if check_angles is not None:
        # the parts' 3D check in child processes (its angles shared among them) while this one writes the
        # deformed state, the DXF and the CSV
        from ..mesh.parts_check import PartsCheckJob
        t_check = time.perf_counter()
        job = PartsCheckJob(solution, meshes, placements(solution), check_angles, children=parts_check_children())
    try:
        files.update(_deformed_files(solution, meshes, out_dir))
        step("deformed state", t0)
        dxf = {}
        for name, part in parts.items():
            t0 = time.perf_counter()
            outline = dxf_outline(part.profile, ex.dxf, exact_curves(solution, name), ex.spline_tol)
            files[f"{name}.dxf"] = write_dxf(out_dir / f"{name}.dxf", part.profile, _dxf_circles(solution, name),
                                             outline=outline)
            dxf[name] = outline[1]
            step(f"DXF {name}", t0)
        t0 = time.perf_counter()
        files["profiles.csv"] = write_csv(out_dir / "profiles.csv", solution)
        step("CSV profiles", t0)
        if job is not None:
            t0 = time.perf_counter()
            checked = job.result().to_json()
            step("3D check of the parts", t0)
            times["3D check of the parts (from its start)"] = time.perf_counter() - t_check
    finally:
        if job is not None:
            job.close()
    t0 = time.perf_counter()
    report = cad_report(solution, parts, triangles, files, times, dxf)
    if checked is not None:
        report["parts_check"] = checked
    files["cad_report.json"] = _atomic(out_dir / "cad_report.json",
                                       lambda p: p.write_text(json.dumps(report, indent=2), encoding="utf-8"))
    step("CAD report", t0)
    return files


def parts_check_children() -> int:
    """Child processes for the parts' 3D check in a build: one per core, at most 4. On two cores the
    check's two halves share the cores with this process's deformed state, DXF and CSV at first, then
    have them to themselves."""
    from ..child import MAX_WORKERS, usable_cores
    return usable_cores(MAX_WORKERS)


def _deformed_files(solution, meshes: dict, out_dir: Path) -> dict[str, Path]:
    """``flexspline_deformed.stl`` and ``assembly_deformed.3mf`` (:mod:`hdgear.mesh.deformed_files`), from the
    triangulations the STLs were written from."""
    from ..mesh.deformed_files import write_deformed_files
    return write_deformed_files(solution, meshes, placements(solution), out_dir)


def cad_report(solution, parts: dict[str, Part], triangles: dict[str, int], files: dict[str, Path],
               times: dict[str, float], dxf: dict[str, dict] | None = None) -> dict:
    """The measured facts as a JSON-ready dict (what ``cad_report.json`` holds).

    ``dxf``: per part, the report of :func:`dxf_outline` (mode, PROFILE entity counts
    per type, deviation from the exact profile measured both ways), under each
    part's ``"dxf"``.
    """
    ex = solution.design.export
    out = {"design": solution.design.name,
           "export": {"spline_tol_um": ex.spline_tol * 1e3, "stl_linear_mm": ex.stl_linear,
                      "stl_angular_deg": ex.stl_angular_deg, "dxf": ex.dxf},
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
        if dxf and name in dxf:
            out["parts"][name]["dxf"] = dxf[name]
        if "relieved" in p.report:
            rel = dict(p.report["relieved"])
            rel["dxf"] = ("the design section's profile (unrelieved): the relieved flanks change along the "
                          "axis, so a 2D wire (EDM) cannot cut them; the STEP and STL carry the relief")
            out["parts"][name]["relief"] = rel
    for key, path in files.items():
        out["files"][key] = {"bytes": path.stat().st_size}
    return out
