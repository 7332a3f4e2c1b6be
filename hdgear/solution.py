"""One call from a design to everything the later stages need: :func:`solve`.

The :class:`Solution` holds the flexspline tooth, the exact rotation relation,
the envelope solver, the conjugate domain and the circular spline's flank, and
builds outlines on request. It imports no CAD kernel.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from .design import Design
from .errors import DesignError
from .geometry.circular_spline import CircularSplineFlank, build_flank
from .geometry.envelope import ConjugateDomain, Envelope
from .geometry.gears import (circular_spline_outline, flexspline_outline, neutral_offset,
                             tooth_frames)
from .geometry.neutral import Kinematics
from .geometry.outline import Outline
from .geometry.tooth import ToothForm, tooth_form

__all__ = ["Solution", "solve"]


@dataclass
class Solution:
    design: Design
    tooth: ToothForm
    kinematics: Kinematics
    envelope: Envelope
    domain: ConjugateDomain
    flank: CircularSplineFlank
    #: intermediates that several later stages use, each computed once on first use (see :meth:`shared`)
    cache: dict = field(default_factory=dict, repr=False, compare=False)

    def shared(self, key, make):
        """``make()``, computed on the first call for ``key`` and returned again on later ones.

        For results that several stages need and that are costly (the circular spline's outline,
        the Fig. 6 variant solves): the analysis, the figures and the report then share one copy.
        Callers treat the value as read-only.
        """
        if key not in self.cache:
            # two threads (the relief's sections) may both make it: every caller gets the first one kept
            return self.cache.setdefault(key, make())
        return self.cache[key]

    # ------------------------------------------------------------------ outlines
    def circular_spline_outline(self, per_mm: float = 1000.0) -> Outline:
        """The circular spline's toothed bore, counter-clockwise (gear frame, mm); computed once per ``per_mm``."""
        return self.shared(("circular_spline_outline", float(per_mm)),
                           lambda: circular_spline_outline(self.flank, self.design.gear.z_circ, per_mm))

    def flexspline_outline(self, theta: float | None = None, n_arc: int = 9) -> Outline:
        """The flexspline's toothed outer boundary; ``theta=None`` undeformed, else deformed at θ (rad)."""
        return flexspline_outline(self.tooth, self.kinematics, self.design.gear.z_flex, theta, n_arc)

    def tooth_frames(self, theta: float | None = None):
        """(origins (Zr, 2), outward axes (Zr, 2), φ (Zr,)) of the flexspline teeth at θ."""
        return tooth_frames(self.kinematics, self.design.gear.z_flex, theta)

    def neutral_offset(self, theta: float, offset: float, n: int = 2048) -> np.ndarray:
        """Closed curve: the deformed neutral curve offset by ``offset`` (mm; < 0 inward), (n, 2)."""
        phi = np.linspace(0.0, 2.0 * np.pi, n, endpoint=False)
        return neutral_offset(self.kinematics, theta, offset, phi)[0]

    @cached_property
    def circular_spline_area(self) -> float:
        return self.circular_spline_outline().area()

    # ------------------------------------------------------------------ S2 views
    def flexspline_tooth_s2(self, phi: float, n_arc: int = 60) -> np.ndarray:
        """Closed polygon of the whole flexspline tooth (flanks, tip and root corners) in S2 at φ."""
        from .geometry.gears import flexspline_tooth_segments
        segs = flexspline_tooth_segments(self.tooth, self.kinematics.r_m, n_arc)
        pts = np.concatenate([s.points[:-1] for s in segs] + [segs[-1].points[-1:]])
        return self.kinematics.to_s2(pts, np.full(len(pts), phi))


def solve(design: Design, n_s: int = 400, n_phi: int = 721) -> Solution:
    """Solve a design: tooth, kinematics, conjugate domain and the circular spline's flank.

    Parameters
    ----------
    n_s : int
        s-samples per flank arc of the conjugate domain (cosine-clustered toward B).
    n_phi : int
        φ grid on (−89.9°, 89.9°) used to bracket the envelope roots.
    """
    dv = design.derived
    tooth = tooth_form(design)
    kin = Kinematics(design)
    env = Envelope(tooth, kin)
    domain = env.domain(n_s=n_s, n_phi=n_phi, r_clip=dv.r_add_circ)
    if not domain.branches:
        raise DesignError("wave.w0_coef", design.wave.w0_coef,
                          "with this deformation the envelope condition (eq. 12) has no root anywhere on "
                          "the flexspline's flank: the tooth is never conjugate to any circular spline; "
                          f"change w0_coef or {tooth.shape_hint}")
    # backlash allowance j (circumferential, both ways, on the pitch circle m·Zc/2): each flank turns by
    # j / (2·r_pitch) about the axis, so every space widens by the same angle at every radius
    r_pitch_circ = design.gear.module * design.gear.z_circ / 2.0
    flank = build_flank(env, domain, dv.r_add_circ, dv.r_ded_circ, np.pi / design.gear.z_circ,
                        backlash_rotation=design.backlash / (2.0 * r_pitch_circ))
    return Solution(design, tooth, kin, env, domain, flank)
