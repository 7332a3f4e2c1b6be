"""Inspection dimensions, checked against an independent computation on the exported outlines.

The module under test root-finds the pin's tangency on the exact flank pieces (and in
closed form on the flexspline's arcs). Here the same pins are placed on the dense
whole-gear outlines (`Solution.circular_spline_outline`, `Solution.flexspline_outline`
subdivided on its exact arcs) with shapely: a pin centre on the space's axis at radius R,
R found by bisection on shapely's point-to-boundary distance = dp/2, each pin separately,
and the dimension taken from the two centres' actual positions (so the odd-count chord
2·R_c·cos(90°/z) is checked too).
"""

from __future__ import annotations

import csv
import math
import subprocess
import sys

import numpy as np
import pytest
import shapely

from hdgear.analysis import inspection as insp
from hdgear.design import default_design
from hdgear.errors import DesignError
from hdgear.solution import solve

UM = 1e-3


@pytest.fixture(scope="module")
def odd_solution():
    return solve(default_design().with_changes(gear={"z_flex": 161, "z_circ": 163}))


@pytest.fixture(scope="module")
def data(solution):
    return insp.inspection_data(solution)


@pytest.fixture(scope="module")
def odd_data(odd_solution):
    return insp.inspection_data(odd_solution)


# ------------------------------------------------------------ independent placement
def _bisect(dist, r_p, lo, hi, n_scan=200):
    """R with dist(R) = r_p: the first crossing from dist > r_p (at lo) toward hi, then bisection."""
    grid = np.linspace(lo, hi, n_scan)
    vals = np.array([dist(R) - r_p for R in grid])
    assert vals[0] > 0, "the scan must start with the pin clear of the profile"
    k = int(np.nonzero(vals <= 0)[0][0])
    a, b = grid[k - 1], grid[k]
    for _ in range(60):
        mid = 0.5 * (a + b)
        if dist(mid) - r_p > 0:
            a = mid
        else:
            b = mid
    return 0.5 * (a + b)


def _cs_pins(sol, dp, spaces):
    """Pin centres in the circular spline's spaces, from its dense outline (gear frame)."""
    z = sol.design.gear.z_circ
    out = sol.circular_spline_outline(per_mm=2000)
    r_p = dp / 2
    centres = []
    for j in spaces:
        # this space and the two tip lands beside it, arcs on their circles at 0.5 µm chords
        segs = [s for s in out.segments if s.tooth == j or (s.tooth == (j - 1) % z and s.label == "tip-land")]
        geom = shapely.MultiLineString([(s.polyline(5e-4) if s.kind == "arc" else s.points) for s in segs])
        ang = 2 * math.pi * j / z
        u = np.array([math.cos(ang), math.sin(ang)])
        dist = lambda R: shapely.distance(geom, shapely.Point(*(R * u)))  # noqa: E731
        R = _bisect(dist, r_p, sol.flank.r_add - r_p, sol.flank.r_ded)
        centres.append(R * u)
    return centres


def _fs_pins(sol, dp, spaces):
    """Pin centres in the undeformed flexspline's spaces (space j after tooth j), from its outline."""
    z = sol.design.gear.z_flex
    out = sol.flexspline_outline(theta=None)
    r_p = dp / 2
    dv = sol.design.derived
    centres = []
    for j in spaces:
        segs = [s for s in out.segments if s.tooth in (j, (j + 1) % z)]
        geom = shapely.MultiLineString([(s.polyline(5e-4) if s.kind == "arc" else s.points) for s in segs])
        ang = 2 * math.pi * (j + 0.5) / z
        u = np.array([math.cos(ang), math.sin(ang)])
        dist = lambda R: shapely.distance(geom, shapely.Point(*(R * u)))  # noqa: E731
        # from outside inward: parametrise by depth below a start well outside the tips
        top = dv.r_tip_flex + 2 * r_p
        depth = _bisect(lambda t: dist(top - t), r_p, 0.0, top - dv.r_root_flex)
        centres.append((top - depth) * u)
    return centres


def _m_independent(centres, dp, internal):
    c = float(np.linalg.norm(centres[0] - centres[1]))
    return c - dp if internal else c + dp


# --------------------------------------------------------------------------- tests
@pytest.mark.parametrize("which", ["even", "odd"])
def test_dimension_between_pins_matches_the_outline(which, solution, odd_solution, data, odd_data):
    sol, d = (solution, data) if which == "even" else (odd_solution, odd_data)
    cs = d.circular_spline
    z = cs.teeth
    assert (z % 2 == 0) == (which == "even")
    assert cs.pin.spaces == ((0, z // 2) if z % 2 == 0 else (0, (z - 1) // 2))
    centres = _cs_pins(sol, cs.pin.pin_diameter_mm, cs.pin.spaces)
    m_ind = _m_independent(centres, cs.pin.pin_diameter_mm, internal=True)
    assert abs(m_ind - cs.pin.dimension_mm) < UM, (m_ind, cs.pin.dimension_mm)
    for c in centres:
        assert abs(np.linalg.norm(c) - cs.pin.pin_centre_radius_mm) < UM / 2
    if z % 2:
        R = cs.pin.pin_centre_radius_mm
        assert cs.pin.dimension_mm == pytest.approx(2 * R * math.cos(math.pi / (2 * z)) - cs.pin.pin_diameter_mm,
                                                    abs=1e-12)


@pytest.mark.parametrize("which", ["even", "odd"])
def test_dimension_over_pins_matches_the_outline(which, solution, odd_solution, data, odd_data):
    sol, d = (solution, data) if which == "even" else (odd_solution, odd_data)
    fs = d.flexspline
    z = fs.teeth
    assert (z % 2 == 0) == (which == "even")
    centres = _fs_pins(sol, fs.pin.pin_diameter_mm, fs.pin.spaces)
    m_ind = _m_independent(centres, fs.pin.pin_diameter_mm, internal=False)
    assert abs(m_ind - fs.pin.dimension_mm) < UM, (m_ind, fs.pin.dimension_mm)


def test_other_pin_sizes_match_the_outline(solution):
    """A pin well away from the shop rule: deeper on the circular spline, higher on the flexspline."""
    for dp in (0.7,):
        p = insp.pin_circular_spline(solution, dp)
        assert p.on_active_flank and p.contact.startswith("envelope")
        m_ind = _m_independent(_cs_pins(solution, dp, p.spaces), dp, internal=True)
        assert abs(m_ind - p.dimension_mm) < UM
    for dp in (0.9,):
        p = insp.pin_flexspline(solution, dp)
        assert p.on_active_flank and p.contact == "convex arc"
        m_ind = _m_independent(_fs_pins(solution, dp, p.spaces), dp, internal=False)
        assert abs(m_ind - p.dimension_mm) < UM


def test_tangency_is_exact_and_the_pin_cuts_nothing(data, odd_data):
    for d in (data, odd_data):
        for g in (d.circular_spline, d.flexspline):
            p = g.pin
            assert p.on_active_flank
            assert p.tangency_residual_mm < 1e-9
            assert p.overlap_mm < 1e-9
            r_tip, r_root = sorted((g.tip_diameter_mm / 2, g.root_diameter_mm / 2))
            assert r_tip < p.contact_radius_mm < r_root or r_root < p.contact_radius_mm < r_tip


def test_the_ideal_pin_touches_on_the_pitch_circle(solution):
    for ideal, place, z in ((insp.ideal_pin_circular_spline, insp.pin_circular_spline, "z_circ"),
                            (insp.ideal_pin_flexspline, insp.pin_flexspline, "z_flex")):
        dp = ideal(solution)
        p = place(solution, dp)
        r_pitch = solution.design.gear.module * getattr(solution.design.gear, z) / 2
        assert abs(p.contact_radius_mm - r_pitch) < 1e-9, (z, p)


def test_shop_rule_rounds_the_pin_and_keeps_the_contact_within_the_rounding(solution, data):
    for g, place in ((data.circular_spline, insp.pin_circular_spline), (data.flexspline, insp.pin_flexspline)):
        step = g.pin_step_mm
        dp = g.pin.pin_diameter_mm
        assert step == 1e-3
        assert abs(dp / step - round(dp / step)) < 1e-9              # a commercial size
        assert abs(dp - g.pin_ideal_diameter_mm) <= step / 2 + 1e-12  # the nearest one
        lo = place(solution, g.pin_ideal_diameter_mm - step / 2).contact_radius_mm
        hi = place(solution, g.pin_ideal_diameter_mm + step / 2).contact_radius_mm
        r_pitch = g.pitch_diameter_mm / 2
        assert min(lo, hi) <= g.pin.contact_radius_mm <= max(lo, hi)
        assert min(lo, hi) < r_pitch < max(lo, hi)
        assert abs(g.pin.contact_radius_mm - r_pitch) < 5 * UM
    assert insp.round_pin(0.5041720904, 1e-3) == 0.504
    assert insp.round_pin(0.7517855, 1e-2) == 0.75
    assert insp.round_pin(0.7515, 1e-3) == 0.752


def test_flush_pin_reaches_the_tip_circle(solution, data):
    for g, place in ((data.circular_spline, insp.pin_circular_spline), (data.flexspline, insp.pin_flexspline)):
        p = place(solution, g.pin_flush_diameter_mm)
        assert abs(p.protrusion_mm) < 1e-9
        assert place(solution, g.pin_flush_diameter_mm + 0.01).protrusion_mm > 0


def test_diameters_match_the_outlines(solution, data):
    cs, fs = data.circular_spline, data.flexspline
    r_in, r_out = solution.circular_spline_outline().radii()
    assert cs.tip_diameter_mm == pytest.approx(2 * r_in, abs=1e-9)
    assert cs.root_diameter_mm == pytest.approx(2 * r_out, abs=1e-9)
    r_in, r_out = solution.flexspline_outline().radii()
    assert fs.root_diameter_mm == pytest.approx(2 * r_in, abs=1e-9)
    assert fs.tip_diameter_mm == pytest.approx(2 * r_out, abs=1e-9)
    m = solution.design.gear.module
    assert cs.pitch_diameter_mm == pytest.approx(m * 162)
    assert fs.pitch_diameter_mm == pytest.approx(m * 160)


def _pitch_angle_on_polyline(P, r):
    """Polar angle where an ordered polyline first crosses radius r (linear interpolation)."""
    rr = np.hypot(P[:, 0], P[:, 1]) - r
    k = int(np.nonzero(rr[:-1] * rr[1:] <= 0)[0][0])
    w = rr[k] / (rr[k] - rr[k + 1])
    Q = P[k] + w * (P[k + 1] - P[k])
    return math.atan2(Q[1], Q[0])


def test_thickness_and_space_width_match_the_outlines(solution, data):
    cs, fs = data.circular_spline, data.flexspline
    out = solution.circular_spline_outline(per_mm=4000)
    right = np.concatenate([s.points for s in out.segments
                            if s.tooth == 0 and s.label.startswith("flank") and s.points[:, 1].mean() > 0])
    r = cs.pitch_diameter_mm / 2
    psi = _pitch_angle_on_polyline(right, r)          # the space's right flank, ccw from +X
    assert cs.space_width_arc_mm == pytest.approx(2 * r * psi, abs=0.1 * UM)
    assert cs.space_width_chord_mm == pytest.approx(2 * r * math.sin(psi), abs=0.1 * UM)
    assert cs.tooth_thickness_arc_mm + cs.space_width_arc_mm == pytest.approx(math.pi * cs.module_mm, abs=1e-12)
    out = solution.flexspline_outline()
    segs = [s for s in out.segments if s.tooth == 0 and s.label.startswith("flank") and s.center is not None]
    pts = np.concatenate([s.polyline(2e-4) for s in segs if s.points[:, 1].mean() > 0])
    r = fs.pitch_diameter_mm / 2
    th = _pitch_angle_on_polyline(pts, r)             # right flank of tooth 0, polar angle ccw from +X
    assert fs.tooth_thickness_arc_mm == pytest.approx(2 * r * th, abs=0.1 * UM)
    assert fs.tooth_thickness_chord_mm == pytest.approx(2 * r * math.sin(th), abs=0.1 * UM)
    assert fs.tooth_thickness_arc_mm + fs.space_width_arc_mm == pytest.approx(math.pi * fs.module_mm, abs=1e-12)


def test_pins_off_the_flank_are_flagged(solution):
    big = insp.pin_circular_spline(solution, 1.2)         # rests on the tooth tips' corners
    assert not big.on_active_flank and "corner" in big.contact
    assert abs(big.contact_radius_mm - solution.flank.r_add) < 1e-9
    small = insp.pin_circular_spline(solution, 0.05)      # bottoms on the root land
    assert not small.on_active_flank and small.contact == "root land"
    assert insp.pin_flexspline(solution, 1.5).contact == "tip corner A"
    assert insp.pin_flexspline(solution, 0.1).contact == "root land"
    with pytest.raises(ValueError):
        insp.pin_flexspline(solution, 0.0)


def test_odd_tooth_counts_need_an_even_difference():
    with pytest.raises(DesignError, match="z_circ"):
        default_design().with_changes(gear={"z_flex": 161, "z_circ": 164})


def test_drawing_data_csv(tmp_path, data):
    path = insp.write_drawing_data(tmp_path / "drawing_data.csv", data)
    assert path.name == "drawing_data.csv"
    rows = list(csv.reader(path.open(encoding="utf-8")))
    assert rows[0] == ["gear", "quantity", "symbol", "value", "unit"]
    assert {r[0] for r in rows[1:]} == {"circular_spline", "flexspline"}
    by = {(r[0], r[2]): r for r in rows[1:] if r[2]}
    assert float(by[("circular_spline", "M")][3]) == pytest.approx(data.circular_spline.pin.dimension_mm, abs=1e-6)
    assert float(by[("flexspline", "M")][3]) == pytest.approx(data.flexspline.pin.dimension_mm, abs=1e-6)
    assert by[("flexspline", "D_M")][4] == "mm"
    assert "between" in by[("circular_spline", "M")][1] and "over" in by[("flexspline", "M")][1]
    assert not list(tmp_path.glob(".*part"))


def test_inspection_imports_no_cad_kernel():
    code = """
import sys, importlib.abc
BLOCKED = ("OCP", "cadquery", "build123d", "trimesh", "manifold3d", "vtk", "ezdxf", "matplotlib")
class Block(importlib.abc.MetaPathFinder):
    def find_spec(self, name, path, target=None):
        if name.split(".")[0] in BLOCKED:
            raise ImportError(name)
sys.meta_path.insert(0, Block())
import hdgear.analysis.inspection
print(sorted(m for m in sys.modules if m.split('.')[0] in BLOCKED))
"""
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "[]"


def test_a_minimum_protrusion_picks_the_next_pin_up(solution, data):
    cs = data.circular_spline
    assert cs.pin.protrusion_mm < 0 < data.flexspline.pin.protrusion_mm   # the default design's case
    d = insp.inspection_data(solution, min_protrusion=0.05)
    p = d.circular_spline.pin
    assert p.protrusion_mm >= 0.05 and p.on_active_flank
    assert insp.pin_circular_spline(solution, p.pin_diameter_mm - 1e-3).protrusion_mm < 0.05
    assert "0.05" in d.circular_spline.pin_rule
    assert d.flexspline.pin == data.flexspline.pin                        # already stands out 0.14 mm
