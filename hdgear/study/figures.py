"""Figures of a study: metric maps over a two-parameter grid (the paper's Fig. 6 automated), a
scatter matrix of parameters against metrics, the feasibility map (where interference starts)
and the Pareto front of an optimisation. PNG, each written atomically.

Plotting belongs to :mod:`hdgear.report`, the one package that loads matplotlib; these figures
draw on the bare ``Figure`` (Agg) it uses, so pyplot and the global backend are left alone.
"""

from __future__ import annotations

import math
from pathlib import Path

from ..fileio import atomic_write
from .spec import METRICS, Study

__all__ = ["study_figures", "map_figure", "scatter_matrix", "feasibility_map", "pareto_figure", "grid_of"]

_STATUS_STYLE = {
    "ok": dict(color="tab:green", marker="o"),
    "interference": dict(color="tab:red", marker="o"),
    "refused": dict(color="0.55", marker="x"),
    "solver failed": dict(color="tab:purple", marker="s"),
    "kernel failed": dict(color="tab:brown", marker="s"),
    "failed": dict(color="black", marker="D"),
    "error": dict(color="black", marker="*"),
}


def _figure(**kw):
    from ..report.figures import Figure          # matplotlib stays inside hdgear.report
    return Figure(**kw)


def _save(fig, path: Path) -> Path:
    path = Path(path)
    atomic_write(path, lambda tmp: fig.savefig(tmp, format="png", dpi=130))
    return path


def _label(metric: str) -> tuple[str, float]:
    """Axis label and scale: lengths in mm are shown in µm (they are µm-sized)."""
    if metric in METRICS:
        _, unit, meaning, _ = METRICS[metric]
        if unit == "mm":
            return f"{meaning} (µm)", 1e3
        return f"{meaning}" + (f" ({unit})" if unit else ""), 1.0
    return metric, 1.0


def _num(v):
    if v is None or isinstance(v, str):
        return None
    v = float(v)
    return v if math.isfinite(v) else None


def grid_of(rows: list[dict], x: str, y: str):
    """(xs, ys) when the rows' (x, y) pairs form a full grid with nothing else varying, else None."""
    xs = sorted({r.get(x) for r in rows if _num(r.get(x)) is not None})
    ys = sorted({r.get(y) for r in rows if _num(r.get(y)) is not None})
    if len(xs) < 2 or len(ys) < 2:
        return None
    pairs = {(r.get(x), r.get(y)) for r in rows}
    if len(pairs) != len(rows) or pairs != {(a, b) for a in xs for b in ys}:
        return None
    return xs, ys


def map_figure(rows: list[dict], x: str, y: str, metric: str, mark: tuple[float, float] | None = None,
               title: str | None = None):
    """``metric`` over the (x, y) grid as a coloured map with contours; refused or failed cells crossed."""
    import numpy as np
    xs, ys = grid_of(rows, x, y)
    label, scale = _label(metric)
    Z = np.full((len(ys), len(xs)), np.nan)
    bad = []
    for r in rows:
        i, j = ys.index(r[y]), xs.index(r[x])
        v = _num(r.get(metric)) if r.get("status") in ("ok", "interference") else None
        if v is None:
            bad.append((r[x], r[y], r.get("status")))
        else:
            Z[i, j] = v * scale
    fig = _figure(figsize=(6.4, 5.0))
    ax = fig.subplots()
    mesh = ax.pcolormesh(xs, ys, np.ma.masked_invalid(Z), shading="nearest", cmap="viridis")
    fig.colorbar(mesh, ax=ax, label=label)
    cell_labels = len(xs) * len(ys) <= 64          # a small grid gets its values written in the cells
    if np.isfinite(Z).sum() >= 4 and len(xs) >= 2 and len(ys) >= 2 and np.nanmax(Z) > np.nanmin(Z):
        cs = ax.contour(xs, ys, Z, levels=8, colors="white", linewidths=0.7)
        if not cell_labels:                         # else the contour labels would sit on the cells'
            ax.clabel(cs, fontsize=7, fmt="%.3g")
    for bx, by, status in bad:
        ax.plot(bx, by, "x", color="0.3", ms=9)
    dy = (ys[1] - ys[0]) if len(ys) > 1 else 1.0
    for (j, i) in ((j, i) for i in range(len(ys)) for j in range(len(xs))):
        if np.isfinite(Z[i, j]) and cell_labels:
            under_mark = mark is not None and np.isclose(mark[0], xs[j]) and np.isclose(mark[1], ys[i])
            ax.text(xs[j], ys[i] - (0.28 * dy if under_mark else 0.0), f"{Z[i, j]:.3g}", ha="center",
                    va="center", fontsize=6.5, color="white")   # below the base design's star, not under it
    if mark is not None:
        ax.plot(*mark, marker="*", color="tab:red", ms=14, mec="white", label="base design")
        ax.legend(fontsize=8, loc="upper right")
    ax.set_xlabel(_axis(x))
    ax.set_ylabel(_axis(y))
    ax.set_title(title or label, fontsize=10)
    if bad:
        ax.text(0.01, 0.01, "× not evaluated (refused or failed)", transform=ax.transAxes, fontsize=7)
    fig.tight_layout()
    return fig


def _axis(key: str) -> str:
    from ..design import schema
    section, _, name = key.partition(".")
    for s, _, flds in schema():
        if s == section:
            for f in flds:
                if f.name == name:
                    unit = f.metadata.get("unit")
                    return f"{key}" + (f", {unit}" if unit else "")
    return key


def scatter_matrix(rows: list[dict], params: list[str], metrics: list[str]):
    """One panel per (metric, parameter): every design, coloured by status."""
    params, metrics = params[:6], metrics[:8]
    fig = _figure(figsize=(2.4 * len(params) + 1.0, 1.9 * len(metrics) + 0.8))
    axes = fig.subplots(len(metrics), len(params), squeeze=False, sharex="col")
    for i, m in enumerate(metrics):
        label, scale = _label(m)
        for j, p in enumerate(params):
            ax = axes[i][j]
            for status, style in _STATUS_STYLE.items():
                pts = [(r.get(p), _num(r.get(m))) for r in rows if r.get("status") == status]
                pts = [(a, b * scale) for a, b in pts if _num(a) is not None and b is not None]
                if pts:
                    ax.scatter(*zip(*pts), s=9, alpha=0.7, lw=0.3, label=status, **style)
            ax.tick_params(labelsize=6.5)
            if i == len(metrics) - 1:
                ax.set_xlabel(_axis(p), fontsize=7)
            if j == 0:
                ax.set_ylabel("\n".join(_wrap(label, 28)), fontsize=7)
    handles, labels = [], []
    for ax in (a for row in axes for a in row):
        for h, l in zip(*ax.get_legend_handles_labels()):
            if l not in labels:
                handles.append(h)
                labels.append(l)
    fig.suptitle("parameters against metrics", fontsize=9, y=0.995)
    top = 1.0 - 0.75 / fig.get_figheight()
    if handles:
        fig.legend(handles, labels, loc="upper center", bbox_to_anchor=(0.5, top + 0.35 / fig.get_figheight()),
                   ncol=len(labels), fontsize=7, frameon=False)
    fig.tight_layout(rect=(0, 0, 1, top))
    return fig


def _wrap(text: str, width: int) -> list[str]:
    import textwrap
    return textwrap.wrap(text, width) or [text]


def feasibility_map(rows: list[dict], x: str, y: str, tolerance_mm: float | None = None,
                    mark: tuple[float, float] | None = None):
    """Every design's status over (x, y); on a grid, the line where the penetration reaches the
    interference tolerance (where interference starts)."""
    import numpy as np
    fig = _figure(figsize=(6.4, 5.0))
    ax = fig.subplots()
    for status, style in _STATUS_STYLE.items():
        pts = [(r.get(x), r.get(y)) for r in rows if r.get("status") == status
               and _num(r.get(x)) is not None and _num(r.get(y)) is not None]
        if pts:
            ax.scatter(*zip(*pts), s=22 if len(rows) < 400 else 8, label=f"{status} ({len(pts)})", alpha=0.8,
                       **style)
    g = grid_of(rows, x, y)
    if g is not None and tolerance_mm is not None and any(_num(r.get("max_penetration_mm")) is not None for r in rows):
        xs, ys = g
        P = np.full((len(ys), len(xs)), np.nan)
        for r in rows:
            v = _num(r.get("max_penetration_mm"))
            if v is not None:
                P[ys.index(r[y]), xs.index(r[x])] = v
        if np.isfinite(P).all() and np.nanmin(P) < tolerance_mm < np.nanmax(P):
            cs = ax.contour(xs, ys, P, levels=[tolerance_mm], colors="tab:red", linewidths=1.5)
            ax.clabel(cs, fmt={tolerance_mm: f"penetration {tolerance_mm * 1e3:g} µm"}, fontsize=7)
    if mark is not None:
        ax.plot(*mark, marker="*", color="gold", ms=14, mec="black", label="base design", ls="none")
    ax.set_xlabel(_axis(x))
    ax.set_ylabel(_axis(y))
    ax.margins(0.06)
    ax.set_title("feasibility: where interference starts", fontsize=10)
    # below the axes: inside, a legend hides designs wherever it goes on a dense sample
    ax.legend(fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.13), ncol=3, frameon=False)
    fig.tight_layout()
    return fig


def pareto_figure(rows: list[dict], objectives, front: list[dict], feasible: set[str]):
    """Objectives of every evaluated design, the feasible ones and the Pareto front."""
    labels = [_label(o.metric) for o in objectives]

    def val(r, k):
        v = _num(r.get(objectives[k].metric))
        return None if v is None else v * labels[k][1]

    fig = _figure(figsize=(6.4, 5.0))
    ax = fig.subplots()
    if len(objectives) == 1:
        done = [r for r in rows if val(r, 0) is not None and r.get("trial") is not None]
        done.sort(key=lambda r: r["trial"])
        xs = [r["trial"] for r in done]
        ys = [val(r, 0) for r in done]
        ok = [r["key"] in feasible for r in done]
        ax.scatter([a for a, f in zip(xs, ok) if f], [b for b, f in zip(ys, ok) if f], s=14, label="feasible")
        ax.scatter([a for a, f in zip(xs, ok) if not f], [b for b, f in zip(ys, ok) if not f], s=14, marker="x",
                   color="0.6", label="infeasible")
        best, run = None, []
        for r, f in zip(done, ok):
            v = val(r, 0)
            if f and (best is None or objectives[0].sign * v < objectives[0].sign * best):
                best = v
            run.append(best)
        ax.step(xs, [b if b is not None else math.nan for b in run], where="post", color="tab:red", label="best so far")
        ax.set_xlabel("trial")
        ax.set_ylabel(labels[0][0])
    else:
        pts = [(val(r, 0), val(r, 1), r["key"] in feasible) for r in rows]
        pts = [p for p in pts if p[0] is not None and p[1] is not None]
        ax.scatter([p[0] for p in pts if p[2]], [p[1] for p in pts if p[2]], s=14, color="tab:blue",
                   label="feasible")
        ax.scatter([p[0] for p in pts if not p[2]], [p[1] for p in pts if not p[2]], s=14, marker="x",
                   color="0.6", label="infeasible")
        fr = sorted((val(r, 0), val(r, 1)) for r in front)
        if fr:
            ax.plot(*zip(*fr), "-o", color="tab:red", ms=5, label=f"Pareto front ({len(fr)})")
        ax.set_xlabel(labels[0][0] + f" — {objectives[0].goal}")
        ax.set_ylabel(labels[1][0] + f" — {objectives[1].goal}")
        if len(objectives) > 2:
            ax.set_title(f"first two of {len(objectives)} objectives", fontsize=9)
    ax.legend(fontsize=8)
    fig.tight_layout()
    return fig


def study_figures(study: Study, rows: list[dict], folder: Path) -> list[Path]:
    """Every figure that fits the study's rows; returns the paths written."""
    folder = Path(folder)
    written: list[Path] = []
    axes = study.map_axes()
    numeric_metrics = [m for m in study.metric_columns if METRICS[m][0] in ("float", "int")]
    base = study.base
    mark = None
    if len(axes) == 2:
        try:
            mark = tuple(float(getattr(getattr(base, k.split(".")[0]), k.split(".")[1])) for k in axes)
        except (TypeError, ValueError, AttributeError):
            mark = None
    if len(axes) == 2 and grid_of(rows, *axes) is not None:
        maps = study.maps if study.maps is not None else numeric_metrics
        for m in maps:
            if any(_num(r.get(m)) is not None for r in rows):
                written.append(_save(map_figure(rows, axes[0], axes[1], m, mark), folder / f"map_{m}.png"))
    if len(axes) == 2:
        written.append(_save(feasibility_map(rows, axes[0], axes[1], base.check.interference_tol, mark),
                             folder / "feasibility_map.png"))
    params = [k for k, kind in study.input_kinds().items() if kind != "str"
              and len({r.get(k) for r in rows if r.get(k) is not None}) > 1]
    if params and numeric_metrics:
        written.append(_save(scatter_matrix(rows, params, numeric_metrics), folder / "scatter_matrix.png"))
    return written
