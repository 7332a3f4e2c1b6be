"""Interference, 2D and 3D: none for the paper's design, caught (teeth and angle named) for broken
ones, the two verdicts equal on a sweep of designs, and the 3D volume equal to the 2D area × width.

These are the design section's checks (``sections=False``): the sections across a cup's face are
tests/test_coning.py's."""

from __future__ import annotations

import numpy as np
import pytest

from hdgear.analysis.check import run_check
from hdgear.design import default_design
from hdgear.solution import solve


@pytest.fixture(scope="session")
def default_check(solution):
    return run_check(solution, sections=False)     # the design's 32 angles, 2D and 3D, one section


def test_default_design_has_no_interference_in_2d_or_3d(default_check):
    r = default_check
    assert r.interference is False and r.interference_2d is False and r.interference_3d is False
    assert len(r.angles) == 32
    # what overlap is left is contact between conjugate flanks: thinner than twice the polygons' sag
    assert 0 < r.max_penetration <= 2 * r.sag
    assert abs(r.min_clearance) < 1e-5                 # conjugate flanks touch
    assert all(a.volume_3d is not None and a.volume_3d < 1e-3 for a in r.angles)


def test_3d_volume_is_the_2d_area_times_the_width(default_check):
    for a in default_check.angles:
        assert a.volume_3d == pytest.approx(a.overlap_area * default_check.width, rel=0.02, abs=1e-7)
        assert a.depth_3d == pytest.approx(a.depth_2d, abs=2e-6)


@pytest.fixture(scope="module")
def w0_against_default(solution):
    fs = solve(default_design().with_changes(name="w0-110", wave={"w0_coef": 1.10}))
    return run_check(fs, angles=4, against=solution, sections=False)


def test_bigger_deformation_against_the_default_ring_is_caught(w0_against_default):
    r = w0_against_default
    assert r.interference and r.interference_2d and r.interference_3d
    assert r.against == "wei2025"
    deepest = max(r.interferences, key=lambda o: o.depth)
    assert deepest.depth > 10 * r.tolerance
    # the teeth pressed deepest into the ring are those near the major axes (0 and 80)
    teeth = r.interfering_teeth
    assert 0 in teeth and 80 in teeth and len(teeth) < 60
    assert all(o.theta in set(r.thetas) for o in r.interferences)
    j = r.to_json()
    assert j["worst_interference"]["tooth"] == deepest.tooth
    assert j["worst_interference"]["theta_deg"] == pytest.approx(np.degrees(deepest.theta))
    assert j["min_clearance_mm"] < -10 * r.tolerance
    # signed distance and overlap thickness, two computations, one penetration
    assert r.min_clearance == pytest.approx(-deepest.depth, rel=0.03)
    assert "INTERFERENCE" in r.summary() and "tooth" in r.summary()


def test_negative_addendum_clearance_is_caught():
    sol = solve(default_design().with_changes(name="tight", circular_spline={"addendum_clearance": -0.02}))
    r = run_check(sol, angles=3, sections=False)
    assert r.interference_2d and r.interference_3d
    deepest = max(r.interferences, key=lambda o: o.depth)
    # the circular spline's tips sit 20 µm inside the flexspline's root at the major axis
    assert deepest.depth == pytest.approx(0.02, abs=0.005)
    assert {0, 80} & set(r.interfering_teeth)
    # the clearance engine sees the same: the root lands near the major axis penetrate, as deep
    assert r.at_zero.root[0] < -0.015
    assert r.min_clearance == pytest.approx(-deepest.depth, rel=0.03)


SWEEP = [
    ("paper", {}, None, False),
    pytest.param("second", "second", None, False, marks=pytest.mark.full),
    # a smaller deformation is not safe either: the tooth leaving mesh near φ = 58° catches the
    # circular spline's tooth tip (6.5 µm at w0* = 1.00, 1.7 µm at 1.02: close to the tolerance)
    pytest.param("w0 1.00 against paper", {"wave": {"w0_coef": 1.00}}, "paper", True, marks=pytest.mark.full),
    ("w0 1.02 against paper", {"wave": {"w0_coef": 1.02}}, "paper", True),
    pytest.param("w0 1.06 against paper", {"wave": {"w0_coef": 1.06}}, "paper", True, marks=pytest.mark.full),
    pytest.param("small arcs", {"tooth": {"rho_a": 0.55, "rho_f": 0.59}}, None, False, marks=pytest.mark.full),
    ("c1 -0.01", {"circular_spline": {"addendum_clearance": -0.01}}, None, True),
    pytest.param("c2 -0.01", {"circular_spline": {"dedendum_clearance": -0.01}}, None, True, marks=pytest.mark.full),
]


@pytest.mark.parametrize("name,changes,against,broken", SWEEP,
                         ids=[(s.values if hasattr(s, "values") else s)[0] for s in SWEEP])
def test_2d_and_3d_verdicts_agree_on_a_sweep(name, changes, against, broken, solution, second_solution):
    if changes == "second":
        sol = second_solution
    else:
        sol = solve(default_design().with_changes(**changes)) if changes else solution
    other = solution if against == "paper" else None
    r = run_check(sol, angles=3, against=other, sections=False)
    assert r.verdicts_agree, (name, r.to_json()["max_penetration_2d_mm"], r.to_json()["max_penetration_3d_mm"])
    assert r.interference == broken, name
    for a in r.angles:
        assert a.volume_3d == pytest.approx(a.overlap_area * r.width, rel=0.02, abs=1e-6)


def test_half_ring_equals_the_whole_ring(solution):
    """The 3D check intersects half the ring for half-turn symmetric states; the whole ring agrees."""
    from hdgear.analysis.assembly import Assembly
    from hdgear.analysis.check import half_turn_symmetric
    from hdgear.mesh.interference3d import ManifoldCheck
    fs = solve(default_design().with_changes(wave={"w0_coef": 1.10}))
    asm = Assembly(fs, solution)
    ring = ManifoldCheck(asm.cs_outline, asm.r_ded + 1.0, 7.5, 1e-3)
    st = asm.state(0.011)
    assert half_turn_symmetric(st)
    whole = ring.intersect(st.theta, st.outline, st.inner_wall, symmetric=False)
    half = ring.intersect(st.theta, st.outline, st.inner_wall, symmetric=True)
    assert half.volume == pytest.approx(whole.volume, rel=1e-5)
    assert half.depth == pytest.approx(whole.depth, rel=1e-3)
    assert len(half.pieces) == len(whole.pieces) > 0


def test_a_failed_manifold_status_raises_kernel_error():
    import manifold3d as m3

    from hdgear.errors import KernelError
    from hdgear.mesh.interference3d import _checked
    # two triangles sharing an edge the same way round: not an oriented 2-manifold
    bad = m3.Manifold(m3.Mesh64(np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1.0]]),
                                np.array([[0, 1, 2], [0, 1, 3]], dtype=np.uint64)))
    with pytest.raises(KernelError, match="status"):
        _checked(bad, "building a test solid")


@pytest.mark.full    # test_mesh_workers holds the pool against one process in the fast suite
def test_forked_workers_give_the_same_result_as_one_process(solution):
    fs = solve(default_design().with_changes(wave={"w0_coef": 1.10}))
    a = run_check(fs, angles=3, against=solution, workers=0, sections=False)
    b = run_check(fs, angles=3, against=solution, workers=2, sections=False)
    assert [x.volume_3d for x in a.angles] == pytest.approx([x.volume_3d for x in b.angles], rel=1e-12)
    assert [x.depth_3d for x in a.angles] == [x.depth_3d for x in b.angles]


def test_the_inradius_of_a_dense_lens_is_its_half_thickness_with_or_without_simplifying(monkeypatch):
    """The 3D check's depth is twice the inradius of a slice, found by erosion; the slice is first
    simplified (collinear vertices within SIMPLIFY × tolerance dropped). On a lens of two crossing
    arcs, sampled as a ruled band's slice is (a vertex every 7 µm, every other one on a chord), the inradius must be half
    the lens's thickness to the bisection's 0.1 %, and the same number without the simplification."""
    import manifold3d as m3

    from hdgear.mesh import interference3d as i3

    R, d = 20.0, 0.02                                  # two circles of 20 mm, their centres 2R − d apart
    half = np.arccos((R - d / 2.0) / R)
    a = np.linspace(-half, half, int(2 * R * half / 0.014) + 1)
    arc = np.stack([R * np.cos(a) - (R - d / 2.0), R * np.sin(a)], -1)
    # a slice through ruled quads has a vertex where it crosses each quad's diagonal too: on the chord
    arc = np.insert(arc, np.arange(1, len(arc)), 0.5 * (arc[1:] + arc[:-1]), axis=0)
    lens = np.concatenate([arc, (-arc)[1:-1]])         # ccw: the right arc of the left circle, then its mirror
    section = m3.CrossSection([lens])
    assert section.num_vert() > 300
    tol = 1e-3
    got = i3.inradius(section, tol)
    assert got == pytest.approx(d / 2.0, rel=2e-3)
    assert section.simplify(i3.SIMPLIFY * tol).num_vert() < section.num_vert()
    monkeypatch.setattr(i3, "SIMPLIFY", 0.0)
    assert abs(i3.inradius(section, tol) - got) <= 1e-3 * got
    monkeypatch.setattr(i3, "SIMPLIFY", 0.3)            # far too coarse: the simplification is applied
    assert abs(i3.inradius(section, tol) - got) > 1e-3 * got
    # a slit hole thinner than the simplification's area bound would be filled: that slice is measured as it is
    square = m3.CrossSection.square((1.0, 1.0), center=True) - m3.CrossSection.square((0.6, 5e-8), center=True)
    monkeypatch.setattr(i3, "SIMPLIFY", 1e-4)
    assert square.num_contour() == 2 and square.simplify(1e-4 * tol).num_contour() == 1
    assert i3.inradius(square, tol) < 0.26
