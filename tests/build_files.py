"""The files of a build, read back the way their users read them: shared by the end-to-end test and
the build sweep. Each function raises AssertionError naming the part and what is wrong."""

from __future__ import annotations

from pathlib import Path

import numpy as np

PARTS = ("flexspline", "circular_spline", "wave_generator")


def step_solids(folder: Path) -> dict[str, float]:
    """Each part's STEP re-imported with cadquery: one valid solid of positive volume; the volumes."""
    import cadquery as cq
    volumes = {}
    for part in PARTS:
        shape = cq.importers.importStep(str(folder / f"{part}.step")).val()
        assert shape.isValid(), f"{part}.step: not a valid shape"
        assert len(shape.Solids()) == 1, f"{part}.step: {len(shape.Solids())} solids"
        volumes[part] = shape.Volume()
        assert volumes[part] > 0, f"{part}.step: volume {volumes[part]}"
    return volumes


def stl_watertight(folder: Path) -> None:
    """Each part's STL loaded with trimesh: watertight and a volume (consistent winding, outward)."""
    import trimesh
    for part in PARTS:
        mesh = trimesh.load_mesh(folder / f"{part}.stl")
        assert mesh.is_watertight and mesh.is_volume, f"{part}.stl: not a closed volume"


def dxf_closed(folder: Path) -> None:
    """Each part's DXF read with ezdxf: closed loops, whatever the direction an ARC is stored in (DXF
    arcs run counter-clockwise): every end point is shared by exactly two entities."""
    import ezdxf
    from ezdxf import path as ezpath
    from scipy.spatial import cKDTree
    for part in PARTS:
        doc = ezdxf.readfile(folder / f"{part}.dxf")
        paths = [ezpath.make_path(e) for e in doc.modelspace()]
        assert paths, f"{part}.dxf: empty"
        pts = np.array([(q.x, q.y) for p in paths if len(p) or p.start != p.end for q in (p.start, p.end)])
        counts = np.array([len(n) for n in cKDTree(pts).query_ball_point(pts, 1e-6)])
        assert (counts == 2).all(), f"{part}.dxf: {int((counts != 2).sum())} open ends"
