"""hdgear in build123d: the three gears of a harmonic drive with a housing flange and an output flange.

Open in VS Code with ocp_vscode (or run with python): edit the parameters below and run.
The gears come from hdgear's solver; the flanges are plain build123d (algebra mode).
"""

import os

from build123d import Color, Compound, Cylinder, Location, Pos, PolarLocations, Rot, Solid  # noqa: F401

from hdgear.cad.ecosystems import build123d_assembly, build123d_parts
from hdgear.cad.parts import build_parts
from hdgear.design import default_design, load_design
from hdgear.solution import solve

# ----------------------------------------------------------------- edit these
DESIGN_FILE = None          # a design TOML from `hdgear init`, or None for the parameters below
MODULE = 0.3958             # mm; the tooth arcs and the wall scale with it (the paper's proportions)
Z_FLEX = 160
Z_CIRC = 162
HOUSING_FLANGE = 12.0       # radial width of the housing flange beyond the circular spline, mm
HOUSING_THICKNESS = 5.0
HOUSING_HOLES = 8
OUTPUT_THICKNESS = 6.0
OUTPUT_SHAFT_DIAMETER = 12.0
OUTPUT_SHAFT_LENGTH = 15.0
# -----------------------------------------------------------------------------

if DESIGN_FILE:
    design = load_design(DESIGN_FILE)
else:
    k = MODULE / 0.3958
    design = default_design().with_changes(
        name=f"bd_{Z_FLEX}_{Z_CIRC}", gear={"module": MODULE, "z_flex": Z_FLEX, "z_circ": Z_CIRC},
        tooth={"rho_a": 0.60 * k, "rho_f": 0.64 * k}, flexspline={"d": 0.40 * k})
solution = solve(design)
parts = build_parts(solution)
gears = build123d_parts(solution, parts)          # name -> build123d.Solid
dims = design.resolved_values()
fs, csd = dims["flexspline"], dims["circular_spline"]
cs_top = 0.5 * fs["width"] + 0.5 * csd["width"]   # the circular spline's hub-side face in the assembly

# housing flange against the circular spline's hub-side face
r_clear = design.derived.r_tip_flex + design.derived.w0 + 0.5
r_out = 0.5 * csd["outer_diameter"] + HOUSING_FLANGE
plate = Cylinder(r_out, HOUSING_THICKNESS, align=None) - Cylinder(r_clear, HOUSING_THICKNESS, align=None)
cs_holes = PolarLocations(0.5 * csd["bolt_circle_diameter"], csd["bolt_count"],
                          start_angle=180.0 / design.gear.z_circ)
mount_holes = PolarLocations(r_out - 0.5 * HOUSING_FLANGE, HOUSING_HOLES)
plate -= [loc * Cylinder(0.5 * csd["bolt_diameter"], HOUSING_THICKNESS, align=None) for loc in cs_holes]
plate -= [loc * Cylinder(0.2 * HOUSING_FLANGE, HOUSING_THICKNESS, align=None) for loc in mount_holes]
housing = Pos(0, 0, cs_top) * plate
housing.label, housing.color = "housing_flange", Color(0.35, 0.35, 0.38)

# output flange on the cup's closed end, bolted through the hub, with a shaft stub
disc = Cylinder(0.5 * fs["hub_diameter"], OUTPUT_THICKNESS, align=None)
disc += Pos(0, 0, OUTPUT_THICKNESS) * Cylinder(0.5 * OUTPUT_SHAFT_DIAMETER, OUTPUT_SHAFT_LENGTH, align=None)
hub_holes = PolarLocations(0.5 * fs["bolt_circle_diameter"], fs["bolt_count"], start_angle=180.0 / fs["bolt_count"])
disc -= [loc * Cylinder(0.5 * fs["bolt_diameter"], OUTPUT_THICKNESS, align=None) for loc in hub_holes]
output = Pos(0, 0, fs["cup_length"]) * disc
output.label, output.color = "output_flange", Color(0.75, 0.75, 0.2)

drive = build123d_assembly(solution, parts)
drive = Compound(label=design.name, children=list(drive.children) + [housing, output])

#: every solid of the drive, for scripts and the tests
solids = {**gears, "housing_flange": housing, "output_flange": output}

if __name__ == "__main__" and not os.environ.get("HDGEAR_HEADLESS"):
    try:
        from ocp_vscode import show
    except ImportError:
        show = None
    if show is not None:
        show(drive)
