"""hdgear in CadQuery: the three gears of a harmonic drive with a housing flange and an output flange.

Open in CQ-editor (or run with python): edit the parameters below, press render.
The gears come from hdgear's solver (envelope-method conjugate teeth); everything
else here is plain CadQuery you can change freely.
"""

import cadquery as cq

from hdgear.cad.ecosystems import cadquery_assembly, cadquery_parts
from hdgear.cad.parts import build_parts
from hdgear.design import default_design, load_design
from hdgear.solution import solve

# ----------------------------------------------------------------- edit these
DESIGN_FILE = None          # a design TOML from `hdgear init`, or None for the parameters below
MODULE = 0.3958             # mm; the tooth arcs and the wall scale with it (the paper's proportions)
Z_FLEX = 160                # flexspline teeth
Z_CIRC = 162                # circular-spline teeth (Z_FLEX + 2)
HOUSING_FLANGE = 12.0       # radial width of the housing flange beyond the circular spline, mm
HOUSING_THICKNESS = 5.0     # mm
HOUSING_HOLES = 8           # mounting holes on the housing flange
OUTPUT_THICKNESS = 6.0      # output flange on the flexspline's hub, mm
OUTPUT_SHAFT_DIAMETER = 12.0
OUTPUT_SHAFT_LENGTH = 15.0
# -----------------------------------------------------------------------------

if DESIGN_FILE:
    design = load_design(DESIGN_FILE)
else:
    k = MODULE / 0.3958
    design = default_design().with_changes(
        name=f"cq_{Z_FLEX}_{Z_CIRC}", gear={"module": MODULE, "z_flex": Z_FLEX, "z_circ": Z_CIRC},
        tooth={"rho_a": 0.60 * k, "rho_f": 0.64 * k}, flexspline={"d": 0.40 * k})
solution = solve(design)
parts = build_parts(solution)                    # built once, shared by the objects below
gears = cadquery_parts(solution, parts)          # name -> cq.Workplane
dims = design.resolved_values()
fs, csd = dims["flexspline"], dims["circular_spline"]
z_mid = 0.5 * fs["width"]                        # the teeth's mid-plane in the assembly
cs_z = z_mid - 0.5 * csd["width"]

# housing flange: bolted to the circular spline's face on the hub side, clears the flexspline's teeth
r_clear = design.derived.r_tip_flex + design.derived.w0 + 0.5
r_out = 0.5 * csd["outer_diameter"] + HOUSING_FLANGE
cs_bolts = [(0.5 * csd["bolt_circle_diameter"], 180.0 / design.gear.z_circ + 360.0 * i / csd["bolt_count"])
            for i in range(csd["bolt_count"])]
housing = (cq.Workplane("XY").circle(r_out).circle(r_clear).extrude(HOUSING_THICKNESS)
           .faces(">Z").workplane()
           .polarArray(0.5 * csd["bolt_circle_diameter"], 180.0 / design.gear.z_circ, 360.0, csd["bolt_count"])
           .hole(csd["bolt_diameter"])
           .faces(">Z").workplane()
           .polarArray(r_out - 0.5 * HOUSING_FLANGE, 0.0, 360.0, HOUSING_HOLES)
           .hole(0.4 * HOUSING_FLANGE)
           .translate((0, 0, cs_z + csd["width"])))

# output flange: against the cup's closed end, bolted through the hub, with a shaft stub
hub_r = 0.5 * fs["hub_diameter"]
output = (cq.Workplane("XY").circle(hub_r).extrude(OUTPUT_THICKNESS)
          .faces(">Z").workplane().circle(0.5 * OUTPUT_SHAFT_DIAMETER).extrude(OUTPUT_SHAFT_LENGTH)
          .faces("<Z").workplane()
          .polarArray(0.5 * fs["bolt_circle_diameter"], 180.0 / fs["bolt_count"], 360.0, fs["bolt_count"])
          .hole(fs["bolt_diameter"], OUTPUT_THICKNESS)
          .translate((0, 0, fs["cup_length"])))

assembly = cadquery_assembly(solution, parts)
assembly.add(housing, name="housing_flange", color=cq.Color(0.35, 0.35, 0.38))
assembly.add(output, name="output_flange", color=cq.Color(0.75, 0.75, 0.2))

#: every solid of the drive, for scripts and the tests
solids = {**{k: wp.val() for k, wp in gears.items()}, "housing_flange": housing.solids().val(),
          "output_flange": output.solids().val()}

if "show_object" in globals():                   # CQ-editor
    show_object(assembly, name=design.name)      # noqa: F821
