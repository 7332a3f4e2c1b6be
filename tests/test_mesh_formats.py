"""3MF and GLB of each part and of the assembly: re-read with trimesh and the stdlib's XML and zip readers.

One coarse design is exported once (``export_all`` into a temporary folder) and
``write_mesh_formats`` writes its 3MF and GLB files from the STLs. Every file is
loaded back and compared with the STL it came from, the exact volumes in
``cad_report.json`` and the STEP assembly's placement (read with OCC's XCAF reader).
"""

from __future__ import annotations

import json
import math
import time
import xml.etree.ElementTree as ET
import zipfile

import numpy as np
import pytest

from hdgear.design import default_design
from hdgear.errors import KernelError, OutputError
from hdgear.solution import solve
from conftest import COARSE

pytest.importorskip("OCP")
trimesh = pytest.importorskip("trimesh")

PARTS = ("flexspline", "circular_spline", "wave_generator")
NS = "{http://schemas.microsoft.com/3dmanufacturing/core/2015/02}"
#: placements that move and turn every part but the flexspline (the coarse design's own are all zero)
MOVED = {"flexspline": (0.0, 0.0, 0.0, 0.0), "circular_spline": (1.5, -2.0, 3.0, 0.3),
         "wave_generator": (0.0, 0.0, -4.0, math.pi / 7)}


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    from hdgear.cad.export import export_all, placements
    from hdgear.mesh.formats import write_mesh_formats
    sol = solve(default_design().with_changes(**COARSE))
    out = tmp_path_factory.mktemp("coarse")
    files = export_all(sol, out)
    stl = {p: files[f"{p}.stl"] for p in PARTS}
    t0 = time.perf_counter()
    new = write_mesh_formats(stl, placements(sol), out)
    seconds = time.perf_counter() - t0
    report = json.loads((out / "cad_report.json").read_text())
    return sol, out, stl, new, report, seconds


@pytest.fixture(scope="module")
def stl_meshes(built):
    _, _, stl, _, _, _ = built
    return {p: trimesh.load_mesh(stl[p]) for p in PARTS}


def model_xml(path):
    with zipfile.ZipFile(path) as z:
        assert "3D/3dmodel.model" in z.namelist() and "[Content_Types].xml" in z.namelist()
        return ET.fromstring(z.read("3D/3dmodel.model"))


def glb_json(path) -> dict:
    data = path.read_bytes()
    assert data[:4] == b"glTF" and int.from_bytes(data[4:8], "little") == 2
    assert int.from_bytes(data[8:12], "little") == len(data)
    return json.loads(data[20:20 + int.from_bytes(data[12:16], "little")])


def placed(scene: trimesh.Scene) -> dict:
    """node name → (its mesh with the scene graph's transform applied, the transform)."""
    out = {}
    for node in scene.graph.nodes_geometry:
        matrix, geom = scene.graph[node]
        out[node] = (scene.geometry[geom].copy().apply_transform(matrix), matrix)
    return out


@pytest.fixture(scope="module")
def step_assembly(built):
    """Component name → its placed box (x0, y0, z0, x1, y1, z1), mm, from ``assembly.step``
    (read once, with OCC's XCAF reader)."""
    from OCP.STEPCAFControl import STEPCAFControl_Reader
    from OCP.TCollection import TCollection_ExtendedString
    from OCP.TDataStd import TDataStd_Name
    from OCP.TDF import TDF_LabelSequence
    from OCP.TDocStd import TDocStd_Document
    from OCP.XCAFApp import XCAFApp_Application
    from OCP.XCAFDoc import XCAFDoc_DocumentTool

    def name(label):
        attr = TDataStd_Name()
        return attr.Get().ToExtString() if label.FindAttribute(TDataStd_Name.GetID_s(), attr) else None

    _, out, _, _, _, _ = built
    doc = TDocStd_Document(TCollection_ExtendedString("XmlXCAF"))
    XCAFApp_Application.GetApplication_s().InitDocument(doc)
    reader = STEPCAFControl_Reader()
    reader.SetNameMode(True)
    assert int(reader.ReadFile(str(out / "assembly.step"))) == 1 and reader.Transfer(doc)
    tool = XCAFDoc_DocumentTool.ShapeTool_s(doc.Main())
    roots = TDF_LabelSequence()
    tool.GetFreeShapes(roots)
    assert roots.Length() == 1 and name(roots.Value(1)) == "harmonic_drive"
    comps = TDF_LabelSequence()
    tool.GetComponents_s(roots.Value(1), comps, False)
    return {name(comps.Value(i)): occ_box(tool.GetShape_s(comps.Value(i))) for i in range(1, comps.Length() + 1)}


def occ_box(shape) -> np.ndarray:
    """Tight axis-aligned box (x0, y0, z0, x1, y1, z1) of a shape, mm."""
    from OCP.Bnd import Bnd_Box
    from OCP.BRepBndLib import BRepBndLib
    box = Bnd_Box()
    BRepBndLib.AddOptimal_s(shape, box, False, False)
    return np.array(box.Get())


def mesh_box(mesh, scale: float = 1.0) -> np.ndarray:
    return (mesh.bounds / scale).reshape(-1)


# ------------------------------------------------------------------------ files
def test_every_file_is_written_with_nothing_left_behind(built):
    _, out, _, new, _, seconds = built
    expected = {f"{p}.{ext}" for p in (*PARTS, "assembly") for ext in ("3mf", "glb")}
    assert set(new) == expected
    for name, path in new.items():
        assert path == out / name and path.is_file() and path.stat().st_size > 0, name
    assert not [p for p in out.iterdir() if p.name.startswith(".")], "temporary file left behind"
    assert seconds < 30


def test_colours_are_the_step_colours():
    from hdgear.cad.export import COLOURS as STEP_COLOURS
    from hdgear.mesh.formats import COLOURS
    assert COLOURS == STEP_COLOURS


# -------------------------------------------------------------------------- 3MF
def test_3mf_states_millimetres_and_names_each_part(built):
    _, out, _, _, report, _ = built
    for part in PARTS:
        root = model_xml(out / f"{part}.3mf")
        assert root.tag == f"{NS}model" and root.get("unit") == "millimeter", part
        objects = root.findall(f"{NS}resources/{NS}object")
        assert [o.get("name") for o in objects] == [part]
        triangles = objects[0].findall(f"{NS}mesh/{NS}triangles/{NS}triangle")
        assert len(triangles) == report["parts"][part]["triangles"], part
        items = root.findall(f"{NS}build/{NS}item")
        assert len(items) == 1 and items[0].get("objectid") == objects[0].get("id")
        title = [m.text for m in root.findall(f"{NS}metadata") if m.get("name") == "Title"]
        assert title == [part]


def test_3mf_parts_are_the_stls_watertight_with_the_exact_volume(built, stl_meshes):
    _, out, _, _, report, _ = built
    for part in PARTS:
        scene = trimesh.load(out / f"{part}.3mf")
        assert scene.metadata["units"] == "millimeter"
        assert list(scene.geometry) == [part] and list(scene.graph.nodes_geometry) == [part]
        mesh, matrix = placed(scene)[part]
        assert np.allclose(matrix, np.eye(4))
        stl = stl_meshes[part]
        assert mesh.is_watertight and mesh.is_volume, part
        assert len(mesh.faces) == len(stl.faces) == report["parts"][part]["triangles"]
        assert np.allclose(mesh.bounds, stl.bounds, rtol=0, atol=1e-9)        # the same vertices, mm
        assert mesh.volume == pytest.approx(stl.volume, rel=1e-9), part
        assert mesh.volume == pytest.approx(report["parts"][part]["exact_volume_mm3"], rel=1e-3), part
        assert mesh.volume == pytest.approx(report["parts"][part]["volume_mm3"], rel=1e-3), part


def test_3mf_assembly_is_one_object_of_the_three_named_parts_in_place(built, stl_meshes, step_assembly):
    sol, out, _, _, report, _ = built
    from hdgear.cad.export import placements
    from hdgear.mesh.formats import placement_matrix
    root = model_xml(out / "assembly.3mf")
    assert root.get("unit") == "millimeter"
    objects = {o.get("id"): o for o in root.findall(f"{NS}resources/{NS}object")}
    names = {o.get("name"): i for i, o in objects.items()}
    assert set(names) == {*PARTS, "harmonic_drive"}
    items = root.findall(f"{NS}build/{NS}item")
    assert [i.get("objectid") for i in items] == [names["harmonic_drive"]]
    comps = objects[names["harmonic_drive"]].findall(f"{NS}components/{NS}component")
    where = placements(sol)
    assert sorted(objects[c.get("objectid")].get("name") for c in comps) == sorted(PARTS)
    for c in comps:
        part = objects[c.get("objectid")].get("name")
        matrix = np.eye(4)
        matrix[:3, :4] = np.array(c.get("transform").split(), float).reshape(4, 3).T
        assert np.allclose(matrix, placement_matrix(where[part]), atol=1e-12), part

    scene = trimesh.load(out / "assembly.3mf")
    step = step_assembly
    parts = placed(scene)
    assert set(parts) == set(PARTS) == set(step)
    for part, (mesh, _) in parts.items():
        assert mesh.is_watertight, part
        assert mesh.volume == pytest.approx(stl_meshes[part].volume, rel=1e-9)
        assert mesh.volume == pytest.approx(report["parts"][part]["exact_volume_mm3"], rel=1e-3)
        # the mesh lies within the 2 µm chord of the exact surface: boxes agree to 10 µm
        assert np.allclose(mesh_box(mesh), step[part], atol=0.01), (part, mesh_box(mesh), step[part])


# -------------------------------------------------------------------------- GLB
def test_glb_parts_are_in_metres_named_and_coloured(built, stl_meshes):
    _, out, _, _, report, _ = built
    from hdgear.mesh.formats import COLOURS, GLB_SCALE
    assert GLB_SCALE == 1e-3
    for part in PARTS:
        tree = glb_json(out / f"{part}.glb")
        assert tree["asset"]["version"] == "2.0" and tree["asset"]["generator"].startswith("hdgear")
        assert tree["scenes"][0]["extras"]["units"] == "meters"
        assert [n["name"] for n in tree["nodes"]] == [part] and [m["name"] for m in tree["meshes"]] == [part]
        assert tree["materials"][0]["name"] == part
        assert tree["materials"][0]["pbrMetallicRoughness"]["baseColorFactor"] == [*COLOURS[part], 1.0]
        assert "NORMAL" not in tree["meshes"][0]["primitives"][0]["attributes"]

        scene = trimesh.load(out / f"{part}.glb")
        assert list(scene.graph.nodes_geometry) == [part]
        mesh, matrix = placed(scene)[part]
        assert np.allclose(matrix, np.eye(4))
        stl = stl_meshes[part]
        assert mesh.is_watertight and mesh.is_volume, part
        assert len(mesh.faces) == len(stl.faces)
        # metres: a ~60 mm part is ~0.06 m across; float32 keeps it to a nanometre
        assert mesh.extents.max() < 1.0
        assert np.allclose(mesh.bounds / GLB_SCALE, stl.bounds, rtol=0, atol=1e-5)
        assert mesh.volume == pytest.approx(stl.volume * GLB_SCALE ** 3, rel=1e-5), part
        assert mesh.volume / GLB_SCALE ** 3 == pytest.approx(report["parts"][part]["exact_volume_mm3"], rel=1e-3)


def test_glb_assembly_has_the_three_named_coloured_parts_in_place(built, stl_meshes, step_assembly):
    _, out, _, _, report, _ = built
    from hdgear.mesh.formats import COLOURS, GLB_SCALE
    tree = glb_json(out / "assembly.glb")
    nodes = tree["nodes"]
    roots = tree["scenes"][0]["nodes"]
    assert [nodes[i]["name"] for i in roots] == ["harmonic_drive"]
    children = {nodes[i]["name"]: nodes[i] for i in nodes[roots[0]]["children"]}
    assert sorted(children) == sorted(PARTS)
    for part, node in children.items():
        mesh = tree["meshes"][node["mesh"]]
        assert mesh["name"] == part
        mat = tree["materials"][mesh["primitives"][0]["material"]]
        assert mat["name"] == part and mat["pbrMetallicRoughness"]["baseColorFactor"] == [*COLOURS[part], 1.0]

    scene = trimesh.load(out / "assembly.glb")
    step = step_assembly
    parts = placed(scene)
    assert set(parts) == set(PARTS)
    for part, (mesh, _) in parts.items():
        assert mesh.is_watertight, part
        assert mesh.volume / GLB_SCALE ** 3 == pytest.approx(stl_meshes[part].volume, rel=1e-5)
        assert mesh.volume / GLB_SCALE ** 3 == pytest.approx(report["parts"][part]["exact_volume_mm3"], rel=1e-3)
        assert np.allclose(mesh_box(mesh, GLB_SCALE), step[part], atol=0.01), part


def occ_placement(place) -> np.ndarray:
    """4×4 matrix of the location the STEP assembly gives a component: translation × rotation about Z (OCC)."""
    from OCP.gp import gp_Ax1, gp_Dir, gp_Pnt, gp_Trsf, gp_Vec
    x, y, z, rot = place
    t, r = gp_Trsf(), gp_Trsf()
    t.SetTranslation(gp_Vec(x, y, z))
    r.SetRotation(gp_Ax1(gp_Pnt(0, 0, 0), gp_Dir(0, 0, 1)), rot)
    trsf = t.Multiplied(r)
    m = np.eye(4)
    m[:3, :4] = [[trsf.Value(i, j) for j in range(1, 5)] for i in range(1, 4)]
    return m


def test_placements_move_and_turn_the_parts_as_the_step_assembly_does(built, stl_meshes, tmp_path):
    """The coarse design's placements are all zero; these move and turn two parts about Z."""
    _, _, stl, _, _, _ = built
    from hdgear.mesh.formats import GLB_SCALE, write_mesh_formats
    new = write_mesh_formats(stl, MOVED, tmp_path)
    for name, scale, atol in (("assembly.3mf", 1.0, 1e-9), ("assembly.glb", GLB_SCALE, 1e-5)):
        parts = placed(trimesh.load(new[name]))
        for part in PARTS:
            want = trimesh.transform_points(stl_meshes[part].vertices, occ_placement(MOVED[part]))
            got = parts[part][0].vertices / scale
            assert np.allclose(got.min(axis=0), want.min(axis=0), rtol=0, atol=atol), (name, part)
            assert np.allclose(got.max(axis=0), want.max(axis=0), rtol=0, atol=atol), (name, part)
            assert parts[part][0].volume / scale ** 3 == pytest.approx(stl_meshes[part].volume, rel=1e-5)
    # the wave generator's long axis, turned by pi/7, no longer lies along X
    wg = placed(trimesh.load(new["assembly.3mf"]))["wave_generator"][0]
    assert wg.extents[0] < stl_meshes["wave_generator"].extents[0] - 0.1


# ------------------------------------------------------------------- failures
def test_a_trimesh_failure_is_a_kernel_error_and_leaves_no_file(built, tmp_path, monkeypatch):
    _, _, stl, _, _, _ = built
    import trimesh.exchange.threemf as threemf
    from hdgear.mesh.formats import write_mesh_formats

    def broken(*args, **kwargs):
        raise RuntimeError("simulated exporter failure")

    monkeypatch.setattr(threemf, "export_3MF", broken)
    with pytest.raises(KernelError, match="flexspline.*flexspline.3mf.*simulated exporter failure"):
        write_mesh_formats(stl, MOVED, tmp_path)
    assert list(tmp_path.iterdir()) == []


def test_an_open_mesh_is_refused(tmp_path):
    from hdgear.mesh.formats import write_mesh_formats
    box = trimesh.creation.box((1, 2, 3))
    open_box = trimesh.Trimesh(box.vertices, box.faces[:-1])
    path = tmp_path / "flexspline.stl"
    path.write_bytes(trimesh.exchange.stl.export_stl(open_box))
    out = tmp_path / "out"
    with pytest.raises(KernelError, match="flexspline: the mesh in flexspline.stl is not watertight"):
        write_mesh_formats({"flexspline": path}, {"flexspline": (0, 0, 0, 0)}, out)
    assert not out.exists() or list(out.iterdir()) == []


def test_unreadable_stl_and_missing_placement_are_kernel_errors(tmp_path):
    from hdgear.mesh.formats import write_mesh_formats
    bad = tmp_path / "wave_generator.stl"
    bad.write_bytes(b"not an stl")
    with pytest.raises(KernelError, match="wave_generator"):
        write_mesh_formats({"wave_generator": bad}, {"wave_generator": (0, 0, 0, 0)}, tmp_path / "o")
    with pytest.raises(KernelError, match="no assembly placement for wave_generator"):
        write_mesh_formats({"wave_generator": bad}, {}, tmp_path / "o")


def test_an_unwritable_folder_is_an_output_error(built, tmp_path):
    _, _, stl, _, _, _ = built
    from hdgear.mesh.formats import write_mesh_formats
    blocker = tmp_path / "file"
    blocker.write_text("x")
    with pytest.raises(OutputError):
        write_mesh_formats(stl, MOVED, blocker / "sub")


def test_3mf_zip_is_a_valid_package(built):
    _, out, _, _, _, _ = built
    with zipfile.ZipFile(out / "assembly.3mf") as z:
        assert z.testzip() is None
        rels = ET.fromstring(z.read("_rels/.rels"))
        targets = [r.get("Target") for r in rels]
        assert targets == ["/3D/3dmodel.model"]
        types = z.read("[Content_Types].xml").decode()
        assert "application/vnd.ms-package.3dmanufacturing-3dmodel+xml" in types


def test_the_same_build_gives_the_same_bytes(built, tmp_path):
    """3MF and GLB are reproducible: written again from the same STLs, every file is identical
    (trimesh alone gives random UUIDs and the current time in the 3MF zip)."""
    from hdgear.cad.export import placements
    from hdgear.mesh.formats import write_mesh_formats
    sol, out, stl, new, _, _ = built
    again = write_mesh_formats(stl, placements(sol), tmp_path)
    assert set(again) == set(new)
    for name in new:
        assert again[name].read_bytes() == new[name].read_bytes(), name
    uuids = []
    for name in new:
        if name.endswith(".3mf"):
            with zipfile.ZipFile(new[name]) as z:
                text = z.read("3D/3dmodel.model").decode()
                assert all(i.date_time == (1980, 1, 1, 0, 0, 0) for i in z.infolist())
            uuids += __import__("re").findall(r'UUID="([0-9a-f-]{36})"', text)
    assert uuids and len(uuids) == len(set(uuids)), "a UUID is used twice"
