"""The assembled state: the vectorised outline equals the solver's, teeth sit in their spaces,
and a circular spline of another tooth count is refused."""

from __future__ import annotations

import numpy as np
import pytest

from hdgear.analysis.assembly import Assembly, mesh_period
from hdgear.errors import DesignError
from hdgear.geometry.gears import flexspline_outline


@pytest.fixture(scope="module")
def assembly(solution):
    return Assembly(solution)


@pytest.mark.parametrize("theta", [0.0, 0.37 * 2 * np.pi / 162, 1.3])
def test_outline_equals_the_solver_outline(assembly, solution, theta):
    st = assembly.state(theta)
    ref = flexspline_outline(solution.tooth, solution.kinematics, 160, theta, 9, assembly.land_samples)
    lands = np.array([s.points for s in ref.segments if s.label == "root-land"])
    assert np.abs(lands - st.lands).max() < 1e-12
    C_right = np.array([s.points[-1] for s in ref.segments if s.label == "flank:concave"][1::2])
    assert np.abs(C_right - st.teeth[:, -1]).max() < 1e-12
    assert abs(abs(_area(st.outline)) - ref.area()) < 2e-3     # polygon vs exact arcs, mm²


def _area(P):
    return 0.5 * np.sum(P[:, 0] * np.roll(P[:, 1], -1) - np.roll(P[:, 0], -1) * P[:, 1])


def test_state_repeats_every_mesh_period(assembly):
    a, b = assembly.state(0.2), assembly.state(0.2 + mesh_period(162))
    # the same picture: tooth i at θ + period is where tooth i+1... nearest-space shift by one
    ang_a = np.sort((a.theta + a.phi) % (2 * np.pi))
    ang_b = np.sort((b.theta + b.phi) % (2 * np.pi))
    shift = 2 * np.pi / 162
    diff = (ang_b[:, None] - ang_a[None, :] - shift + np.pi) % (2 * np.pi) - np.pi
    assert np.abs(diff).min(axis=1).max() < 1e-9


def test_major_axis_tooth_sits_in_space_zero(assembly):
    st = assembly.state(0.0)
    assert st.space[0] == 0 and abs(st.phi[0]) < 1e-12
    assert st.space[80] == 81                    # the other lobe: Zc/2 spaces on
    assert np.all(np.diff(st.space[:40]) >= 0)


def test_sag_bounds_every_chord(assembly):
    """Every vertex of the rigid tooth lies on one of its five arcs, every chord within the sag of it."""
    from hdgear.geometry.gears import flexspline_tooth_segments
    arcs = [(s.center, s.radius) for s in flexspline_tooth_segments(assembly.fs.tooth, assembly.kin.r_m, 9)]
    loc = assembly.local_tooth
    worst = 0.0
    for p, q in zip(loc[:-1], loc[1:]):
        c, r = min(arcs, key=lambda a: abs(np.linalg.norm(p - a[0]) - a[1]) + abs(np.linalg.norm(q - a[0]) - a[1]))
        assert abs(np.linalg.norm(p - c) - r) < 1e-12 and abs(np.linalg.norm(q - c) - r) < 1e-12
        worst = max(worst, r - np.linalg.norm((p + q) / 2 - c))
    assert 0 < worst <= assembly.sag * 1.0001


def test_against_a_circular_spline_of_other_tooth_numbers_is_refused(solution, second_solution):
    with pytest.raises(DesignError, match="cannot mesh"):
        Assembly(solution, second_solution)
