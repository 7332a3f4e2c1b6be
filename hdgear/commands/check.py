"""`hdgear check [DESIGN.toml] [--json] [--angles N] [--against OTHER.toml] [--no-3d]`."""

from __future__ import annotations

import json
import os

HELP = "check the mesh: clearance, backlash, teeth in mesh and interference (2D and 3D)"
DESCRIPTION = (
    "Place the flexspline against the circular spline at N wave-generator angles spread over one mesh "
    "period and check every tooth: signed clearance on both flanks, circumferential backlash, teeth in "
    "mesh, and interference by exact polygon overlap (2D) and by manifold3d solids (3D). Exit code 0 "
    "when no tooth interferes and every limit given holds, 1 when a tooth interferes or a limit fails "
    "(the reason is printed); the other codes are listed below.")


def add_arguments(p) -> None:
    p.add_argument("design", nargs="?", help="design TOML file (default: the built-in wei2025)")
    p.add_argument("--json", action="store_true", help="print a JSON object instead of the verdict")
    p.add_argument("--angles", type=int, metavar="N",
                   help="wave-generator angles over one mesh period (default: the design's check.angles)")
    p.add_argument("--against", metavar="OTHER.toml",
                   help="check this design's flexspline against OTHER's circular spline")
    p.add_argument("--no-3d", dest="with_3d", action="store_false",
                   help="skip the manifold3d check (the 2D polygon check always runs)")
    g = p.add_argument_group("CI gate limits (each failing limit is exit 1, with the reason)")
    g.add_argument("--min-teeth-in-mesh", type=int, metavar="N",
                   help="fail when fewer than N teeth are in mesh at any checked angle")
    g.add_argument("--max-backlash-arcmin", type=float, metavar="X",
                   help="fail when the lost motion at the output exceeds X arcmin at any checked angle")
    g.add_argument("--min-clearance-um", type=float, metavar="Y",
                   help="fail when any tooth's signed clearance falls below Y µm (negative: penetration)")
    g.add_argument("--junit", metavar="FILE", help="also write the gates as a JUnit XML report to FILE")
    p.add_argument("--tolerances", action="store_true",
                   help="also find, by bisection on the 2D check, how much flank error, deformation (w0) error "
                        "and centre offset the design takes before a tooth interferes (margins in µm; slower)")


def run(args) -> int:
    from ..design import check_angles, load_design
    from ..errors import EXIT_INTERFERENCE, EXIT_OK
    from . import out

    design = load_design(args.design)
    other_design = load_design(args.against) if args.against else None
    if args.angles is not None:
        check_angles("--angles", args.angles)
    _check_limits(args, design)
    if args.tolerances and args.against:
        from ..errors import DesignError
        raise DesignError("--tolerances", True, "the tolerance study runs on the design's own circular spline; "
                                                "drop --against")
    junit = _junit_target(args.junit) if args.junit else None
    import time

    from ..analysis.check import run_check
    from ..analysis.gates import evaluate, junit_xml
    from ..solution import solve
    t0 = time.perf_counter()
    other = solve(other_design) if other_design is not None else None
    sol = solve(design)
    result = run_check(sol, angles=args.angles, against=other, with_3d=args.with_3d)
    data = result.to_json()
    gates = evaluate(data, min_teeth_in_mesh=args.min_teeth_in_mesh,
                     max_lost_motion_arcmin=args.max_backlash_arcmin, min_clearance_um=args.min_clearance_um)
    data["gates"] = [g.to_json() for g in gates]
    study = None
    if args.tolerances:
        from ..analysis.tolerance_study import tolerance_margins
        study = tolerance_margins(sol, args.angles)
        data["tolerances"] = study.to_json()
    failed = [g for g in gates if not g.passed]
    code = EXIT_INTERFERENCE if failed else EXIT_OK
    if junit is not None:
        from ..fileio import atomic_text
        atomic_text(junit, junit_xml(gates, design.name, time.perf_counter() - t0))
    # the verdict is settled before anything is printed: a reader closing the pipe cannot change it
    if args.json:
        out(json.dumps(data, allow_nan=False))
    else:
        lines = [result.summary()]
        limits = [g for g in gates if g.option]
        lines += [("LIMIT FAILED: " if not g.passed else "limit passed: ") + g.message for g in limits]
        if study is not None:
            lines.append(study.summary())
        out("\n".join(lines))
    return code


def _check_limits(args, design) -> None:
    """Refuse limits that cannot mean anything (exit 2), before any work."""
    import math

    from ..errors import DesignError
    z = design.gear.z_flex
    if args.min_teeth_in_mesh is not None and not 0 <= args.min_teeth_in_mesh <= z:
        raise DesignError("--min-teeth-in-mesh", args.min_teeth_in_mesh, f"must lie between 0 and z_flex = {z}")
    if args.max_backlash_arcmin is not None and not (math.isfinite(args.max_backlash_arcmin)
                                                     and args.max_backlash_arcmin >= 0.0):
        raise DesignError("--max-backlash-arcmin", args.max_backlash_arcmin, "must be a finite number ≥ 0")
    if args.min_clearance_um is not None and not math.isfinite(args.min_clearance_um):
        raise DesignError("--min-clearance-um", args.min_clearance_um, "must be a finite number")


def _junit_target(path: str):
    """The JUnit file's path, refused before the check when it cannot be written there."""
    from pathlib import Path

    from ..errors import DesignError, OutputError
    p = Path(path)
    if p.is_dir():
        raise DesignError("--junit", path, "is a folder; give a file name")
    if not p.parent.is_dir():
        raise OutputError(f"cannot write {path}: the folder {p.parent} does not exist")
    if not os.access(p.parent, os.W_OK):
        raise OutputError(f"cannot write {path}: the folder {p.parent} is not writable")
    return p
