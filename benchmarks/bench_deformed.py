"""Benchmark: the deformed flexspline body of the default design, per wave-generator angle.

Medians over ``--angles`` angles of one mesh period (after one warm-up angle), in one process:

* deform: the field at every vertex of the refined mesh (the axial cuts included) and the trimesh;
* manifold: manifold3d's Manifold from it (status checked);
* check: :func:`hdgear.mesh.deformed.check_body` (normals, volume, the sections' crossing test);
* intersect: the body ∩ the circular spline's tessellation, pieces decomposed (``--intersect``).

The flexspline's tessellation is its STEP re-imported and meshed with OCC as ``flexspline.stl`` is
(not timed). Not a test: these machines are shared and noisy.

    python benchmarks/bench_deformed.py [--angles N] [--intersect]
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from pathlib import Path

import numpy as np


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--angles", type=int, default=32)
    ap.add_argument("--intersect", action="store_true")
    args = ap.parse_args()

    import manifold3d as m3
    import trimesh

    from hdgear.analysis.assembly import mesh_period
    from hdgear.cad.export import write_step
    from hdgear.cad.parts import circular_spline_solid, flexspline_solid
    from hdgear.cad.tessellate import step_triangulation
    from hdgear.design import default_design
    from hdgear.dimensions import placements
    from hdgear.mesh.deformed import DeformationField, _manifold, axial_cuts, check_body, refine_axially
    from hdgear.solution import solve

    sol = solve(default_design())
    ex = sol.design.export
    with tempfile.TemporaryDirectory() as tmp:
        V, F = step_triangulation(write_step(flexspline_solid(sol), Path(tmp) / "fs.step"), ex.stl_linear,
                                  ex.stl_angular_deg)
        cs = None
        if args.intersect:
            Vc, Fc = step_triangulation(write_step(circular_spline_solid(sol), Path(tmp) / "cs.step"), ex.stl_linear,
                                        ex.stl_angular_deg)
            Vc = Vc + np.array([0.0, 0.0, placements(sol)["circular_spline"][2]])
            cs = m3.Manifold(m3.Mesh64(Vc, Fc.astype(np.uint64)))
    t = time.perf_counter()
    field = DeformationField(sol)
    t_field = time.perf_counter() - t
    t = time.perf_counter()
    V1, F1 = refine_axially(V, F, axial_cuts(sol))
    t_refine = time.perf_counter() - t
    times = {"deform": [], "manifold": [], "check": [], "intersect": []}
    from hdgear.mesh.deformed import DeformedBody
    thetas = np.arange(args.angles + 1) * mesh_period(sol.design.gear.z_circ) / args.angles
    for k, theta in enumerate(thetas):
        t0 = time.perf_counter()
        X = field(V1, theta)
        mesh = trimesh.Trimesh(X, F1, process=False)
        t1 = time.perf_counter()
        solid = _manifold(X, F1, "deformed")
        t2 = time.perf_counter()
        check = check_body(DeformedBody(theta, mesh, solid), (V1, F1), field)
        assert check.ok, check
        t3 = time.perf_counter()
        if cs is not None:
            inter = solid ^ cs
            _ = [p.volume() for p in inter.decompose()]
        t4 = time.perf_counter()
        if k:                                       # the first is a warm-up
            for key, dt in zip(times, (t1 - t0, t2 - t1, t3 - t2, t4 - t3)):
                times[key].append(dt)
    print(f"default design: {len(V):,} vertices / {len(F):,} triangles as meshed, {len(V1):,} / {len(F1):,} after "
          f"{len(axial_cuts(sol))} axial cuts ({t_refine * 1e3:.0f} ms); field set-up {t_field * 1e3:.0f} ms, "
          f"{len(field.z_levels)} z levels")
    print(f"{'per angle, median of ' + str(args.angles):<28}" + "".join(f"{k:>11}" for k in times))
    print(f"{'seconds':<28}" + "".join(f"{statistics.median(v):11.3f}" if v and any(v) else f"{'-':>11}"
                                       for v in times.values()))


if __name__ == "__main__":
    main()
