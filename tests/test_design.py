"""The design file: defaults, derived values against docs/method.md, TOML round trips, refusals."""

from __future__ import annotations

import math
import textwrap

import pytest

from hdgear.design import Design, default_design, load_design
from hdgear.errors import DesignError

# docs/method.md §2-§5, printed precision in the second column
REFERENCE = {
    "r_m": (31.107780, 1e-6), "a": (31.515454, 1e-6), "b": (30.697417, 1e-6),
    "l1": (0.298370, 1e-6), "l2": (0.693630, 1e-6),
    "x1": (0.348025, 1e-6), "y1": (0.062717, 1e-6), "x2": (0.263461, 1e-6), "y2": (0.066898, 1e-6),
}


@pytest.mark.parametrize("name", sorted(REFERENCE))
def test_derived_lengths_match_algorithm_md(design, name):
    value, tol = REFERENCE[name]
    assert getattr(design.derived, name) == pytest.approx(value, abs=tol)


def test_derived_angles_match_algorithm_md(design):
    dv = design.derived
    # printed to 1e-3 deg in docs/method.md; recomputed here independently to 1e-4 deg
    m, t = 0.3958, design.tooth
    s_half = math.pi * m / (2 * 2.5)
    y1, y2 = 0.6 * math.sin(math.radians(6)), 0.64 * math.sin(math.radians(6))
    assert math.degrees(dv.alpha_a) == pytest.approx(34.492, abs=5e-4)
    assert math.degrees(dv.alpha_f) == pytest.approx(41.386, abs=5e-4)
    assert math.degrees(dv.alpha_a) == pytest.approx(math.degrees(math.asin((0.7 * m + y1) / 0.6)), abs=1e-4)
    assert math.degrees(dv.alpha_f) == pytest.approx(math.degrees(math.asin((0.9 * m + y2) / 0.64)), abs=1e-4)
    assert dv.x1 == pytest.approx(0.6 * math.cos(math.radians(6)) - s_half, abs=1e-12)
    assert t.k == 1.5


def test_b_lies_on_the_pitch_line_with_the_right_thickness(design):
    dv = design.derived
    bx = dv.Xa + design.tooth.rho_a * math.cos(dv.delta)
    by = dv.Ya + design.tooth.rho_a * math.sin(dv.delta)
    assert by == pytest.approx(dv.hf + design.flexspline.d / 2, abs=1e-12)
    assert 2 * bx == pytest.approx(dv.pitch / (1 + design.tooth.k), abs=1e-12)


def test_shipped_file_is_the_default(design):
    # the paper's design is the exact conjugate: it sets no backlash allowance; a new design gets 0.02·m
    assert design == Design().with_changes(circular_spline={"backlash": 0.0})
    assert design.name == "wei2025" and design.backlash == 0.0
    assert Design().backlash == pytest.approx(0.02 * design.gear.module)


def test_toml_round_trip(tmp_path, design):
    path = design.save(tmp_path / "d.toml")
    assert load_design(path) == design


def test_resolved_copy_reproduces_the_design(tmp_path, design):
    path = design.save(tmp_path / "r.toml", resolved=True)
    text = path.read_text()
    assert "[derived]" in text and "x1 = " in text and "cup_length" in text
    again = load_design(path)
    assert again.derived == design.derived
    assert again.resolved_values() == design.resolved_values()


def test_table1_explicit_centres_are_accepted_and_close(tmp_path):
    text = DEFAULT_TOML.replace("k = 1.5", "k = 1.5\nx1 = 0.348013\ny1 = 0.062737\nx2 = 0.263473\ny2 = 0.066878")
    d = _load(tmp_path, text)
    assert d.derived.x1 == 0.348013
    from hdgear.solution import solve
    import numpy as np
    r1 = solve(d).domain.regions
    r0 = solve(default_design()).domain.regions
    for k in ("I", "II"):
        assert np.degrees(np.abs(np.subtract(r1[k], r0[k]))).max() < 0.01


DEFAULT_TOML = textwrap.dedent("""\
    name = "t"
    [gear]
    module = 0.3958
    z_flex = 160
    z_circ = 162
    [tooth]
    profile = "double-arc"
    ha_coef = 0.7
    hf_coef = 0.9
    rho_a = 0.60
    rho_f = 0.64
    delta_deg = 6.0
    k = 1.5
    [flexspline]
    d = 0.40
    [wave]
    shape = "ellipse"
    w0_coef = 1.03
    [check]
    angles = 32
    interference_tol = 0.001
    [export]
    spline_tol = 0.0005
    stl_linear = 0.002
    stl_angular_deg = 12.0
    """)


def _load(tmp_path, text):
    p = tmp_path / "design.toml"
    p.write_text(text)
    return load_design(p)


REFUSED = [
    # (replace this, with this, parameter named, reason pattern)
    ("rho_a = 0.60", "rho_a = 0.20", "tooth.rho_a", r"outside \[-1, 1\]"),
    ("rho_f = 0.64", "rho_f = 0.30", "tooth.rho_f", r"outside \[-1, 1\]"),
    ("k = 1.5", "k = 1.5\nx1 = 0.35\ny1 = -0.30\nx2 = 0.26\ny2 = 0.07", "tooth.delta_deg", "arcs cannot meet"),
    ("delta_deg = 6.0", "delta_deg = 95.0", "tooth.delta_deg", r"must lie in \(0, 90\) deg"),
    # a derived quantity out of range names the key the user changed, not a bystander
    ("delta_deg = 6.0", "delta_deg = 30.0", "tooth.delta_deg", r"outside \[-1, 1\].*with tooth.rho_f"),
    ("k = 1.5", "k = 6.0", "tooth.k", "tip land has negative width"),
    ("k = 1.5", "k = 0.3", "tooth.k", "root land has negative width"),
    ("d = 0.40", "d = 0.0", "flexspline.d", r"must lie in \(0, 3.958\] mm"),
    ("d = 0.40", "d = -0.1", "flexspline.d", "must lie in"),
    ("z_circ = 162", "z_circ = 161", "gear.z_circ", "must be 2, 4, 6 or 8"),
    ("z_circ = 162", "z_circ = 158", "gear.z_circ", "must be 2, 4, 6 or 8"),
    ("z_flex = 160", "z_flex = 5000", "gear.z_flex", r"must lie in \[20, 1000\]"),
    ("angles = 32", "angles = 5000000", "check.angles", r"must lie in \[1, 1000\]"),
    ("interference_tol = 0.001", "interference_tol = 0.0", "check.interference_tol", "must lie in"),
    ("stl_angular_deg = 12.0", "stl_angular_deg = 1e-9", "export.stl_angular_deg", r"must lie in \[1, 45\] deg"),
    ("spline_tol = 0.0005", "spline_tol = -1.0", "export.spline_tol", "must lie in"),
    ("stl_linear = 0.002", "stl_linear = 0.0", "export.stl_linear", "must lie in"),
    ("rho_a = 0.60", "rho_aa = 0.60", "tooth.rho_aa", "did you mean 'rho_a'"),
    ("[gear]", "[gaer]", "gaer", "did you mean 'gear'"),
    ("[wave]", "[wave]\nd = 0.4", "wave.d", r"belongs in \[flexspline\]"),
    ("module = 0.3958", 'module = "0.3958"', "gear.module", "must be a number"),
    ("z_flex = 160", "z_flex = 160.0", "gear.z_flex", "whole number"),
    ('profile = "double-arc"', 'profile = "cycloid"', "tooth.profile", "must be one of"),
    ('shape = "ellipse"', 'shape = "elipse"', "wave.shape", "did you mean 'ellipse'"),
    ("w0_coef = 1.03", "w0_coef = 30.0", "wave.w0_coef", "w0"),
    ("w0_coef = 1.03", "w0_coef = -1.0", "wave.w0_coef", "must lie in"),
    ("w0_coef = 1.03", "w0_coef = 0.7", "wave.w0_coef", "never leave mesh"),
    ("k = 1.5", "k = 1.5\nx1 = 0.35", "tooth.", "give all of x1, y1, x2, y2"),
    ("k = 1.5", "k = 1.5\nx1 = 0.30\ny1 = 0.06\nx2 = 0.26\ny2 = 0.06", "tooth.x1", "do not meet at B"),
    ("[wave]", "[circular_spline]\naddendum_clearance = 0.8\n[wave]", "circular_spline.addendum_clearance", r"must lie in \[-0.7916, 0.7916\] mm"),
    ("[wave]", "[circular_spline]\naddendum_clearance = 0.6\ndedendum_clearance = -0.6\n[wave]", "circular_spline.addendum_clearance", "tip circle"),
    ("[wave]", "[circular_spline]\nbolt_circle_diameter = 66.0\n[wave]", "circular_spline.bolt_circle_diameter", "cut into the teeth"),
    ('name = "t"', 'name = "a/b"', "name", "folder name"),
    ('name = "t"', 'name = "a\\u001b[31mred"', "name", "printable characters only"),
    ('name = "t"', 'name = "a\\nb"', "name", "printable characters only"),
    ('name = "t"', 'name = ".hidden"', "name", "no leading dot"),
    ('name = "t"', 'name = "' + "x" * 65 + '"', "name", "at most 64 characters"),
]


@pytest.mark.parametrize("old,new,param,reason", REFUSED, ids=[r[2] + ":" + r[3][:20] for r in REFUSED])
def test_invalid_designs_are_refused_with_a_named_reason(tmp_path, old, new, param, reason):
    assert old in DEFAULT_TOML
    with pytest.raises(DesignError, match=reason) as info:
        _load(tmp_path, DEFAULT_TOML.replace(old, new, 1))
    assert info.value.parameter.startswith(param)
    assert str(info.value).startswith(info.value.parameter)


def test_broken_toml_is_refused(tmp_path):
    with pytest.raises(DesignError, match="not valid TOML") as info:
        _load(tmp_path, DEFAULT_TOML + "\n[gear\n")
    assert info.value.parameter == "design file"


def test_missing_file_is_refused(tmp_path):
    with pytest.raises(DesignError, match="no such file"):
        load_design(tmp_path / "nope.toml")


def test_python_api_type_checks():
    with pytest.raises(DesignError, match="whole number"):
        default_design().with_changes(gear={"z_flex": 160.5})
    with pytest.raises(DesignError, match="did you mean 'module'"):
        default_design().with_changes(gear={"modul": 0.4})
