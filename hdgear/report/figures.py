"""Figures of the mesh, after the paper's Figs. 4-10, and two it lacks (backlash, clearance vs θ).

Every figure is drawn on a bare :class:`matplotlib.figure.Figure` (the Agg
renderer; pyplot and the global backend are left alone) and written in each of
the design's ``export.figures`` formats (PNG and SVG by default, PDF on request,
none for ``[]``), each through a temporary file renamed into place.

A figure is laid out once and then rendered once per format: one layout pass
(constrained layout and text extents, no pixels) fixes the axes and the tight
bounding box, the layout engine is then switched off and every format is drawn
from that layout. ``savefig(bbox_inches="tight")`` would instead draw each file
twice (a dry run for the box, then the render) and lay it out again each time.
"""

from __future__ import annotations

import textwrap
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from matplotlib import rc_context
from matplotlib.figure import Figure

from ..analysis.assembly import Assembly
from ..analysis.check import CheckResult, check_sag
from ..analysis.clearance import ClearanceEngine
from ..analysis.trajectory import motion_trajectory
from ..fileio import atomic_write
from ..errors import HdgearError, OutputError
from ..solution import Solution, solve

__all__ = ["write_figures", "FIGURES", "Quantity", "profile_gap_23", "smaller_radii_variants"]

#: file stem → what it shows
FIGURES = {
    "fig04_conjugate_domain": "conjugate domain: φ against s, curves 1-4 (paper Fig. 4)",
    "fig05_conjugate_profiles": "conjugate profiles 1-4 and the circular spline's flank in S2 (paper Fig. 5)",
    "fig06_smaller_arc_radii": "conjugate profiles with smaller ρa or ρf (paper Fig. 6)",
    "fig07_motion_trajectory": "one tooth's motion over a mesh cycle, with close-up (paper Fig. 7)",
    "fig08_assembly_whole": "assembled state at θ = 0, whole gear (paper Fig. 8)",
    "fig09_assembly_first_quadrant": "assembled state, first quadrant, positions 1-3 marked (paper Fig. 9)",
    "fig10_assembly_closeups": "close-ups at positions 1, 2, 3 (paper Fig. 10)",
    "backlash_per_tooth": "flank clearances and circumferential backlash of every tooth at θ = 0",
    "min_clearance_vs_theta": "smallest clearance of each part against θ over one mesh period",
    "coning_sections": "across the face: clearance map (z against θ), relief and penetration, teeth in mesh",
}

_CURVE_COLORS = {1: "tab:blue", 2: "tab:orange", 3: "tab:green", 4: "tab:red"}


#: the figures that show the 3D check's results; the others need only the 2D check
NEEDS_3D = ("min_clearance_vs_theta",)


def write_figures(solution: Solution, result: CheckResult, out_dir: Path,
                  formats: tuple[str, ...] | None = None, only=None) -> list[Path]:
    """Draw the figures of :data:`FIGURES` into ``out_dir`` in each of ``formats`` (default: the design's
    ``export.figures``); returns the files written, none when ``formats`` is empty.

    ``only``: the stems to draw (default all). A build draws all but :data:`NEEDS_3D` while the
    3D check runs, from the check's 2D result, and those after it."""
    formats = tuple(solution.design.export.figures if formats is None else formats)
    stems = [s for s in FIGURES if only is None or s in set(only)]
    if not formats or not stems:
        return []
    out_dir = Path(out_dir)
    try:
        out_dir.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise OutputError(f"cannot create {out_dir}: {err}") from err
    if result.assembly is not None and result.against is None and result.state_at_zero is not None:
        # the check's own assembly and its clearance at θ = 0 (angle 0 is always checked)
        asm, state, clearance = result.assembly, result.state_at_zero, result.at_zero
    else:
        asm = Assembly(solution, sag=check_sag(solution.design))       # the check's polygons
        state = asm.state(0.0)
        clearance = ClearanceEngine(asm, result.mesh_gap).evaluate(state)
    drawers = {
        "fig04_conjugate_domain": lambda: _conjugate_domain(solution),
        "fig05_conjugate_profiles": lambda: _conjugate_profiles(solution),
        "fig06_smaller_arc_radii": lambda: _smaller_radii(solution),
        "fig07_motion_trajectory": lambda: _trajectory(solution),
        "fig08_assembly_whole": lambda: _assembly_whole(asm, state, clearance),
        "fig09_assembly_first_quadrant": lambda: _assembly_quadrant(asm, state, clearance),
        "fig10_assembly_closeups": lambda: _assembly_closeups(asm, state, clearance),
        "backlash_per_tooth": lambda: _backlash(state, clearance),
        "min_clearance_vs_theta": lambda: _clearance_vs_theta(result),
        "coning_sections": lambda: _coning_sections(result),
    }
    written = []
    for stem in stems:
        written += save_formats(drawers[stem](), out_dir, stem, formats)
    return written


def positions(state, clearance) -> list[int]:
    """The three teeth of Figs. 9-10: nearest the major axis, in the second conjugate zone near
    φ = 30°, and the last tooth in mesh of the first quadrant."""
    phi = np.degrees(state.phi)
    quadrant = (phi >= 0.0) & (phi < 90.0)
    first = int(np.argmin(np.where(quadrant, np.abs(phi - 1.0), np.inf)))
    second = int(np.argmin(np.where(quadrant, np.abs(phi - 30.0), np.inf)))
    engaged = np.nonzero(quadrant & clearance.engaged)[0]
    third = int(engaged[np.argmax(phi[engaged])]) if engaged.size else int(np.argmin(np.abs(phi - 55.0)))
    return [first, second, third]


# ------------------------------------------------------------------ conjugate domain and profiles
def _conjugate_domain(sol: Solution) -> Figure:
    fig = Figure(figsize=(7.0, 5.0))
    ax = fig.subplots()
    for b in sol.domain.branches:
        ax.plot(b.s, np.degrees(b.phi), color=_CURVE_COLORS[b.curve], lw=1.6, label=f"curve {b.curve} ({b.arc})")
    for f in sol.domain.folds:
        ax.plot([f.s], [np.degrees(f.phi)], "k.", ms=6)
    for name, (lo, hi) in sol.domain.regions.items():
        for v in (lo, hi):
            ax.axhline(np.degrees(v), color="0.6", lw=0.6, ls="--")
        ax.text(0.005, np.degrees(hi), f" region {name}: [{np.degrees(lo):.3f}°, {np.degrees(hi):.3f}°]",
                fontsize=8, va="bottom", transform=ax.get_yaxis_transform())
    ax.axvline(sol.tooth.l1, color="0.3", lw=0.6, ls=":")
    ax.text(sol.tooth.l1, ax.get_ylim()[0], " B (s = l1)", fontsize=8, va="bottom")
    notes = [f"region {k}: {v}" for k, v in sol.domain.region_notes.items()]
    from ..geometry.envelope import curve_absence
    notes += [curve_absence(c) for c in (1, 2, 3, 4) if sol.domain.get(c) is None]
    if notes:
        ax.text(0.01, 0.99, "\n".join(line for n in notes for line in textwrap.wrap(n, 90)), fontsize=7,
                va="top", transform=ax.transAxes, bbox=dict(fc="white", ec="0.7", alpha=0.9))
    ax.set_xlabel("arc length s from the tip A, mm")
    ax.set_ylabel("conjugate angle φ, deg")
    ax.set_title(f"Conjugate domain of the double-arc flexspline tooth ({sol.design.name})")
    ax.legend(fontsize=8, loc="center right")
    ax.grid(alpha=0.3)
    return fig


#: Where along each conjugate profile its number goes (fraction of its points), so that numbers of
#: profiles running side by side (2 and 3 near B) do not sit on each other.
_LABEL_AT = {1: 0.5, 2: 0.3, 3: 0.7, 4: 0.9}


def _draw_profiles(ax, sol: Solution, curves=(1, 2, 3, 4), flank=True, tooth=True):
    placed: list[np.ndarray] = []
    span = max((np.ptp(b.point[:, 1]) for b in sol.domain.branches if b.curve in curves), default=1.0)
    for b in sol.domain.branches:
        if b.curve in curves:
            ax.plot(b.point[:, 0], b.point[:, 1], color=_CURVE_COLORS[b.curve], lw=1.4, label=f"profile {b.curve}")
            # each curve's number at its own place along it, clear of the numbers already placed
            for frac in (_LABEL_AT.get(b.curve, 0.5), 0.15, 0.85, 0.35, 0.65):
                p = b.point[int(frac * (len(b.point) - 1))]
                if all(np.hypot(*(p - q)) > 0.08 * span for q in placed):
                    break
            placed.append(p)
            ax.annotate(str(b.curve), p, fontsize=9, color=_CURVE_COLORS[b.curve],
                        xytext=(6, 0), textcoords="offset points", va="center",
                        bbox=dict(boxstyle="round,pad=0.1", fc="white", ec="none", alpha=0.8))
    if flank:
        F = sol.flank.polyline(2000.0)
        ax.plot(F[:, 0], F[:, 1], "k-", lw=0.8, label="circular spline flank")
        ax.plot(-F[:, 0], F[:, 1], "k-", lw=0.8)
    if tooth:
        T = sol.flexspline_tooth_s2(0.0)
        ax.plot(T[:, 0], T[:, 1], color="0.55", lw=0.6, ls=":", label="flexspline tooth at φ = 0")
    ax.set_aspect("equal")
    ax.set_xlabel("X2, mm")
    ax.set_ylabel("Y2, mm")


def _conjugate_profiles(sol: Solution) -> Figure:
    fig = Figure(figsize=(6.5, 6.0))
    ax = fig.subplots()
    _draw_profiles(ax, sol)
    ax.axhline(sol.flank.r_add, color="0.7", lw=0.6, ls=":")
    ax.axhline(sol.flank.r_ded, color="0.7", lw=0.6, ls=":")
    on_flank = sorted({p.curve for p in sol.flank.pieces if p.kind == "envelope"})
    absent = [c for c in (1, 2, 3, 4) if sol.domain.get(c) is None]
    b4 = sol.domain.get(4)
    notes = []
    if b4 is not None and 4 not in on_flank:
        notes.append("curve 4 lies inside the tip circle and is dropped" if b4.radius.max() < sol.flank.r_add
                     else "curve 4 is not part of the flank")
    if absent:
        notes.append("curve" + ("s " if len(absent) > 1 else " ") + ", ".join(map(str, absent)) + " do"
                     + ("" if len(absent) > 1 else "es") + " not exist")
    title = "Conjugate profiles; the flank is made of " + (
        "profile" + ("s " if len(on_flank) > 1 else " ") + ", ".join(map(str, on_flank)) if on_flank else "no profile")
    ax.set_title(title + (f"\n({'; '.join(notes)})" if notes else ""), fontsize=10)
    ax.legend(fontsize=8, loc="lower left")
    return fig


@dataclass(frozen=True)
class Quantity:
    """A reported number, or None with the reason it is not defined (never NaN)."""

    value: float | None
    note: str | None = None

    @property
    def defined(self) -> bool:
        return self.value is not None

    def text(self, scale: float = 1.0, fmt: str = "{:.1f}", unit: str = "") -> str:
        if self.value is None:
            return self.note or "not defined"
        return fmt.format(self.value * scale) + (f" {unit}" if unit else "")


def profile_gap_23(sol: Solution) -> Quantity:
    """Largest distance from profile 2 to profile 3 over the radii both reach, mm (the paper's Fig. 6 gap).

    Not defined (value None, with the reason) where curve 2 or 3 does not exist or the two profiles
    share no radius.
    """
    from scipy.spatial import cKDTree
    from ..geometry.envelope import curve_absence
    b2, b3 = sol.domain.get(2), sol.domain.get(3)
    missing = [curve_absence(c) for c, b in ((2, b2), (3, b3)) if b is None]
    if missing:
        return Quantity(None, "not defined: " + "; ".join(missing))
    r2, r3 = b2.radius, b3.radius
    lo, hi = max(r2.min(), r3.min()), min(r2.max(), r3.max())
    sel = (r2 >= lo) & (r2 <= hi)
    if lo > hi or not sel.any():
        return Quantity(None, f"not defined: profiles 2 and 3 share no radius (profile 2 spans "
                              f"r = {r2.min():.4f} … {r2.max():.4f} mm, profile 3 {r3.min():.4f} … {r3.max():.4f} mm)")
    d, _ = cKDTree(b3.point).query(b2.point[sel])
    gap = float(d.max())
    if not np.isfinite(gap):
        return Quantity(None, "not defined: the profiles' points are not finite")
    return Quantity(gap)


def smaller_radii_variants(sol: Solution, step: float = 0.05):
    """(label, solution or None, error) for the design and for ρa and ρf smaller by ``step`` mm.

    Solved once per solution and step: Fig. 6 and the report share them."""
    return sol.shared(("smaller_radii_variants", step), lambda: _solve_smaller_radii(sol, step))


def _solve_smaller_radii(sol: Solution, step: float):
    t = sol.design.tooth
    if t.profile != "double-arc":       # the paper's Fig. 6 varies the double arc's radii: the design alone
        return [(f"{t.profile} tooth (design): no arc radii to vary", sol, None)]
    out = [(f"ρa = {t.rho_a:g}, ρf = {t.rho_f:g} mm (design)", sol, None)]
    for key, label in (("rho_a", "ρa"), ("rho_f", "ρf")):
        value = round(getattr(t, key) - step, 6)
        try:
            other = solve(sol.design.with_changes(tooth={key: value}))
            out.append((f"{label} = {value:g} mm", other, None))
        except HdgearError as err:
            out.append((f"{label} = {value:g} mm", None, str(err)))
    return out


def _smaller_radii(sol: Solution, variants=None) -> Figure:
    variants = smaller_radii_variants(sol) if variants is None else variants
    fig = Figure(figsize=(12.0, 4.3), layout="constrained")
    # shared limits on both axes: with equal aspect every panel is then the same box, side by side
    axes = fig.subplots(1, len(variants), sharex=True, sharey=True, squeeze=False)[0]
    drawn = []
    for ax, (label, other, err) in zip(axes, variants):
        if other is None:
            ax.text(0.5, 0.5, "\n".join([label, "not solvable:"] + textwrap.wrap(err, 45)), ha="center",
                    va="center", fontsize=7, transform=ax.transAxes)
            ax.set_title(f"{label}\nnot solvable", fontsize=9)
            continue
        drawn.append(ax)
        _draw_profiles(ax, other, curves=(1, 2, 3), tooth=False)
        gap = profile_gap_23(other)
        if gap.defined:
            ax.set_title(f"{label}\ngap between profiles 2 and 3: {gap.text(1e3, '{:.1f}', 'µm')}", fontsize=9)
        else:
            ax.set_title(f"{label}\ngap between profiles 2 and 3 not defined", fontsize=9)
            ax.text(0.5, 0.98, "\n".join(textwrap.wrap(gap.note, 50)), ha="center", va="top", fontsize=7,
                    transform=ax.transAxes, bbox=dict(fc="white", ec="0.7", alpha=0.9))
    if drawn and drawn[0].get_legend_handles_labels()[0]:
        handles, labels = drawn[0].get_legend_handles_labels()
        fig.legend(handles, labels, fontsize=8, loc="outside lower center", ncol=len(labels))
    fig.suptitle("Effect of smaller arc radii on the conjugate profiles (paper Fig. 6)", fontsize=10)
    return fig


# ------------------------------------------------------------------ motion trajectory
def _trajectory(sol: Solution) -> Figure:
    tr = motion_trajectory(sol, positions=61)
    fig = Figure(figsize=(13.0, 6.0))
    ax, zoom = fig.subplots(1, 2, gridspec_kw={"width_ratios": [1.5, 1.0]})
    B = sol.kinematics.to_s2(sol.tooth.B, 0.0)
    for a in (ax, zoom):
        for k, P in enumerate(tr.outlines):
            a.plot(P[:, 0], P[:, 1], color="tab:blue", lw=0.35, alpha=0.55, label="flexspline tooth" if k == 0 else None)
        a.plot(tr.tip_right[:, 0], tr.tip_right[:, 1], color="tab:red", lw=1.0, label="tip corner paths")
        a.plot(tr.tip_left[:, 0], tr.tip_left[:, 1], color="tab:red", lw=1.0)
        F = tr.flank_right
        a.plot(F[:, 0], F[:, 1], "k-", lw=1.2, label="circular spline flank")
        a.plot(-F[:, 0], F[:, 1], "k-", lw=1.2)
        a.set_aspect("equal")
        a.set_xlabel("X2, mm")
    ax.set_ylabel("Y2, mm")
    # the paper's window (the default design's); a larger tooth gets a larger one
    scale = max(1.0, sol.design.gear.module / 0.3958)
    ax.set_xlim(-1.6 * scale, 1.6 * scale)
    ax.set_ylim(sol.flank.r_add - 0.9 * scale, sol.flank.r_ded + 0.15 * scale)
    ax.set_title(f"(a) one tooth over a mesh cycle, φ from −90° to 90° ({len(tr.phi)} positions)", fontsize=10)
    h = 0.12 * scale
    zoom.set_xlim(B[0] - h, B[0] + h)
    zoom.set_ylim(B[1] - h, B[1] + h)
    zoom.set_title("(b) close-up where the convex and concave arcs meet (B at φ = 0)", fontsize=10)
    ax.indicate_inset_zoom(zoom, edgecolor="0.3")
    ax.legend(fontsize=8, loc="lower left")
    return fig


# ------------------------------------------------------------------ assembled state
def _draw_assembly(ax, asm: Assembly, state, clearance, step: int = 1, lw: float = 0.6):
    cs = asm.cs_outline
    fs = state.outline
    ax.plot(*np.vstack([cs[::step], cs[:1]]).T, color="k", lw=lw, label="circular spline")
    ax.plot(*np.vstack([fs[::step], fs[:1]]).T, color="tab:blue", lw=lw, label="flexspline")
    wall = state.inner_wall
    ax.plot(*np.vstack([wall, wall[:1]]).T, color="tab:blue", lw=lw * 0.6)
    ax.set_aspect("equal")
    ax.set_xlabel("x, mm")
    ax.set_ylabel("y, mm")


def _assembly_whole(asm, state, clearance) -> Figure:
    fig = Figure(figsize=(7.5, 7.5))
    ax = fig.subplots()
    _draw_assembly(ax, asm, state, clearance, step=3, lw=0.4)
    tips = state.origin + state.axis * (asm.fs.tooth.y_tip + 0.05)
    e = clearance.engaged
    ax.plot(tips[e, 0], tips[e, 1], ".", color="tab:red", ms=2.5, label=f"in mesh ({e.sum()} of {e.size})")
    ang = np.linspace(0, 2 * np.pi, 200)
    ax.plot(state.theta + 0 * ang, 0 * ang)  # keeps the axes' autoscale honest about the origin
    r = 1.1 * asm.r_ded
    ax.plot([0, r * np.cos(state.theta)], [0, r * np.sin(state.theta)], color="0.6", lw=0.6, ls="--",
            label="wave generator major axis")
    ax.set_title("Assembled state at θ = 0, whole gear", fontsize=10)
    ax.legend(fontsize=8, loc="center")
    return fig


def _assembly_quadrant(asm, state, clearance) -> Figure:
    fig = Figure(figsize=(7.5, 7.5))
    ax = fig.subplots()
    _draw_assembly(ax, asm, state, clearance, step=1, lw=0.5)
    marks = [state.origin[i] + state.axis[i] * (asm.fs.tooth.y_tip + 1.2) for i in positions(state, clearance)]
    # the position markers stand outside the teeth: the window holds them all (marker 1, on the major
    # axis, was cut off)
    r = max([asm.r_ded + 0.3] + [float(np.max(m)) + 1.0 for m in marks])
    low = min([-0.3] + [float(np.min(m)) - 1.0 for m in marks])
    ax.set_xlim(low, r)
    ax.set_ylim(low, r)
    first = ((state.theta + state.phi) % (2 * np.pi)) < np.pi / 2
    e = clearance.engaged & first
    tips = state.origin + state.axis * (asm.fs.tooth.y_tip + 0.25)
    ax.plot(tips[e, 0], tips[e, 1], ".", color="tab:red", ms=3, label=f"in mesh: {e.sum()} of {first.sum()}")
    for k, i in enumerate(positions(state, clearance), 1):
        p = state.origin[i] + state.axis[i] * (asm.fs.tooth.y_tip + 1.2)
        ax.annotate(f"{k}", p, fontsize=12, color="tab:red", ha="center", va="center",
                    bbox=dict(boxstyle="circle", fc="white", ec="tab:red"))
    ax.set_title("Assembled state at θ = 0, first quadrant; positions 1-3 of Fig. 10", fontsize=10)
    ax.legend(fontsize=8, loc="center", bbox_to_anchor=(0.3, 0.3))       # inside the ring: no teeth there
    return fig


def _assembly_closeups(asm, state, clearance) -> Figure:
    fig = Figure(figsize=(14.0, 5.2))
    axes = fig.subplots(1, 3)
    names = ("main mesh zone (region I)", "second conjugate zone (region II)", "edge of the engagement")
    half = max(0.9, 1.3 * float(asm.fs.tooth.C[0]) + 0.1)      # the paper's ±0.9 mm, or the whole tooth
    for k, (ax, i, name) in enumerate(zip(axes, positions(state, clearance), names), 1):
        # each close-up in the tooth's own frame: its axis up, the tooth's origin at (0, 0)
        n = state.axis[i]
        t = np.array([-n[1], n[0]])
        local = lambda P: np.stack([(P - state.origin[i]) @ t, (P - state.origin[i]) @ n], -1)  # noqa: E731
        for P, color, label in ((asm.cs_outline, "k", "circular spline"), (state.outline, "tab:blue", "flexspline")):
            Q = local(np.vstack([P, P[:1]]))
            near = np.abs(Q[:, 0]) < 1.8 * half
            Q = np.where(near[:, None], Q, np.nan)
            ax.plot(Q[:, 0], Q[:, 1], color=color, lw=1.0, label=label)
        ax.set_aspect("equal")
        ax.set_xlim(-half, half)
        ax.set_ylim(asm.fs.tooth.y_root - 0.35, asm.fs.tooth.y_tip + 0.55)
        ax.set_xlabel("along the neutral curve, mm")
        ax.set_ylabel("along the tooth axis, mm")
        bl = clearance.backlash[i]
        bl_txt = "not defined (tooth below the tip circle)" if not np.isfinite(bl) else f"{bl * 1e3:.1f} µm"
        ax.set_title(f"({'abc'[k - 1]}) position {k}: tooth {i}, φ = {np.degrees(state.phi[i]):.1f}°, {name}\n"
                     f"gap left {_um_text(clearance.left[i])}, right {_um_text(clearance.right[i])}, "
                     f"backlash {bl_txt}", fontsize=8)
    axes[0].legend(fontsize=7, loc="lower left")
    fig.suptitle("Close-ups of the assembled state at θ = 0, each in its tooth's frame (paper Fig. 10)", fontsize=10)
    return fig


def _um_text(x: float, fmt: str = "{:.2f}") -> str:
    return fmt.format(x * 1e3) + " µm" if np.isfinite(x) else "not defined"


def _finite(a) -> np.ndarray:
    """Float array with ±inf as NaN (matplotlib leaves NaN out of lines and limits)."""
    a = np.array(a, dtype=float)
    a[~np.isfinite(a)] = np.nan
    return a


# ------------------------------------------------------------------ the two the paper lacks
def _backlash(state, clearance) -> Figure:
    fig = Figure(figsize=(10.0, 5.5))
    ax, ax2 = fig.subplots(2, 1, sharex=True)
    ang = np.degrees((state.theta + state.phi + np.pi) % (2 * np.pi) - np.pi)
    order = np.argsort(ang)
    a = ang[order]
    bl = _finite(clearance.backlash[order])
    ax.plot(a, bl * 1e3, "k.-", ms=3, lw=0.8, label="circumferential backlash")
    if not np.isfinite(bl).any():
        ax.text(0.5, 0.5, "backlash not defined on any tooth: no tooth reaches the circular spline's tip circle",
                ha="center", va="center", fontsize=8, transform=ax.transAxes)
    ax.set_ylabel("backlash, µm")
    ax.set_yscale("symlog", linthresh=1.0)
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    ax2.plot(a, _finite(clearance.left[order]) * 1e3, ".-", ms=2, lw=0.6, label="left flank gap")
    ax2.plot(a, _finite(clearance.right[order]) * 1e3, ".-", ms=2, lw=0.6, label="right flank gap")
    ax2.set_yscale("symlog", linthresh=0.1)
    ax2.set_ylabel("normal gap, µm")
    ax2.set_xlabel("tooth position (angle from the x axis at θ = 0), deg")
    e = clearance.engaged[order]
    for axis in (ax, ax2):
        axis.fill_between(a, 0, 1, where=e, color="tab:green", alpha=0.12, transform=axis.get_xaxis_transform(),
                          label="in mesh")
    ax2.legend(fontsize=8, ncol=3)
    ax2.grid(alpha=0.3)
    ax.set_title("Clearance and backlash of every tooth around the ring, θ = 0 (no value: out of the toothed ring)",
                 fontsize=10)
    return fig


def _clearance_vs_theta(result: CheckResult) -> Figure:
    fig = Figure(figsize=(11.0, 7.0), layout="constrained")
    ax, ax2 = fig.subplots(2, 1, sharex=True, gridspec_kw={"height_ratios": [3, 2]})
    th = np.degrees(result.thetas)
    parts = _finite([a.part_minima for a in result.angles]) * 1e3
    for k, name in enumerate(("left flank", "right flank", "tip land", "root land")):
        ax.plot(th, parts[:, k], ".-", lw=0.8, label=f"{name}")
    ax.plot(th, _finite([a.min_clearance for a in result.angles]) * 1e3, "k-", lw=1.5, label="smallest")
    ax.axhline(-result.tolerance * 1e3, color="tab:red", ls="--", lw=0.8, label="interference tolerance")
    ax.set_yscale("symlog", linthresh=0.01)
    ax.set_ylabel("smallest signed clearance\nover all teeth, µm")
    ax.set_title(f"Minimum clearance against θ ({len(th)} angles; negative is penetration)", fontsize=10)
    ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0))     # beside the data, never on it
    ax.margins(x=0.03, y=0.1)                                               # no marker cut at an edge
    ax.grid(alpha=0.3)
    ax2.plot(th, _finite([a.depth_2d for a in result.angles]) * 1e3, ".-", label="2D polygon overlap")
    if result.with_3d:
        ax2.plot(th, _finite([np.nan if a.depth_3d is None else a.depth_3d for a in result.angles]) * 1e3, "x--",
                 label="3D manifold3d intersection")
    ax2.axhline(result.tolerance * 1e3, color="tab:red", ls="--", lw=0.8, label="interference tolerance")
    ax2.axhline(2 * result.sag * 1e3, color="0.5", ls=":", lw=0.8, label="chord-error bound of contact slivers")
    ax2.set_yscale("symlog", linthresh=0.01)
    ax2.set_ylabel("deepest overlap, µm")
    ax2.set_xlabel("wave-generator angle θ over one mesh period, deg")
    ax2.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    ax2.margins(x=0.03, y=0.1)
    ax2.grid(alpha=0.3)
    return fig


def _coning_sections(result: CheckResult) -> Figure:
    """The check across the face: a map of the smallest clearance over z and θ, the relief and the
    deepest penetration per section, and the teeth in mesh per section."""
    fig = Figure(figsize=(11.0, 8.0), layout="constrained")
    top, bottom = fig.subfigures(2, 1, height_ratios=[3, 2])
    ax = top.subplots()
    secs = result.sections
    if not secs:
        ax.text(0.5, 0.5, "no sections were checked", ha="center", va="center", transform=ax.transAxes)
        ax.set_axis_off()
        bottom.subplots().set_axis_off()
        return fig
    z = np.array([s.z for s in secs])
    th = np.degrees(result.thetas)
    C = np.array([s.clearance_by_angle for s in secs]) * 1e3                 # (sections, angles), µm
    lim = max(1.0, float(np.nanmax(np.abs(C[np.isfinite(C)]), initial=1.0)))
    from matplotlib.colors import SymLogNorm
    mesh = ax.pcolormesh(th, z, C, shading="nearest", cmap="RdBu", norm=SymLogNorm(0.1, vmin=-lim, vmax=lim))
    top.colorbar(mesh, ax=ax, label="smallest clearance over all teeth, µm (negative: penetration)")
    for s in secs:
        if s.design_section:
            ax.axhline(s.z, color="k", ls="--", lw=0.8)
            ax.text(th[0], s.z, " design section", va="bottom", fontsize=8)
    ax.set_xlabel("wave-generator angle θ over one mesh period, deg")
    ax.set_ylabel("z from the open end, mm")
    ax.set_title(f"Clearance across the face (coning {result.coning}; {len(secs)} sections, each at its own "
                 "deformation)", fontsize=10)
    ax.invert_yaxis()                     # the open end on top, as the cup is usually drawn
    a1, a2 = bottom.subplots(1, 2)
    a1.plot(z, [s.max_penetration * 1e3 for s in secs], "o-", color="tab:red", label="deepest penetration")
    relief = [np.nan if s.relief_depth is None else s.relief_depth * 1e3 for s in secs]
    if np.isfinite(relief).any():
        a1.plot(z, relief, "s-", color="tab:blue", label="relief depth of the flexspline tooth")
    a1.axhline(result.tolerance * 1e3, color="tab:red", ls=":", lw=0.8, label="interference tolerance")
    a1.set_xlabel("z from the open end, mm")
    a1.set_ylabel("µm")
    a1.legend(fontsize=8)
    a1.grid(alpha=0.3)
    e = np.array([s.engaged_by_angle for s in secs])
    a2.plot(z, e[:, 0], "o-", label="at θ = 0")
    a2.fill_between(z, e.min(axis=1), e.max(axis=1), alpha=0.25, label="over the period")
    a2.set_xlabel("z from the open end, mm")
    a2.set_ylabel("teeth in mesh")
    a2.legend(fontsize=8)
    a2.grid(alpha=0.3)
    return fig


#: savefig's padding around the tight bounding box, inches (its default for bbox_inches="tight")
_PAD_INCHES = 0.1
_DPI = 150


def save_formats(fig: Figure, out_dir: Path, stem: str, formats) -> list[Path]:
    """Lay ``fig`` out once and write ``out_dir/stem.<fmt>`` for each format from that layout."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    renderer = FigureCanvasAgg(fig).get_renderer()
    fig.draw_without_rendering()                 # runs the layout engine: the one layout pass
    bbox = fig.get_tightbbox(renderer).padded(_PAD_INCHES)
    # keep that layout for every format's render: no engine at all ('none' leaves a placeholder, for which
    # savefig would draw a dry run first); None obeys the rc settings, pinned off here
    with rc_context({"figure.autolayout": False, "figure.constrained_layout.use": False}):
        fig.set_layout_engine(None)
    return [atomic_write(out_dir / f"{stem}.{fmt}",
                         lambda tmp, fmt=fmt: fig.savefig(tmp, format=fmt, dpi=_DPI, bbox_inches=bbox))
            for fmt in formats]
