"""``report.html``: the mesh report as one self-contained page, with a 3D view of the assembled drive.

The page opens offline and fetches nothing: every figure is embedded as a
``data:`` URI, ``assembly.glb`` as base64, and the viewer (``viewer.js``, shipped
with this package: a small WebGL glTF viewer in plain JavaScript, no library) is
inlined. A Content-Security-Policy meta tag (:data:`CSP`) forbids every network
request, so a browser could not load anything even if the page asked.

It holds, in this order: the verdict (interference or not, deepest penetration,
least clearance, teeth in mesh, lost motion, the CI gates when the check has
them), the 3D view, the gear data (module, teeth, every diameter, the
inspection dimensions with pins, backlash, the design values and the parts'
masses), the conjugate domain and every figure with its caption. The paper's
column appears only for the paper's design (``data["paper"]`` is not None).
No number is shown without its unit (counts say what they count, ratios and
coefficients say so), a negative zero shows as 0, and a flag reads yes or no.

Masses are the exact volumes of ``cad_report.json`` times a density per part:
the ``densities`` argument (part → kg/m³) first, then a ``density`` key (kg/m³)
in the part's design table or at the design's top level, else steel,
:data:`DEFAULT_DENSITY`, which the table then says is assumed.
"""

from __future__ import annotations

import base64
import html
import math
import tomllib
from dataclasses import fields
from importlib import resources
from pathlib import Path

from ..fileio import atomic_text
from ..geometry.wave import SHAPES

__all__ = ["write_html_report", "render_html", "CSP", "DEFAULT_DENSITY", "part_densities", "VIEWER_JS"]

#: The page's Content-Security-Policy: no request of any kind, inline styles and scripts, data: images.
CSP = "default-src 'none'; img-src data:; style-src 'unsafe-inline'; script-src 'unsafe-inline'"
#: Steel, kg/m³: the density assumed for a part whose density neither the caller nor the design gives.
DEFAULT_DENSITY = 7850.0
#: The viewer's file inside this package.
VIEWER_JS = "viewer.js"

PARTS = ("flexspline", "circular_spline", "wave_generator")
_SECTION = {"flexspline": "flexspline", "circular_spline": "circular_spline", "wave_generator": "wave"}
_PART_NAME = {"flexspline": "flexspline", "circular_spline": "circular spline", "wave_generator": "wave generator"}
_NBSP = "\u00a0"


# ====================================================================== formatting
def _fixed(x, digits: int) -> str:
    """``x`` with ``digits`` decimals; a value that rounds to zero shows as 0 (never -0.00)."""
    text = f"{float(x):.{digits}f}"
    if text.startswith("-") and float(text) == 0.0:
        text = text[1:]
    return text


def _plain(x, digits: int = 6) -> str:
    """``x`` as written in a design file: up to ``digits`` decimals, trailing zeros dropped."""
    if isinstance(x, bool):
        return _yes(x)
    if isinstance(x, int):
        return str(x)
    text = _fixed(x, digits)
    if "." in text:
        text = text.rstrip("0").rstrip(".")
    return "0" if text in ("", "-0") else text


def _finite(x) -> bool:
    return x is not None and not isinstance(x, bool) and isinstance(x, (int, float)) and math.isfinite(x)


def _q(x, unit: str, digits: int = 3, missing: str = "n/a") -> str:
    """A quantity with its unit, ``digits`` decimals."""
    return f"{_fixed(x, digits)}{_NBSP}{unit}" if _finite(x) else missing


def _um(mm, digits: int = 3, missing: str = "n/a") -> str:
    """A length given in mm, shown in µm."""
    return _q(mm * 1e3, "µm", digits) if _finite(mm) else missing


def _mm(x, digits: int = 4, missing: str = "n/a") -> str:
    return _q(x, "mm", digits, missing)


def _deg(x, digits: int = 4, missing: str = "n/a") -> str:
    return f"{_fixed(x, digits)}°" if _finite(x) else missing


def _yes(flag) -> str:
    return "n/a" if flag is None else ("yes" if flag else "no")


def _count(n, what: str) -> str:
    return f"{int(n)}{_NBSP}{what}" if n is not None else "n/a"


def _e(text) -> str:
    return html.escape(str(text), quote=True)


def _table(head: list[str], rows: list[list[str]], cls: str = "", raw: bool = False) -> str:
    """An HTML table; cells are escaped unless ``raw``."""
    cell = (lambda c: c) if raw else _e  # noqa: E731
    out = [f'<table class="{cls}">' if cls else "<table>", "<thead><tr>"]
    out += [f"<th>{_e(h)}</th>" for h in head]
    out.append("</tr></thead><tbody>")
    for r in rows:
        out.append("<tr>" + "".join(f"<td>{cell(c)}</td>" for c in r) + "</tr>")
    out.append("</tbody></table>")
    return "".join(out)


# ====================================================================== inputs
def _load_design(out_dir: Path, design: dict | None) -> dict:
    """The resolved design mapping: the one given, else ``design.toml`` beside the report, else empty."""
    if design is not None:
        return design
    path = Path(out_dir) / "design.toml"
    try:
        return tomllib.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return {}


def part_densities(design: dict | None, densities: dict | None = None,
                   design_values: dict | None = None) -> dict[str, tuple[float, str]]:
    """part → (density kg/m³, where it comes from) for the three parts."""
    out = {}
    for part in PARTS:
        sec = _SECTION[part]
        found = None
        if densities and _finite(densities.get(part)):
            found = (float(densities[part]), "given")
        else:
            for table in ((design or {}).get(sec), (design_values or {}).get(sec)):
                if isinstance(table, dict) and _finite(table.get("density")):
                    found = (float(table["density"]) * _density_scale(sec), f"design: {sec}.density")
                    break
            if found is None and _finite((design or {}).get("density")):
                found = (float(design["density"]), "design: density")
        out[part] = found or (DEFAULT_DENSITY, "assumed: steel (the design gives no density)")
    return out


def _density_scale(section: str) -> float:
    """kg/m³ per unit of a ``density`` design key: 1, or 1000 where the design declares g/cm³."""
    unit = _field_meta().get(section, {}).get("density", ("", ""))[0].replace("³", "3").lower()
    return 1000.0 if unit.startswith("g/cm") else 1.0


def _part_volumes(volumes: dict | None) -> dict[str, float]:
    """part → exact volume, mm³, from ``cad_report.json`` (or a part → mm³ / part → {…} mapping)."""
    if not volumes:
        return {}
    table = volumes.get("parts", volumes)
    out = {}
    for part, v in table.items():
        if isinstance(v, dict):
            v = v.get("exact_volume_mm3", v.get("volume_mm3"))
        if _finite(v):
            out[part] = float(v)
    return out


def _field_meta() -> dict[str, dict[str, tuple[str, str]]]:
    """section → key → (unit, meaning), from the design's dataclasses."""
    from ..design import CircularSplineParams, FlexsplineParams, GearParams, ToothParams, WaveParams
    out = {}
    for sec, cls in (("gear", GearParams), ("tooth", ToothParams), ("flexspline", FlexsplineParams),
                     ("circular_spline", CircularSplineParams), ("wave", WaveParams)):
        out[sec] = {f.name: (f.metadata.get("unit", ""), f.metadata.get("doc", f.name)) for f in fields(cls)}
    return out


_COUNT_UNITS = {"z_flex": "teeth", "z_circ": "teeth", "bolt_count": "holes"}


def _value_with_unit(key: str, value, unit: str) -> str:
    if value is None:
        return "n/a"
    if isinstance(value, str):
        return value
    if not isinstance(value, (int, float)):
        return str(value)
    if isinstance(value, bool):
        return _yes(value)
    if key in _COUNT_UNITS:
        return _count(value, _COUNT_UNITS[key])
    if key.endswith("_coef"):
        return f"{_plain(value)} (× m)"
    if unit == "deg":
        return f"{_plain(value)}°"
    if unit:
        return f"{_plain(value)}{_NBSP}{unit}"
    return f"{_plain(value)} (ratio)"


# ====================================================================== sections
def _verdict(data: dict, design: dict) -> str:
    c = data["check"]
    paper = data.get("paper")
    bad = bool(c.get("interference"))
    z = (design.get("gear") or {}).get("z_flex")
    head = "INTERFERENCE" if bad else "No interference"
    three = c.get("interference_3d")
    scope = ("2D exact polygons and 3D solids" if three is not None
             else "2D exact polygons (the 3D check was not run)")
    lines = [f'<section id="verdict" class="verdict {"bad" if bad else "good"}">',
             f'<h2 class="verdict-head">{_e(head)}</h2>',
             f"<p>{_e(scope)}, at {_count(c.get('angles_checked'), 'wave-generator angles')} over one mesh "
             f"period ({_e(_deg(c.get('period_deg')))}); a penetration deeper than "
             f"{_e(_um(c.get('tolerance_mm'), 3))} is interference.</p>"]
    w = c.get("worst") or {}
    e = c.get("engaged_over_period") or {}
    lm = c.get("lost_motion_arcmin") or {}
    engaged = c.get("engaged_teeth")
    of_z = f" of {z} teeth" if z else " teeth"
    pct = f" ({_fixed(100 * engaged / z, 0)} %)" if z and engaged is not None else ""
    pen3 = c.get("max_penetration_3d_mm")
    rows = [
        ["interference", _yes(bad), "none" if paper else None],
        ["deepest penetration (2D" + (" / 3D)" if three is not None else ")"),
         _um(c.get("max_penetration_2d_mm", c.get("max_penetration_mm")))
         + (f" / {_um(pen3)}" if three is not None else ""), None],
        ["least clearance (negative: overlap)",
         f"{_um(c.get('min_clearance_mm'))} at tooth {w.get('tooth', 'n/a')}, {w.get('part', 'n/a')}, "
         f"θ = {_deg(w.get('theta_deg'))}", None],
        ["teeth in mesh at θ = 0", f"{engaged if engaged is not None else 'n/a'}{of_z}{pct}",
         f"{paper['engaged_teeth']} of 160 teeth (70 %)" if paper else None],
        ["teeth in mesh in the first quadrant at θ = 0",
         f"{c.get('engaged_first_quadrant', 'n/a')} of {z // 4 if z else 'n/a'} teeth",
         f"{paper['engaged_first_quadrant']} of {paper['teeth_first_quadrant']} teeth" if paper else None],
        ["teeth in mesh over the period",
         (f"{e['min']} to {e['max']} teeth (mean {_fixed(e['mean'], 1)} teeth)" if e else "n/a"), None],
        ["lost motion at the output over the period",
         (f"{_q(lm.get('min'), 'arcmin', 4)} to {_q(lm.get('max'), 'arcmin', 4)} "
          f"(at θ = 0: {_q(lm.get('at_zero'), 'arcmin', 4)})"
          if _finite(lm.get("max")) else "not defined (no tooth in the toothed ring)"), None],
        ["largest overlap area (2D)", _q(c["overlap_area_mm2"] * 1e6, "µm²", 3) if _finite(c.get("overlap_area_mm2"))
         else "n/a", None],
    ]
    if three is not None:
        rows += [["interference in 3D", _yes(three), None],
                 ["2D and 3D verdicts agree", _yes(c.get("verdicts_agree")), None],
                 ["largest intersection volume (3D)", _q(c.get("overlap_volume_mm3"), "mm³", 6), None]]
    head_cols = ["quantity", "hdgear"] + (["paper (Wei et al. 2025)"] if paper else [])
    lines.append(_table(head_cols, [r[:2] + ([r[2] or "—"] if paper else []) for r in rows], "numbers"))
    gates = c.get("gates") or data.get("gates")
    if gates:
        lines.append("<h3>Gates</h3>")
        lines.append(_table(["gate", "limit", "measured", "passed", "set by"],
                            [[g.get("name", ""), g.get("limit", ""), g.get("measured", ""), _yes(g.get("passed")),
                              g.get("option") or "always"] for g in gates], "numbers"))
    if bad:
        teeth = c.get("interfering_teeth") or []
        shown = ", ".join(map(str, teeth[:40])) + (f", … ({len(teeth) - 40} more)" if len(teeth) > 40 else "")
        lines.append(f"<p>Interfering teeth: {_e(shown or 'n/a')}.</p>")
        wi = c.get("worst_interference")
        if wi:
            lines.append(f"<p>Deepest: {_e(_um(wi.get('depth_mm'), 2))} at tooth {_e(wi.get('tooth'))} "
                         f"(circular-spline space {_e(wi.get('space'))}), θ = {_e(_deg(wi.get('theta_deg')))}, "
                         f"overlap {_e(_q(wi.get('area_mm2'), 'mm²', 6))}.</p>")
    elif _finite(c.get("polygon_sag_mm")):
        sag = c["polygon_sag_mm"]
        lines.append(f"<p>The overlap that remains is contact: conjugate flanks touch exactly, and polygons whose "
                     f"chords stray at most {_e(_um(sag, 2))} from the curves overlap by at most twice that "
                     f"({_e(_um(2 * sag, 2))}).</p>")
    if c.get("teeth_in_mesh_rule"):
        lines.append(f"<p class=\"note\">Teeth in mesh: {_e(c['teeth_in_mesh_rule'])} "
                     f"(check.mesh_gap = {_e(_um(c.get('mesh_gap_mm'), 1))}).</p>")
    if c.get("against"):
        lines.append(f"<p>Checked against the circular spline of <b>{_e(c['against'])}</b>.</p>")
    lines.append("</section>")
    return "\n".join(lines)


def _viewer(glb: Path | None) -> str:
    out = ['<section id="view3d"><h2>The assembled drive in 3D</h2>']
    blob = None
    if glb is None:
        out.append("<p>No assembly.glb was given, so there is no 3D view.</p>")
    else:
        try:
            raw = Path(glb).read_bytes()
        except OSError as err:
            out.append(f"<p>{_e(Path(glb).name)} could not be read ({_e(err.strerror or err)}), "
                       "so there is no 3D view.</p>")
        else:
            blob = base64.b64encode(raw).decode("ascii")
    if blob is not None:
        js = resources.files(__package__).joinpath(VIEWER_JS).read_text(encoding="utf-8")
        if "</script" in js.lower():
            raise ValueError("viewer.js must not contain '</script'")
        out += [f"<p>{_e(Path(glb).name)}: the parts in place at θ = 0, in the colours of the STEP files. "
                "Shaded facets are the STL's triangles.</p>",
                '<div id="hdgear-viewer" data-status="loading">',
                '<canvas aria-label="3D view of the assembled drive"></canvas>',
                '<div class="hv-message" role="alert"></div>',
                '<div class="hv-legend"></div><p class="hv-info"></p></div>',
                "<noscript><p>The 3D view needs JavaScript.</p></noscript>",
                f'<script type="application/octet-stream" id="hdgear-glb">{blob}</script>',
                f"<script>\n{js}\n</script>"]
    out.append("</section>")
    return "\n".join(out)


def _gear_data(data: dict, design: dict, inspection: dict | None, volumes: dict | None,
               densities: dict | None) -> str:
    c = data["check"]
    g = design.get("gear") or {}
    dv = design.get("derived") or {}
    m, zf, zc = g.get("module"), g.get("z_flex"), g.get("z_circ")
    fs_i = (inspection or {}).get("flexspline")
    cs_i = (inspection or {}).get("circular_spline")
    if m is None and fs_i:
        m, zf, zc = fs_i["module_mm"], fs_i["teeth"], cs_i["teeth"]
    out = ['<section id="gear-data"><h2>Gear data</h2>']

    def pair(fs, cs):                      # one row's flexspline and circular-spline cells
        return [fs, cs]

    def diam(ins, key, nominal):
        if ins and _finite(ins.get(key)):
            return _mm(ins[key])
        return _mm(nominal) + (" (nominal)" if _finite(nominal) else "")

    r = lambda k: (2 * dv[k]) if _finite(dv.get(k)) else None  # noqa: E731
    rows = [
        ["number of teeth", "z"] + pair(_count(zf, "teeth") if zf else "n/a", _count(zc, "teeth") if zc else "n/a"),
        ["module", "m"] + pair(_mm(m), _mm(m)),
        ["gear type", ""] + pair("external", "internal"),
        ["reduction ratio, circular spline fixed", "Zr / (Zc - Zr)",
         f"{_plain(data.get('ratio'), 4)} : 1" if _finite(data.get("ratio")) else "n/a", ""],
        ["pitch (reference) diameter m·z", "d"]
        + pair(diam(fs_i, "pitch_diameter_mm", m * zf if m and zf else None),
               diam(cs_i, "pitch_diameter_mm", m * zc if m and zc else None)),
        ["tip diameter", "d_a"] + pair(diam(fs_i, "tip_diameter_mm", r("r_tip_flex")),
                                       diam(cs_i, "tip_diameter_mm", r("r_add_circ"))),
        ["root diameter", "d_f"] + pair(diam(fs_i, "root_diameter_mm", r("r_root_flex")),
                                        diam(cs_i, "root_diameter_mm", r("r_ded_circ"))),
    ]
    if fs_i and cs_i:
        def both(fn):
            return pair(fn(fs_i), fn(cs_i))
        rows += [
            ["tooth thickness on the pitch circle, arc", "s"] + both(lambda i: _mm(i["tooth_thickness_arc_mm"])),
            ["tooth thickness on the pitch circle, chordal", "s_c"]
            + both(lambda i: _mm(i["tooth_thickness_chord_mm"])),
            ["chordal height (tip circle to the chord)", "h_c"] + both(lambda i: _mm(i["chordal_height_mm"])),
            ["space width on the pitch circle, arc", "e"] + both(lambda i: _mm(i["space_width_arc_mm"])),
            ["space width on the pitch circle, chordal", "e_c"] + both(lambda i: _mm(i["space_width_chord_mm"])),
            ["pin diameter touching on the pitch circle (exact)", "D_M,ideal"]
            + both(lambda i: _mm(i["pin_ideal_diameter_mm"], 6)),
            ["pin diameter", "D_M"] + both(lambda i: f"{_mm(i['pin']['pin_diameter_mm'])} ({i['pin_rule']})"),
            ["tooth spaces holding the pins", ""]
            + both(lambda i: f"spaces {i['pin']['spaces'][0]} and {i['pin']['spaces'][1]} (space j at 360°·j/z)"),
            ["pin-centre diameter", "2·R_c"] + both(lambda i: _mm(2 * i["pin"]["pin_centre_radius_mm"])),
            ["pin contact diameter", "d_M"]
            + both(lambda i: f"{_mm(2 * i['pin']['contact_radius_mm'])} ({i['pin']['contact']})"),
            ["pin touches the active flank", ""] + both(lambda i: _yes(i["pin"]["on_active_flank"])),
            ["pin protrusion beyond the tip circle", ""] + both(lambda i: _mm(i["pin"]["protrusion_mm"])),
            ["smallest pin reaching the tip circle", "D_M,flush"] + both(lambda i: _mm(i["pin_flush_diameter_mm"])),
            ["dimension over (flexspline) or between (circular spline) two pins", "M"]
            + both(lambda i: _mm(i["pin"]["dimension_mm"])),
        ]
    backlash = c.get("backlash_mm") or []
    engaged = c.get("engaged") or [False] * len(backlash)
    for label, pick in (("teeth in mesh", lambda i: engaged[i]), ("every tooth where it is defined", lambda i: True)):
        bl = [x for i, x in enumerate(backlash) if _finite(x) and i < len(engaged) and pick(i)]
        rows.append([f"circumferential backlash at θ = 0, {label}", "j_t",
                     (f"{_um(min(bl))} to {_um(max(bl))} ({len(bl)} of {len(backlash)} teeth)" if bl
                      else "not defined on any tooth"), ""])
    lm = c.get("lost_motion_arcmin") or {}
    rows.append(["lost motion at the output, largest over the period", "",
                 _q(lm.get("max"), "arcmin", 4) if _finite(lm.get("max")) else "not defined", ""])
    out.append(_table(["quantity", "symbol", "flexspline", "circular spline"], rows, "numbers gear"))
    if not (fs_i and cs_i):
        out.append("<p class=\"note\">The inspection dimensions (tooth thickness, pins, the dimension over or "
                   "between pins) were not available for this report; drawing_data.csv holds them when the "
                   "build computes them. Diameters marked nominal come from the design.</p>")
    else:
        out.append("<p class=\"note\">Diameters, thickness and pins are measured on the profiles as built "
                   "(drawing_data.csv holds the same to 1 nm).</p>")

    # ---------------------------------------------------------------- every diameter
    fsd, csd, wvd = (design.get(k) or {} for k in ("flexspline", "circular_spline", "wave"))
    drows = []

    def add(part, what, value, note=""):
        if _finite(value):
            drows.append([part, what, _mm(value), note])

    add("flexspline", "pitch diameter d = m·z", (fs_i or {}).get("pitch_diameter_mm", m * zf if m and zf else None))
    add("flexspline", "tip diameter d_a", (fs_i or {}).get("tip_diameter_mm", r("r_tip_flex")),
        "as built" if fs_i else "nominal")
    add("flexspline", "root diameter d_f", (fs_i or {}).get("root_diameter_mm", r("r_root_flex")),
        "as built" if fs_i else "nominal")
    add("flexspline", "neutral-layer diameter, undeformed 2·r_m", r("r_m"))
    add("flexspline", "bore of the toothed rim 2·(r_m - d/2)", r("r_inner_flex"))
    add("flexspline", "hub diameter", fsd.get("hub_diameter"))
    add("flexspline", "hub bore diameter", fsd.get("bore_diameter"))
    add("flexspline", "hub bolt-circle diameter", fsd.get("bolt_circle_diameter"))
    add("flexspline", "hub bolt-hole diameter", fsd.get("bolt_diameter"),
        _count(fsd["bolt_count"], "holes") if fsd.get("bolt_count") is not None else "")
    add("circular spline", "pitch diameter d = m·z", (cs_i or {}).get("pitch_diameter_mm", m * zc if m and zc else None))
    add("circular spline", "tip (addendum) diameter d_a", (cs_i or {}).get("tip_diameter_mm", r("r_add_circ")),
        "as built" if cs_i else "nominal")
    add("circular spline", "root (dedendum) diameter d_f", (cs_i or {}).get("root_diameter_mm", r("r_ded_circ")),
        "as built" if cs_i else "nominal")
    add("circular spline", "outer diameter", csd.get("outer_diameter"))
    add("circular spline", "bolt-circle diameter", csd.get("bolt_circle_diameter"))
    add("circular spline", "bolt-hole diameter", csd.get("bolt_diameter"),
        _count(csd["bolt_count"], "holes") if csd.get("bolt_count") is not None else "")
    add("wave generator", "deformed neutral curve, major axis 2a", r("a"))
    add("wave generator", "deformed neutral curve, minor axis 2b", r("b"))
    part = SHAPES[wvd.get("shape") or "ellipse"].part_label
    add("wave generator", f"{part} bore diameter", wvd.get("bore_diameter"))
    if drows:
        out.append("<h3>Diameters</h3>")
        out.append(_table(["part", "diameter", "value", "note"], drows, "numbers"))

    # ---------------------------------------------------------------- design values
    meta = _field_meta()
    vrows = []
    for sec, title in (("gear", "gear"), ("tooth", "tooth profile"), ("flexspline", "flexspline"),
                       ("circular_spline", "circular spline"), ("wave", "wave generator")):
        table = dict(design.get(sec) or {})
        for key, value in (data.get("design_values") or {}).get(sec, {}).items():
            table.setdefault(key, value)
        for key, value in table.items():
            unit, doc = meta.get(sec, {}).get(key, ("", key))
            vrows.append([title, f"{sec}.{key}", doc, _value_with_unit(key, value, unit)])
    for key, what, unit in (("ha", "addendum ha = ha*·m", "mm"), ("hf", "dedendum hf = hf*·m", "mm"),
                            ("pitch", "circular pitch π·m", "mm"), ("w0", "radial deformation w0 = w0*·m", "mm"),
                            ("alpha_a_deg", "convex-arc angle at the tip, αa", "deg"),
                            ("alpha_f_deg", "concave-arc angle at the root, αf", "deg"),
                            ("l1", "arc length of the convex arc AB", "mm"),
                            ("l2", "arc length to C (AB + BC)", "mm")):
        if _finite(dv.get(key)):
            vrows.append(["derived", f"derived.{key}", what, _value_with_unit(key, dv[key], unit)])
    if vrows:
        out.append("<h3>Design values</h3>")
        out.append(_table(["part", "key", "meaning", "value"], vrows, "numbers"))

    # ---------------------------------------------------------------- masses
    vols = _part_volumes(volumes)
    dens = part_densities(design, densities, data.get("design_values"))
    mrows = []
    total = 0.0
    for part in PARTS:
        if part not in vols:
            continue
        rho, source = dens[part]
        kg = vols[part] * 1e-9 * rho
        total += kg
        mrows.append([_PART_NAME[part], _q(vols[part], "mm³", 1), _q(rho, "kg/m³", 0), _q(kg * 1e3, "g", 2), source])
    if mrows:
        mrows.append(["the three parts", "", "", _q(total * 1e3, "g", 2), ""])
        out.append("<h3>Masses</h3>")
        out.append(_table(["part", "volume (exact, cad_report.json)", "density", "mass", "density from"],
                          mrows, "numbers"))
        if any(src.startswith("assumed") for _, src in dens.values()):
            out.append(f"<p class=\"note\">Where the design gives no density, steel at "
                       f"{_q(DEFAULT_DENSITY, 'kg/m³', 0)} is assumed. "
                       + SHAPES[(design.get("wave") or {}).get("shape") or "ellipse"].mass_note + "</p>")
    else:
        out.append("<p class=\"note\">No volumes were given (cad_report.json), so no masses are shown.</p>")
    out.append("</section>")
    return "\n".join(out)


_PIECE = {"tip-path": "path of the flexspline's tip corner A", "root-path": "path of the flexspline's root corner C",
          "radial": "radial piece to the root circle"}


def _conjugate(data: dict) -> str:
    con = data.get("conjugate") or {}
    paper = data.get("paper")
    out = ['<section id="conjugate"><h2>Conjugate domain</h2>']
    rows = []
    notes = con.get("regions_note") or {}
    for k, rng in (con.get("regions_deg") or {}).items():
        ours = (f"{_deg(rng[0], 5)} to {_deg(rng[1], 5)}" if rng is not None else notes.get(k, "not defined"))
        row = [f"region {k}", ours]
        if paper:
            pp = paper.get(f"region_{k}_deg")
            row.append(f"{_deg(pp[0], 5)} to {_deg(pp[1], 5)}" if pp else "—")
        rows.append(row)
    out.append("<p>Ranges of φ, the polar angle of a flexspline tooth on the deformed neutral curve (from "
               "the major axis), over which its arcs envelope the circular spline's flank: curves 1 and 3 make "
               "up region I, curves 2 and 4 region II (the paper's Fig. 4).</p>")
    out.append(_table(["region", "φ range, hdgear"] + (["φ range, paper"] if paper else []), rows, "numbers"))
    curves = con.get("curves")
    if curves is not None:
        missing = [str(k) for k in (1, 2, 3, 4) if k not in curves]
        out.append(f"<p>Envelope curves present: {_e(', '.join(map(str, curves)) or 'none')}"
                   + (f"; absent: {_e(', '.join(missing))}" if missing else "") + ".</p>")
    folds = con.get("folds") or []
    if folds:
        out.append("<h3>Folds next to B</h3><p>Where the low and high roots of one arc merge; s is the arc "
                   "length along the flexspline profile from the tip corner A.</p>")
        out.append(_table(["arc", "s", "φ"],
                          [[f["arc"], _mm(f["s_mm"], 6), _deg(f["phi_deg"], 5)] for f in folds], "numbers"))
    pieces = con.get("circular_spline_flank") or []
    if pieces:
        named = [(_PIECE.get(p) or (f"envelope curve {p[len('envelope'):]}" if p.startswith("envelope") else p))
                 for p in pieces]
        out.append("<h3>Circular spline flank, tip circle to root</h3><ol>"
                   + "".join(f"<li>{_e(n)}</li>" for n in named) + "</ol>")
    rows = [["tip (addendum) radius r_add", _mm(con.get("r_add_mm"))],
            ["root (dedendum) radius r_ded", _mm(con.get("r_ded_mm"))]]
    gap = con.get("profile_gap_2_3_mm")
    rows.append(["gap between conjugate profiles 2 and 3",
                 _um(gap) if _finite(gap) else (con.get("profile_gap_2_3_note") or "not defined")])
    out.append(_table(["quantity", "value"], rows, "numbers"))
    variants = data.get("smaller_arc_radii") or []
    if variants:
        out.append("<h3>Smaller arc radii (the paper's Fig. 6)</h3>")
        vr = []
        for v in variants:
            g = v.get("profile_gap_2_3_mm")
            why = v.get("profile_gap_2_3_note") or (f"not solvable: {v['error']}" if v.get("error") else "not defined")
            vr.append([v.get("variant", ""), _um(g) if _finite(g) else why])
        out.append(_table(["variant", "gap between profiles 2 and 3"], vr, "numbers"))
    out.append("</section>")
    return "\n".join(out)


def _figure_captions() -> dict[str, str]:
    try:
        from .figures import FIGURES
    except Exception:                                   # noqa: BLE001 - captions are a nicety
        return {}
    return dict(FIGURES)


def _figures(figures: list[Path]) -> tuple[str, int]:
    captions = _figure_captions()
    order = {stem: i for i, stem in enumerate(captions)}
    by_stem: dict[str, dict[str, Path]] = {}
    for p in map(Path, figures):
        by_stem.setdefault(p.stem, {})[p.suffix.lower()] = p
    # the PNG is embedded; a figure written only as SVG is embedded as SVG (a PDF alone is not embedded)
    pngs = sorted((f.get(".png") or f[".svg"] for f in by_stem.values() if ".png" in f or ".svg" in f),
                  key=lambda p: (order.get(p.stem, len(order)), p.name))
    svgs = {stem for stem, f in by_stem.items() if ".svg" in f and ".png" in f}
    out = ['<section id="figures"><h2>Figures</h2>']
    n = 0
    for i, p in enumerate(pngs, 1):
        what = captions.get(p.stem, p.stem.replace("_", " "))
        try:
            blob = base64.b64encode(p.read_bytes()).decode("ascii")
        except OSError as err:
            out.append(f"<p>Figure {i}: {_e(p.name)} could not be read ({_e(err.strerror or err)}).</p>")
            continue
        vector = f"; vector copy {p.stem}.svg" if p.stem in svgs else ""
        mime = "image/png" if p.suffix.lower() == ".png" else "image/svg+xml"
        out.append(f'<figure id="fig-{_e(p.stem)}"><img src="data:{mime};base64,{blob}" alt="{_e(what)}">'
                   f"<figcaption>Figure {i}. {_e(what[:1].upper() + what[1:])}. "
                   f"<span class=\"file\">({_e(p.name)}{_e(vector)})</span></figcaption></figure>")
        n += 1
    if not pngs:
        out.append("<p>No figures were drawn (<code>[export] figures = []</code>).</p>")
    out.append("</section>")
    return "\n".join(out), n


_STYLE = """
:root { --ink: #1d232b; --muted: #5b6572; --line: #d9dee5; --good: #1f7a3f; --bad: #b3261e; }
* { box-sizing: border-box; }
body { font: 15px/1.45 system-ui, -apple-system, "Segoe UI", Roboto, sans-serif; color: var(--ink);
       margin: 0 auto; max-width: 1100px; padding: 16px 24px 48px; background: #fff; }
h1 { font-size: 1.6em; margin: 0.2em 0; }
h2 { font-size: 1.25em; margin: 1.6em 0 0.5em; border-bottom: 1px solid var(--line); padding-bottom: 0.2em; }
h3 { font-size: 1.05em; margin: 1.2em 0 0.4em; }
.sub, .note, .file { color: var(--muted); }
.note { font-size: 0.92em; }
nav a { color: var(--muted); margin-right: 1em; text-decoration: none; }
.verdict { border: 2px solid; border-radius: 8px; padding: 4px 16px 8px; margin-top: 12px; }
.verdict.good { border-color: var(--good); background: #f1f8f3; }
.verdict.bad { border-color: var(--bad); background: #fdf1f0; }
.verdict h2.verdict-head { border: 0; margin: 0.4em 0 0.2em; font-size: 1.5em; }
.verdict.good h2.verdict-head { color: var(--good); }
.verdict.bad h2.verdict-head { color: var(--bad); }
table { border-collapse: collapse; margin: 0.4em 0 0.8em; font-size: 0.93em; }
th, td { border: 1px solid var(--line); padding: 3px 8px; text-align: left; vertical-align: top; }
th { background: #f3f5f8; }
table.numbers td { font-variant-numeric: tabular-nums; }
#hdgear-viewer { position: relative; border: 1px solid var(--line); border-radius: 6px; background: #f6f7f9; }
#hdgear-viewer canvas { display: block; width: 100%; height: 520px; cursor: grab; touch-action: none; }
.hv-message { display: none; padding: 40px 24px; color: var(--bad); font-weight: 600; }
.hv-legend { padding: 6px 10px 0; }
.hv-legend label { margin-right: 1.4em; white-space: nowrap; }
.hv-swatch { display: inline-block; width: 0.9em; height: 0.9em; border-radius: 2px; margin: 0 0.35em -0.1em 0.2em; }
.hv-info { margin: 2px 10px 8px; color: var(--muted); font-size: 0.9em; }
figure { margin: 1em 0 1.6em; }
figure img { max-width: 100%; height: auto; border: 1px solid var(--line); }
figcaption { font-size: 0.93em; margin-top: 0.3em; }
#hdgear-errors { display: none; color: var(--bad); white-space: pre-wrap; }
@media print { #view3d { display: none; } body { max-width: none; } }
"""

#: Runs first: records every script error, rejected promise, console error and blocked request of the page.
_ERROR_HOOK = """
(function () {
  var errors = window.hdgearErrors = [];
  function note(text) { errors.push(String(text)); }
  window.addEventListener("error", function (e) {
    if (e && e.message !== undefined) { note("error: " + e.message + " (" + (e.filename || "page") + ":" + (e.lineno || 0) + ")"); }
    else if (e && e.target && e.target !== window) { note("could not load: " + (e.target.src || e.target.href || e.target.tagName)); }
  }, true);
  window.addEventListener("unhandledrejection", function (e) { note("unhandled rejection: " + (e.reason && e.reason.message || e.reason)); });
  document.addEventListener("securitypolicyviolation", function (e) { note("blocked by the page's policy: " + e.violatedDirective + " " + e.blockedURI); });
  if (window.console && console.error) {
    var original = console.error;
    console.error = function () { note("console: " + Array.prototype.join.call(arguments, " ")); return original.apply(console, arguments); };
  }
})();
"""

_ERROR_SHOW = """
(function () {
  function show() {
    var errors = window.hdgearErrors || [], box = document.getElementById("hdgear-errors");
    document.body.setAttribute("data-errors", String(errors.length));
    if (errors.length) { box.textContent = "Errors in this page (please report them):\\n" + errors.join("\\n"); box.style.display = "block"; }
  }
  show();
  window.addEventListener("load", show);
})();
"""


def render_html(data: dict, figures: list[Path], glb: Path | None, inspection: dict | None,
                volumes: dict | None, densities: dict | None = None, design: dict | None = None) -> str:
    """The text of ``report.html`` (see :func:`write_html_report`)."""
    design = design or {}
    g = design.get("gear") or {}
    name = data.get("design", "design")
    figures_html, _ = _figures(list(figures or []))
    sub = [f"hdgear {data.get('hdgear', '')}"]
    if g.get("module") is not None:
        sub.append(f"module {_plain(g['module'])} mm, {g.get('z_flex')}/{g.get('z_circ')} teeth")
    if _finite(data.get("ratio")):
        sub.append(f"ratio {_plain(data['ratio'], 4)} : 1")
    if data.get("paper"):
        sub.append("the paper's design (Wei et al. 2025, Table 1): the paper's numbers stand beside ours")
    parts = [
        "<!DOCTYPE html>",
        '<html lang="en"><head><meta charset="utf-8">',
        f'<meta http-equiv="Content-Security-Policy" content="{_e(CSP)}">',
        '<meta name="viewport" content="width=device-width, initial-scale=1">',
        f"<title>Mesh report: {_e(name)}</title>",
        f"<style>{_STYLE}</style>",
        f"<script>{_ERROR_HOOK}</script>",
        "</head><body>",
        f"<header><h1>Mesh report: {_e(name)}</h1><p class=\"sub\">{_e('; '.join(sub))}.</p>",
        '<nav><a href="#verdict">verdict</a><a href="#view3d">3D view</a><a href="#gear-data">gear data</a>'
        '<a href="#conjugate">conjugate domain</a><a href="#figures">figures</a></nav></header>',
        '<pre id="hdgear-errors"></pre>',
        _verdict(data, design),
        _viewer(glb),
        _gear_data(data, design, inspection, volumes, densities),
        _conjugate(data),
        figures_html,
        "<footer class=\"note\"><p>report.json holds every number of this page and the check at every angle; "
        "clearance_per_tooth.csv the clearances and backlash of every tooth; this page needs no network.</p>"
        "</footer>",
        f"<script>{_ERROR_SHOW}</script>",
        "</body></html>",
    ]
    return "\n".join(parts) + "\n"


def write_html_report(out_dir: Path, data: dict, figures: list[Path], glb: Path | None,
                      inspection: dict | None, volumes: dict | None, densities: dict | None = None,
                      *, design: dict | None = None) -> Path:
    """Write ``report.html`` into ``out_dir`` (atomically) and return its path.

    Parameters
    ----------
    out_dir : pathlib.Path
        The build's folder (``report.md`` lies there too).
    data : dict
        :func:`hdgear.report.report.report_data` (what ``report.json`` holds).
    figures : list of pathlib.Path
        The figure files the build wrote; every PNG is embedded, in the order of
        :data:`hdgear.report.figures.FIGURES`.
    glb : pathlib.Path or None
        ``assembly.glb``, embedded for the 3D view; None: no 3D view.
    inspection : dict or None
        :func:`hdgear.analysis.inspection.inspection_dict` of the design's inspection data; None: the
        gear-data table has no pins, thickness or dimension over pins (the diameters are then nominal).
    volumes : dict or None
        ``cad_report.json`` as loaded (its ``"parts"`` give ``exact_volume_mm3`` per part), or part → mm³.
    densities : dict, optional
        part (``"flexspline"``, ``"circular_spline"``, ``"wave_generator"``) → kg/m³; ahead of the design's.
    design : dict, optional
        The resolved design mapping (``Design.to_dict(resolved=True)``): module, teeth, every design value
        and the derived radii. Default: ``design.toml`` in ``out_dir``, which the build writes first.
    """
    out_dir = Path(out_dir)
    text = render_html(data, figures, glb, inspection, volumes, densities, _load_design(out_dir, design))
    return atomic_text(out_dir / "report.html", text)
