"""The 3D check of a flexspline STEP in the deformed state: the unrelieved (coning = "none") teeth of the
paper's cup interfere at the face far from the design section, as the 2D check at that section's w0 says,
piece by piece and z by z, to within the tessellations' chords."""

from __future__ import annotations

import numpy as np
import pytest

from hdgear.analysis.check import run_check
from hdgear.analysis.relief import section_solution
from hdgear.design import default_design
from hdgear.geometry.coning import Coning
from hdgear.solution import solve

pytest.importorskip("OCP")


@pytest.fixture(scope="module")
def straight(tmp_path_factory):
    """The paper's design with unrelieved straight teeth, its two STEP files, and the 2D check at the inner end."""
    from hdgear.cad.export import write_step
    from hdgear.cad.parts import circular_spline_solid, flexspline_solid
    sol = solve(default_design().with_changes(flexspline={"coning": "none"}))
    folder = tmp_path_factory.mktemp("straight")
    fs = write_step(flexspline_solid(sol), folder / "flexspline.step")
    cs = write_step(circular_spline_solid(sol), folder / "circular_spline.step")
    coning = Coning.of(sol.design)
    inner = run_check(section_solution(sol, coning, coning.width), against=sol, with_3d=False, sections=False)
    return sol, coning, fs, cs, inner


def _depth_at(pieces, z):
    return max(np.interp(z, [q for q, _ in p.depth_by_z], [d for _, d in p.depth_by_z])
               for p in pieces if p.z_min < z < p.z_max)


def test_the_inner_end_interferes_in_3d_as_in_2d(straight):
    from hdgear.cad.tessellate import step_interference
    sol, coning, fs, cs, inner = straight
    assert coning.design_z == 0.0 and coning.w0_coef_at(coning.width) == pytest.approx(0.8212, abs=1e-4)
    k = int(np.argmax([a.depth_2d for a in inner.angles]))
    worst = inner.angles[k]
    assert 0.045 < worst.depth_2d < 0.05                               # 48.2 µm at these angles
    pieces = step_interference(sol, fs, cs, worst.theta)
    deepest = pieces[0]
    teeth_2d = {o.tooth for o in worst.overlaps if o.depth > worst.depth_2d - 1e-6}
    assert deepest.tooth in teeth_2d                                   # the same tooth (or its twin a half turn on)
    assert deepest.z_max == pytest.approx(coning.width, abs=0.01)       # it reaches the inner end ...
    assert deepest.z_min < 0.5                                         # ... from near the design section
    assert deepest.volume > 0.0
    # the chord bound: each tessellation lies within stl_linear of its surface, the 2D polygons within the sag
    bound = 2.0 * sol.design.export.stl_linear + 2.0 * inner.sag
    assert abs(deepest.depth - worst.depth_2d) < bound
    for z in (2.5, 5.0):
        sec = run_check(section_solution(sol, coning, z), against=sol, with_3d=False, sections=False)
        assert sec.angles[k].theta == pytest.approx(worst.theta)
        assert abs(_depth_at(pieces, z) - sec.angles[k].depth_2d) < bound, z
