"""``report.json``, ``report.md`` and ``clearance_per_tooth.csv``: the design's mesh, every number
beside the paper's where the paper gives one."""

from __future__ import annotations

import csv
import io
import json
from pathlib import Path

import numpy as np

from .. import __version__
from ..analysis.check import TEETH_IN_MESH_RULE, CheckResult
from ..fileio import atomic_text
from ..solution import Solution
from .figures import FIGURES, profile_gap_23, smaller_radii_variants

__all__ = ["write_report", "PAPER"]

#: What Wei et al. (2025) report for their design (Table 1), the built-in default.
PAPER = {
    "region_I_deg": (-1.04536, 4.90633),
    "region_II_deg": (6.98131, 53.7667),
    "engaged_teeth": 112,
    "engaged_first_quadrant": 28,
    "teeth_first_quadrant": 40,
    "interference": False,
}


#: Why a per-tooth value can be null in report.json (blank in clearance_per_tooth.csv): not defined there.
PER_TOOTH_NOTES = {
    "backlash_mm": "not defined where no point of the tooth lies between the circular spline's tip and root "
                   "circles (the tooth does not reach into the toothed ring: nothing to turn against)",
    "tip_clearance_mm": "not defined where no part of the circular spline's root lies over the tooth's tip land "
                        "(between the normals at its corners A): the tooth is not under a tooth space's root",
    "clearance_mm": "the smallest of the defined clearances (flanks, tip land, root land)",
}

_CSV_NOTES = {"backlash_mm": "backlash not defined: the tooth does not reach the circular spline's tip circle",
              "tip_clearance_mm": "tip clearance not defined: no circular-spline root over the tip land"}


def _is_paper_design(solution: Solution) -> bool:
    from ..design import default_design
    return solution.design.derived == default_design().derived


def report_data(solution: Solution, result: CheckResult, files: dict[str, Path] | None = None,
                figures: list[Path] | None = None) -> dict:
    """Everything ``report.json`` holds."""
    d = solution.design
    dom = solution.domain
    regions = {k: ([float(np.degrees(dom.regions[k][0])), float(np.degrees(dom.regions[k][1]))]
                   if k in dom.regions else None) for k in ("I", "II")}
    gap = profile_gap_23(solution)
    variants = []
    for label, s, err in smaller_radii_variants(solution):
        g = profile_gap_23(s) if s is not None else None
        variants.append({"variant": label, "profile_gap_2_3_mm": None if g is None else g.value,
                         "profile_gap_2_3_note": (g.note if g is not None else f"not solvable: {err}"),
                         "error": err})
    data = {
        "hdgear": __version__,
        "design": d.name,
        "design_values": d.resolved_values(),
        "ratio": d.ratio,
        "conjugate": {
            "regions_deg": regions,
            "regions_note": dom.region_notes,
            "curves": list(dom.curves),
            "folds": [{"arc": f.arc, "s_mm": f.s, "phi_deg": float(np.degrees(f.phi))} for f in solution.domain.folds],
            "circular_spline_flank": [p.kind + (str(p.curve) if p.kind == "envelope" else "")
                                      for p in solution.flank.pieces],
            "r_add_mm": solution.flank.r_add, "r_ded_mm": solution.flank.r_ded,
            "profile_gap_2_3_mm": gap.value,
            "profile_gap_2_3_note": gap.note,
        },
        "smaller_arc_radii": variants,
        "check": result.to_json(),
        "per_tooth_notes": PER_TOOTH_NOTES,
        "paper": dict(PAPER) if _is_paper_design(solution) else None,
        "files": {k: str(Path(v).name) for k, v in (files or {}).items()},
        "figures": [Path(p).name for p in (figures or [])],
    }
    return data


def write_report(solution: Solution, result: CheckResult, out_dir: Path,
                 files: dict[str, Path] | None = None, figures: list[Path] | None = None,
                 inspection=None) -> list[Path]:
    """Write ``report.json``, ``report.md``, ``report.html`` and ``clearance_per_tooth.csv`` into ``out_dir``.

    ``inspection``: the design's :class:`~hdgear.analysis.inspection.InspectionData` (None: not defined);
    ``files`` should hold ``assembly.glb`` and ``cad_report.json`` for the HTML report's 3D view and masses.
    """
    from ..analysis.inspection import inspection_dict
    from .html import write_html_report
    out_dir = Path(out_dir)
    files = dict(files or {})
    data = report_data(solution, result, files, figures)
    data["inspection"] = None if inspection is None else _finite(inspection_dict(inspection))
    written = [
        _write(out_dir / "report.json", json.dumps(data, indent=1, allow_nan=False) + "\n"),
        _write(out_dir / "clearance_per_tooth.csv", _csv(result)),
    ]
    written.append(_write(out_dir / "report.md", _markdown(solution, result, data, figures or [])))
    volumes = None
    if "cad_report.json" in files:
        volumes = json.loads(Path(files["cad_report.json"]).read_text(encoding="utf-8"))
    written.append(write_html_report(out_dir, data, list(figures or []), files.get("assembly.glb"),
                                     data["inspection"], volumes,
                                     design=solution.design.to_dict(resolved=True)))
    return written


def _csv(result: CheckResult) -> str:
    c = result.at_zero
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    cols = ["clearance_left_mm", "clearance_right_mm", "tip_clearance_mm", "root_clearance_mm", "backlash_mm",
            "radial_engagement_mm"]
    w.writerow(["tooth", "phi_deg"] + cols + ["in_mesh", "note"])
    for i in range(len(c.phi)):
        vals = (c.left[i], c.right[i], c.tip[i], c.root[i], c.backlash[i], c.depth[i])
        notes = [_CSV_NOTES.get(k, f"{k} not defined") for k, v in zip(cols, vals) if not np.isfinite(v)]
        w.writerow([i, f"{np.degrees(c.phi[i]):.6f}"] + [("" if not np.isfinite(v) else f"{v:.9f}") for v in vals]
                   + [int(c.engaged[i]), "; ".join(notes)])
    return buf.getvalue()


def _um(x) -> str:
    if x is None or not np.isfinite(x):
        return "n/a"
    return f"{_num(x * 1e3, 3)} µm" if abs(x) >= 1e-6 else f"{x * 1e3:.1e} µm (contact)"


def _finite(obj):
    """``obj`` with every NaN or infinite float replaced by None (JSON has neither)."""
    if isinstance(obj, dict):
        return {k: _finite(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_finite(v) for v in obj]
    if isinstance(obj, float) and not np.isfinite(obj):
        return None
    return obj


def _num(x: float, digits: int) -> str:
    """``x`` to ``digits`` decimals, never "-0.00"."""
    text = f"{x:.{digits}f}"
    return text[1:] if text.startswith("-") and float(text) == 0.0 else text


def _yes(flag) -> str:
    """A verdict for a person: yes, no, or not run."""
    return "not run" if flag is None else ("yes" if flag else "no")


def _tooth_summary(d) -> str:
    """The tooth's own shape keys for the report's first line."""
    t = d.tooth
    if t.profile == "double-arc":
        return f"double-arc tooth ρa = {t.rho_a} mm, ρf = {t.rho_f} mm"
    used = {**d.resolved_values().get("tooth", {}), **{k: v for k, v in vars(t).items() if v is not None}}
    from ..geometry.tooth import form_class      # local: the report reads the form's own keys
    keys = [k for k in form_class(t.profile).keys if used.get(k) is not None]
    return f"{t.profile} tooth" + ("" if not keys else " (" + ", ".join(f"{k} = {used[k]:g}" for k in keys) + ")")


def _markdown(solution: Solution, result: CheckResult, data: dict, figures: list[Path]) -> str:
    d = solution.design
    c = data["check"]
    paper = data["paper"]
    p = (lambda key, fmt="{}": fmt.format(paper[key]) if paper else "—")  # noqa: E731
    L = [f"# Mesh report: {d.name}", ""]
    L.append(f"hdgear {__version__}. Module {d.gear.module} mm, {d.gear.z_flex}/{d.gear.z_circ} teeth, "
             f"ratio {d.ratio:g}, w0* = {d.wave.w0_coef}, " + _tooth_summary(d) + f", wave generator {d.wave.shape}."
             + (f" Checked against the circular spline of **{c['against']}**." if c["against"] else ""))
    if paper:
        L.append("This is the paper's design (Wei et al. 2025, Table 1); the paper's numbers stand beside ours.")
    L += ["", "## Verdict", ""]
    verdict = "**INTERFERENCE**" if c["interference"] else "**no interference**"
    L.append(f"{verdict} at {c['angles_checked']} wave-generator angles spread over one mesh period "
             f"({c['period_deg']:.4f}°), tolerance {c['tolerance_mm'] * 1e3:g} µm.")
    L += ["", "| quantity | hdgear | paper |", "|---|---|---|"]
    L.append(f"| interference (2D polygon overlap) | {_yes(c['interference_2d'])} | "
             f"{_yes(paper['interference']) if paper else '—'} |")
    L.append(f"| interference (3D manifold3d) | {_yes(c['interference_3d'])} | — |")
    L.append(f"| 2D and 3D verdicts agree | {_yes(c['verdicts_agree'])} | — |")
    lm = c.get("lost_motion_arcmin") or {}
    L.append(f"| lost motion at the output, over the period | "
             + (f"{_num(lm['min'], 3)}–{_num(lm['max'], 3)} arcmin" if lm.get("min") is not None else "not defined")
             + f" (backlash allowance {_num(d.backlash * 1e3, 2)} µm) | — |")
    L.append(f"| deepest overlap, 2D / 3D | {_um(c['max_penetration_2d_mm'])} / {_um(c['max_penetration_3d_mm'])} | — |")
    L.append(f"| largest overlap area, 2D | {c['overlap_area_mm2']:.3g} mm² | — |")
    vol = c["overlap_volume_mm3"]
    L.append(f"| largest intersection volume, 3D | {'n/a' if vol is None else f'{vol:.3g} mm³'} | — |")
    L.append(f"| smallest clearance | {_um(c['min_clearance_mm'])} (tooth {c['worst']['tooth']}, "
             f"{c['worst']['part']}, θ = {c['worst']['theta_deg']:.4f}°) | — |")
    z = d.gear.z_flex
    L.append(f"| teeth in mesh at θ = 0 | {c['engaged_teeth']} of {z} ({100 * c['engaged_teeth'] / z:.0f} %) | "
             + (f"{paper['engaged_teeth']} of {z} ({100 * paper['engaged_teeth'] / z:.0f} %) |" if paper else "— |"))
    L.append(f"| … in the first quadrant | {c['engaged_first_quadrant']} of {z // 4} | "
             f"{p('engaged_first_quadrant')} of {p('teeth_first_quadrant')} |")
    e = c["engaged_over_period"]
    L.append(f"| teeth in mesh over the period | {e['min']}–{e['max']} (mean {e['mean']:.1f}) | — |")
    if c["interference"]:
        wi = c["worst_interference"]
        L += ["", f"Interfering teeth: {', '.join(map(str, c['interfering_teeth']))}."]
        if wi:
            L.append(f"Deepest: {wi['depth_mm'] * 1e3:.2f} µm at tooth {wi['tooth']} (circular-spline space "
                     f"{wi['space']}), θ = {wi['theta_deg']:.4f}°, overlap {wi['area_mm2']:.4g} mm².")
    else:
        L += ["", f"The overlap that remains is contact: conjugate flanks touch exactly, and polygons whose "
                  f"chords stray at most {c['polygon_sag_mm'] * 1e3:.2f} µm from the curves overlap by at most "
                  f"twice that ({2 * c['polygon_sag_mm'] * 1e3:.2f} µm)."]
    L += ["", f"Teeth in mesh: {TEETH_IN_MESH_RULE} (= {c['mesh_gap_mm'] * 1e3:g} µm)."]
    if paper:
        L += ["", "The count differs from the paper's because the paper does not state how it counts or which "
                  "addendum its circular spline has. Here the flank gap is not what limits the count (every tooth "
                  "that reaches past the circular spline's tip circle is within a few µm of a flank); the radial "
                  "overlap is, and it ends where the flexspline's tip circle, carried by the wave generator, "
                  f"drops below the circular spline's tip circle (r = {solution.flank.r_add:.4f} mm, set by the "
                  f"addendum clearance c1 = {d.addendum_clearance * 1e3:.1f} µm)."]
    L += ["", "## Conjugate domain", "", "| region | hdgear | paper |", "|---|---|---|"]
    for k, rng in data["conjugate"]["regions_deg"].items():
        pp = paper and paper.get(f"region_{k}_deg")
        ours = (f"[{rng[0]:.5f}°, {rng[1]:.5f}°]" if rng is not None
                else data["conjugate"]["regions_note"].get(k, "not defined"))
        L.append(f"| {k} | {ours} | " + (f"[{pp[0]}°, {pp[1]}°] |" if pp else "— |"))
    if paper:
        regions = data["conjugate"]["regions_deg"]
        outer = [abs(regions["I"][0] - paper["region_I_deg"][0]), abs(regions["II"][1] - paper["region_II_deg"][1])]
        L.append("")
        L.append(f"The outer ends differ from the paper's by {max(outer):.3f}° at most; the inner ends sit beside "
                 "the cusp at B, where the two roots of each arc merge (hdgear solves that fold exactly, the "
                 "paper's values depend on its sampling).")
    L.append("")
    L.append("Circular spline flank, tip circle to root: " + ", ".join(data["conjugate"]["circular_spline_flank"]) + ".")
    missing = [c for c in (1, 2, 3, 4) if c not in data["conjugate"]["curves"]]
    if missing:
        from ..geometry.envelope import curve_absence
        L += ["", "Curves not present in this design's conjugate domain: "
              + "; ".join(curve_absence(c) for c in missing) + "."]
    L += ["", "Smaller arc radii (the paper's Fig. 6: the gap between profiles 2 and 3 grows):", "",
          "| variant | gap between profiles 2 and 3 |", "|---|---|"]
    for v in data["smaller_arc_radii"]:
        g = v["profile_gap_2_3_mm"]
        L.append(f"| {v['variant']} | " + (_um(g) if g is not None else _cell(v["profile_gap_2_3_note"])) + " |")
    L += ["", "## Figures", ""]
    names = {Path(f).name for f in figures}
    for stem, what in FIGURES.items():
        shown = next((f"{stem}.{ext}" for ext in ("png", "svg") if f"{stem}.{ext}" in names), None)
        if shown:
            L += [f"### {what}", "", f"![{what}]({shown})", ""]
        elif f"{stem}.pdf" in names:
            L += [f"### {what}", "", f"[{stem}.pdf]({stem}.pdf)", ""]
    if not names:
        L += ["No figures were drawn (`[export] figures = []`).", ""]
    L += ["## Per-tooth numbers", "",
          "`clearance_per_tooth.csv` holds every tooth's flank, tip and root clearances, backlash and radial "
          "engagement at θ = 0; `report.json` holds the same and the result at every checked angle.", ""]
    z0 = result.at_zero
    for key, arr in (("backlash_mm", z0.backlash), ("tip_clearance_mm", z0.tip)):
        n = int((~np.isfinite(arr)).sum())
        if n:
            L.append(f"- `{key}` is not defined on {n} of {len(arr)} teeth (blank in the CSV, null in the JSON): "
                     f"{PER_TOOTH_NOTES[key]}.")
    L.append("")
    return "\n".join(L) + "\n"


def _cell(text: str | None) -> str:
    """Text for one Markdown table cell (no pipes or line breaks)."""
    return (text or "not defined").replace("|", "/").replace("\n", " ")


def _write(path: Path, text: str) -> Path:
    return atomic_text(path, text)
