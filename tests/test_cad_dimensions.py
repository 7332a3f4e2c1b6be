"""Part dimensions: defaults build for any valid gear; impossible combinations are refused by name."""

from __future__ import annotations

import pytest

from hdgear.design import default_design
from hdgear.errors import DesignError


@pytest.mark.parametrize("changes, parameter, reason", [
    ({"flexspline": {"wall": 0.4}}, "flexspline.wall", "thinner than d"),
    ({"flexspline": {"cup_length": 10.0}}, "flexspline.cup_length", "at least width"),
    ({"flexspline": {"hub_diameter": 70.0}}, "flexspline.hub_diameter", "inner diameter"),
    ({"flexspline": {"bore_diameter": 30.0}}, "flexspline.bore_diameter", "smaller than hub_diameter"),
    ({"flexspline": {"bolt_circle_diameter": 10.0}}, "flexspline.bolt_circle_diameter", "cut into the bore"),
    ({"flexspline": {"bolt_count": 40}}, "flexspline.bolt_count", "overlap"),
    ({"circular_spline": {"bolt_circle_diameter": 66.0}}, "circular_spline.bolt_circle_diameter",
     "cut into the teeth"),
    ({"circular_spline": {"bolt_circle_diameter": 79.0}}, "circular_spline.bolt_circle_diameter",
     "outer rim"),
    ({"circular_spline": {"outer_diameter": 64.0}}, "circular_spline.outer_diameter", "root diameter"),
    ({"wave": {"bearing_section": 40.0}}, "wave.bearing_section", "no wave-generator plug"),
    ({"wave": {"bore_diameter": 53.0}}, "wave.bore_diameter", "plug on the minor axis"),
    ({"flexspline": {"width": -1.0}}, "flexspline.width", "positive"),
])
def test_impossible_dimensions_are_refused_with_the_key(changes, parameter, reason):
    with pytest.raises(DesignError, match=reason) as err:
        default_design().with_changes(**changes)
    assert err.value.parameter == parameter


def test_defaults_follow_the_gear_size():
    d = default_design()
    v = d.resolved_values()
    D = 2 * d.derived.r_pitch_flex
    fs = v["flexspline"]
    assert fs["wall"] < d.flexspline.d                       # the cup wall is thinner than the rim
    assert fs["cup_length"] == pytest.approx(0.6 * D, abs=0.1)
    assert fs["bore_diameter"] < fs["bolt_circle_diameter"] < fs["hub_diameter"] < 2 * d.derived.r_inner_flex
    cs = v["circular_spline"]
    assert 2 * d.derived.r_ded_circ < cs["bolt_circle_diameter"] < cs["outer_diameter"]
    big = default_design().with_changes(gear={"module": 0.4, "z_flex": 200, "z_circ": 202})
    assert big.resolved_values()["flexspline"]["cup_length"] > fs["cup_length"]
