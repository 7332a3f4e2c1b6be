"""A cup flexspline's coning: the deformation along the axis, the design section, the relieved tooth,
the 2D check at every section and the 3D check on the coned rim (docs/method.md §12)."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest
import shapely
from conftest import COARSE

from hdgear.analysis.check import run_check
from hdgear.analysis.relief import Relief, relief_of, section_solution
from hdgear.design import default_design, load_design
from hdgear.errors import DesignError
from hdgear.geometry.coning import Coning
from hdgear.solution import solve


# ------------------------------------------------------------------ the model
def test_the_deformation_falls_linearly_to_the_diaphragm():
    d = default_design()
    c = Coning.of(d)
    v = d.resolved_values()["flexspline"]
    assert c.pivot == v["cup_length"] - v["diaphragm_thickness"] == 37.0
    assert c.design_z == 0.0                                   # default: the open end
    assert c.w0_coef_at(0.0) == d.wave.w0_coef
    z = np.array([1.0, 3.0, 7.5, 20.0])
    assert c.w0_coef_at(z) == pytest.approx(1.03 * (37.0 - z) / 37.0, rel=1e-15)
    assert c.w0_coef_at(37.0) == 0.0 and c.w0_coef_at(40.0) == 0.0     # the closed end is round
    assert c.slope == pytest.approx(-1.03 * 0.3958 / 37.0)
    # the lean's effect on a transverse section: a fifth of a µm at the tooth tip
    h = d.flexspline.d / 2 + (d.tooth.ha_coef + d.tooth.hf_coef) * d.gear.module
    assert 0.1e-3 < c.tilt_bound(h) < 0.3e-3


def test_the_design_section_takes_millimetres_or_words():
    d = default_design()
    for word, z in (("open_end", 0.0), ("middle", 3.75), ("inner_end", 7.5)):
        c = Coning.of(d.with_changes(flexspline={"design_section": word}))
        assert c.design_z == z and c.w0_coef_at(z) == 1.03
    c = Coning.of(d.with_changes(flexspline={"design_section": 2.5}))
    assert c.design_z == 2.5
    assert list(c.sections(5)) == [0.0, 1.875, 2.5, 3.75, 5.625, 7.5]     # the design section added
    with pytest.raises(DesignError, match=r"flexspline.design_section.*\[0, 7.5\] mm"):
        d.with_changes(flexspline={"design_section": 8.0})
    with pytest.raises(DesignError, match="did you mean 'middle'"):
        d.with_changes(flexspline={"design_section": "midle"})
    with pytest.raises(DesignError, match="flexspline.coning"):
        d.with_changes(flexspline={"coning": "yes"})
    with pytest.raises(DesignError, match=r"check.sections.*\[2, 41\]"):
        d.with_changes(check={"sections": 1})


def test_a_ring_is_deformed_alike_in_every_section():
    d = default_design().with_changes(flexspline={"type": "ring"})
    c = Coning.of(d)
    assert not c.cup and c.slope == 0.0
    assert np.all(c.w0_coef_at(np.linspace(0, 7.5, 9)) == d.wave.w0_coef)
    assert c.section_design(d, 7.5) is d
    assert d.coning == "none" and relief_of(solve(d)) is None


def test_a_sections_circular_spline_is_the_designs():
    d = default_design()
    c = Coning.of(d)
    dz = c.section_design(d, 7.5)
    assert dz.wave.w0_coef == pytest.approx(1.03 * 29.5 / 37.0)
    assert dz.derived.r_add_circ == pytest.approx(d.derived.r_add_circ, abs=1e-12)
    assert dz.derived.r_ded_circ == pytest.approx(d.derived.r_ded_circ, abs=1e-12)


# ------------------------------------------------------------------ the check across the face
@pytest.fixture(scope="module")
def ring_check():
    sol = solve(default_design().with_changes(**COARSE).with_changes(flexspline={"type": "ring"}))
    return sol, run_check(sol, angles=4, with_3d=False)


def test_a_rings_sections_are_todays_result(ring_check):
    sol, r = ring_check
    assert [s.z for s in r.sections] == list(np.linspace(0.0, r.width, 5))
    plain = run_check(sol, angles=4, with_3d=False, sections=False)
    for s in r.sections:
        assert s.w0_coef == sol.design.wave.w0_coef
        assert s.min_clearance == plain.min_clearance and s.max_penetration == max(a.depth_2d for a in plain.angles)
        assert s.engaged_teeth == plain.angles[0].engaged and s.relief_depth is None
    assert r.interference == plain.interference is False
    assert r.to_json()["coning"] == "none"


@pytest.fixture(scope="module")
def straight_cup():
    """The default cup with straight teeth (coning none): the design section is the open end."""
    d = default_design().with_changes(flexspline={"coning": "none"})
    sol = solve(d)
    return sol, run_check(sol, angles=4, with_3d=False)


def test_a_straight_cup_interferes_away_from_the_design_section(straight_cup):
    sol, r = straight_cup
    secs = r.sections
    assert [s.z for s in secs] == [0.0, 1.875, 3.75, 5.625, 7.5]
    assert secs[0].design_section and secs[0].max_penetration < 2 * r.sag
    depth = [s.max_penetration for s in secs]
    assert all(b > a for a, b in zip(depth[1:], depth[2:]))            # deeper towards the diaphragm
    assert depth[-1] == pytest.approx(0.0488, abs=0.001)              # 48.8 µm at the inner end
    assert r.interference and not r.interference_2d and r.interference_sections
    assert secs[-1].interfering_teeth and set(secs[-1].interfering_teeth) <= set(r.interfering_teeth)
    j = r.to_json()
    assert j["design_section_mm"] == 0.0 and j["coning"] == "none"
    last = j["sections"][-1]
    assert last["z_mm"] == 7.5 and last["w0_coef"] == pytest.approx(1.03 * 29.5 / 37)
    assert last["max_penetration_mm"] == depth[-1] and last["interfering_teeth"]
    assert "z =   7.500 mm" in r.summary() and "INTERFERENCE" in r.summary()


def test_the_inner_ends_depth_matches_an_independent_polygon_check(straight_cup):
    """At z = width: the flexspline outline built by hdgear.geometry.gears (not the check's Assembly) at
    that section's w0, intersected with the circular spline's ring by shapely, depth by the largest
    inscribed circle: equal to the section's penetration to 1 µm."""
    sol, r = straight_cup
    c = Coning.of(sol.design)
    sec = section_solution(sol, c, 7.5)
    bore = sol.circular_spline_outline(400.0).polygon(0.005)
    ring = shapely.Polygon(sol.design.derived.r_ded_circ * 1.1 * np.c_[np.cos(np.linspace(0, 2 * np.pi, 720)),
                                                                      np.sin(np.linspace(0, 2 * np.pi, 720))],
                           [bore[::-1]])
    deepest = 0.0
    for theta in r.thetas:
        fs = sec.flexspline_outline(float(theta)).polygon(0.005)
        band = shapely.Polygon(fs, [sec.neutral_offset(float(theta), -sol.tooth.y_root, 4096)[::-1]])
        inter = shapely.intersection(band, ring)
        for g in shapely.get_parts(inter):
            if g.area > 1e-9:
                deepest = max(deepest, 2 * shapely.length(shapely.maximum_inscribed_circle(g, 1e-5)))
    assert deepest == pytest.approx(r.sections[-1].max_penetration, abs=1e-3)


def test_check_cli_exits_1_for_a_straight_cup_and_names_z(tmp_path):
    d = default_design().with_changes(name="straight", flexspline={"coning": "none"})
    path = d.save(tmp_path / "straight.toml")
    out = subprocess.run([sys.executable, "-m", "hdgear", "check", str(path), "--json", "--angles", "2", "--no-3d"],
                         capture_output=True, text=True, cwd=tmp_path)
    assert out.returncode == 1, out.stderr
    j = json.loads(out.stdout)
    assert j["interference"] and j["interference_sections"] and not j["interference_2d"]
    bad = [s for s in j["sections"] if s["interfering_teeth"]]
    assert bad and bad[-1]["z_mm"] == 7.5 and bad[-1]["max_penetration_mm"] > 0.04
    assert {"z_mm", "w0_coef", "max_penetration_mm", "min_clearance_mm", "engaged_teeth"} <= set(j["sections"][0])


# ------------------------------------------------------------------ the relief
@pytest.fixture(scope="module")
def coarse_relief():
    sol = solve(default_design().with_changes(**COARSE))
    return sol, relief_of(sol)


def test_the_relief_clears_every_section_by_its_allowance(coarse_relief):
    sol, R = coarse_relief
    assert isinstance(R, Relief) and list(R.zs) == list(np.linspace(0.0, 7.0, 5))
    design = R.sections[0]
    assert design.z == 0.0 and design.depth == 0.0 and np.array_equal(design.points, R.base)
    c_far = sol.design.relief_clearance
    for s in R.sections[1:]:
        assert s.unrelieved_clearance < -0.01                    # without relief: tens of µm in
        assert s.allowance == pytest.approx(c_far * s.z / 7.0)
        assert s.clearance == pytest.approx(s.allowance, abs=2e-6)   # every placement, not only the nearest
        assert s.depth > -s.unrelieved_clearance                # the swept region is thicker than one angle's
        a, b = s.relieved_span
        assert 0 < a and b < len(R.base) - 1                     # the root corners C do not move
        assert shapely.LineString(s.points).is_simple
    depths = [s.depth for s in R.sections]
    assert all(b > a for a, b in zip(depths, depths[1:]))


def test_the_relief_depth_is_the_swept_depth_plus_the_allowance(straight_cup):
    """At the inner end of the default cup, independently of the relief's own distance field: the circular
    spline's ring (its outline polygon) placed in the unrelieved tooth's frame at every tooth and every one
    of 32 angles of a mesh period, each overlap with the tooth and their union by shapely. The relief's
    thickness is the union's depth plus the allowance; one angle's overlap (what coning = "none" reports)
    is thinner than the union by what the tooth's path through the mesh adds."""
    sol, straight = straight_cup
    relieved = solve(default_design())
    R = relief_of(relieved)
    far = R.sections[-1]
    sec = section_solution(relieved, R.coning, far.z)
    zc = sol.design.gear.z_circ
    pitch = 2 * np.pi / zc
    ring_r = sol.design.derived.r_ded_circ * 1.1
    ring = shapely.Polygon(ring_r * np.c_[np.cos(np.linspace(0, 2 * np.pi, 1440)),
                                          np.sin(np.linspace(0, 2 * np.pi, 1440))],
                           [sol.circular_spline_outline(400.0).polygon(0.002)[::-1]])
    wedge = lambda k: shapely.Polygon([(0, 0)] + [(2 * ring_r * np.cos(a), 2 * ring_r * np.sin(a))  # noqa: E731
                                                  for a in (k + np.linspace(-1.5, 1.5, 7)) * pitch])
    sectors = {}                                   # the ring around each space, cut once
    B = R.base
    bottom = B[:, 1].min() - 0.2
    tooth = shapely.Polygon(np.r_[B, [[B[-1, 0], bottom], [B[0, 0], bottom]]])
    pieces, single = [], 0.0
    for theta in np.arange(32) * pitch / 32:
        O, n, phi = sec.tooth_frames(float(theta))
        tip = np.linalg.norm(O + B[:, 1].max() * n, axis=1)
        for o, nn in zip(O[(tip > tip.max() - 0.5) & (np.abs(phi) < np.pi / 2)],
                         n[(tip > tip.max() - 0.5) & (np.abs(phi) < np.pi / 2)]):
            k = int(np.rint(np.arctan2(o[1], o[0]) / pitch)) % zc
            if k not in sectors:
                sectors[k] = shapely.intersection(ring, wedge(k))
            t = np.array([-nn[1], nn[0]])
            local = shapely.transform(sectors[k], lambda G: np.c_[(G - o) @ t, (G - o) @ nn])
            overlap = shapely.intersection(local, tooth)
            if overlap.area > 1e-12:
                pieces.append(overlap)
                single = max([single] + [2 * shapely.length(shapely.maximum_inscribed_circle(g, 1e-6))
                                         for g in shapely.get_parts(overlap) if g.area > 0])
    union = shapely.union_all(pieces)
    swept = max(2 * shapely.length(shapely.maximum_inscribed_circle(g, 1e-6))
                for g in shapely.get_parts(union) if g.area > 0)
    assert far.depth == pytest.approx(swept + far.allowance, abs=1e-4)          # 0.03 µm measured
    assert single == pytest.approx(straight.sections[-1].max_penetration, abs=1e-3)
    assert single < swept < single + 0.002                                        # 0.76 µm measured
    assert far.depth < -far.unrelieved_clearance + far.allowance + 0.005


def test_the_sections_made_on_threads_are_the_ones_made_one_at_a_time(coarse_relief, monkeypatch):
    """The relief's sections are made two at a time on threads: each must be, bit for bit, what one
    thread alone makes, and a failing section must raise for the first z, in order, that fails."""
    from hdgear.analysis import relief as RL
    sol, R = coarse_relief
    monkeypatch.setattr(RL, "SECTION_THREADS", 1)
    alone = Relief(sol).sections
    monkeypatch.setattr(RL, "SECTION_THREADS", 2)
    from hdgear.child import usable_cores
    if usable_cores() < 2:
        pytest.skip("one core: no threads")
    fresh = Relief(sol)
    made = fresh.sections
    assert [s.z for s in made] == [s.z for s in alone] == list(R.zs)
    for a, b in zip(alone, made):
        assert np.array_equal(a.points, b.points) and np.array_equal(a.relief, b.relief)
        assert (a.clearance, a.unrelieved_clearance) == (b.clearance, b.unrelieved_clearance)

    import threading
    import time
    real = RL.Relief._section
    ran_on = set()

    def failing(self, z, *rest):
        ran_on.add(threading.current_thread().name.split("_")[0])
        if z == 1.75:                          # the first to fail in z, the last to fail in time
            time.sleep(0.5)
            raise DesignError("flexspline.coning", "relief", f"made to fail at z = {z:g}")
        if z > 1.75:
            raise DesignError("flexspline.coning", "relief", f"made to fail at z = {z:g}")
        return real(self, z, *rest)
    failing_relief = Relief(sol)
    failing_relief._layout                     # its trial section is made before the threads start
    monkeypatch.setattr(RL.Relief, "_section", failing)
    with pytest.raises(DesignError, match="at z = 1.75"):
        failing_relief.sections
    assert ran_on == {"hdgear-relief"}         # every section on the pool's threads


def test_between_sections_the_relief_follows_its_neighbours(coarse_relief):
    sol, R = coarse_relief
    P, (depth, allowance) = R.tooth_at(2.625)
    lo, hi = R.sections[1], R.sections[2]
    assert lo.depth <= depth <= hi.depth
    box_lo, box_hi = np.minimum(lo.points, hi.points), np.maximum(lo.points, hi.points)
    assert np.all(P >= box_lo - 1e-12) and np.all(P <= box_hi + 1e-12)   # on the chord: no overshoot
    u = (2.625 - lo.z) / (hi.z - lo.z)
    assert np.abs(P - ((1 - u) * lo.points + u * hi.points)).max() < 1e-12
    with pytest.raises(ValueError):
        R.tooth_at(7.5)


def test_the_relieved_cup_passes_in_every_section_and_in_3d(coarse_relief):
    sol, R = coarse_relief
    r = run_check(sol, angles=3)
    assert not r.interference, r.summary()
    assert [s.relief_depth for s in r.sections][0] is None or r.sections[0].relief_depth == 0.0
    for s in r.sections[1:]:
        assert s.max_penetration < r.tolerance and s.relief_depth > 0
    assert r.interference_3d is False and r.to_json()["teeth_only_3d"] == []


def test_the_3d_check_finds_a_straight_cups_interference_with_its_axial_extent():
    d = default_design().with_changes(**COARSE).with_changes(flexspline={"coning": "none"})
    sol = solve(d)
    r = run_check(sol, angles=2)
    assert r.interference_3d and r.interference_sections
    pieces = r.interferences_3d
    assert pieces and all(p["flank"] in ("left", "right") for p in pieces)
    width = r.width
    deepest = max(pieces, key=lambda p: p["depth_mm"])
    # deepest at the inner end, where the section runs at the smallest w0
    assert deepest["deepest_at_z_mm"] > 0.9 * width and deepest["z_mm"][1] > 0.95 * width
    inner = r.sections[-1]
    assert deepest["depth_mm"] == pytest.approx(inner.max_penetration, abs=max(4 * r.sag, 0.02 * inner.max_penetration))
    assert set(p["tooth"] for p in pieces) <= set(r.interfering_teeth)


def test_only_the_3d_check_sees_a_relief_that_undercuts_between_sections(monkeypatch):
    """A planted fault between the sampled sections: the relief interpolated along the axis by a smooth
    cubic (PCHIP) instead of the chord, with no allowance. PCHIP flattens where a point's relief starts
    from zero and falls short of what the section between needs (the law hdgear used first). Every 2D
    section (the relief's own) is clear; the 3D check, slicing between them, finds the teeth."""
    from scipy.interpolate import PchipInterpolator

    from hdgear.analysis import relief as RL

    def pchip_tooth_at(self, z):
        for sec in self.sections:
            if sec.z == z:
                return sec.points, (sec.depth, sec.allowance)
        P = PchipInterpolator(self.zs, np.stack([s.points for s in self.sections]), axis=0)(z)
        return P, (RL.removed_thickness(self.base, P), self.allowance(z))

    monkeypatch.setattr(RL.Relief, "tooth_at", pchip_tooth_at)
    sol = solve(default_design().with_changes(**COARSE).with_changes(flexspline={"relief_clearance": 0.0}))
    r = run_check(sol, angles=4)
    assert not r.interference_2d and not r.interference_sections
    assert r.interference_3d and r.interference
    assert r.teeth_only_3d and r.teeth_only_3d == r.interfering_teeth
    relief_z = list(relief_of(sol).zs)
    for p in r.interferences_3d:
        # between two relief sections, away from both
        assert all(abs(p["deepest_at_z_mm"] - z) > 0.1 for z in relief_z), p
    assert "INTERFERENCE" in r.summary()


def test_the_3d_check_cuts_a_coned_band_to_the_teeth_that_reach_the_ring():
    """The coned band cut to the teeth that can reach the circular spline (C-shaped windows, and the
    teeth's tops alone, which the check uses) intersects the ring as the whole band does: the same volume, depth and pieces, on a straight coarse cup that interferes; both
    lobes, and one lobe counted twice (as for a state symmetric under a half turn: this one is, to the
    7 nm of its rotation relation). Every tooth left out lies inside the ring's tip circle in every
    section, or its twin is checked."""
    from hdgear.analysis.assembly import Assembly, mesh_period
    from hdgear.analysis.check import SAG_PER_TOLERANCE, coned_sections
    from hdgear.mesh.interference3d import ManifoldCheck, _levels

    sol = solve(default_design().with_changes(**COARSE).with_changes(flexspline={"coning": "none"},
                                                                      check={"sections": 3}))
    tol = sol.design.check.interference_tol
    asm = Assembly(sol, sag=tol / SAG_PER_TOLERANCE)
    theta = 0.45 * mesh_period(asm.z_circ)
    (outline,), (wall,) = coned_sections(sol, asm, [theta])
    check = ManifoldCheck(asm.cs_outline, asm.r_ded + 2.0 * sol.design.gear.module, 7.0, tol)
    whole = check.intersect(theta, outline, wall)
    assert whole.depth > 0.02
    N = outline.shape[1]
    key = lambda p: (round(p[1], 2), round(p[2], 2), round(p[5] * 1e3, 1))   # noqa: E731
    for sym, runs in ((False, 2), (True, 1)):
        windows, copies = check.reach_windows(outline, wall, asm.z_flex, sym)
        assert len(windows) == runs and copies == (2.0 if sym else 1.0)
        kept = np.concatenate([o for o, _ in windows])
        assert len(kept) < N * (1.0 if runs == 2 else 0.5)
        left_out = np.setdiff1d(np.arange(N), kept)
        reach = np.hypot(outline[:, left_out, 0], outline[:, left_out, 1]).max(axis=0) > check.r_tip - tol
        assert np.isin((left_out[reach] + N // 2) % N, kept).all() if sym else not reach.any()
        windowed = check._measure(theta, check.ring ^ check.windowed_band(outline, wall, windows), copies,
                                  levels=_levels(outline[..., 2]))
        # the tooth tops (what intersect uses): each tooth that reaches, from a point inside the tip circle
        # less twice the tolerance in every section to another; every point left out is inside it too
        caps, copies = check.tooth_caps(outline, asm.z_flex, sym)
        assert copies == (2.0 if sym else 1.0)
        r = np.hypot(outline[..., 0], outline[..., 1]).max(axis=0)
        inner = check.r_tip - 2.0 * tol
        assert all(r[o[0]] < inner and r[o[-1]] < inner for o in caps)
        kept = np.concatenate(caps)
        assert len(kept) < 0.7 * len(np.concatenate([o for o, _ in windows]))
        left_out = np.setdiff1d(np.arange(N), kept)
        assert np.isin((left_out[r[left_out] > inner] + N // 2) % N, kept).all() if sym else \
            not (r[left_out] > inner).any()
        for cut in (windowed, check.intersect(theta, outline, wall, sym, asm.z_flex)):
            assert cut.depth == pytest.approx(whole.depth, abs=1e-6)
            assert cut.volume == pytest.approx(whole.volume, rel=1e-4)
            assert sorted(map(key, cut.pieces)) == sorted(map(key, whole.pieces))
        # the tops and the windows measure the same lobe (counted twice where symmetric): the same pieces in
        # the same order, the same volume but for manifold3d's round-off
        assert cut.volume == pytest.approx(windowed.volume, rel=1e-6)
        assert np.allclose([p[1:3] for p in cut.pieces], [p[1:3] for p in windowed.pieces], atol=1e-6, rtol=0)


def test_a_relieved_tooth_out_of_mesh_gets_a_bound_and_every_tooth_in_mesh_its_exact_clearance(coarse_relief):
    """The section check measures only the relieved tooth's vertices within mesh_gap of the circular
    spline's tip circle: a tooth out of mesh gets a lower bound above mesh_gap, every other tooth the
    clearance all its vertices give."""
    from hdgear.analysis.assembly import Assembly
    from hdgear.analysis.clearance import ClearanceEngine

    sol, R = coarse_relief
    z = float(R.zs[-1])
    asm = Assembly(section_solution(sol, R.coning, z), sol, sag=R.sag, tooth_polygon=R.tooth_at(z)[0],
                   tip_span=R.tip_span)
    engine = ClearanceEngine(asm, 0.01)
    state = asm.state(0.3 * 2 * np.pi / sol.design.gear.z_circ)
    c = engine._evaluate(state)
    alpha = state.space * asm.pitch_circ
    ca, sa = np.cos(alpha)[:, None], np.sin(alpha)[:, None]
    T = state.teeth
    P = np.stack([ca * T[..., 0] + sa * T[..., 1], -sa * T[..., 0] + ca * T[..., 1]], -1)
    exact = engine.signed_distance_to_cs(P.reshape(-1, 2)).reshape(P.shape[:2])
    a, b = asm.tip_span
    for got, want in ((c.left, exact[:, :a + 1].min(axis=1)), (c.right, exact[:, b:].min(axis=1))):
        in_mesh = want < engine.mesh_gap
        assert in_mesh.sum() >= 4 and (~in_mesh).sum() >= 4
        assert np.array_equal(got[in_mesh], want[in_mesh])
        assert np.all(got[~in_mesh] >= engine.mesh_gap) and np.all(got[~in_mesh] <= want[~in_mesh] + 1e-12)


def test_the_reliefs_pruned_searches_give_what_measuring_every_pair_gives(coarse_relief):
    """The relief's distance searches skip the pairs (placement, point) whose cheap grid bound shows they
    cannot matter (:meth:`_Swept.smallest`, :meth:`_Swept.nearest`); they must return, number for number,
    what measuring every pair returns: the smallest over every placement, and per point the smallest over
    every STRIDE-th placement and the placements next to its three best of those."""
    from hdgear.analysis.relief import STRIDE, _Swept

    sol, R = coarse_relief
    default = relief_of(solve(default_design()))
    for z, R in ((float(R.zs[-1]), R), (float(R.zs[2]), R), (float(default.zs[0]), default)):
        sw = _Swept(R, section_solution(R.solution, R.coning, z), R.base, R.pieces)
        for P in (R.base, R.tooth_at(z)[0]):
            every = sw.all(P)                                     # (placements, points), every pair measured
            assert sw.smallest(P) == every.min()
            coarse = np.arange(0, len(sw.O), STRIDE)
            D = every[coarse]
            best = coarse[np.argsort(D, axis=0, kind="stable")[:3]]
            want = D.min(axis=0)
            for j in range(len(P)):
                near = np.clip((best[:, j, None] + np.arange(-STRIDE, STRIDE + 1)).ravel(), 0, len(sw.O) - 1)
                want[j] = min(want[j], every[near, j].min())
            assert np.array_equal(sw.nearest(P), want)
            lower, upper = sw.engine.bounds_near(sw._frames(np.arange(len(sw.O)), P).reshape(-1, 2), sw.bound)
            assert np.all(lower <= every.ravel()) and np.all(every.ravel() <= upper)


def test_the_coned_sections_sent_to_the_workers_are_the_straightforward_ones(coarse_relief):
    """:class:`ConedSections` crosses a pickle (as the 3D workers receive it: the solutions without their
    caches) and makes each angle's sections: they must be, bit for bit, the ones built directly here,
    each level the section's own assembled state with the relieved tooth there, and each point lifted
    by h·w / (z_p − z)."""
    import pickle

    from hdgear.analysis.assembly import Assembly
    from hdgear.analysis.check import ConedSections, check_sag

    sol, R = coarse_relief
    asm = Assembly(sol, sag=check_sag(sol.design))
    sent = pickle.loads(pickle.dumps(ConedSections.of(sol, asm)))
    zs = np.sort(np.r_[R.zs, (R.zs[1:] + R.zs[:-1]) / 2.0])
    assert sent.zs == list(zs)
    for theta in (0.0, 0.021):
        outline, wall = sent.at(theta)
        assert sent.vertices == outline.shape[0] * (outline.shape[1] + wall.shape[1])    # the time bound's count
        for k, z in enumerate(zs):
            sol_z = section_solution(sol, R.coning, float(z))
            st = Assembly(sol_z, sag=asm.sag, tooth_polygon=R.tooth_at(float(z))[0], tip_span=R.tip_span,
                          samples=(asm.land_samples, asm._wall_samples)).state(theta)
            for P, got in ((st.outline, outline[k]), (st.inner_wall, wall[k])):
                rho = sol_z.kinematics.curve.radius(np.arctan2(P[:, 1], P[:, 0]) - theta, order=0)[0]
                lift = (np.hypot(P[:, 0], P[:, 1]) - rho) * (rho - sol.kinematics.r_m) / (R.coning.pivot - z)
                assert np.array_equal(got[:, :2], P) and np.array_equal(got[:, 2], z + lift)


def test_a_relieved_sections_clearance_is_every_vertexs_on_all_three_parts(coarse_relief):
    """The relieved section's clearance skips the vertices whose grid bound shows they cannot be their part's
    smallest: the left flank, tip land and right flank of every tooth, in mesh or not, must have the
    numbers measuring every vertex gives (:meth:`ClearanceEngine.signed_distance_near`, then each part's
    smallest)."""
    from hdgear.analysis.assembly import Assembly
    from hdgear.analysis.clearance import ClearanceEngine

    sol, R = coarse_relief
    z = float(R.zs[-1])
    asm = Assembly(section_solution(sol, R.coning, z), sol, sag=R.sag, tooth_polygon=R.tooth_at(z)[0],
                   tip_span=R.tip_span)
    engine = ClearanceEngine(asm, 0.01)
    a, b = asm.tip_span
    for theta in (0.0, 0.3 * 2 * np.pi / sol.design.gear.z_circ):
        state = asm.state(theta)
        c = engine._evaluate(state)
        alpha = state.space * asm.pitch_circ
        ca, sa = np.cos(alpha)[:, None], np.sin(alpha)[:, None]
        T = state.teeth
        P = np.stack([ca * T[..., 0] + sa * T[..., 1], -sa * T[..., 0] + ca * T[..., 1]], -1)
        every = engine.signed_distance_near(P.reshape(-1, 2), engine.mesh_gap).reshape(P.shape[:2])
        assert (every < engine.mesh_gap).any() and (every.min(axis=1) > engine.mesh_gap).any()
        assert np.array_equal(c.left, every[:, :a + 1].min(axis=1))
        assert np.array_equal(c.right, every[:, b:].min(axis=1))
        assert np.array_equal(c.tip, every[:, a + 1:b].min(axis=1, initial=np.inf))
