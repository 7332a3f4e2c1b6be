"""assembly.step composed from the parts' STEP files equals the assembly OCC translates itself."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hdgear.design import default_design
from hdgear.solution import solve
from conftest import COARSE



@pytest.fixture(scope="module")
def parts(tmp_path_factory):
    from hdgear.cad.export import write_step
    from hdgear.cad.parts import circular_spline_solid, flexspline_solid, wave_generator_solid
    sol = solve(default_design().with_changes(**COARSE))
    folder = tmp_path_factory.mktemp("parts")
    built = {"flexspline": flexspline_solid(sol), "circular_spline": circular_spline_solid(sol),
             "wave_generator": wave_generator_solid(sol)}
    files = {k: write_step(p, folder / f"{k}.step") for k, p in built.items()}
    return sol, built, files, folder


def _read(path):
    """(root name, [(component name, placed box, colour, volume)]) of an assembly STEP, via OCC's XCAF reader."""
    from OCP.BRepCheck import BRepCheck_Analyzer
    from OCP.BRepGProp import BRepGProp
    from OCP.GProp import GProp_GProps
    from OCP.Quantity import Quantity_Color
    from OCP.STEPCAFControl import STEPCAFControl_Reader
    from OCP.TCollection import TCollection_ExtendedString
    from OCP.TDataStd import TDataStd_Name
    from OCP.TDF import TDF_LabelSequence
    from OCP.TDocStd import TDocStd_Document
    from OCP.XCAFApp import XCAFApp_Application
    from OCP.XCAFDoc import XCAFDoc_ColorTool, XCAFDoc_ColorType, XCAFDoc_DocumentTool
    from test_mesh_formats import occ_box

    def name(label):
        attr = TDataStd_Name()
        return attr.Get().ToExtString() if label.FindAttribute(TDataStd_Name.GetID_s(), attr) else None

    doc = TDocStd_Document(TCollection_ExtendedString("XmlXCAF"))
    XCAFApp_Application.GetApplication_s().InitDocument(doc)
    reader = STEPCAFControl_Reader()
    reader.SetNameMode(True)
    reader.SetColorMode(True)
    assert int(reader.ReadFile(str(path))) == 1 and reader.Transfer(doc)
    tool = XCAFDoc_DocumentTool.ShapeTool_s(doc.Main())
    colours = XCAFDoc_DocumentTool.ColorTool_s(doc.Main())
    roots = TDF_LabelSequence()
    tool.GetFreeShapes(roots)
    assert roots.Length() == 1
    comps = TDF_LabelSequence()
    tool.GetComponents_s(roots.Value(1), comps, False)
    out = []
    for i in range(1, comps.Length() + 1):
        label = comps.Value(i)
        shape = tool.GetShape_s(label)
        ref = label
        from OCP.TDF import TDF_Label
        target = TDF_Label()
        if tool.GetReferredShape_s(label, target):
            ref = target
        c = Quantity_Color()
        found = (XCAFDoc_ColorTool.GetColor_s(ref, XCAFDoc_ColorType.XCAFDoc_ColorSurf, c)
                 or colours.GetColor(tool.GetShape_s(ref), XCAFDoc_ColorType.XCAFDoc_ColorSurf, c))
        props = GProp_GProps()
        BRepGProp.VolumeProperties_s(shape, props)
        assert BRepCheck_Analyzer(shape).IsValid()
        out.append((name(label), occ_box(shape), (c.Red(), c.Green(), c.Blue()) if found else None, props.Mass()))
    return name(roots.Value(1)), out


@pytest.mark.parametrize("turn", [pytest.param(0.0, marks=pytest.mark.full), 0.3])
def test_composed_assembly_reads_back_as_the_translated_one(parts, tmp_path, monkeypatch, turn):
    import hdgear.cad.export as E
    sol, built, files, _ = parts
    if turn:       # a placement with a turn and an offset on every axis, to hold the transformation's sense
        monkeypatch.setattr(E, "placements", lambda s: {"flexspline": (0.0, 0.0, 0.0, 0.0),
                                                        "circular_spline": (1.5, -2.0, 3.25, turn),
                                                        "wave_generator": (0.0, 0.5, -1.0, -2 * turn)})
    composed = E.write_assembly_step(built, sol, tmp_path / "composed.step", part_files=files)
    translated = E.write_assembly_step(built, sol, tmp_path / "translated.step")
    a_root, a = _read(composed)
    b_root, b = _read(translated)
    assert a_root == b_root == "harmonic_drive"
    assert [c[0] for c in a] == [c[0] for c in b] == list(built)
    for (name, box_a, col_a, vol_a), (_, box_b, col_b, vol_b) in zip(a, b):
        np.testing.assert_allclose(box_a, box_b, atol=1e-9, err_msg=name)
        assert col_a == pytest.approx(col_b, abs=1e-6) and col_a is not None, name
        assert vol_a == pytest.approx(vol_b, rel=1e-12), name
    # the same entities, give or take the numbering: the two files are within 1 % in size
    assert composed.stat().st_size == pytest.approx(translated.stat().st_size, rel=0.01)


@pytest.mark.full       # the fallback path: a second OCC translation of the coarse assembly
def test_a_part_file_in_another_form_falls_back_to_translating(parts, tmp_path):
    import hdgear.cad.export as E
    sol, built, files, folder = parts
    odd = dict(files)
    odd["wave_generator"] = folder / "not_step.step"
    odd["wave_generator"].write_text("ISO-10303-21;\nHEADER;\nENDSEC;\n")      # no DATA section
    out = E.write_assembly_step(built, sol, tmp_path / "assembly.step", part_files=odd)
    root, comps = _read(out)
    assert root == "harmonic_drive" and [c[0] for c in comps] == list(built)
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]


def test_step_reals_keep_their_digits():
    from hdgear.cad.step_assembly import _real
    for x in (0.0, 1.0, -2.5, 1e-300, 123456789.125, math.cos(0.3), -1e20):
        s = _real(x)
        assert "." in s and float(s) == x, (x, s)
