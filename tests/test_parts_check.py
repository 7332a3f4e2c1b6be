"""The 3D check on the real parts (hdgear.mesh.parts_check): the parts' own tessellations, the flexspline
deformed at every checked angle, intersected with the circular spline. Clear on a relieved cup; a
circular spline whose bore is made 15 µm too small is caught, tooth by tooth, across the face, and it
turns the build's verdict."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import COARSE

from hdgear.design import default_design
from hdgear.dimensions import placements
from hdgear.solution import solve

pytest.importorskip("OCP")


@pytest.fixture(scope="module")
def coarse_parts(tmp_path_factory):
    """The coarse cup's relieved flexspline and its circular spline, triangulated as their STLs are."""
    from hdgear.cad.export import write_stl
    from hdgear.cad.parts import circular_spline_solid, flexspline_solid
    from hdgear.cad.tessellate import triangulation
    sol = solve(default_design().with_changes(**COARSE))
    ex = sol.design.export
    folder = tmp_path_factory.mktemp("parts")
    meshes = {}
    for name, make in (("flexspline", flexspline_solid), ("circular_spline", circular_spline_solid)):
        part = make(sol)
        write_stl(part, folder / f"{name}.stl", ex.stl_linear, ex.stl_angular_deg)
        meshes[name] = triangulation(part.shape, name)
    return sol, meshes


def test_the_relieved_parts_clear_each_other_at_every_angle(coarse_parts):
    from hdgear.mesh.parts_check import parts_check
    sol, meshes = coarse_parts
    pc = parts_check(sol, meshes, placements(sol), 3)
    j = pc.to_json()
    assert j["angles"] == 3 and len(j["deepest_by_angle_mm"]) == 3
    assert not pc.interference and j["max_depth_mm"] < pc.gate and j["interfering_teeth"] == []
    assert pc.chord_bound == 2 * sol.design.export.stl_linear and pc.gate == pc.tolerance + pc.chord_bound


def test_a_circular_spline_bore_too_small_is_caught_and_fails_the_build(coarse_parts):
    from hdgear.mesh.parts_check import parts_check
    from hdgear.pipeline import BuildResult
    sol, meshes = coarse_parts
    V, F = meshes["circular_spline"]
    r = np.hypot(V[:, 0], V[:, 1])
    shrunk = V.copy()
    shrunk[:, :2] *= ((r - 0.015) / r)[:, None]                     # every point 15 µm nearer the axis
    pc = parts_check(sol, {"flexspline": meshes["flexspline"], "circular_spline": (shrunk, F)},
                     placements(sol), 2)
    j = pc.to_json()
    assert pc.interference and j["max_depth_mm"] > 0.01
    assert len(j["interfering_teeth"]) >= 4
    deep = [p for p in j["pieces"] if p["depth_mm"] > pc.gate]
    assert all(0.0 <= p["z_mm"][0] < p["z_mm"][1] <= sol.design.resolved_values()["flexspline"]["width"] + 1e-6
               for p in deep)
    assert max(p["z_mm"][1] - p["z_mm"][0] for p in deep) > 3.0       # along the face, not a sliver
    assert {p["flank"] for p in deep} == {"left", "right"}             # a bore too small closes both flanks

    class Clean:
        interference = False
    built = BuildResult(design=sol.design, out_dir=None, files={}, check=Clean(), parts_check=j)
    assert built.interference and built.exit_code == 1
    assert BuildResult(design=sol.design, out_dir=None, files={}, check=Clean(),
                       parts_check=parts_check(sol, meshes, placements(sol), 1).to_json()).exit_code == 0


def test_the_check_shared_among_child_processes_is_the_one_process_check(coarse_parts):
    """The build runs the angles in runs of consecutive angles, each in a child process: joined in order,
    the pieces, depths and angles are those of one process, to the bit (a shrunk bore, so there are
    pieces to compare)."""
    from hdgear.mesh.parts_check import PartsCheckJob, parts_check
    sol, meshes = coarse_parts
    V, F = meshes["circular_spline"]
    r = np.hypot(V[:, 0], V[:, 1])
    shrunk = {"flexspline": meshes["flexspline"], "circular_spline": (V * np.c_[(r - 0.008) / r, (r - 0.008) / r,
                                                                              np.ones_like(r)], F)}
    here = parts_check(sol, shrunk, placements(sol), 3).to_json()
    job = PartsCheckJob(sol, shrunk, placements(sol), 3, children=2)
    try:
        assert job.runs == [[0, 1], [2]] and len(job.calls) == 2
        shared = job.result().to_json()
    finally:
        job.close()
    assert here["pieces"] and shared == here


def test_a_child_that_dies_is_reported_and_closing_the_job_ends_the_others(coarse_parts):
    import os
    import signal
    from hdgear.errors import KernelError
    from hdgear.mesh.parts_check import PartsCheckJob
    sol, meshes = coarse_parts
    job = PartsCheckJob(sol, meshes, placements(sol), 4, children=2)
    pids = [c.proc.pid for c in job.calls]
    try:
        os.kill(pids[0], signal.SIGKILL)
        with pytest.raises(KernelError, match="killed by signal 9"):
            job.result()
    finally:
        job.close()
    for pid in pids:                                               # reaped: no process of that id is left
        with pytest.raises(ChildProcessError):
            os.waitpid(pid, os.WNOHANG)
