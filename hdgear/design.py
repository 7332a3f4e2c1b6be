"""The design: primary parameters, TOML in and out, validation, derived values.

A design is a small tree of frozen dataclasses, one per TOML table. Each field
carries its unit and meaning in ``metadata`` so that the loader, the resolved
copy (:meth:`Design.to_toml`) and ``hdgear init`` all read from one schema.
Fields whose default is ``None`` are *derived* when left out: the flexspline
arc centres from B on the pitch line (ALGORITHM.md §2), part dimensions from
the gear size (:mod:`hdgear.dimensions`).

Validation happens in :meth:`Design.validate` (called by every constructor
path): any parameter that would make an arcsine leave its domain, the arcs miss
each other, a land take a negative width or the wall vanish is refused with a
:class:`~hdgear.errors.DesignError` naming it, before anything is solved.
"""

from __future__ import annotations

import difflib
import math
import tomllib
from dataclasses import dataclass, field, fields, replace, asdict
from functools import cached_property
from importlib import resources
from pathlib import Path
from typing import Any

from .errors import DesignError

__all__ = [
    "Design",
    "GearParams",
    "ToothParams",
    "FlexsplineParams",
    "CircularSplineParams",
    "WaveParams",
    "CheckParams",
    "ExportParams",
    "Derived",
    "default_design",
    "load_design",
]


def _f(default, unit: str, doc: str, **extra):
    return field(default=default, metadata={"unit": unit, "doc": doc, **extra})


@dataclass(frozen=True)
class GearParams:
    module: float = _f(0.3958, "mm", "module m")
    z_flex: int = _f(160, "", "flexspline tooth number Zr")
    z_circ: int = _f(162, "", "circular-spline tooth number Zc (Zc - Zr a positive multiple of 2)")


@dataclass(frozen=True)
class ToothParams:
    profile: str = _f("double-arc", "", "flexspline tooth profile",
                      choices=("double-arc",))
    ha_coef: float = _f(0.7, "", "addendum coefficient ha* (ha = ha*·m)")
    hf_coef: float = _f(0.9, "", "dedendum coefficient hf* (hf = hf*·m)")
    rho_a: float = _f(0.60, "mm", "radius of the convex arc AB")
    rho_f: float = _f(0.64, "mm", "radius of the concave arc BC")
    delta_deg: float = _f(6.0, "deg", "inclination of the common tangent at B to the tooth axis")
    k: float = _f(1.5, "", "tooth-space to tooth-thickness ratio on the pitch line")
    x1: float | None = _f(None, "mm", "convex arc centre offset along X1")
    y1: float | None = _f(None, "mm", "convex arc centre offset along Y1")
    x2: float | None = _f(None, "mm", "concave arc centre offset along X1")
    y2: float | None = _f(None, "mm", "concave arc centre offset along Y1")


@dataclass(frozen=True)
class FlexsplineParams:
    d: float = _f(0.40, "mm", "wall thickness under the tooth root")
    type: str = _f("cup", "", "flexspline body: cup (toothed rim, wall, diaphragm, hub) or ring (toothed band)",
                   choices=("cup", "ring"))
    width: float | None = _f(None, "mm", "tooth (face) width")
    cup_length: float | None = _f(None, "mm", "axial length from the open end to the diaphragm's outer face")
    wall: float | None = _f(None, "mm", "cup wall thickness between the teeth and the diaphragm")
    diaphragm_thickness: float | None = _f(None, "mm", "axial thickness of the diaphragm")
    hub_diameter: float | None = _f(None, "mm", "outer diameter of the hub boss")
    hub_length: float | None = _f(None, "mm", "axial length of the hub boss inside the cup")
    bore_diameter: float | None = _f(None, "mm", "hub bore diameter")
    bolt_count: int | None = _f(None, "", "bolt holes through the hub (0 for none)")
    bolt_diameter: float | None = _f(None, "mm", "hub bolt-hole diameter")
    bolt_circle_diameter: float | None = _f(None, "mm", "hub bolt-circle diameter")


@dataclass(frozen=True)
class CircularSplineParams:
    addendum_clearance: float | None = _f(None, "mm", "c1: radial gap from the tooth tips to the flexspline root at the major axis")
    dedendum_clearance: float | None = _f(None, "mm", "c2: radial gap from the root to the flexspline tip at the major axis")
    width: float | None = _f(None, "mm", "axial width")
    outer_diameter: float | None = _f(None, "mm", "outer diameter of the ring")
    bolt_count: int | None = _f(None, "", "bolt holes through the ring (0 for none)")
    bolt_diameter: float | None = _f(None, "mm", "bolt-hole diameter")
    bolt_circle_diameter: float | None = _f(None, "mm", "bolt-circle diameter")


@dataclass(frozen=True)
class WaveParams:
    shape: str = _f("ellipse", "", "wave-generator shape (the paper's perimeter-preserving ellipse)",
                    choices=("ellipse",))
    w0_coef: float = _f(1.03, "", "radial deformation coefficient w0* (w0 = w0*·m)")
    bearing_section: float | None = _f(None, "mm", "radial section of the flexible bearing between plug and flexspline")
    width: float | None = _f(None, "mm", "axial width of the plug")
    bore_diameter: float | None = _f(None, "mm", "plug bore diameter")


@dataclass(frozen=True)
class CheckParams:
    angles: int = _f(32, "", "wave-generator angles checked over one mesh period 2π/Zc")
    interference_tol: float = _f(1e-3, "mm", "penetration deeper than this is interference")
    mesh_gap: float = _f(0.01, "mm", "a tooth pair with a flank gap below this counts as in mesh")


@dataclass(frozen=True)
class ExportParams:
    spline_tol: float = _f(5e-4, "mm", "largest B-spline deviation from the exact profile")
    stl_linear: float = _f(2e-3, "mm", "STL chord deflection")
    stl_angular_deg: float = _f(12.0, "deg", "STL angular deflection")


_SECTIONS: dict[str, type] = {
    "gear": GearParams,
    "tooth": ToothParams,
    "flexspline": FlexsplineParams,
    "circular_spline": CircularSplineParams,
    "wave": WaveParams,
    "check": CheckParams,
    "export": ExportParams,
}
_SECTION_DOCS = {
    "gear": "tooth numbers and module",
    "tooth": "the flexspline's double-circular-arc tooth (ALGORITHM.md §2)",
    "flexspline": "flexspline wall and body",
    "circular_spline": "circular spline (rigid internal gear)",
    "wave": "wave generator and deformation",
    "check": "mesh analysis and interference check",
    "export": "file export accuracy",
}


@dataclass(frozen=True)
class Derived:
    """Values computed from the primary parameters (all lengths mm, angles rad)."""

    ha: float
    hf: float
    pitch: float                 # circular pitch π·m
    s_half: float                # half tooth thickness on the pitch line
    x1: float
    y1: float
    x2: float
    y2: float
    delta: float
    Xa: float                    # convex arc centre in S1
    Ya: float
    Xf: float                    # concave arc centre in S1
    Yf: float
    alpha_a: float
    alpha_f: float
    l1: float
    l2: float
    x_tip: float                 # half width of the tip land (x of A)
    x_root: float                # x of C, where the concave arc meets the root
    r_pitch_flex: float          # m·Zr/2
    r_m: float                   # undeformed neutral radius
    w0: float
    a: float                     # ellipse semi-axes of the deformed neutral curve
    b: float
    r_root_flex: float           # r_m + d/2
    r_tip_flex: float            # r_m + d/2 + hf + ha
    r_inner_flex: float          # r_m - d/2
    r_add_circ: float            # circular spline addendum (tip) circle
    r_ded_circ: float            # circular spline dedendum (root) circle


_ANGLES = ("delta", "alpha_a", "alpha_f")


@dataclass(frozen=True)
class Design:
    """A harmonic-drive design: the paper's primary parameters and the parts' dimensions."""

    name: str = "wei2025"
    gear: GearParams = field(default_factory=GearParams)
    tooth: ToothParams = field(default_factory=ToothParams)
    flexspline: FlexsplineParams = field(default_factory=FlexsplineParams)
    circular_spline: CircularSplineParams = field(default_factory=CircularSplineParams)
    wave: WaveParams = field(default_factory=WaveParams)
    check: CheckParams = field(default_factory=CheckParams)
    export: ExportParams = field(default_factory=ExportParams)

    def __post_init__(self):
        self.validate()

    # ------------------------------------------------------------------ derived
    @cached_property
    def derived(self) -> Derived:
        g, t, fs = self.gear, self.tooth, self.flexspline
        m = g.module
        ha, hf = t.ha_coef * m, t.hf_coef * m
        delta = math.radians(t.delta_deg)
        pitch = math.pi * m
        s_half = pitch / (2.0 * (1.0 + t.k))
        # B on the pitch line, tooth 1/(1+k) of the pitch there (ALGORITHM.md §2)
        x1 = t.x1 if t.x1 is not None else t.rho_a * math.cos(delta) - s_half
        y1 = t.y1 if t.y1 is not None else t.rho_a * math.sin(delta)
        x2 = t.x2 if t.x2 is not None else t.rho_f * math.cos(delta) + s_half - pitch / 2.0
        y2 = t.y2 if t.y2 is not None else t.rho_f * math.sin(delta)
        d = fs.d
        Xa, Ya = -x1, hf + d / 2.0 - y1                      # eq. (1)
        Xf, Yf = pitch / 2.0 + x2, hf + d / 2.0 + y2         # eq. (2), with the lost π
        alpha_a = math.asin((ha + y1) / t.rho_a)
        alpha_f = math.asin((hf + y2) / t.rho_f)
        l1 = t.rho_a * (alpha_a - delta)
        l2 = l1 + t.rho_f * (alpha_f - delta)
        r_pitch = m * g.z_flex / 2.0
        r_m = r_pitch - hf - d / 2.0                          # eq. (3)
        w0 = self.wave.w0_coef * m
        a = r_m + w0
        b = (12.0 * r_m - 7.0 * a + 4.0 * math.sqrt(a * (3.0 * r_m - 2.0 * a))) / 9.0  # eq. (4)
        c1, c2 = self.addendum_clearance, self.dedendum_clearance
        return Derived(
            ha=ha, hf=hf, pitch=pitch, s_half=s_half, x1=x1, y1=y1, x2=x2, y2=y2, delta=delta,
            Xa=Xa, Ya=Ya, Xf=Xf, Yf=Yf, alpha_a=alpha_a, alpha_f=alpha_f, l1=l1, l2=l2,
            x_tip=t.rho_a * math.cos(alpha_a) + Xa,
            x_root=Xf - t.rho_f * math.cos(alpha_f),
            r_pitch_flex=r_pitch, r_m=r_m, w0=w0, a=a, b=b,
            r_root_flex=r_m + d / 2.0, r_tip_flex=r_m + d / 2.0 + hf + ha,
            r_inner_flex=r_m - d / 2.0,
            r_add_circ=a + d / 2.0 + c1,
            r_ded_circ=a + d / 2.0 + hf + ha + c2,
        )

    @property
    def addendum_clearance(self) -> float:
        """c1 in mm (derived default 0.1·m)."""
        c1 = self.circular_spline.addendum_clearance
        return 0.1 * self.gear.module if c1 is None else c1

    @property
    def dedendum_clearance(self) -> float:
        """c2 in mm (derived default 0.1·m)."""
        c2 = self.circular_spline.dedendum_clearance
        return 0.1 * self.gear.module if c2 is None else c2

    @property
    def ratio(self) -> float:
        """Reduction ratio with the circular spline fixed: Zr / (Zc - Zr)."""
        return self.gear.z_flex / (self.gear.z_circ - self.gear.z_flex)

    # --------------------------------------------------------------- validation
    def validate(self) -> None:
        """Refuse anything that cannot be solved; raise DesignError naming the parameter."""
        _check_types(self)
        g, t, fs, w, cs = self.gear, self.tooth, self.flexspline, self.wave, self.circular_spline
        _positive("gear.module", g.module)
        if g.z_flex < 20:
            raise DesignError("gear.z_flex", g.z_flex, "needs at least 20 teeth for a harmonic drive")
        diff = g.z_circ - g.z_flex
        if diff <= 0 or diff % 2:
            raise DesignError(
                "gear.z_circ", g.z_circ,
                f"z_circ - z_flex = {diff} must be a positive multiple of 2 for a two-lobe wave generator"
                f" (e.g. z_circ = {g.z_flex + 2})")
        for name in ("ha_coef", "hf_coef", "rho_a", "rho_f", "k"):
            _positive(f"tooth.{name}", getattr(t, name))
        if not 0.0 < t.delta_deg < 90.0:
            raise DesignError("tooth.delta_deg", t.delta_deg, "must lie strictly between 0 and 90 degrees")
        _positive("flexspline.d", fs.d, "the wall under the tooth root must be thicker than zero")
        _positive("wave.w0_coef", w.w0_coef)
        explicit = [n for n in ("x1", "y1", "x2", "y2") if getattr(t, n) is not None]
        if explicit and len(explicit) != 4:
            missing = sorted({"x1", "y1", "x2", "y2"} - set(explicit))
            raise DesignError(f"tooth.{missing[0]}", None,
                              "give all of x1, y1, x2, y2 or none of them (they fix B together)")
        for key in ("addendum_clearance", "dedendum_clearance"):
            v = getattr(cs, key)
            if v is not None and not math.isfinite(v):
                raise DesignError(f"circular_spline.{key}", v, "must be a finite number")
        self._validate_geometry()
        from . import dimensions  # local: dimensions validates part sizes from derived values
        dimensions.validate(self)

    def _validate_geometry(self) -> None:
        t, m = self.tooth, self.gear.module
        ha, hf = t.ha_coef * m, t.hf_coef * m
        delta = math.radians(t.delta_deg)
        pitch = math.pi * m
        y1 = t.y1 if t.y1 is not None else t.rho_a * math.sin(delta)
        y2 = t.y2 if t.y2 is not None else t.rho_f * math.sin(delta)
        arg_a = (ha + y1) / t.rho_a
        if not -1.0 <= arg_a <= 1.0:
            raise DesignError("tooth.rho_a", t.rho_a,
                              f"alpha_a = asin((ha + y1)/rho_a) has argument {arg_a:.6g} outside [-1, 1]; "
                              f"rho_a must be at least ha + y1 = {ha + y1:.6g} mm")
        arg_f = (hf + y2) / t.rho_f
        if not -1.0 <= arg_f <= 1.0:
            raise DesignError("tooth.rho_f", t.rho_f,
                              f"alpha_f = asin((hf + y2)/rho_f) has argument {arg_f:.6g} outside [-1, 1]; "
                              f"rho_f must be at least hf + y2 = {hf + y2:.6g} mm")
        alpha_a, alpha_f = math.asin(arg_a), math.asin(arg_f)
        if alpha_a <= delta:
            raise DesignError("tooth.delta_deg", t.delta_deg,
                              f"the convex arc AB has no length: alpha_a = {math.degrees(alpha_a):.4f} deg "
                              "must exceed delta (arcs cannot meet at B)")
        if alpha_f <= delta:
            raise DesignError("tooth.delta_deg", t.delta_deg,
                              f"the concave arc BC has no length: alpha_f = {math.degrees(alpha_f):.4f} deg "
                              "must exceed delta (arcs cannot meet at B)")
        dv = self.derived
        # B from both arcs must coincide (automatic for derived centres; checked for explicit ones)
        bx_a, by_a = dv.Xa + t.rho_a * math.cos(delta), dv.Ya + t.rho_a * math.sin(delta)
        bx_f, by_f = dv.Xf - t.rho_f * math.cos(delta), dv.Yf - t.rho_f * math.sin(delta)
        gap = math.hypot(bx_a - bx_f, by_a - by_f)
        if gap > 1e-5:
            raise DesignError("tooth.x1", t.x1,
                              f"the convex and concave arcs do not meet at B (gap {gap:.3g} mm); "
                              "omit x1, y1, x2, y2 to derive them, or make them consistent")
        if dv.x_tip < 0.0:
            raise DesignError("tooth.rho_a", t.rho_a,
                              f"the tip land has negative width ({2 * dv.x_tip:.4g} mm): the two convex "
                              "arcs cross before the tip; use a larger rho_a or a smaller ha_coef or k")
        if dv.x_root > pitch / 2.0:
            raise DesignError("tooth.rho_f", t.rho_f,
                              f"the root land has negative width ({pitch - 2 * dv.x_root:.4g} mm): the "
                              "concave arcs of neighbouring teeth cross; use a smaller rho_f or hf_coef")
        if dv.r_m - self.flexspline.d / 2.0 <= 0.0:
            raise DesignError("gear.module", m, "the flexspline's inner radius is not positive")
        if 3.0 * dv.r_m - 2.0 * dv.a <= 0.0 or dv.b <= 0.0:
            raise DesignError("wave.w0_coef", self.wave.w0_coef,
                              "deformation too large for the perimeter-preserving ellipse (eq. 4)")
        if dv.w0 >= 0.25 * dv.r_m:
            raise DesignError("wave.w0_coef", self.wave.w0_coef,
                              f"w0 = {dv.w0:.4g} mm is over a quarter of the neutral radius {dv.r_m:.4g} mm")
        # out of mesh at the minor axis: the flexspline's tips must clear the circular spline's
        r_tip_minor = dv.b + self.flexspline.d / 2.0 + dv.hf + dv.ha
        if r_tip_minor >= dv.r_add_circ:
            raise DesignError("wave.w0_coef", self.wave.w0_coef,
                              f"too little deformation: at the minor axis the flexspline's tips "
                              f"(radius {r_tip_minor:.4f} mm) do not clear the circular spline's tips "
                              f"(radius {dv.r_add_circ:.4f} mm), so the teeth never leave mesh; raise "
                              f"w0_coef, or lower ha_coef/hf_coef or circular_spline.addendum_clearance")
        if dv.r_add_circ >= dv.r_ded_circ:
            raise DesignError("circular_spline.addendum_clearance", self.circular_spline.addendum_clearance,
                              "the circular spline's tip circle lies outside its root circle")

    # ---------------------------------------------------------------- TOML I/O
    @classmethod
    def from_dict(cls, data: dict[str, Any], source: str = "design") -> "Design":
        """Build a design from a parsed TOML mapping; unknown keys are refused with a suggestion."""
        if not isinstance(data, dict):
            raise DesignError(source, type(data).__name__, "a design must be a TOML table")
        top_keys = {"name", "derived", *(_SECTIONS)}
        kwargs: dict[str, Any] = {}
        for key, value in data.items():
            if key not in top_keys:
                raise DesignError(key, value, f"unknown key{_suggest(key, data_keys=top_keys)}")
        name = data.get("name", "wei2025")
        if not isinstance(name, str) or not name.strip():
            raise DesignError("name", name, "must be a non-empty string")
        if any(c in name for c in '/\\:*?"<>|') or name in (".", ".."):
            raise DesignError("name", name, "must be usable as a folder name (no / \\ : * ? \" < > |)")
        kwargs["name"] = name
        for section, klass in _SECTIONS.items():
            table = data.get(section, {})
            if not isinstance(table, dict):
                raise DesignError(section, table, "must be a table ([" + section + "])")
            allowed = {f.name: f for f in fields(klass)}
            values = {}
            for key, value in table.items():
                if key not in allowed:
                    raise DesignError(f"{section}.{key}", value, f"unknown key{_suggest(key, section=section)}")
                values[key] = _coerce(f"{section}.{key}", allowed[key], value)
            kwargs[section] = klass(**values)
        return cls(**kwargs)

    def to_dict(self, resolved: bool = False) -> dict[str, Any]:
        """The design as a TOML-ready mapping; with ``resolved`` every derived default filled in."""
        out: dict[str, Any] = {"name": self.name}
        filled = self.resolved_values() if resolved else {}
        for section in _SECTIONS:
            table = asdict(getattr(self, section))
            if resolved:
                table.update({k: v for k, v in filled.get(section, {}).items() if table.get(k) is None})
            out[section] = {k: v for k, v in table.items() if v is not None}
        if resolved:
            dv = asdict(self.derived)
            out["derived"] = {(k + "_deg" if k in _ANGLES else k): (math.degrees(v) if k in _ANGLES else v)
                              for k, v in dv.items()}
        return out

    def resolved_values(self) -> dict[str, dict[str, Any]]:
        """Every optional value as it is used, keyed by section."""
        from . import dimensions
        dv = self.derived
        vals = dimensions.resolve(self)
        vals.setdefault("tooth", {}).update(x1=dv.x1, y1=dv.y1, x2=dv.x2, y2=dv.y2)
        vals.setdefault("circular_spline", {}).update(
            addendum_clearance=self.addendum_clearance, dedendum_clearance=self.dedendum_clearance)
        return vals

    def to_toml(self, resolved: bool = False) -> str:
        """TOML text; the ``[derived]`` table of a resolved copy is informational and ignored on load."""
        from .tomlwrite import dumps
        header = (f"# hdgear design '{self.name}'\n"
                  + ("# resolved: every derived value filled in; [derived] is for reading only\n"
                     if resolved else ""))
        return header + dumps(self.to_dict(resolved=resolved))

    def save(self, path: str | Path, resolved: bool = False) -> Path:
        path = Path(path)
        path.write_text(self.to_toml(resolved=resolved), encoding="utf-8")
        return path

    def with_changes(self, **sections: dict[str, Any]) -> "Design":
        """A copy with some values changed, e.g. ``d.with_changes(wave={"w0_coef": 1.1})``."""
        kwargs = {}
        for section, changes in sections.items():
            if section == "name":
                kwargs["name"] = changes
                continue
            if section not in _SECTIONS:
                raise DesignError(section, changes, f"unknown section{_suggest(section, data_keys=set(_SECTIONS))}")
            current = getattr(self, section)
            allowed = {f.name: f for f in fields(current)}
            for key, value in changes.items():
                if key not in allowed:
                    raise DesignError(f"{section}.{key}", value, f"unknown key{_suggest(key, section=section)}")
                changes[key] = _coerce(f"{section}.{key}", allowed[key], value)
            kwargs[section] = replace(current, **changes)
        return replace(self, **kwargs)


# ------------------------------------------------------------------------ helpers
def _suggest(key: str, section: str | None = None, data_keys: set[str] | None = None) -> str:
    candidates = set(data_keys or ())
    if section is not None:
        candidates |= {f.name for f in fields(_SECTIONS[section])}
    near = difflib.get_close_matches(key, sorted(candidates), n=1, cutoff=0.6)
    if near:
        return f"; did you mean '{near[0]}'?"
    for other, klass in _SECTIONS.items():           # the right key in the wrong table
        if other != section and key in {f.name for f in fields(klass)}:
            return f"; '{key}' belongs in [{other}]"
    valid = ", ".join(sorted(candidates))
    return f"; valid keys here: {valid}"


def _coerce(name: str, fld, value):
    typ = fld.type if isinstance(fld.type, str) else str(fld.type)
    if "float" in typ:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise DesignError(name, value, f"must be a number ({fld.metadata['unit'] or 'dimensionless'})")
        if not math.isfinite(value):
            raise DesignError(name, value, "must be a finite number")
        return float(value)
    if "int" in typ:
        if isinstance(value, bool) or not isinstance(value, int):
            if isinstance(value, float) and value.is_integer():
                raise DesignError(name, value, f"must be a whole number; write {int(value)} without the decimal point")
            raise DesignError(name, value, "must be a whole number")
        return value
    if "str" in typ:
        if not isinstance(value, str):
            raise DesignError(name, value, "must be a string")
        choices = fld.metadata.get("choices")
        if choices and value not in choices:
            near = difflib.get_close_matches(value, choices, n=1, cutoff=0.5)
            hint = f"; did you mean '{near[0]}'?" if near else ""
            raise DesignError(name, value, f"must be one of {', '.join(repr(c) for c in choices)}{hint}")
        return value
    return value


def _check_types(design: Design) -> None:
    """Type-check values set from Python (the TOML path coerces them already)."""
    for section in _SECTIONS:
        obj = getattr(design, section)
        for fld in fields(obj):
            value = getattr(obj, fld.name)
            if value is None:
                if "None" not in str(fld.type):
                    raise DesignError(f"{section}.{fld.name}", value, "is required")
                continue
            _coerce(f"{section}.{fld.name}", fld, value)


def _positive(name: str, value: float, reason: str = "must be positive") -> None:
    if not value > 0.0:
        raise DesignError(name, value, reason)


def schema() -> list[tuple[str, str, list]]:
    """(section, description, fields) for every table, in file order (used by ``hdgear init``)."""
    return [(s, _SECTION_DOCS[s], list(fields(k))) for s, k in _SECTIONS.items()]


def load_design(path: str | Path | None = None) -> Design:
    """Load a design file; ``None`` gives the built-in default (the paper's Table 1)."""
    if path is None:
        text = resources.files("hdgear.data").joinpath("wei2025.toml").read_text(encoding="utf-8")
        source = "wei2025.toml"
    else:
        path = Path(path)
        if not path.is_file():
            raise DesignError("design file", str(path), "no such file")
        try:
            text = path.read_text(encoding="utf-8")
        except (OSError, UnicodeDecodeError) as err:
            raise DesignError("design file", str(path), f"cannot be read: {err}") from err
        source = str(path)
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as err:
        raise DesignError("design file", source, f"is not valid TOML: {err}") from err
    return Design.from_dict(data, source=source)


def default_design() -> Design:
    """The paper's Table 1 design, as shipped in ``hdgear/data/wei2025.toml``."""
    return load_design(None)
