"""Part dimensions: defaults derived from the gear size, and their validation.

The defaults follow the proportions of commercial cup-type drives, scaled by the
flexspline's pitch diameter D = m·Zr (for the paper's design D = 63.3 mm):

| value                            | default                                      |
|----------------------------------|----------------------------------------------|
| tooth width (flexspline, CS, WG) | 0.12·D, rounded to 0.5 mm, at least 3 mm      |
| cup length                       | 0.6·D                                        |
| cup wall (behind the rim)        | 0.8·d, thinner than the rim (wall under the teeth d) |
| diaphragm thickness              | max(2.5·d, 0.6 mm)                           |
| hub diameter / length            | 0.40·D / 0.08·D                              |
| hub bore                         | 0.15·D                                       |
| hub bolts                        | 8 × (0.045·D) on the hub's mid circle         |
| CS outer diameter                | CS root diameter + 2·max(0.12·D, 4 mm)       |
| CS bolts                         | 12 × (0.045·D) midway between root and rim    |
| bearing radial section           | 0.06·D                                       |
| WG bore                          | 0.25·D                                       |
| density of every part            | 7850 kg/m³ (steel), for the masses in the report |

Every value can be overridden in the design file; combinations that cannot be
built (a bolt hole into the teeth, a bore wider than its hub) are refused.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

from .errors import DesignError

if TYPE_CHECKING:
    from .design import Design

__all__ = ["bearing_section", "placements", "resolve", "validate"]


#: Default material density of every part, kg/m³ (steel; flexsplines are usually alloy steel).
STEEL_DENSITY = 7850.0


def _round(x: float, step: float = 0.1) -> float:
    return round(round(x / step) * step, 6)


def bearing_section(design: "Design") -> float:
    """The wave generator's bearing radial section as it is built, mm (default 0.06·D).

    Needs no derived value: the cam wave generator's neutral curve, a derived value, depends on it.
    """
    wg = design.wave
    D = design.gear.module * design.gear.z_flex
    return _round(0.06 * D) if wg.bearing_section is None else wg.bearing_section


def resolve(design: "Design") -> dict[str, dict[str, Any]]:
    """Every optional part dimension as it will be built, keyed by TOML section."""
    from .geometry.wave import SHAPES
    dv = design.derived
    D = 2.0 * dv.r_pitch_flex
    fs, cs, wg = design.flexspline, design.circular_spline, design.wave
    pick = lambda v, default: default if v is None else v  # noqa: E731

    width = pick(fs.width, max(3.0, round(0.12 * D * 2.0) / 2.0))
    hub_d = pick(fs.hub_diameter, _round(0.40 * D))
    bore = pick(fs.bore_diameter, _round(0.15 * D))
    fs_vals = {
        "width": width,
        "cup_length": pick(fs.cup_length, _round(0.6 * D)),
        "wall": pick(fs.wall, _round(0.8 * fs.d, 0.01)),
        "diaphragm_thickness": pick(fs.diaphragm_thickness, _round(max(2.5 * fs.d, 0.6), 0.05)),
        "hub_diameter": hub_d,
        "hub_length": pick(fs.hub_length, _round(0.08 * D)),
        "bore_diameter": bore,
        "bolt_count": pick(fs.bolt_count, 8),
        "bolt_diameter": pick(fs.bolt_diameter, _round(0.045 * D)),
        "bolt_circle_diameter": pick(fs.bolt_circle_diameter, _round((hub_d + bore) / 2.0)),
        "density": pick(fs.density, STEEL_DENSITY),
    }
    r_root_cs = dv.r_ded_circ
    outer = pick(cs.outer_diameter, _round(2.0 * r_root_cs + 2.0 * max(0.12 * D, 4.0)))
    cs_vals = {
        "width": pick(cs.width, width),
        "outer_diameter": outer,
        "bolt_count": pick(cs.bolt_count, 12),
        "bolt_diameter": pick(cs.bolt_diameter, _round(0.045 * D)),
        "bolt_circle_diameter": pick(cs.bolt_circle_diameter, _round(r_root_cs + outer / 2.0)),
        "density": pick(cs.density, STEEL_DENSITY),
    }
    wg_vals = {
        "bearing_section": bearing_section(design),
        "width": pick(wg.width, width),
        "bore_diameter": pick(wg.bore_diameter, SHAPES[wg.shape].default_bore(design)),
        "density": pick(wg.density, STEEL_DENSITY),
    }
    return {"flexspline": fs_vals, "circular_spline": cs_vals, "wave": wg_vals}


def validate(design: "Design") -> None:
    """Refuse part dimensions that cannot be built; raise DesignError naming the key."""
    v = resolve(design)
    fs, cs, wg = v["flexspline"], v["circular_spline"], v["wave"]
    dv = design.derived
    for section, table in v.items():
        for key, value in table.items():
            if key == "bolt_count":
                if value < 0:
                    raise DesignError(f"{section}.{key}", value, "must be zero or more")
            elif not value > 0.0:
                raise DesignError(f"{section}.{key}", value, "must be positive")
    r_inner = dv.r_inner_flex
    d = design.flexspline.d
    if fs["wall"] > d - 0.01 * d:
        # the rim (wall d under the teeth) ends in a shoulder onto the thinner cup wall; a wall as
        # thick as the rim would put the wall's outer cylinder on the tooth roots
        raise DesignError("flexspline.wall", fs["wall"],
                          f"must be thinner than d = {d:.4g} mm, the wall under the teeth "
                          f"(at most {0.99 * d:.4g} mm)")
    if fs["cup_length"] < fs["width"] + fs["diaphragm_thickness"] + fs["hub_length"]:
        raise DesignError("flexspline.cup_length", fs["cup_length"],
                          f"must be at least width + diaphragm_thickness + hub_length = "
                          f"{fs['width'] + fs['diaphragm_thickness'] + fs['hub_length']:.4g} mm "
                          "(the hub inside the cup must end before the toothed rim)")
    if fs["hub_diameter"] >= 2.0 * r_inner:
        raise DesignError("flexspline.hub_diameter", fs["hub_diameter"],
                          f"must be smaller than the cup's inner diameter {2 * r_inner:.4g} mm")
    if fs["bore_diameter"] >= fs["hub_diameter"]:
        raise DesignError("flexspline.bore_diameter", fs["bore_diameter"],
                          f"must be smaller than hub_diameter {fs['hub_diameter']:.4g} mm")
    _bolts("flexspline", fs, fs["bore_diameter"] / 2.0, fs["hub_diameter"] / 2.0, "the bore", "the hub's rim")
    if cs["outer_diameter"] <= 2.0 * dv.r_ded_circ:
        raise DesignError("circular_spline.outer_diameter", cs["outer_diameter"],
                          f"must exceed the root diameter {2 * dv.r_ded_circ:.4g} mm")
    _bolts("circular_spline", cs, dv.r_ded_circ, cs["outer_diameter"] / 2.0, "the teeth", "the outer rim")
    from .geometry.wave import SHAPES
    SHAPES[design.wave.shape].check_dimensions(design, wg)


def _bolts(section: str, t: dict, r_in: float, r_out: float, inner: str, outer: str) -> None:
    if t["bolt_count"] == 0:
        return
    r_c, r_h = t["bolt_circle_diameter"] / 2.0, t["bolt_diameter"] / 2.0
    if r_c - r_h <= r_in + 0.2:
        raise DesignError(f"{section}.bolt_circle_diameter", t["bolt_circle_diameter"],
                          f"bolt holes of diameter {t['bolt_diameter']:.4g} mm cut into {inner} (radius {r_in:.4g} mm)")
    if r_c + r_h >= r_out - 0.2:
        raise DesignError(f"{section}.bolt_circle_diameter", t["bolt_circle_diameter"],
                          f"bolt holes of diameter {t['bolt_diameter']:.4g} mm cut through {outer} (radius {r_out:.4g} mm)")
    spacing = 2.0 * r_c * math.sin(math.pi / t["bolt_count"])
    if spacing <= 2.0 * r_h + 0.2:
        raise DesignError(f"{section}.bolt_count", t["bolt_count"], "bolt holes overlap each other")


def placements(solution) -> dict[str, tuple[float, float, float, float]]:
    """Where each part sits in the assembly: (x, y, z, rotation about Z in rad).

    The toothed mid-planes coincide at z = width_flexspline/2; the circular
    spline's tooth space 0 and the wave generator's major axis are on +X; the
    flexspline (undeformed, as manufactured) has tooth 0 on +X.
    """
    v = solution.design.resolved_values()
    mid = 0.5 * v["flexspline"]["width"]
    return {"flexspline": (0.0, 0.0, 0.0, 0.0),
            "circular_spline": (0.0, 0.0, mid - 0.5 * v["circular_spline"]["width"], 0.0),
            "wave_generator": (0.0, 0.0, mid - 0.5 * v["wave"]["width"], 0.0)}
