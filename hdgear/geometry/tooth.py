"""The flexspline's tooth in its local frame S1: the tooth-form interface and the double circular arc.

Origin O1 on the neutral layer, Y1 the tooth axis, X1 tangent to the neutral
layer (docs/method.md §2). Every tooth form gives the rest of the solver the
same things, through :class:`ToothForm` (docs/method.md §11):

* the right flank by arc length s from the tip corner A (s = 0) to the root
  corner C (s = l2): exact points, unit tangents and curvature vectors
  (:meth:`ToothForm.evaluate`), in ordered pieces (:meth:`ToothForm.spans`);
* where the flank turns from convex to concave, s = l1 ("B"): the envelope
  labels its curves 1-2 on [0, l1] and 3-4 on [l1, l2];
* the lands: the tip line y_tip and root line y_root (the tip and root circles
  on the gear), A and C (the half widths are their x), and half_pitch, where
  the root land ends;
* the flank as circular arcs (:meth:`ToothForm.flank_arcs`, arcs of the one curve
  model :mod:`hdgear.geometry.curves`) for the outlines,
  the clearance and inspection code and the CAD layer: exact for a flank made
  of arcs, a fitted arc spline within :attr:`ToothForm.arc_deviation` otherwise.

===========  ===========================================================  =========================
profile      right flank, tip to root                                     arcs
===========  ===========================================================  =========================
double-arc   convex arc AB (eq. 1), concave arc BC (eq. 2)                 exact
double-arc-  convex arc, common tangent line, concave arc                  arcs exact, the line an
tangent      (:mod:`hdgear.geometry.double_arc_tangent`)                   arc within 0.1 nm of it
involute     tip fillet (optional), involute on the base circle, root      fillets exact, the
             fillet (:mod:`hdgear.geometry.involute`)                      involute fitted (biarcs)
===========  ===========================================================  =========================

To add a form: one subclass of :class:`ToothForm` with ``profile``, ``keys``
(its own design keys), ``from_design``, ``evaluate``, ``spans``, ``flank_curves``
(the exact pieces) and ``flank_arcs``; register it in :func:`tooth_form` and add its name to
``ToothParams.profile``'s choices.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import TYPE_CHECKING, ClassVar

import numpy as np

from .curves import Arc, Curve

if TYPE_CHECKING:
    from ..design import Design

__all__ = ["ToothForm", "FlankSpan", "flank_arc", "is_convex", "DoubleArcTooth", "tooth_form",
           "form_class", "forms"]


@dataclass(frozen=True)
class FlankSpan:
    """One smooth piece of the right flank: ``name`` over arc lengths [s0, s1] mm from the tip."""

    name: str
    s0: float
    s1: float


def flank_arc(center, radius: float, start: float, end: float, label: str) -> Arc:
    """One circular arc of the right flank in S1, run from polar angle ``start`` (its tip-side end,
    rad from +X1 about ``center``) to ``end`` (its root-side end).

    ``label`` says what it is (``"convex"``, ``"concave"``, ``"line"``, ``"tip-fillet"``,
    ``"involute"``, ``"root-fillet"``). Run from tip to root the right flank has the tooth's
    material on its right, so an arc is convex (the material on its centre's side) exactly when it
    turns clockwise: :func:`is_convex`.
    """
    return Arc.from_angles((float(center[0]), float(center[1])), float(radius), float(start), float(end),
                           label=label)


def is_convex(arc: Arc) -> bool:
    """Whether a right-flank arc (run tip → root) is convex: the tooth's material on its centre's side."""
    return not arc.ccw


class ToothForm(ABC):
    """One flexspline tooth form in S1 (all lengths mm, angles rad).

    Attributes
    ----------
    l1 : float
        Arc length from A to B, where the flank turns from convex to concave.
    l2 : float
        Arc length from A to C, the whole right flank.
    y_root, y_tip : float
        The root line d/2 and the tip line d/2 + hf + ha in S1 (on the gear: the root and
        tip circles about the gear axis, at these distances from the neutral layer).
    half_pitch : float
        π·m/2, the x where the root land ends (the middle of the tooth space).
    """

    profile: ClassVar[str]
    #: this form's own [tooth] keys (the shared ones, ha_coef, hf_coef and k, are not listed)
    keys: ClassVar[tuple[str, ...]]
    #: the values its keys take when a design leaves them out (written to the resolved design);
    #: keys derived from others (the double arc's x1..y2) are filled by Design.resolved_values
    defaults: ClassVar[dict[str, float]] = {}
    #: the keys that shape the flank, named when a design has no conjugate at all
    shape_hint: ClassVar[str]
    l1: float
    l2: float
    y_root: float
    y_tip: float
    half_pitch: float

    @classmethod
    @abstractmethod
    def from_design(cls, design: "Design") -> "ToothForm":
        """The tooth of a validated design."""

    @abstractmethod
    def evaluate(self, s):
        """Point, unit tangent d/ds and curvature vector d²/ds² of the right flank.

        Parameters
        ----------
        s : array_like, shape (n,)
            Arc length from the tip A, in [0, l2] mm.

        Returns
        -------
        xy, dxy, ddxy : ndarray, shape (n, 2)
        """

    @abstractmethod
    def spans(self) -> tuple[FlankSpan, ...]:
        """The flank's smooth pieces in order from A to C; their ends are the piece boundaries."""

    @abstractmethod
    def flank_curves(self) -> tuple["Curve", ...]:
        """The right flank from A to C as exact curves of the one curve model, in the order and
        with the lengths of :meth:`spans` (each ends where the next starts): by arc length they are
        :meth:`evaluate` (a test holds every form to that)."""

    @abstractmethod
    def flank_arcs(self) -> tuple[Arc, ...]:
        """The right flank from A to C as circular arcs, each ending where the next starts."""

    @property
    def arc_deviation(self) -> float:
        """Largest distance of :meth:`flank_arcs` from the exact flank, mm (0 where the flank is arcs)."""
        return 0.0

    def point(self, s) -> np.ndarray:
        return self.evaluate(s)[0]

    @property
    def A(self) -> np.ndarray:
        """Tip corner A (right flank), S1."""
        return self.point(0.0)[0]

    @property
    def B(self) -> np.ndarray:
        """Where the flank turns from convex to concave (s = l1), S1."""
        return self.point(self.l1)[0]

    @property
    def C(self) -> np.ndarray:
        """Root corner C (right flank), S1."""
        return self.point(self.l2)[0]

    @property
    def x_tip(self) -> float:
        """Half width of the tip land (x of A), mm."""
        return float(self.A[0])

    @property
    def x_root(self) -> float:
        """Where the root land starts (x of C), mm."""
        return float(self.C[0])


@dataclass(frozen=True)
class DoubleArcTooth(ToothForm):
    """The paper's double circular arc without a common tangent line (eqs. 1 and 2).

    The right flank is the convex arc AB for s in [0, l1] and the concave arc BC
    for s in [l1, l2]; both arcs are exact.
    """

    profile: ClassVar[str] = "double-arc"
    keys: ClassVar[tuple[str, ...]] = ("rho_a", "rho_f", "delta_deg", "x1", "y1", "x2", "y2")
    shape_hint: ClassVar[str] = "the tooth's arcs (rho_a, rho_f, delta_deg)"

    rho_a: float
    rho_f: float
    Xa: float
    Ya: float
    Xf: float
    Yf: float
    alpha_a: float
    alpha_f: float
    delta: float
    l1: float
    l2: float
    y_root: float      # d/2, the root line in S1
    y_tip: float       # d/2 + hf + ha, the tip line in S1
    half_pitch: float  # π·m/2, where the root land ends

    @classmethod
    def from_design(cls, design: "Design") -> "DoubleArcTooth":
        dv, t = design.derived, design.tooth
        d = design.flexspline.d
        return cls(rho_a=t.rho_a, rho_f=t.rho_f, Xa=dv.Xa, Ya=dv.Ya, Xf=dv.Xf, Yf=dv.Yf,
                   alpha_a=dv.alpha_a, alpha_f=dv.alpha_f, delta=dv.delta, l1=dv.l1, l2=dv.l2,
                   y_root=d / 2.0, y_tip=d / 2.0 + dv.hf + dv.ha, half_pitch=dv.pitch / 2.0)

    def evaluate(self, s):
        s = np.atleast_1d(np.asarray(s, dtype=float))
        convex = s <= self.l1
        t_a = self.alpha_a - s / self.rho_a              # eq. (1)
        t_f = self.delta + (s - self.l1) / self.rho_f    # eq. (2) (the paper's γ is delta)
        ca, sa, cf, sf = np.cos(t_a), np.sin(t_a), np.cos(t_f), np.sin(t_f)
        x = np.where(convex, self.rho_a * ca + self.Xa, -self.rho_f * cf + self.Xf)
        y = np.where(convex, self.rho_a * sa + self.Ya, -self.rho_f * sf + self.Yf)
        dx = np.where(convex, sa, sf)
        dy = np.where(convex, -ca, -cf)
        ddx = np.where(convex, -ca / self.rho_a, cf / self.rho_f)
        ddy = np.where(convex, -sa / self.rho_a, sf / self.rho_f)
        return np.stack([x, y], -1), np.stack([dx, dy], -1), np.stack([ddx, ddy], -1)

    def spans(self) -> tuple[FlankSpan, ...]:
        return (FlankSpan("convex", 0.0, self.l1), FlankSpan("concave", self.l1, self.l2))

    def flank_curves(self) -> tuple[Curve, ...]:
        return self.flank_arcs()                       # the double arc's arcs are exact

    def flank_arcs(self) -> tuple[Arc, ...]:
        (ca, ra, a_A, a_B), (cf, rf, f_B, f_C) = self.arcs()
        return (flank_arc(ca, ra, a_A, a_B, "convex"), flank_arc(cf, rf, f_B, f_C, "concave"))

    def arcs(self):
        """The two flank arcs as (centre, radius, start angle, end angle) in S1 (rad, from +X1)."""
        convex = ((self.Xa, self.Ya), self.rho_a, self.alpha_a, self.delta)
        concave = ((self.Xf, self.Yf), self.rho_f, np.pi + self.delta, np.pi + self.alpha_f)
        return convex, concave


def forms() -> dict[str, type[ToothForm]]:
    """Every tooth form by its ``[tooth] profile`` name."""
    from .double_arc_tangent import DoubleArcTangentTooth   # local: these modules build on this one
    from .involute import InvoluteTooth
    return {DoubleArcTooth.profile: DoubleArcTooth, DoubleArcTangentTooth.profile: DoubleArcTangentTooth,
            InvoluteTooth.profile: InvoluteTooth}


def form_class(profile: str) -> type[ToothForm]:
    """The :class:`ToothForm` subclass of ``[tooth] profile``."""
    return forms()[profile]


def tooth_form(design: "Design") -> ToothForm:
    """The flexspline tooth of a validated design, of the form its ``[tooth] profile`` names."""
    return form_class(design.tooth.profile).from_design(design)
