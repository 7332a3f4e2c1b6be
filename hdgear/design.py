"""The design: primary parameters, TOML in and out, validation, derived values.

A design is a small tree of frozen dataclasses, one per TOML table. Each field
carries its unit and meaning in ``metadata`` so that the loader, the resolved
copy (:meth:`Design.to_toml`) and ``hdgear init`` all read from one schema.
``[tooth] profile`` picks the tooth form (:mod:`hdgear.geometry.tooth`); a key of
another form than the design's is refused (:meth:`Design._check_form_keys`).
Fields whose default is ``None`` are *derived* when left out: the flexspline
arc centres from B on the pitch line (docs/method.md §2), part dimensions from
the gear size (:mod:`hdgear.dimensions`).

Validation happens in :meth:`Design.validate` (called by every constructor
path): any parameter that would make an arcsine leave its domain, the arcs miss
each other, a land take a negative width or the wall vanish is refused with a
:class:`~hdgear.errors.DesignError` naming it, before anything is solved.
"""

from __future__ import annotations

import contextvars
import difflib
import math
import tomllib
from dataclasses import dataclass, field, fields, replace, asdict
from functools import cached_property
from importlib import resources
from pathlib import Path
from typing import Any

from .errors import DesignError
from .tolerances import TOLERANCES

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
    "is_paper_design",
    "check_angles",
    "BOUNDS",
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
                      choices=("double-arc", "double-arc-tangent", "involute"))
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
    pressure_angle_deg: float | None = _f(None, "deg", "involute only: pressure angle on the pitch circle "
                                          "(default 20)")
    tip_fillet_coef: float | None = _f(None, "", "involute only: tip fillet radius / m (default 0, a sharp tip "
                                       "corner)")
    root_fillet_coef: float | None = _f(None, "", "involute only: root fillet radius / m (default 0.25)")
    line_length: float | None = _f(None, "mm", "double-arc-tangent only (required there): length of the common "
                                   "tangent line between the arcs, its middle on the pitch line")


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
    density: float | None = _f(None, "kg/m³", "material density, for the part's mass in the report")
    design_section: float | str = _f("open_end", "mm", "cup: the transverse section where the deformation is "
                                     "w0 and the circular spline is solved, mm from the open end, or "
                                     "open_end, middle, inner_end", words=("open_end", "middle", "inner_end"))
    coning: str | None = _f(None, "", "cup: relief (each section of the tooth cleared of what the circular "
                            "spline sweeps there) or none (a straight tooth); default relief for a cup, none "
                            "for a ring", choices=("relief", "none"))
    relief_sections: int = _f(5, "", "cup with coning = relief: transverse sections the relief is solved in, "
                              "evenly over the face, both ends included (the design section is added when it "
                              "is not among them); the flanks are lofted through them")
    relief_clearance: float | None = _f(None, "mm", "cup with coning = relief: clearance left at the face end "
                                        "farther from the design section (0 there), default 0.005·m")


@dataclass(frozen=True)
class CircularSplineParams:
    addendum_clearance: float | None = _f(None, "mm", "c1: radial gap from the tooth tips to the flexspline root at the major axis")
    dedendum_clearance: float | None = _f(None, "mm", "c2: radial gap from the root to the flexspline tip at the major axis")
    backlash: float | None = _f(None, "mm", "circumferential backlash on the circular spline's pitch circle, both "
                                "directions together, made by widening every tooth space; 0 is the exact conjugate")
    backlash_arcmin: float | None = _f(None, "arcmin", "the same backlash given as the output's lost motion "
                                       "(give backlash or backlash_arcmin, not both)")
    width: float | None = _f(None, "mm", "axial width")
    outer_diameter: float | None = _f(None, "mm", "outer diameter of the ring")
    bolt_count: int | None = _f(None, "", "bolt holes through the ring (0 for none)")
    bolt_diameter: float | None = _f(None, "mm", "bolt-hole diameter")
    bolt_circle_diameter: float | None = _f(None, "mm", "bolt-circle diameter")
    density: float | None = _f(None, "kg/m³", "material density, for the part's mass in the report")


@dataclass(frozen=True)
class WaveParams:
    shape: str = _f("ellipse", "", "wave-generator shape: ellipse (the paper's perimeter-preserving ellipse as "
                    "the neutral curve), cosine (w0·cos 2φ on the neutral circle) or cam (an elliptical cam "
                    "under a flexible bearing) or rollers (two or four rollers under the wall)",
                    choices=("ellipse", "cosine", "cam", "rollers"))
    w0_coef: float = _f(1.03, "", "radial deformation coefficient w0* (w0 = w0*·m)")
    bearing_section: float | None = _f(None, "mm", "radial section of the flexible bearing between plug (or cam) "
                                       "and flexspline")
    cam_a: float | None = _f(None, "mm", "cam semi-major axis, shape = cam only: derived as r_m + w0 - "
                             "(bearing_section + d/2); if given it must agree")
    cam_b: float | None = _f(None, "mm", "cam semi-minor axis, shape = cam only: derived so the neutral layer "
                             "keeps its length; if given it must agree")
    roller_count: int | None = _f(None, "", "shape = rollers only: 2 (on the major axis) or 4 (two pairs at "
                                  "±roller_angle_deg about it); default 2")
    roller_diameter: float | None = _f(None, "mm", "shape = rollers only: the rollers' running diameter "
                                       "(default 0.3·m·Zr)")
    roller_angle_deg: float | None = _f(None, "°", "shape = rollers with 4 rollers only: each pair's rollers at "
                                        "±this angle about the major axis (default 30)")
    roller_center_radius: float | None = _f(None, "mm", "shape = rollers only: the roller centres' distance from "
                                            "the axis, derived from w0; if given it must agree")
    width: float | None = _f(None, "mm", "axial width of the plug")
    bore_diameter: float | None = _f(None, "mm", "plug bore diameter")
    density: float | None = _f(None, "kg/m³", "material density, for the part's mass in the report")


@dataclass(frozen=True)
class CheckParams:
    angles: int = _f(32, "", "wave-generator angles checked over one mesh period 2π/Zc")
    interference_tol: float = _f(TOLERANCES.interference, "mm", "penetration deeper than this is interference")
    mesh_gap: float = _f(TOLERANCES.mesh_gap, "mm", "a tooth pair with a flank gap below this counts as in mesh")
    sections: int = _f(5, "", "transverse sections checked across the face, both ends included (the design "
                       "section is added when it is not among them)")


@dataclass(frozen=True)
class ExportParams:
    spline_tol: float = _f(TOLERANCES.spline_fit, "mm", "largest B-spline deviation from the exact profile")
    stl_linear: float = _f(TOLERANCES.stl_linear, "mm", "STL chord deflection")
    stl_angular_deg: float = _f(TOLERANCES.stl_angular_deg, "deg", "STL angular deflection")
    dxf: str = _f("arcs", "", "DXF flank curves: 'arcs' (tangent lines and arcs, what wire-EDM posts accept) "
                  "or 'splines' (B-splines)", choices=("arcs", "splines"))
    figures: tuple[str, ...] = _f(("png", "svg"), "", "formats every figure is written in; [] for no figures",
                                  choices=("png", "svg", "pdf"))


#: Accepted range of every bounded key: (low, high, low_open, high_open, unit or "·m"/"·D" scale).
#: Lengths scaled by the module m or the flexspline pitch diameter D = m·Zr are checked after the
#: gear table. Outside these ranges a design is refused before anything is solved: the bounds keep
#: every run finite (polygon and mesh sizes grow as a tolerance shrinks) and the geometry physical.
BOUNDS: dict[str, tuple] = {
    "gear.module": (0.05, 10.0, False, False, "mm"),
    "gear.z_flex": (20, 1000, False, False, ""),
    "tooth.ha_coef": (0.0, 3.0, True, False, ""),
    "tooth.hf_coef": (0.0, 3.0, True, False, ""),
    "tooth.rho_a": (0.0, 20.0, True, False, "·m"),
    "tooth.rho_f": (0.0, 20.0, True, False, "·m"),
    "tooth.delta_deg": (0.0, 90.0, True, True, "deg"),
    "tooth.k": (0.0, 10.0, True, False, ""),
    "tooth.x1": (-10.0, 10.0, False, False, "·m"),
    "tooth.y1": (-10.0, 10.0, False, False, "·m"),
    "tooth.x2": (-10.0, 10.0, False, False, "·m"),
    "tooth.y2": (-10.0, 10.0, False, False, "·m"),
    "tooth.pressure_angle_deg": (10.0, 35.0, False, False, "deg"),
    "tooth.tip_fillet_coef": (0.0, 1.0, False, False, ""),
    "tooth.root_fillet_coef": (0.0, 1.0, True, False, ""),
    "tooth.line_length": (0.0, 3.0, False, False, "·m"),
    "flexspline.d": (0.0, 10.0, True, False, "·m"),
    "wave.w0_coef": (0.0, 3.0, True, False, ""),
    "circular_spline.addendum_clearance": (-2.0, 2.0, False, False, "·m"),
    "circular_spline.dedendum_clearance": (-2.0, 2.0, False, False, "·m"),
    "circular_spline.backlash": (0.0, 0.2, False, False, "·m"),
    "circular_spline.backlash_arcmin": (0.0, 30.0, False, False, "arcmin"),
    "flexspline.density": (100.0, 30000.0, False, False, "kg/m³"),
    "circular_spline.density": (100.0, 30000.0, False, False, "kg/m³"),
    "wave.density": (100.0, 30000.0, False, False, "kg/m³"),
    "check.angles": (1, 1000, False, False, ""),
    "check.sections": (2, 41, False, False, ""),
    "flexspline.relief_sections": (2, 41, False, False, ""),
    "flexspline.relief_clearance": (0.0, 0.1, False, False, "·m"),
    "check.interference_tol": (1e-4, 0.1, False, False, "mm"),
    "check.mesh_gap": (0.0, 1.0, True, False, "mm"),
    "export.spline_tol": (1e-4, 0.05, False, False, "mm"),
    "export.stl_linear": (5e-4, 0.5, False, False, "mm"),
    "export.stl_angular_deg": (1.0, 45.0, False, False, "deg"),
}
#: True while :mod:`hdgear.geometry.coning` derives a transverse section's design from a validated one.
SECTION_OF_A_CUP = contextvars.ContextVar("hdgear_section_of_a_cup", default=False)
#: Derived circumferential backlash, as a multiple of the module (0.02·m: 7.9 µm and 0.85 arcmin on the
#: paper's drive; the lost motion 0.04/Zc rad is the same for any module).
DEFAULT_BACKLASH_M = 0.02
#: Derived relief clearance of a cup's relieved tooth at the face end farther from the design section.
DEFAULT_RELIEF_CLEARANCE_M = 0.005
#: A cam semi-axis given in the design file must agree with the derived one to this, mm (1 nm).
CAM_AXIS_AGREEMENT = 1e-6
#: Part sizes (every optional length of these tables) must stay below this many D.
PART_SIZE_LIMIT_D = 5.0
MAX_BOLTS = 64
NAME_MAX = 64
#: A design file is a few kB; anything over this is not one.
MAX_DESIGN_BYTES = 1_000_000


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
    "tooth": ("the flexspline's tooth: the double circular arc (docs/method.md §2), the double arc "
              "with a common tangent line or the involute (§11)"),
    "flexspline": "flexspline wall and body",
    "circular_spline": "circular spline (rigid internal gear)",
    "wave": "wave generator and deformation",
    "check": "mesh analysis and interference check",
    "export": "file export accuracy",
}


@dataclass(frozen=True)
class Derived:
    """Values computed from the primary parameters (all lengths mm, angles rad).

    x1 … alpha_f belong to the double arc and are None for another tooth form.
    """

    ha: float
    hf: float
    pitch: float                 # circular pitch π·m
    s_half: float                # half tooth thickness on the pitch line (pitch circle, for the involute)
    x1: float | None
    y1: float | None
    x2: float | None
    y2: float | None
    delta: float | None
    Xa: float | None             # convex arc centre in S1
    Ya: float | None
    Xf: float | None             # concave arc centre in S1
    Yf: float | None
    alpha_a: float | None
    alpha_f: float | None
    l1: float                    # arc length from the tip A to B, where the flank turns concave
    l2: float                    # arc length from A to the root corner C
    x_tip: float                 # half width of the tip land (x of A)
    x_root: float                # x of C, where the flank meets the root
    r_pitch_flex: float          # m·Zr/2
    r_m: float                   # undeformed neutral radius
    w0: float
    a: float                     # the deformed neutral curve's radius on the major axis (r_m + w0) and
    b: float                     # on the minor axis (the ellipse's semi-axes for shape = ellipse)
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
        pitch = math.pi * m
        s_half = pitch / (2.0 * (1.0 + t.k))
        d = fs.d
        arcs = self._double_arc_values(ha, hf, pitch, s_half) if t.profile == "double-arc" else None
        if arcs is not None:
            l1, l2, x_tip, x_root = (arcs[k] for k in ("l1", "l2", "x_tip", "x_root"))
        else:
            from .geometry.tooth import form_class   # local: the tooth forms read the design's types
            tooth = form_class(t.profile).from_design(self)
            l1, l2, x_tip, x_root = tooth.l1, tooth.l2, tooth.x_tip, tooth.x_root
            arcs = dict.fromkeys(("x1", "y1", "x2", "y2", "delta", "Xa", "Ya", "Xf", "Yf", "alpha_a", "alpha_f"))
        r_pitch = m * g.z_flex / 2.0
        r_m = r_pitch - hf - d / 2.0                          # eq. (3)
        w0 = self.wave.w0_coef * m
        from .geometry.wave import SHAPES      # local: the wave module reads the design's types
        a, b = SHAPES[self.wave.shape].axes(self, r_m, w0)   # neutral curve on the major, minor axis
        c1, c2 = self.addendum_clearance, self.dedendum_clearance
        return Derived(
            ha=ha, hf=hf, pitch=pitch, s_half=s_half,
            **{k: arcs[k] for k in ("x1", "y1", "x2", "y2", "delta", "Xa", "Ya", "Xf", "Yf", "alpha_a", "alpha_f")},
            l1=l1, l2=l2, x_tip=x_tip, x_root=x_root,
            r_pitch_flex=r_pitch, r_m=r_m, w0=w0, a=a, b=b,
            r_root_flex=r_m + d / 2.0, r_tip_flex=r_m + d / 2.0 + hf + ha,
            r_inner_flex=r_m - d / 2.0,
            r_add_circ=a + d / 2.0 + c1,
            r_ded_circ=a + d / 2.0 + hf + ha + c2,
        )

    def _double_arc_values(self, ha: float, hf: float, pitch: float, s_half: float) -> dict[str, float]:
        """The double arc's centres, angles and lengths (docs/method.md §2)."""
        t, d = self.tooth, self.flexspline.d
        delta = math.radians(t.delta_deg)
        # B on the pitch line, tooth 1/(1+k) of the pitch there (docs/method.md §2)
        x1 = t.x1 if t.x1 is not None else t.rho_a * math.cos(delta) - s_half
        y1 = t.y1 if t.y1 is not None else t.rho_a * math.sin(delta)
        x2 = t.x2 if t.x2 is not None else t.rho_f * math.cos(delta) + s_half - pitch / 2.0
        y2 = t.y2 if t.y2 is not None else t.rho_f * math.sin(delta)
        Xa, Ya = -x1, hf + d / 2.0 - y1                      # eq. (1)
        Xf, Yf = pitch / 2.0 + x2, hf + d / 2.0 + y2         # eq. (2), with the lost π
        alpha_a = math.asin((ha + y1) / t.rho_a)
        alpha_f = math.asin((hf + y2) / t.rho_f)
        l1 = t.rho_a * (alpha_a - delta)
        l2 = l1 + t.rho_f * (alpha_f - delta)
        return dict(x1=x1, y1=y1, x2=x2, y2=y2, delta=delta, Xa=Xa, Ya=Ya, Xf=Xf, Yf=Yf,
                    alpha_a=alpha_a, alpha_f=alpha_f, l1=l1, l2=l2,
                    x_tip=t.rho_a * math.cos(alpha_a) + Xa, x_root=Xf - t.rho_f * math.cos(alpha_f))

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
    def coning(self) -> str:
        """``[flexspline] coning`` as used: given, else relief for a cup and none for a ring."""
        fs = self.flexspline
        return fs.coning if fs.coning is not None else ("relief" if fs.type == "cup" else "none")

    @property
    def relief_clearance(self) -> float:
        """``[flexspline] relief_clearance`` as used, mm (derived default 0.005·m: 2 µm on the paper's drive)."""
        c = self.flexspline.relief_clearance
        return DEFAULT_RELIEF_CLEARANCE_M * self.gear.module if c is None else c

    @property
    def backlash(self) -> float:
        """Circumferential backlash j on the circular spline's pitch circle m·Zc/2, both ways together, mm.

        From ``circular_spline.backlash``, or from ``backlash_arcmin`` as j = θ·m·Zc/2 (θ the lost
        motion in rad); derived default 0.02·m (0.85 arcmin on the paper's 162-tooth circular spline).
        """
        cs = self.circular_spline
        if cs.backlash is not None:
            return cs.backlash
        if cs.backlash_arcmin is not None:
            return math.radians(cs.backlash_arcmin / 60.0) * self.gear.module * self.gear.z_circ / 2.0
        return DEFAULT_BACKLASH_M * self.gear.module

    @property
    def ratio(self) -> float:
        """Reduction ratio with the circular spline fixed: Zr / (Zc - Zr)."""
        return self.gear.z_flex / (self.gear.z_circ - self.gear.z_flex)

    # --------------------------------------------------------------- validation
    def validate(self) -> None:
        """Refuse anything that cannot be solved; raise DesignError naming the parameter."""
        _check_name(self.name)
        _check_types(self)
        g, t, fs, w, cs = self.gear, self.tooth, self.flexspline, self.wave, self.circular_spline
        _in_bounds("gear.module", g.module, 1.0)
        _in_bounds("gear.z_flex", g.z_flex, 1.0)
        diff = g.z_circ - g.z_flex
        if diff <= 0 or diff % 2 or diff > 8:
            raise DesignError(
                "gear.z_circ", g.z_circ,
                f"z_circ - z_flex = {diff} must be 2, 4, 6 or 8 for a two-lobe wave generator"
                f" (e.g. z_circ = {g.z_flex + 2})")
        m = g.module
        for section in ("tooth", "flexspline", "wave", "circular_spline", "check", "export"):
            obj = getattr(self, section)
            for fld in fields(obj):
                key = f"{section}.{fld.name}"
                value = getattr(obj, fld.name)
                if key in BOUNDS and value is not None:
                    _in_bounds(key, value, m)
        if cs.backlash is not None and cs.backlash_arcmin is not None:
            raise DesignError("circular_spline.backlash_arcmin", cs.backlash_arcmin,
                              "give circular_spline.backlash (mm) or backlash_arcmin, not both")
        self._check_form_keys()
        explicit = [n for n in ("x1", "y1", "x2", "y2") if getattr(t, n) is not None]
        if explicit and len(explicit) != 4:
            missing = sorted({"x1", "y1", "x2", "y2"} - set(explicit))
            raise DesignError(f"tooth.{missing[0]}", None,
                              "give all of x1, y1, x2, y2 or none of them (they fix B together)")
        D = m * g.z_flex
        for section in ("flexspline", "circular_spline", "wave"):
            obj = getattr(self, section)
            for fld in fields(obj):
                value = getattr(obj, fld.name)
                if (value is None or f"{section}.{fld.name}" in BOUNDS or not isinstance(value, (int, float))
                        or fld.name == "design_section"):        # checked on the teeth below
                    continue
                if fld.name == "bolt_count":
                    if not 0 <= value <= MAX_BOLTS:
                        raise DesignError(f"{section}.{fld.name}", value, f"must lie between 0 and {MAX_BOLTS}")
                elif not 0.0 < value <= PART_SIZE_LIMIT_D * D:
                    raise DesignError(f"{section}.{fld.name}", value,
                                      f"must be positive and at most {PART_SIZE_LIMIT_D:g}·D = "
                                      f"{PART_SIZE_LIMIT_D * D:.4g} mm (D = m·z_flex, the pitch diameter)")
        self._validate_geometry()
        from . import dimensions  # local: dimensions validates part sizes from derived values
        try:
            dimensions.validate(self)
        except DesignError as err:
            raise self._derived_part_error(err) from None
        from .geometry.wave import SHAPES
        SHAPES[self.wave.shape].check_part(self)         # the plug or cam the part dimensions leave
        from .geometry.coning import design_section_z
        design_section_z(self)                           # on the teeth

    def _differs(self, key: str) -> bool:
        """True when ``key`` (dotted) is set to something other than the built-in default's value."""
        section, name = key.split(".")
        mine = getattr(getattr(self, section), name)
        base = getattr(_SECTIONS[section](), name)
        return mine is not None and mine != base

    def _blame(self, candidates: tuple[str, ...], reason: str) -> DesignError:
        """A DesignError on the candidate key the user changed from the default (else the first);
        the reason lists the other keys that take part."""
        changed = [k for k in candidates if self._differs(k)]
        key = (changed or list(candidates))[0]
        section, name = key.split(".")
        others = [k for k in candidates if k != key]
        if others:
            shown = ", ".join(f"{k} = {getattr(getattr(self, k.split('.')[0]), k.split('.')[1])!r}"
                              for k in others if getattr(getattr(self, k.split(".")[0]), k.split(".")[1]) is not None)
            if shown:
                reason += f" (with {shown})"
        return DesignError(key, getattr(getattr(self, section), name), reason)

    def _derived_part_error(self, err: DesignError) -> DesignError:
        """A part dimension refused although the file does not set it: say what it derives from."""
        section, _, name = err.parameter.partition(".")
        obj = getattr(self, section, None)
        if obj is None or not hasattr(obj, name) or getattr(obj, name) is not None:
            return err
        sources = "flexspline.d" if name in ("wall", "diaphragm_thickness") else "gear.module and gear.z_flex"
        return DesignError(err.parameter, err.value,
                           f"{err.reason}; this value is derived from {sources} (the file does not set it): "
                           f"set {err.parameter} explicitly or change {sources}")

    def _check_form_keys(self) -> None:
        """Refuse a key of another tooth form than ``[tooth] profile``: it would have no effect.

        A key whose default is a number (the double arc's rho_a, rho_f, delta_deg) cannot be told
        from one left out while it keeps that number; there it is ignored (and not written to the
        resolved design).
        """
        from .geometry.tooth import forms     # local: the tooth forms read the design's types
        profile = self.tooth.profile
        own = forms()[profile].keys                # keys two forms share (rho_a, ...) are this one's
        for other, form in forms().items():
            if other == profile:
                continue
            for name in form.keys:
                if name not in own and self._differs(f"tooth.{name}"):
                    raise DesignError(f"tooth.{name}", getattr(self.tooth, name),
                                      f"is a key of the {other} tooth, and [tooth] profile = {profile!r} has no "
                                      f"use for it: remove it, or set profile = {other!r}")

    def _validate_geometry(self) -> None:
        if self.tooth.profile == "double-arc":
            self._validate_double_arc()
        dv = self.derived            # another form's tooth is built (and refused, naming its key) here
        if dv.r_m - self.flexspline.d / 2.0 <= 0.0:
            raise self._blame(("flexspline.d", "tooth.hf_coef", "gear.module", "gear.z_flex"),
                              "the flexspline's inner radius r_m - d/2 is not positive")
        self._validate_wave()

    def _validate_double_arc(self) -> None:
        t, m = self.tooth, self.gear.module
        ha, hf = t.ha_coef * m, t.hf_coef * m
        delta = math.radians(t.delta_deg)
        pitch = math.pi * m
        y1 = t.y1 if t.y1 is not None else t.rho_a * math.sin(delta)
        y2 = t.y2 if t.y2 is not None else t.rho_f * math.sin(delta)
        arg_a = (ha + y1) / t.rho_a
        if not -1.0 <= arg_a <= 1.0:
            raise self._blame(("tooth.rho_a", "tooth.delta_deg", "tooth.ha_coef", "tooth.y1"),
                              f"alpha_a = asin((ha + y1)/rho_a) has argument {arg_a:.6g} outside [-1, 1]: "
                              f"rho_a must be at least ha + y1 = {ha + y1:.6g} mm, with "
                              f"y1 = rho_a·sin(delta) unless given")
        arg_f = (hf + y2) / t.rho_f
        if not -1.0 <= arg_f <= 1.0:
            raise self._blame(("tooth.rho_f", "tooth.delta_deg", "tooth.hf_coef", "tooth.y2"),
                              f"alpha_f = asin((hf + y2)/rho_f) has argument {arg_f:.6g} outside [-1, 1]: "
                              f"rho_f must be at least hf + y2 = {hf + y2:.6g} mm, with "
                              f"y2 = rho_f·sin(delta) unless given")
        alpha_a, alpha_f = math.asin(arg_a), math.asin(arg_f)
        if alpha_a <= delta:
            raise self._blame(("tooth.delta_deg", "tooth.rho_a", "tooth.ha_coef"),
                              f"the convex arc AB has no length: alpha_a = {math.degrees(alpha_a):.4f} deg "
                              "must exceed delta (arcs cannot meet at B)")
        if alpha_f <= delta:
            raise self._blame(("tooth.delta_deg", "tooth.rho_f", "tooth.hf_coef"),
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
            raise self._blame(("tooth.rho_a", "tooth.ha_coef", "tooth.k", "tooth.delta_deg"),
                              f"the tip land has negative width ({2 * dv.x_tip:.4g} mm): the two convex "
                              "arcs cross before the tip; use a larger rho_a or a smaller ha_coef or k")
        if dv.x_root > pitch / 2.0:
            raise self._blame(("tooth.rho_f", "tooth.hf_coef", "tooth.k", "tooth.delta_deg"),
                              f"the root land has negative width ({pitch - 2 * dv.x_root:.4g} mm): the "
                              "concave arcs of neighbouring teeth cross; use a larger rho_f or a smaller hf_coef (a larger "
                              "rho_f flattens the concave arc and widens the land)")

    def _validate_wave(self) -> None:
        dv = self.derived
        from .geometry.wave import SHAPES
        SHAPES[self.wave.shape].check(self)
        self._check_shape_keys()
        if dv.w0 >= 0.25 * dv.r_m:
            raise DesignError("wave.w0_coef", self.wave.w0_coef,
                              f"w0 = {dv.w0:.4g} mm is over a quarter of the neutral radius {dv.r_m:.4g} mm")
        # out of mesh at the minor axis: the flexspline's tips must clear the circular spline's
        # (not asked of a transverse section of a cup away from the design section: there the check
        # reports the teeth that do not leave mesh as interference, see hdgear.geometry.coning)
        r_tip_minor = dv.b + self.flexspline.d / 2.0 + dv.hf + dv.ha
        if r_tip_minor >= dv.r_add_circ and not SECTION_OF_A_CUP.get():
            raise DesignError("wave.w0_coef", self.wave.w0_coef,
                              f"too little deformation: at the minor axis the flexspline's tips "
                              f"(radius {r_tip_minor:.4f} mm) do not clear the circular spline's tips "
                              f"(radius {dv.r_add_circ:.4f} mm), so the teeth never leave mesh; raise "
                              f"w0_coef, or lower ha_coef/hf_coef or circular_spline.addendum_clearance")
        if dv.r_add_circ >= dv.r_ded_circ:
            raise DesignError("circular_spline.addendum_clearance", self.circular_spline.addendum_clearance,
                              "the circular spline's tip circle lies outside its root circle")

    def _shape_values(self) -> dict:
        from .geometry.wave import SHAPES
        return SHAPES[self.wave.shape].key_values(self)

    def cam_axes(self) -> tuple[float, float] | None:
        """The cam's derived semi-axes (cam_a, cam_b), mm, for a cam; else None."""
        v = self._shape_values()
        return (v["cam_a"], v["cam_b"]) if "cam_a" in v else None

    def roller_center_radius(self) -> float | None:
        """The roller centres' derived distance from the axis, mm, for rollers; else None."""
        return self._shape_values().get("roller_center_radius")

    def _check_shape_keys(self) -> None:
        """The shapes' own keys: one shape's keys are refused for another, the shape's own checks, and a
        derived key (the cam's axes, the rollers' centre radius) must agree with its derived value."""
        from .geometry.wave import SHAPES
        w = self.wave
        own = SHAPES[w.shape]
        for other in SHAPES.values():
            for name in other.own_keys:
                given = getattr(w, name)
                if given is not None and name not in own.own_keys:
                    raise DesignError(f"wave.{name}", given, f"{other.key_role}, only for wave.shape = "
                                      f"\"{other.shape}\" (the shape is {w.shape!r})")
        own.check_keys(self)
        given = {name: getattr(w, name) for name in own.derived_keys if getattr(w, name) is not None}
        if not given:
            return
        derived = own.key_values(self)
        hint, instead = own.derived_hint
        for name, value in given.items():
            if abs(value - derived[name]) > CAM_AXIS_AGREEMENT:
                raise DesignError(f"wave.{name}", value,
                                  f"disagrees with the derived value {derived[name]:.9f} mm by "
                                  f"{abs(value - derived[name]) * 1e6:.4g} nm ({hint}): omit it, or change "
                                  f"{instead}")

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
        _check_name(name)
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
        if self.tooth.profile != "double-arc":    # the double arc's numeric defaults mean nothing here
            from .geometry.tooth import DoubleArcTooth, form_class
            for name in set(DoubleArcTooth.keys) - set(form_class(self.tooth.profile).keys):
                out["tooth"].pop(name, None)
        if resolved:
            dv = asdict(self.derived)
            out["derived"] = {(k + "_deg" if k in _ANGLES else k): (math.degrees(v) if k in _ANGLES else v)
                              for k, v in dv.items() if v is not None}
        return out

    def resolved_values(self) -> dict[str, dict[str, Any]]:
        """Every optional value as it is used, keyed by section."""
        from . import dimensions
        dv = self.derived
        vals = dimensions.resolve(self)
        if self.tooth.profile == "double-arc":
            vals.setdefault("tooth", {}).update(x1=dv.x1, y1=dv.y1, x2=dv.x2, y2=dv.y2)
        else:
            from .geometry.tooth import form_class
            vals.setdefault("tooth", {}).update(form_class(self.tooth.profile).defaults)
        vals["flexspline"].update(coning=self.coning, relief_clearance=self.relief_clearance)
        vals.setdefault("circular_spline", {}).update(
            addendum_clearance=self.addendum_clearance, dedendum_clearance=self.dedendum_clearance)
        if self.circular_spline.backlash_arcmin is None:      # a resolved file must not carry both
            vals["circular_spline"]["backlash"] = self.backlash
        from .geometry.wave import SHAPES
        shape = SHAPES[self.wave.shape]
        for name in shape.unused_keys:
            vals["wave"].pop(name, None)
        vals["wave"].update(shape.key_values(self))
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
            coerced = {}                  # the caller's mapping is left as it was
            for key, value in dict(changes).items():
                if key not in allowed:
                    raise DesignError(f"{section}.{key}", value, f"unknown key{_suggest(key, section=section)}")
                coerced[key] = _coerce(f"{section}.{key}", allowed[key], value)
            kwargs[section] = replace(current, **coerced)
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
    if value is None and "None" in typ:          # from Python: back to the derived default
        return None
    if typ.startswith("tuple"):                  # a list of choices, e.g. export.figures
        if isinstance(value, str) or not isinstance(value, (list, tuple)):
            raise DesignError(name, value, "must be a list, e.g. " + repr(list(fld.default)).replace("'", '"'))
        choices = fld.metadata["choices"]
        for item in value:
            if item not in choices:
                raise DesignError(name, item, f"must be one of {', '.join(repr(c) for c in choices)}")
        if len(set(value)) != len(value):
            raise DesignError(name, list(value), "lists a value twice")
        return tuple(value)
    words = fld.metadata.get("words")
    if words and isinstance(value, str):         # a number or one of a few words, e.g. design_section
        if value not in words:
            near = difflib.get_close_matches(value, words, n=1, cutoff=0.5)
            hint = f"; did you mean '{near[0]}'?" if near else ""
            raise DesignError(name, value, f"must be a number ({fld.metadata['unit']}) or one of "
                              f"{', '.join(repr(c) for c in words)}{hint}")
        return value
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


def _in_bounds(key: str, value, module: float) -> None:
    """Refuse ``value`` outside :data:`BOUNDS` [key], naming the accepted range."""
    lo, hi, lo_open, hi_open, unit = BOUNDS[key]
    scale = module if unit == "·m" else 1.0
    lo_v, hi_v = lo * scale, hi * scale
    below = value <= lo_v if lo_open else value < lo_v
    above = value >= hi_v if hi_open else value > hi_v
    if below or above:
        shown_unit = "mm" if unit == "·m" else unit
        rng = (f"{'(' if lo_open else '['}{lo_v:.6g}, {hi_v:.6g}{')' if hi_open else ']'}"
               + (f" {shown_unit}" if shown_unit else ""))
        if unit == "·m":
            rng += f" ({lo:g}·m to {hi:g}·m for m = {module:g} mm)"
        raise DesignError(key, value, f"must lie in {rng}")


def _check_name(name) -> None:
    """A design name becomes a folder name and is printed: printable, short, no path syntax."""
    if not isinstance(name, str) or not name.strip():
        raise DesignError("name", name, "must be a non-empty string")
    if not name.isprintable():
        raise DesignError("name", name, "must hold printable characters only (no control characters)")
    if len(name) > NAME_MAX:
        raise DesignError("name", name, f"must be at most {NAME_MAX} characters long")
    if any(c in name for c in '/\\:*?"<>|') or name.startswith(".") or name != name.strip():
        raise DesignError("name", name, "must be usable as a folder name: no / \\ : * ? \" < > |, "
                                        "no leading dot, no leading or trailing space")


def check_angles(key: str, value: int) -> int:
    """``value`` as a count of wave-generator angles, refused outside :data:`BOUNDS`."""
    if isinstance(value, bool) or not isinstance(value, int):
        raise DesignError(key, value, "must be a whole number")
    lo, hi = BOUNDS["check.angles"][:2]
    if not lo <= value <= hi:
        raise DesignError(key, value, f"must lie in [{lo}, {hi}] wave-generator angles")
    return value


def is_paper_design(design: "Design") -> bool:
    """True when ``design`` has the geometry of the paper's Table 1, whatever it is called."""
    return design.derived == default_design().derived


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
        if not path.exists():
            raise DesignError("design file", str(path), "no such file")
        if path.is_dir():
            raise DesignError("design file", str(path), "is a folder, not a file")
        try:
            with open(path, "rb") as f:                      # a pipe or /dev/stdin works too
                raw = f.read(MAX_DESIGN_BYTES + 1)
            if len(raw) > MAX_DESIGN_BYTES:
                raise DesignError("design file", str(path), f"is over {MAX_DESIGN_BYTES} bytes; a design "
                                                             "file is a few kB")
            text = raw.decode("utf-8-sig")                   # a UTF-8 byte-order mark is accepted
        except UnicodeDecodeError as err:
            raise DesignError("design file", str(path),
                              f"is not UTF-8 text (byte {err.start}: {err.reason}); save it as UTF-8") from err
        except OSError as err:
            raise DesignError("design file", str(path), f"cannot be read: {err.strerror or err}") from err
        source = str(path)
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as err:
        raise DesignError("design file", source, f"is not valid TOML: {err}") from err
    except RecursionError as err:
        raise DesignError("design file", source, "is not valid TOML: nested too deeply") from err
    return Design.from_dict(data, source=source)


def default_design() -> Design:
    """The paper's Table 1 design, as shipped in ``hdgear/data/wei2025.toml``."""
    return load_design(None)
