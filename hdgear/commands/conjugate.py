"""`hdgear conjugate [DESIGN.toml] [--json]`: the conjugate domain as a table or JSON."""

from __future__ import annotations

import json

HELP = "solve the conjugate domain (curves 1-4, regions I and II) and print it"
DESCRIPTION = ("Solve the envelope (eq. 12) for the design and print the conjugate domain: "
               "curves 1-4, regions I and II, and the folds next to B where the two roots of an arc merge.")


def add_arguments(p) -> None:
    p.add_argument("design", nargs="?", help="design TOML file (default: the built-in wei2025)")
    p.add_argument("--json", action="store_true", help="print a JSON object instead of a table")
    p.add_argument("--samples", type=int, default=400, metavar="N",
                   help="s-samples per flank arc (default 400)")


def run(args) -> int:
    import numpy as np

    from ..design import is_paper_design, load_design
    from ..errors import DesignError
    from ..geometry.wave import wave_generator
    from ..solution import solve
    from . import out

    design = load_design(args.design)
    if not 10 <= args.samples <= 100_000:
        raise DesignError("--samples", args.samples, "must lie between 10 and 100000 samples per arc")
    sol = solve(design, n_s=args.samples)
    dom = sol.domain
    if args.json:
        data = dom.to_json()
        data["design"] = design.name
        data["max_residual"] = float(max(np.abs(b.residual).max() for b in dom.branches))
        out_json = json.dumps(data, allow_nan=False)
        out(out_json)
        return 0
    dv = design.derived
    out(f"design {design.name}: m = {design.gear.module} mm, Zr/Zc = "
          f"{design.gear.z_flex}/{design.gear.z_circ}, ratio {design.ratio:g}")
    to_b = "convex AB" if design.tooth.profile == "double-arc" else f"{design.tooth.profile}: A to B, where it turns concave"
    out(f"flexspline flank: l1 = {dv.l1:.6f} mm ({to_b}), l2 = {dv.l2:.6f} mm (to C); "
          f"r_m = {dv.r_m:.6f}, a = {dv.a:.6f}, b = {dv.b:.6f} mm")
    if design.wave.shape != "ellipse":        # a, b above are then the neutral curve's radii on the axes
        line = f"wave generator: {design.wave.shape}, neutral curve 2π·r_m long, a and b its radii on the axes"
        own = wave_generator(design).describe()
        if own:
            line += f"; {own}"
        out(line)
    out()
    out(f"{'curve':>5} {'arc':>8} {'region':>6} {'roots':>6} {'s from':>9} {'s to':>9} "
          f"{'phi min':>10} {'phi max':>10} {'|f| max':>9}")
    for b in dom.branches:
        out(f"{b.curve:>5} {b.arc:>8} {b.region:>6} {b.s.size:>6} {b.s.min():>9.6f} {b.s.max():>9.6f} "
              f"{np.degrees(b.phi.min()):>9.5f}° {np.degrees(b.phi.max()):>9.5f}° "
              f"{np.abs(b.residual).max():>9.1e}")
    out()
    for f in dom.folds:
        out(f"fold of the {f.arc} arc (roots merge next to B): s = {f.s:.6f} mm, "
              f"phi = {np.degrees(f.phi):.5f}°")
    if not dom.folds:
        out("no folds: the branches run through B (curves 1→3 and 2→4)")
    out()
    # the paper's values only for the paper's geometry, whatever the design is called
    paper = {"I": (-1.04536, 4.90633), "II": (6.98131, 53.7667)} if is_paper_design(design) else {}
    for k, (lo, hi) in dom.regions.items():
        line = f"region {k:>2}: {np.degrees(lo):>9.5f}° … {np.degrees(hi):>9.5f}°"
        if k in paper:
            line += f"   (paper: {paper[k][0]}° … {paper[k][1]}°)"
        out(line)
    for k, note in dom.region_notes.items():          # a region that is empty or cut short, and why
        out(f"region {k:>2}: {note}")
    out(f"region II counts curve 4 only outside the circular spline's tip circle "
          f"r = {dv.r_add_circ:.6f} mm")
    out("circular-spline flank pieces (tip circle → root): "
          + ", ".join(p.kind + (str(p.curve) if p.kind == "envelope" else "") for p in sol.flank.pieces))
    return 0
