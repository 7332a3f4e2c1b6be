"""Exact volumes of the parts, from the solver's exact outlines and closed-form solids (numpy only).

These are what the kernel's volumes are checked against: the rings are outline
area × width (the outline's arcs integrate exactly, its curves from exact points
1 µm apart), the cup body is a solid of revolution (Pappus), the plug is the
inward offset of an ellipse, whose area is A − P·δ + π·δ² for an offset δ no larger
than the smallest radius of curvature b²/a (P the perimeter, an elliptic integral).
"""

from __future__ import annotations

import math

from scipy.special import ellipe

__all__ = ["circular_spline_volume", "flexspline_volume", "wave_generator_volume", "ellipse_offset_area",
           "revolved_volume", "flexspline_body_profile"]


def circular_spline_volume(solution) -> float:
    dims = solution.design.resolved_values()["circular_spline"]
    R = 0.5 * dims["outer_diameter"]
    holes = dims["bolt_count"] * math.pi * (0.5 * dims["bolt_diameter"]) ** 2
    return (math.pi * R * R - solution.circular_spline_outline().area() - holes) * dims["width"]


def flexspline_body_profile(solution) -> list[tuple[float, float]]:
    """(r, z) polygon of the cup's body behind the toothed rim (counter-clockwise in the r-z plane)."""
    d = solution.design
    v = d.resolved_values()["flexspline"]
    r_i = d.derived.r_inner_flex
    r_o = r_i + v["wall"]
    w, L, t, h = v["width"], v["cup_length"], v["diaphragm_thickness"], v["hub_length"]
    r_hub, r_bore = 0.5 * v["hub_diameter"], 0.5 * v["bore_diameter"]
    return [(r_i, w), (r_o, w), (r_o, L), (r_bore, L), (r_bore, L - t - h), (r_hub, L - t - h),
            (r_hub, L - t), (r_i, L - t)]


def revolved_volume(rz: list[tuple[float, float]]) -> float:
    """Volume of a closed (r, z) polygon revolved about the z axis (Pappus, exact for polygons)."""
    vol = 0.0
    n = len(rz)
    for k in range(n):
        (r0, z0), (r1, z1) = rz[k], rz[(k + 1) % n]
        # ∮ π r² dz over the polygon's edges
        vol += math.pi * (z1 - z0) * (r0 * r0 + r0 * r1 + r1 * r1) / 3.0
    return abs(vol)


def flexspline_volume(solution) -> float:
    d = solution.design
    v = d.resolved_values()["flexspline"]
    r_i = d.derived.r_inner_flex
    rim = (solution.flexspline_outline().area() - math.pi * r_i * r_i) * v["width"]
    if d.flexspline.type == "ring":
        return rim
    # the rim continues under the wall? no: the body starts at z = width
    body = revolved_volume(flexspline_body_profile(solution))
    holes = v["bolt_count"] * math.pi * (0.5 * v["bolt_diameter"]) ** 2 * (v["diaphragm_thickness"] + v["hub_length"])
    return rim + body - holes


def ellipse_offset_area(a: float, b: float, delta: float) -> float:
    """Area inside the ellipse (a, b) offset inward by ``delta`` ≥ 0 (delta ≤ b²/a)."""
    if delta > b * b / a:
        raise ValueError("offset beyond the smallest radius of curvature: the offset curve has cusps")
    e2 = 1.0 - (b / a) ** 2
    perimeter = 4.0 * a * ellipe(e2)
    return math.pi * a * b - perimeter * delta + math.pi * delta * delta


def wave_generator_volume(solution) -> float:
    d = solution.design
    v = d.resolved_values()["wave"]
    delta = d.flexspline.d / 2.0 + v["bearing_section"]
    area = ellipse_offset_area(d.derived.a, d.derived.b, delta) - math.pi * (0.5 * v["bore_diameter"]) ** 2
    return area * v["width"]
