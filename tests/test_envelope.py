"""The envelope (eq. 12) and the conjugate domain: the paper reproduced, every root checked."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import brentq

PAPER_I_LOW = -1.04536
PAPER_II_HIGH = 53.7667


def test_paper_regions_reproduced(solution):
    lo_I = np.degrees(solution.domain.regions["I"][0])
    hi_II = np.degrees(solution.domain.regions["II"][1])
    assert abs(lo_I - PAPER_I_LOW) < 0.05
    assert abs(hi_II - PAPER_II_HIGH) < 0.05
    # and docs/method.md's independently computed values, tighter
    assert lo_I == pytest.approx(-1.028, abs=1e-3)
    assert hi_II == pytest.approx(53.741, abs=1e-3)


def test_region_ends_lie_where_algorithm_md_puts_them(solution):
    d = solution.domain
    c1, c3, c4 = d.branch(1), d.branch(3), d.branch(4)
    assert np.argmin(c3.phi) == np.argmax(c3.s)                 # region I lowest at s = l2
    assert c3.s.max() == pytest.approx(solution.tooth.l2, abs=1e-15)
    assert np.argmax(d.branch(2).phi) == np.argmin(d.branch(2).s)  # region II highest at s = 0
    assert np.degrees(c4.phi.max()) == pytest.approx(60.08, abs=0.01)
    assert c1.s.min() == 0.0


def test_every_root_is_at_round_off(solution, second_solution):
    for sol in (solution, second_solution):
        for b in sol.domain.branches:
            assert np.abs(b.residual).max() <= 1e-9
            # recomputed independently of the stored residual
            assert np.abs(sol.envelope.f(b.s, b.phi)).max() <= 1e-9


def test_analytic_f_matches_finite_differences_of_x2(solution):
    env = solution.envelope
    rng = np.random.default_rng(1)
    s = rng.uniform(0, solution.tooth.l2, 200)
    phi = rng.uniform(-1.2, 1.2, 200)
    h = 1e-6
    Xs = (env.point(s + h, phi)[0] - env.point(s - h, phi)[0]) / (2 * h)
    Xp = (env.point(s, phi + h)[0] - env.point(s, phi - h)[0]) / (2 * h)
    f_fd = Xs[:, 0] * Xp[:, 1] - Xp[:, 0] * Xs[:, 1]
    np.testing.assert_allclose(env.f(s, phi), f_fd, atol=1e-7)


def _independent_roots(env, s):
    """Roots of eq. (12) at one s, by finite differences of X2 and scalar Brent: no shared code path."""
    def f(phi):
        h = 1e-7
        Xs = (env.point([s + h], [phi])[0] - env.point([s - h], [phi])[0])[0] / (2 * h)
        Xp = (env.point([s], [phi + h])[0] - env.point([s], [phi - h])[0])[0] / (2 * h)
        return Xs[0] * Xp[1] - Xp[0] * Xs[1]
    grid = np.radians(np.linspace(-89.9, 89.9, 1799))
    vals = np.array([f(p) for p in grid])
    idx = np.nonzero(np.sign(vals[:-1]) * np.sign(vals[1:]) < 0)[0]
    return np.array([brentq(f, grid[i], grid[i + 1], xtol=1e-14) for i in idx])


@pytest.mark.parametrize("frac", [0.0, pytest.param(0.2, marks=pytest.mark.full), pytest.param(0.4, marks=pytest.mark.full),
                                  0.6, pytest.param(0.9, marks=pytest.mark.full), 1.0])
def test_roots_agree_with_an_independent_scan(solution, frac):
    t = solution.tooth
    s = frac * t.l2 if frac < 1 else t.l2
    if solution.domain.folds and min(f.s for f in solution.domain.folds) < s < max(f.s for f in solution.domain.folds):
        pytest.skip("inside the cusp gap")
    ours = sorted(float(np.interp(s, b.s, b.phi)) for b in solution.domain.branches
                  if b.s.min() <= s <= b.s.max())
    theirs = _independent_roots(solution.envelope, s)
    assert len(ours) == len(theirs) == 2
    assert np.abs(np.subtract(ours, theirs)).max() < 1e-6


def test_labels_follow_the_arcs_and_the_sign_of_f(solution):
    t = solution.tooth
    for b in solution.domain.branches:
        if b.arc == "convex":
            assert b.s.max() <= t.l1 + 1e-15
        else:
            assert b.s.min() >= t.l1 - 1e-15
        inner = slice(1, -1)
        h = 1e-6
        slope = (solution.envelope.f(b.s[inner], b.phi[inner] + h) - solution.envelope.f(b.s[inner], b.phi[inner] - h))
        want = -1 if b.region == "I" else 1
        assert np.all(np.sign(slope) == want)
    assert [b.curve for b in solution.domain.branches] == [1, 2, 3, 4]


def test_folds_are_exact_and_bound_a_root_free_gap(solution):
    env = solution.envelope
    folds = {f.arc: f for f in solution.domain.folds}
    assert set(folds) == {"convex", "concave"}
    t = solution.tooth
    assert folds["convex"].s < t.l1 < folds["concave"].s
    for f in folds.values():
        assert abs(f.residual) <= 1e-12
        h = 1e-5
        fp = (env.f(f.s, f.phi + h) - env.f(f.s, f.phi - h)) / (2 * h)
        assert abs(fp) < 1e-6
    # inside the gap no root at all, on a fine φ grid
    s = np.linspace(folds["convex"].s, folds["concave"].s, 12)[1:-1]
    grid = np.radians(np.linspace(-89.9, 89.9, 20001))
    F = env.f_grid(s, grid)
    assert np.all(np.sign(F[:, :-1]) * np.sign(F[:, 1:]) > 0)
    # the inner ends of the regions are the fold angles, next to the cusp at B
    assert solution.domain.regions["I"][1] == pytest.approx(max(folds["convex"].phi, folds["concave"].phi))


def test_arcs_meet_at_b_in_position_and_direction(solution, second_solution):
    for sol in (solution, second_solution):
        t = sol.tooth
        eps = 1e-13
        p0, d0, _ = t.evaluate([t.l1 - eps])
        p1, d1, _ = t.evaluate([t.l1 + eps])
        assert np.linalg.norm(p0 - p1) <= 1e-9
        assert np.linalg.norm(d0 - d1) <= 1e-9
        # direction inclined delta to Y1
        assert np.degrees(np.arctan2(d0[0, 0], -d0[0, 1])) == pytest.approx(np.degrees(t.delta), abs=1e-9)
        # the flank runs from the tip line to the root line
        assert t.A[1] == pytest.approx(t.y_tip, abs=1e-12)
        assert t.C[1] == pytest.approx(t.y_root, abs=1e-12)


def test_second_design_solves_cleanly(second_solution):
    d = second_solution.domain
    assert {b.curve for b in d.branches} == {1, 2, 3, 4}
    # pinned against an independent re-implementation from docs/method.md (quad for φ1,
    # complex-step μ', Brent on a 1801-point scan) made by a reviewer
    assert np.degrees(d.regions["I"][0]) == pytest.approx(-1.556529, abs=2e-6)
    assert np.degrees(d.regions["II"][1]) == pytest.approx(55.629799, abs=2e-6)
    assert not d.folds                       # this design's curves run through B
    for b in d.branches:
        assert b.s.size >= 100
