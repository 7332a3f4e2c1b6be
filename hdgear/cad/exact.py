"""Exact volumes of the parts, from the solver's exact outlines and closed-form solids (numpy only).

These are what the kernel's volumes are checked against: the rings are outline
area × width (the outline's arcs integrate exactly, its curves from exact points
1 µm apart), the cup body is a solid of revolution (Pappus), the wave generator's
part is its contour's exact area (:meth:`hdgear.geometry.wave.WaveGenerator.contour_area`:
for a plug, the inward offset of the neutral curve, A − P·δ + π·δ² for an offset δ
no larger than the smallest radius of curvature, P the perimeter; for a cam, π·cam_a·cam_b)
times the width, less the bore.
"""

from __future__ import annotations

import math

import numpy as np

from ..geometry.wave import EllipseWave, wave_generator

__all__ = ["circular_spline_volume", "flexspline_volume", "wave_generator_volume", "wave_generator_volumes",
           "ellipse_offset_area",
           "revolved_volume", "flexspline_body_profile", "relief_volume"]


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
    return rim - relief_volume(solution) + body - holes


def relief_volume(solution, per_interval: int = 8) -> float:
    """The material the coning relief takes off the rim, mm³ (0 without relief).

    Zr × ∫ (area of the unrelieved tooth − area of the relieved one) dz, each closed by the chord between
    its root corners C (which never move, so the chord cancels), the relieved tooth at each z by
    :meth:`~hdgear.analysis.relief.Relief.tooth_at` (the law the part's flank surfaces follow),
    composite Simpson with ``per_interval`` (even) steps between neighbouring relief sections.
    """
    from ..analysis.relief import relief_of
    relief = relief_of(solution)
    if relief is None:
        return 0.0
    zs = [float(z) for z in relief.zs]

    def area(P) -> float:                        # signed (shoelace), the closing chord C → C included
        x, y = P[:, 0], P[:, 1]
        return 0.5 * float((x * np.roll(y, -1) - np.roll(x, -1) * y).sum())

    base = area(relief.base)
    total = 0.0
    for z0, z1 in zip(zs[:-1], zs[1:]):
        h = (z1 - z0) / per_interval
        for k in range(per_interval + 1):
            wgt = 1 if k in (0, per_interval) else (4 if k % 2 else 2)
            total += wgt * (base - area(relief.tooth_at(z0 + k * h)[0])) * h / 3.0
    return solution.design.gear.z_flex * abs(total)


def ellipse_offset_area(a: float, b: float, delta: float) -> float:
    """Area inside the ellipse (a, b) offset inward by ``delta`` ≥ 0 (delta ≤ b²/a)."""
    return EllipseWave(a, b, plug_offset=delta).contour_area()


def wave_generator_volumes(solution) -> tuple[float, list[float]]:
    """The wave generator's main body (bore taken off) and each further solid (a carrier's rollers), mm³."""
    d = solution.design
    v = d.resolved_values()["wave"]
    wg = wave_generator(d)
    main = (wg.part_area() - math.pi * (0.5 * v["bore_diameter"]) ** 2) * v["width"]
    return main, [math.pi * (r_out ** 2 - r_in ** 2) * v["width"] for _, r_out, r_in in wg.bodies()]


def wave_generator_volume(solution) -> float:
    main, bodies = wave_generator_volumes(solution)
    return main + sum(bodies)
