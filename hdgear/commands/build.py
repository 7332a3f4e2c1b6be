"""`hdgear build [DESIGN.toml] [-o DIR]`: the whole pipeline, design file to a checked folder."""

from __future__ import annotations

import sys

HELP = "build everything: solve, check, solids (STEP/STL/DXF/CSV), figures, report"
DESCRIPTION = (
    "Run the whole pipeline on a design (default: the built-in wei2025, the paper's Table 1): "
    "validate, solve the conjugate circular-spline tooth, analyse the mesh and check for "
    "interference in 2D and 3D, build the flexspline, circular spline and wave generator, "
    "export STEP, STL, DXF and profile CSV, draw the figures and write report.json/report.md "
    "and a resolved copy of the design. The folder is replaced only when the build is complete. "
    "Exit code 1 when a tooth interferes (the files and report are still written); the other codes "
    "are listed below.")


def add_arguments(p) -> None:
    p.add_argument("design", nargs="?", help="design TOML file (default: the built-in wei2025)")
    p.add_argument("-o", "--output", metavar="DIR",
                   help="output folder (default: outputs/<design name>); a folder hdgear made is replaced, "
                        "one holding other files is refused unless --force")
    p.add_argument("--force", action="store_true",
                   help="write into a folder that holds files hdgear did not write: hdgear's files are "
                        "replaced, the others are left alone")
    p.add_argument("--angles", type=int, metavar="N",
                   help="wave-generator angles checked over one mesh period (default: design's check.angles)")
    p.add_argument("--no-3d", action="store_true", help="skip the manifold3d check (2D check only)")
    p.add_argument("--draft", action="store_true",
                   help="a quick build while iterating on a design: at most 8 wave-generator angles, no figures, "
                        "STL at a 10 µm chord and 20° angle; STEP, DXF, CSV and the report as in a full build "
                        "(README: Draft builds)")
    p.add_argument("-q", "--quiet", action="store_true",
                   help="plain log lines, one per stage, instead of the live progress display")
    p.add_argument("-v", "--verbose", action="store_true", help="detail lines and tracebacks on errors")


def run(args) -> int:
    from ..design import check_angles, load_design
    from ..pipeline import build, draft_design
    from ..progress import Progress
    from . import out, safe_text

    if args.output is not None:         # a refused folder is refused at once, before the design's numerics load
        from ..outdir import BUILD_TARGET_HINT, check_target
        check_target(args.output, BUILD_TARGET_HINT)
    design = load_design(args.design)
    if args.angles is not None:
        check_angles("--angles", args.angles)
    if args.draft:
        design = draft_design(design)
    progress = Progress(quiet=args.quiet, verbose=args.verbose)
    print(f"hdgear build: {safe_text(design.name)} (m = {design.gear.module} mm, "
          f"{design.gear.z_flex}/{design.gear.z_circ} teeth)" + (", draft" if args.draft else ""), file=sys.stderr)
    result = build(design, args.output, angles=args.angles, with_3d=not args.no_3d, progress=progress,
                   force=args.force)
    out(summary(result))
    return result.exit_code


def _parts_line(parts: dict | None) -> list[str]:
    """The build's line on the parts' own 3D check (none with --no-3d)."""
    if parts is None:
        return []
    verdict = (f"INTERFERENCE on teeth {', '.join(map(str, parts['interfering_teeth'][:12]))}"
               if parts["interference"] else "clear")
    return [f"parts in 3D       {verdict}: deepest {parts['max_depth_mm'] * 1e3:.2f} µm between the STL"
            f" tessellations over {parts['angles']} angles"
            f"  (counts above {parts['gate_mm'] * 1e3:g} µm: tolerance + the STL chords)"]


def summary(result) -> str:
    """The short table printed at the end of a build."""
    c = result.check.to_json()
    z = result.design.gear.z_flex
    lines = [
        f"design            {result.design.name}",
        f"teeth in mesh     {c['engaged_teeth']} of {z}  (first quadrant {c['engaged_first_quadrant']} of {z // 4})",
        f"min clearance     {_um(c['min_clearance_mm'])} over {c['angles_checked']} angles"
        + ("  (conjugate flanks in contact)" if abs(c['min_clearance_mm']) < c['tolerance_mm'] else ""),
        f"interference      {'YES — max penetration %.2f µm' % (c['max_penetration_mm'] * 1e3) if c['interference'] else 'none'}"
        f"  (tolerance {c['tolerance_mm'] * 1e3:g} µm)",
        *_parts_line(result.parts_check),
        f"output            {result.out_dir}"
        + (f"  ({len(result.kept)} entries hdgear did not write left alone)" if result.kept else ""),
        "files:",
    ]
    for name in sorted(result.files):
        p = result.files[name]
        try:
            size = p.stat().st_size
        except OSError:
            continue
        lines.append(f"  {p.relative_to(result.out_dir)!s:<32} {_size(size):>10}")
    lines.append(f"total time        {result.times.get('total', 0.0):.1f} s")
    return "\n".join(lines)


def _um(mm: float) -> str:
    """A length in µm with three significant digits (contact shows as e.g. -0.0005 µm)."""
    return f"{mm * 1e3:.3g} µm"


def _size(n: int) -> str:
    for unit in ("B", "kB", "MB", "GB"):
        if n < 1000 or unit == "GB":
            return f"{n:.0f} {unit}" if unit == "B" else f"{n:.1f} {unit}"
        n /= 1000.0
    return str(n)
