"""3MF and GLB of each part and of the assembly, made from the STL files hdgear already wrote.

The meshes are read back from the STLs (trimesh merges the facets' shared
corners), so every 3MF and GLB holds exactly the STL's triangles: the same
chord, the same volume, watertight. Nothing is re-meshed.

==========================  ================================================================
``flexspline.3mf`` …        one named object (the part's name), ``unit="millimeter"``, mm
``assembly.3mf``            one object ``harmonic_drive`` made of the three named parts as
                            components in place (a slicer keeps them together), mm
``flexspline.glb`` …        one named node and mesh, a PBR colour per part, **metres**
``assembly.glb``            node ``harmonic_drive`` with the three named, coloured parts as
                            children in place, **metres**
==========================  ================================================================

Units. 3MF states its unit; hdgear writes millimetres, as in the STL. glTF has
no unit field: the glTF 2.0 specification fixes the unit of length as the metre,
and viewers (Blender's importer, three.js, model-viewer, AR viewers) take it so.
The GLB vertices are therefore the STL's millimetres × 0.001 (:data:`GLB_SCALE`),
stored as float32 as glTF requires: a 50 mm part opens 50 mm wide, not 50 m,
and its volume in m³ is the STL's mm³ × 1e-9. The scene's ``extras`` say
``"units": "meters"`` for readers that look. No normals are written, so viewers
shade each facet flat (the spec's rule), which shows a CAD mesh truthfully.

Placements are plain numbers, ``part → (x, y, z, rotation about Z in rad)`` in mm,
the convention of :func:`hdgear.cad.export.placements`: the part is rotated about
the Z axis through its own origin, then moved by (x, y, z) — the STEP assembly's
location. (This package does not import the CAD package; the caller passes them.)

Each file is written through :func:`hdgear.fileio.atomic_write`: a failed write
leaves no partial file. A failure inside trimesh (reading an STL, making the
scene, exporting) raises :class:`~hdgear.errors.KernelError`.
"""

from __future__ import annotations

import math
import zipfile
from pathlib import Path

import numpy as np
import trimesh

from .. import __version__
from ..errors import HdgearError, KernelError
from ..fileio import atomic_write

__all__ = ["write_mesh_formats", "read_stl", "placement_matrix", "COLOURS", "GLB_SCALE", "ASSEMBLY"]

#: RGB of the parts, the same as the STEP files' (``hdgear.cad.export.COLOURS``; a test keeps them equal).
COLOURS = {"flexspline": (0.80, 0.55, 0.20), "circular_spline": (0.55, 0.60, 0.68),
           "wave_generator": (0.25, 0.45, 0.75)}
#: glTF length unit is the metre: vertex coordinates in the GLB are the STL's mm × GLB_SCALE.
GLB_SCALE = 1e-3
#: name of the assembly's object (3MF) and root node (GLB), as in ``assembly.step``.
ASSEMBLY = "harmonic_drive"
_GREY = (0.7, 0.7, 0.7)


def placement_matrix(place) -> np.ndarray:
    """4×4 transform of ``(x, y, z, rot)``: rotate by ``rot`` rad about Z, then translate by (x, y, z)."""
    x, y, z, rot = (float(v) for v in place)
    c, s = math.cos(rot), math.sin(rot)
    return np.array([[c, -s, 0.0, x], [s, c, 0.0, y], [0.0, 0.0, 1.0, z], [0.0, 0.0, 0.0, 1.0]]) + 0.0  # no -0.0


def read_stl(path: Path, name: str) -> trimesh.Trimesh:
    """The STL's triangles as one indexed mesh (shared corners merged), checked closed.

    Raises
    ------
    KernelError
        trimesh cannot read the file, or the mesh is empty or not watertight
        (a 3MF object must be a closed manifold).
    """
    try:
        mesh = trimesh.load_mesh(str(path), file_type="stl", process=True)
    except Exception as err:                                       # noqa: BLE001 - trimesh raises anything
        raise KernelError(f"{name}: trimesh could not read {Path(path).name}: {err}") from err
    if not isinstance(mesh, trimesh.Trimesh) or len(mesh.faces) == 0:
        raise KernelError(f"{name}: {Path(path).name} holds no triangles")
    if not mesh.is_watertight:
        raise KernelError(f"{name}: the mesh in {Path(path).name} is not watertight "
                          f"({len(mesh.faces)} triangles); 3MF needs closed solids — report the design")
    # a clean mesh: no STL header or other metadata travels into the files
    return trimesh.Trimesh(vertices=mesh.vertices, faces=mesh.faces, process=False)


def _coloured(mesh: trimesh.Trimesh, name: str, rgb, scale: float) -> trimesh.Trimesh:
    from trimesh.visual import TextureVisuals
    from trimesh.visual.material import PBRMaterial
    out = trimesh.Trimesh(vertices=mesh.vertices * scale, faces=mesh.faces, process=False)
    out.visual = TextureVisuals(material=PBRMaterial(name=name, baseColorFactor=[*rgb, 1.0],
                                                     metallicFactor=0.0, roughnessFactor=0.6))
    return out


def _scene(parts: dict[str, trimesh.Trimesh], where: dict[str, np.ndarray] | None, title: str,
           colours: dict | None = None, scale: float = 1.0) -> trimesh.Scene:
    """One node per part; under a parent node ``ASSEMBLY`` (placed) when ``where`` is given."""
    scene = trimesh.Scene()
    parent = None
    if where is not None:
        parent = ASSEMBLY
        scene.graph.update(frame_from=scene.graph.base_frame, frame_to=parent)
    for name, mesh in parts.items():
        geom = mesh if colours is None else _coloured(mesh, name, colours.get(name, _GREY), scale)
        transform = np.eye(4)
        if where is not None:
            transform = where[name].copy()
            transform[:3, 3] *= scale
        scene.add_geometry(geom, node_name=name, geom_name=name, transform=transform,
                           parent_node_name=parent)
    scene.metadata["Title"] = title
    return scene


def _glb(scene: trimesh.Scene, colours: dict) -> bytes:
    from trimesh.exchange.gltf import export_glb

    def post(tree: dict) -> None:
        tree["asset"]["generator"] = f"hdgear {__version__} (trimesh {trimesh.__version__})"
        tree["scenes"][0]["extras"] = {"units": "meters", "title": scene.metadata["Title"]}
        for mat in tree.get("materials", []):                # the exact colour, not its 8-bit rounding
            rgb = colours.get(mat.get("name"))
            if rgb is not None:
                mat["pbrMetallicRoughness"]["baseColorFactor"] = [*map(float, rgb), 1.0]

    return export_glb(scene, include_normals=False, tree_postprocessor=post)


def _3mf(scene: trimesh.Scene) -> bytes:
    """The 3MF of ``scene``, the same bytes for the same scene: trimesh gives every object and build
    item a random UUID (``uuid.uuid4``) and the zip entries the current time. Here the UUIDs are
    name-based (``uuid5`` of the scene's title and a counter: unique within the file, and across
    hdgear's files, which have different titles), and every entry is stamped 1980-01-01, the zip
    format's epoch."""
    import itertools
    import uuid
    from types import SimpleNamespace

    from trimesh.exchange import threemf
    scene.metadata["Application"] = f"hdgear {__version__}"
    count = itertools.count()
    title = scene.metadata.get("Title", "")
    stable = SimpleNamespace(uuid4=lambda: uuid.uuid5(uuid.NAMESPACE_URL, f"hdgear:{title}:{next(count)}"))
    saved, threemf.uuid = threemf.uuid, stable          # write_mesh_formats writes one file at a time
    try:
        # stored, not compressed: the entries are compressed once, below (trimesh's own deflate, undone and
        # done again there, took half the 3MF time of a large cup)
        data = threemf.export_3MF(scene, compression=zipfile.ZIP_STORED)
    finally:
        threemf.uuid = saved
    return _zip_at_epoch(data)


def _zip_at_epoch(data: bytes) -> bytes:
    """The same zip with every entry's time set to 1980-01-01 00:00 (order, names and bytes kept), each
    entry deflated at level 5 (trimesh's own setting)."""
    import io
    out = io.BytesIO()
    with zipfile.ZipFile(io.BytesIO(data)) as src, zipfile.ZipFile(out, "w") as dst:
        for info in src.infolist():
            fixed = zipfile.ZipInfo(info.filename, date_time=(1980, 1, 1, 0, 0, 0))
            fixed.external_attr = info.external_attr
            dst.writestr(fixed, src.read(info), compress_type=zipfile.ZIP_DEFLATED, compresslevel=5)
    return out.getvalue()


def write_mesh_formats(stl_files: dict[str, Path], placements: dict, out_dir: Path, *,
                       colours: dict | None = None) -> dict[str, Path]:
    """Write ``<part>.3mf``, ``<part>.glb``, ``assembly.3mf`` and ``assembly.glb`` into ``out_dir``.

    Parameters
    ----------
    stl_files : dict
        part name → its STL (``{"flexspline": …/flexspline.stl, …}``), in assembly order.
    placements : dict
        part name → ``(x, y, z, rotation about Z in rad)``, mm, as
        :func:`hdgear.cad.export.placements` gives them.
    out_dir : pathlib.Path
        Folder to write into.
    colours : dict, optional
        part name → RGB in [0, 1] for the GLB materials (default :data:`COLOURS`, the STEP's).

    Returns
    -------
    dict
        file name → path, e.g. ``"flexspline.3mf"``, ``"assembly.glb"``.

    Raises
    ------
    KernelError
        trimesh failed to read an STL or to build or export a file; a placement is missing.
    OutputError
        A file could not be written (no partial file is left).
    """
    out_dir = Path(out_dir)
    colours = COLOURS if colours is None else colours
    missing = [name for name in stl_files if name not in placements]
    if missing:
        raise KernelError(f"no assembly placement for {', '.join(missing)}")
    meshes = {name: read_stl(path, name) for name, path in stl_files.items()}
    where = {name: placement_matrix(placements[name]) for name in meshes}

    jobs = []                                                  # (file name, what, make bytes)
    for name, mesh in meshes.items():
        one = {name: mesh}
        jobs.append((f"{name}.3mf", name, lambda one=one, name=name: _3mf(_scene(one, None, name))))
        jobs.append((f"{name}.glb", name,
                     lambda one=one, name=name: _glb(_scene(one, None, name, colours, GLB_SCALE), colours)))
    jobs.append(("assembly.3mf", ASSEMBLY, lambda: _3mf(_scene(meshes, where, ASSEMBLY))))
    jobs.append(("assembly.glb", ASSEMBLY,
                 lambda: _glb(_scene(meshes, where, ASSEMBLY, colours, GLB_SCALE), colours)))

    files: dict[str, Path] = {}
    for filename, what, make in jobs:
        try:
            data = make()
        except HdgearError:
            raise
        except Exception as err:                               # noqa: BLE001 - trimesh / lxml raise anything
            raise KernelError(f"{what}: trimesh could not export {filename}: {type(err).__name__}: {err}") from err
        files[filename] = atomic_write(out_dir / filename, lambda tmp, data=data: tmp.write_bytes(data))
    return files

