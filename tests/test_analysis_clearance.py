"""Clearance, backlash and teeth in mesh, against independent computations."""

from __future__ import annotations

import numpy as np
import pytest
import shapely

from hdgear.analysis.assembly import Assembly
from hdgear.analysis.clearance import ClearanceEngine


def _ring(asm):
    ang = np.linspace(0, 2 * np.pi, 720, endpoint=False)
    return shapely.Polygon(40 * np.stack([np.cos(ang), np.sin(ang)], -1), [asm.cs_outline[::-1]])


@pytest.fixture(scope="module")
def setup(solution):
    asm = Assembly(solution)
    eng = ClearanceEngine(asm, solution.design.check.mesh_gap)
    st = asm.state(0.0)
    return asm, eng, st, eng.evaluate(st)


def test_conjugate_flank_touches_in_region_one(setup, solution):
    asm, eng, st, c = setup
    lo, hi = solution.domain.regions["I"]
    inside = (st.phi > lo + 1e-3) & (st.phi < hi - 1e-3)
    assert inside.sum() >= 2
    # in region I the flexspline touches the envelope (curves 1 and 3 are the flank): gap at round-off
    assert np.abs(c.right[inside]).max() < 1e-6
    assert (c.left[inside & (st.phi > 0.01)] > 1e-4).all()       # the other flank is free


def test_mirror_symmetry_of_the_two_flanks(setup):
    _, _, st, c = setup
    i = np.arange(1, 80)
    j = (160 - i) % 160                          # tooth at −φ
    assert np.allclose(st.phi[i], -st.phi[j], atol=1e-12)
    assert np.allclose(c.left[i], c.right[j], atol=2e-6)
    # to 1e-8 rad: the second half of the teeth takes the first half's numbers (a half-turn symmetric state,
    # whose twins agree to 0.14 nm, i.e. 5e-9 rad at the pitch radius)
    assert np.allclose(c.play_ccw[i], c.play_cw[j], atol=1e-8, equal_nan=True)


def test_flank_clearance_matches_an_independent_polygon_distance(setup):
    """Every circular-spline vertex (off the root lands) goes to the nearer half of the tooth (split on
    its axis); the smallest distance per half, by shapely, is that flank's clearance. Where the bore
    crosses the tooth's axis, the crossing point belongs to both halves (tooth 30 faces a flank with its
    tip: without it each half's minimum is a chord of the bore off, 4 µm). The tip lands are exact arcs,
    given a point every 5 µm."""
    asm, eng, st, c = setup
    segs = [s for s in asm.cs.circular_spline_outline(asm.cs_per_mm).segments if s.label != "root-land"]
    parts = [s.polyline(0.005) if s.kind == "arc" else s.points for s in segs]
    for i in (3, 10, 20, 30, 60):
        n = st.axis[i]
        t = np.array([-n[1], n[0]])
        x1 = (st.teeth[i] - st.origin[i]) @ t
        near = [P for P in parts if np.linalg.norm(P - st.origin[i], axis=1).min() < 2.5]
        on_axis = []
        for P in near:
            u = (P - st.origin[i]) @ t
            k = np.nonzero((u[:-1] < 0) != (u[1:] < 0))[0]
            on_axis.append(P[k] + (P[k + 1] - P[k]) * (u[k] / (u[k] - u[k + 1]))[:, None])
        walls = np.concatenate(near + on_axis)
        q = walls[np.linalg.norm(walls - st.origin[i], axis=1) < 2.5]
        pts = shapely.points(q)
        k = int(np.argmax(x1 > 0))                    # split the chord across the axis on the axis
        P = st.teeth[i]
        cross = P[k - 1] + (P[k] - P[k - 1]) * (-x1[k - 1] / (x1[k] - x1[k - 1]))
        dl = shapely.distance(pts, shapely.LineString(np.vstack([P[:k], cross])))
        dr = shapely.distance(pts, shapely.LineString(np.vstack([cross, P[k:]])))
        # the chords of the flexspline polygon make shapely's distance up to the sag larger
        ax = np.isin(np.arange(len(q)), np.nonzero(np.abs((q - st.origin[i]) @ t) < 1e-12)[0])
        assert c.left[i] == pytest.approx(dl[(dl <= dr) | ax].min(), abs=2.5 * asm.sag), i
        assert c.right[i] == pytest.approx(dr[(dr <= dl) | ax].min(), abs=2.5 * asm.sag), i


def test_backlash_is_the_rotation_that_closes_the_gap(setup):
    """Rotate one tooth about the axis by its computed play: it just touches the circular spline."""
    asm, eng, st, c = setup
    ring = _ring(asm)
    shapely.prepare(ring)
    for i in (6, 15, 24):
        tooth = st.teeth[i]
        for play, sgn in ((c.play_ccw[i], 1), (c.play_cw[i], -1)):
            assert play > 0
            margin = max(0.03 * play, 4 * asm.sag / asm.r_add)     # beyond the polygons' chord error
            for delta, expect in ((-margin, False), (margin, True)):
                a = sgn * (play + delta)
                R = np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])
                assert shapely.intersects(ring, shapely.LineString(tooth @ R.T)) == expect, (i, sgn, delta)


def test_teeth_in_mesh_follow_the_stated_rule(setup):
    asm, eng, st, c = setup
    rule = (c.depth > 0) & (np.minimum(c.left, c.right) < asm.fs.design.check.mesh_gap)
    assert np.array_equal(rule, c.engaged)
    r_tip = np.hypot(*st.teeth.reshape(-1, 2).T).reshape(st.teeth.shape[:2]).max(axis=1)
    assert np.allclose(c.depth, r_tip - asm.r_add)


def test_teeth_in_mesh_beside_the_paper(setup):
    """Paper: about 112 of 160 (70 %), 28 of the 40 in the first quadrant. hdgear counts 106 and 27 at
    θ = 0 with the default addendum clearance c1 = 0.1·m (the paper does not give its c1; with c1 = 0.01 mm
    the same rule gives 110 and 28)."""
    _, _, st, c = setup
    first = ((st.theta + st.phi) % (2 * np.pi)) < np.pi / 2
    total, quadrant = int(c.engaged.sum()), int((c.engaged & first).sum())
    assert first.sum() == 40
    assert abs(total - 112) <= 8 and abs(quadrant - 28) <= 2
    assert total == 106 and quadrant == 27        # what this rule gives today; a change must be deliberate


def test_root_and_tip_clearances_are_the_radial_clearances_at_the_major_axis(setup, solution):
    _, _, st, c = setup
    d = solution.design
    assert c.tip[0] == pytest.approx(d.dedendum_clearance, abs=2e-3)
    assert c.root[0] == pytest.approx(d.addendum_clearance, abs=5e-3)


@pytest.mark.parametrize("bound", [0.01, 0.05])
def test_distance_near_the_ring_is_exact_below_its_bound_and_a_lower_bound_above(setup, bound):
    """signed_distance_near skips the search for points whose grid bound (a node's exact distance less the
    step to it) is above ``bound``: every value at or below ``bound`` must be the exact distance, every
    other value above ``bound`` and no more than the exact one. The points fill space 0 and its teeth,
    both sides of the bore, and run off the grid."""
    asm, eng, _, _ = setup
    rng = np.random.default_rng(7)
    a = rng.uniform(-1.3, 1.3, 40_000) * asm.pitch_circ
    r = rng.uniform(asm.r_add - 0.2, asm.r_ded + 0.3, a.size)
    P = np.stack([r * np.cos(a), r * np.sin(a)], -1)
    exact = eng.signed_distance_to_cs(P)
    got = eng.signed_distance_near(P, bound)
    low = (got <= bound) | (exact <= bound)
    assert np.array_equal(got[low], exact[low])
    assert (got[~low] > bound).all() and (got[~low] <= exact[~low]).all()
    # the grid itself: a bound everywhere on it, and tight to its step
    lo, step, shape, grid = eng._grid
    assert step == 0.01 and grid.size <= 40_000
    ij = np.rint((P - lo) / step).astype(int)
    on = (ij >= 0).all(axis=1) & (ij < shape).all(axis=1)
    node = lo + ij[on] * step
    lower = grid[ij[on, 0], ij[on, 1]] - np.linalg.norm(P[on] - node, axis=1)
    assert on.mean() > 0.5 and (lower <= exact[on] + 1e-12).all()
    assert (exact[on] - lower).max() <= step * np.sqrt(2) + 1e-12
    # and it saves work: most of the points near the tip circle that are far from the bore are skipped
    assert ((got > bound) & (got < exact)).sum() > 0.2 * (exact > bound).sum()
    # every point skipped (sweep seed 5050 once crashed on it), and none given
    far = P[(got > bound) & (got < exact)][:50]
    assert np.array_equal(eng.signed_distance_near(far, bound), got[(got > bound) & (got < exact)][:50])
    assert eng.signed_distance_near(P[:0], bound).shape == (0,) == eng.signed_distance_to_cs(P[:0]).shape


def test_the_distance_grid_of_a_large_module_keeps_its_node_count_and_its_bound():
    """The grid's area grows with the module squared; at module 3 its step grows instead (40,000 nodes at
    most, the review measured 10 grids taking 102 s of a 112 s check without that), and the bound holds."""
    from conftest import COARSE

    from hdgear.analysis.clearance import GRID_NODES
    from hdgear.design import default_design
    from hdgear.solution import solve
    sol = solve(default_design().with_changes(**{**COARSE, "gear": {**COARSE["gear"], "module": 3.0},
                                                  "tooth": {"rho_a": 4.5, "rho_f": 4.8}, "flexspline": {"d": 3.0}}))
    asm = Assembly(sol)
    eng = ClearanceEngine(asm, 0.01)
    lo, step, shape, grid = eng._grid
    assert grid.size <= GRID_NODES * 1.02 and step > 0.01
    rng = np.random.default_rng(5)
    a = rng.uniform(-1.2, 1.2, 20_000) * asm.pitch_circ
    r = rng.uniform(asm.r_add - 0.3, asm.r_ded + 0.3, a.size)
    P = np.stack([r * np.cos(a), r * np.sin(a)], -1)
    exact = eng.signed_distance_to_cs(P)
    got = eng.signed_distance_near(P, 0.05)
    low = (got <= 0.05) | (exact <= 0.05)
    assert np.array_equal(got[low], exact[low]) and (got[~low] <= exact[~low]).all()


def test_the_distance_grid_is_made_once_per_circular_spline():
    """Engines of one circular spline (a check's sections, the relief's, the design section's) share its
    grid, which holds the values a fresh one computes; another circular spline gets its own."""
    from conftest import COARSE

    from hdgear.analysis import clearance
    from hdgear.design import default_design
    from hdgear.solution import solve
    from hdgear.analysis.relief import section_solution
    from hdgear.geometry.coning import Coning
    sol = solve(default_design().with_changes(**COARSE))
    a = ClearanceEngine(Assembly(sol), 0.01)
    coning = Coning.of(sol.design)
    end = section_solution(sol, coning, float(coning.width))       # the face's other end: its own deformation
    assert end is not sol
    b = ClearanceEngine(Assembly(end, sol), 0.02)
    ga, gb = a._grid, b._grid
    assert ga is gb and not ga[3].flags.writeable
    fresh = a._make_grid()
    assert all(np.array_equal(x, y) for x, y in zip(ga, fresh))
    other = solve(default_design().with_changes(**{**COARSE, "circular_spline": {"backlash": 0.004}}))
    assert ClearanceEngine(Assembly(other), 0.01)._grid is not ga
    assert len(clearance._GRIDS) <= clearance._GRIDS_KEPT
