"""The deformation along the axis: a cup flexspline's coning (docs/method.md §12).

The 2D method solves one transverse section. A cup flexspline is not deformed
alike in every section: its closed end is held round by the diaphragm and the
wave generator spreads the open end, so the radial deformation grows with the
distance from the diaphragm. hdgear uses the linear model of the cup-type
literature (the cup wall is a shell whose generatrices stay straight and pivot
where the wall meets the diaphragm):

* the radial deformation of every transverse section is the wave generator's
  shape scaled to w0(z) = w0 · (z_p − z) / (z_p − z_s), with z measured from
  the open end into the cup, z_p the diaphragm's inner face (the plane held
  round: the diaphragm is stiff in its own plane, the thin wall is not, so the
  wall pivots at their junction) and z_s the design section, where w0(z_s) is
  the design's w0 and the circular spline is solved;
* each section's neutral curve keeps its length (the 2D inextensibility), so
  its tangential displacement and its rotation relation are those of the 2D
  method at that section's w0;
* the generatrix tilts by dw/dz = −w0 / (z_p − z_s) (times the shape's cos 2φ
  profile); a tooth leans with it. In a transverse section the lean shows as a
  point at height h above the neutral layer coming from the section h·|dw/dz|
  away, whose deformation differs by h·(dw/dz)², and as the cosine foreshortening
  h·(1 − cos(dw/dz)): :meth:`Coning.tilt_bound` is their sum, reported beside the
  section results (0.03 µm on the default cup), and the 3D body carries the lean
  itself, so the 3D check sees it.

A ring flexspline (``[flexspline] type = "ring"``) is deformed alike in every
section: w0(z) = w0 everywhere, and every section's result is the 2D one.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..design import SECTION_OF_A_CUP, Design
from ..errors import DesignError

__all__ = ["Coning", "SECTION_WORDS", "design_section_z"]

#: The words ``[flexspline] design_section`` takes beside a number (mm from the open end).
SECTION_WORDS = ("open_end", "middle", "inner_end")


def design_section_z(design: Design) -> float:
    """The design section's axial position, mm from the flexspline's open end (0 … face width)."""
    value = design.flexspline.design_section
    width = design.resolved_values()["flexspline"]["width"]
    if isinstance(value, str):
        return {"open_end": 0.0, "middle": 0.5 * width, "inner_end": width}[value]
    if not 0.0 <= value <= width:
        raise DesignError("flexspline.design_section", value,
                          f"must lie on the teeth, in [0, {width:g}] mm from the open end (the face width "
                          f"flexspline.width = {width:g} mm), or be one of "
                          + ", ".join(repr(w) for w in SECTION_WORDS))
    return float(value)


@dataclass(frozen=True)
class Coning:
    """The radial deformation's axial law of one design (mm, rad; z from the open end).

    Attributes
    ----------
    cup : bool
        True for a cup flexspline; a ring is deformed alike in every section.
    width : float
        The face width: the teeth span z ∈ [0, width].
    pivot : float
        z of the plane held round (the diaphragm's inner face, cup_length − diaphragm_thickness);
        ``inf`` for a ring.
    design_z : float
        The design section.
    w0_coef : float
        The design's w0* (at the design section).
    module : float
    """

    cup: bool
    width: float
    pivot: float
    design_z: float
    w0_coef: float
    module: float

    @classmethod
    def of(cls, design: Design) -> "Coning":
        v = design.resolved_values()["flexspline"]
        cup = design.flexspline.type == "cup"
        pivot = v["cup_length"] - v["diaphragm_thickness"] if cup else float("inf")
        return cls(cup=cup, width=float(v["width"]), pivot=float(pivot), design_z=design_section_z(design),
                   w0_coef=float(design.wave.w0_coef), module=float(design.gear.module))

    def w0_coef_at(self, z):
        """w0*(z): the section's radial deformation on the major axis over the module (array-safe).

        Zero on and beyond the diaphragm's plane (the closed end is round)."""
        z = np.asarray(z, float)
        if not self.cup:
            return np.full(z.shape, self.w0_coef)[()] if z.shape else self.w0_coef
        out = self.w0_coef * np.clip(self.pivot - z, 0.0, None) / (self.pivot - self.design_z)
        return out[()] if out.shape else float(out)

    @property
    def slope(self) -> float:
        """dw/dz on the major axis: the generatrix's tilt there, rad (negative: w falls toward the diaphragm)."""
        return 0.0 if not self.cup else -self.w0_coef * self.module / (self.pivot - self.design_z)

    def tilt_bound(self, height: float) -> float:
        """Bound on what the teeth's lean changes in a transverse section, mm, for a point ``height``
        above the neutral layer (the tooth tip is the farthest): h·β² + h·(1 − cos β), β = |dw/dz|."""
        b = abs(self.slope)
        return float(height * b * b + height * (1.0 - np.cos(b)))

    def sections(self, n: int, key: str = "check.sections") -> np.ndarray:
        """``n`` sections evenly over the face, both ends included, and the design section if it is
        not among them (then n + 1), ascending, mm from the open end."""
        if n < 2:
            raise DesignError(key, n, "at least 2 sections (both face ends) are needed")
        z = np.linspace(0.0, self.width, n)
        if np.min(np.abs(z - self.design_z)) > 1e-9 * max(self.width, 1.0):
            z = np.sort(np.append(z, self.design_z))
        return z

    def section_design(self, design: Design, z: float) -> Design:
        """The design as seen by the section at ``z``: its w0* in place of the design's.

        The design section (and every section of a ring) gets the design itself back. For a cam
        wave generator the section's cam axes are derived again (the file's cam_a/cam_b describe
        the design section's cam; so do the rollers' centre radius)."""
        w = float(self.w0_coef_at(z))
        if w == design.wave.w0_coef:
            return design
        if w <= 0.0:
            raise DesignError("flexspline.design_section", design.flexspline.design_section,
                              f"the section z = {z:g} mm lies on or past the diaphragm's plane, where the cup is "
                              "not deformed")
        changes = {"w0_coef": w}
        from .wave import SHAPES
        changes.update(dict.fromkeys(SHAPES[design.wave.shape].derived_keys))
        # the circular spline is the design's in every section: keep its tip and root circles (the
        # section's own derived clearances would put them about the section's own major axis)
        dv = design.derived
        rim = dv.r_m + w * design.gear.module + design.flexspline.d / 2.0     # every shape: a = r_m + w0
        cs = {"addendum_clearance": dv.r_add_circ - rim, "dedendum_clearance": dv.r_ded_circ - rim - dv.hf - dv.ha}
        token = SECTION_OF_A_CUP.set(True)
        try:
            return design.with_changes(wave=changes, circular_spline=cs)
        except DesignError as err:
            raise DesignError("flexspline.design_section", design.flexspline.design_section,
                              f"the section z = {z:g} mm from the open end runs at w0_coef = {w:.4f}, which the "
                              f"design cannot take there: {err.parameter} = {err.value!r} {err.reason}") from None
        finally:
            SECTION_OF_A_CUP.reset(token)
