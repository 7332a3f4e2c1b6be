"""The deformed state's files: ``flexspline_deformed.stl`` and ``assembly_deformed.3mf``.

==============================  ============================================================
``flexspline_deformed.stl``     binary STL, mm: the flexspline at θ = 0 (:mod:`.deformed`), the
                                triangles of ``flexspline.stl`` refined axially and deformed
``assembly_deformed.3mf``       one object ``harmonic_drive_deformed`` with the three named parts
                                as components in place, the flexspline deformed at θ = 0, the
                                circular spline and the wave generator as in ``assembly.3mf``; mm
==============================  ============================================================

Why 3MF for the assembly: it holds several named bodies in one file with their placements
and states its unit (millimetre); CAD and slicer tools (Fusion 360, SolidWorks, PrusaSlicer, Cura)
open it, and trimesh writes it without OCC. A deformed STEP would need the flexspline refitted as
B-spline surfaces (its faces are no longer planes or ruled along the axis), which this mesh is not.

Both files are checked before they are written (:func:`hdgear.mesh.deformed.check_body`: a
manifold3d manifold with status NoError, watertight, no triangle turned over, no section
crossing itself) and written through :func:`hdgear.fileio.atomic_write`.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import trimesh

from ..errors import KernelError
from ..fileio import atomic_write
from .deformed import DeformationField, axial_cuts, check_body, deformed_body, refine_axially
from .stl import drop_collapsed

__all__ = ["write_deformed_files", "ASSEMBLY_DEFORMED"]

#: name of the deformed assembly's 3MF object.
ASSEMBLY_DEFORMED = "harmonic_drive_deformed"


def write_deformed_files(solution, meshes: dict[str, tuple[np.ndarray, np.ndarray]], placements: dict,
                         out_dir: Path, theta: float = 0.0) -> dict[str, Path]:
    """Write the deformed flexspline's STL and the deformed assembly's 3MF into ``out_dir``.

    Parameters
    ----------
    solution : hdgear.solution.Solution
    meshes : dict
        part name → (vertices (V, 3), faces (F, 3)): each part's triangulation as its STL holds it
        (:func:`hdgear.cad.tessellate.triangulation`), part coordinates, mm.
    placements : dict
        part name → (x, y, z, rotation about Z, rad), as :func:`hdgear.dimensions.placements`.
    theta : float
        Wave-generator angle of the deformed state, rad (the wave generator is turned by it).

    Returns
    -------
    dict
        ``{"flexspline_deformed.stl": path, "assembly_deformed.3mf": path}``.
    """
    from .formats import _3mf, _scene, placement_matrix
    out_dir = Path(out_dir)
    field = DeformationField(solution)
    V, F = meshes["flexspline"]
    body = deformed_body((V, F), field, theta)
    V1, F1 = refine_axially(V, F, axial_cuts(solution))
    check = check_body(body, (V1, F1), field)
    if not check.ok:
        raise KernelError(f"the deformed flexspline at θ = {theta:g} rad is not a valid solid ({check}); "
                          "report the design")
    files = {}
    stl, dropped = drop_collapsed(trimesh.exchange.stl.export_stl(body.mesh))

    def write_stl(tmp: Path) -> None:
        tmp.write_bytes(stl)
        if dropped:                        # float32 collapsed some triangles: the file must still be closed
            from .formats import read_stl
            read_stl(tmp, "flexspline_deformed")
    files["flexspline_deformed.stl"] = atomic_write(out_dir / "flexspline_deformed.stl", write_stl)
    parts = {}
    where = {}
    for name, (Vp, Fp) in meshes.items():
        parts[name] = body.mesh if name == "flexspline" else trimesh.Trimesh(Vp, Fp, process=False)
        x, y, z, rot = placements[name]
        if name == "wave_generator":
            rot += theta
        where[name] = placement_matrix((x, y, z, rot))
    try:
        data = _3mf(_scene(parts, where, ASSEMBLY_DEFORMED))
    except Exception as err:                               # noqa: BLE001 - trimesh / lxml raise anything
        raise KernelError(f"trimesh could not export assembly_deformed.3mf: {type(err).__name__}: {err}") from err
    files["assembly_deformed.3mf"] = atomic_write(out_dir / "assembly_deformed.3mf", lambda tmp: tmp.write_bytes(data))
    return files
