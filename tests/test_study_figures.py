"""A study's figures from its rows: maps on a grid (Fig. 6), the feasibility map, the scatter matrix, the
Pareto front; refused and failed designs drawn as such, never dropped."""

from __future__ import annotations

import tomllib

from hdgear.study.figures import grid_of, study_figures
from hdgear.study.spec import Objective, study_from_dict

STUDY = """
[parameters]
"tooth.rho_a" = { range = [0.5, 0.6], steps = 3 }
"tooth.rho_f" = { range = [0.54, 0.64], steps = 3 }
[evaluate]
metrics = ["profile_gap_23_mm", "max_penetration_mm", "interference"]
"""


def _rows():
    rows = []
    for i, a in enumerate((0.5, 0.55, 0.6)):
        for j, f in enumerate((0.54, 0.59, 0.64)):
            status = "refused" if (i, j) == (0, 0) else ("interference" if j == 0 else "ok")
            rows.append({"key": f"k{i}{j}", "tooth.rho_a": a, "tooth.rho_f": f, "status": status,
                         "profile_gap_23_mm": None if status == "refused" else 0.03 - 0.02 * (i + j) / 4,
                         "max_penetration_mm": None if status == "refused" else 0.004 - 0.002 * j,
                         "interference": status == "interference", "trial": 3 * i + j})
    return rows


def test_every_figure_of_a_grid_study(tmp_path):
    st = study_from_dict(tomllib.loads(STUDY))
    rows = _rows()
    assert grid_of(rows, "tooth.rho_a", "tooth.rho_f") == ([0.5, 0.55, 0.6], [0.54, 0.59, 0.64])
    assert grid_of(rows[:-1], "tooth.rho_a", "tooth.rho_f") is None          # a hole: not a grid
    paths = study_figures(st, rows, tmp_path / "figures")
    names = sorted(p.name for p in paths)
    assert names == ["feasibility_map.png", "map_max_penetration_mm.png", "map_profile_gap_23_mm.png",
                     "scatter_matrix.png"]
    assert all(p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and p.stat().st_size > 5000 for p in paths)


def test_a_random_study_gets_no_map_but_the_rest(tmp_path):
    st = study_from_dict(tomllib.loads(STUDY.replace("steps = 3", "steps = 2")))
    rows = _rows()
    rows[1]["tooth.rho_f"] = 0.6                       # scattered: not a grid
    names = sorted(p.name for p in study_figures(st, rows, tmp_path))
    assert names == ["feasibility_map.png", "scatter_matrix.png"]


def test_the_pareto_figure(tmp_path):
    from hdgear.study.figures import _save, pareto_figure
    rows = [r for r in _rows() if r["status"] != "refused"]
    objs = [Objective("profile_gap_23_mm", "minimize"), Objective("max_penetration_mm", "minimize")]
    front = rows[:2]
    p = _save(pareto_figure(rows, objs, front, {r["key"] for r in rows}), tmp_path / "pareto.png")
    assert p.stat().st_size > 5000
    p1 = _save(pareto_figure(rows, objs[:1], front[:1], {r["key"] for r in rows[:4]}), tmp_path / "single.png")
    assert p1.stat().st_size > 5000


def test_a_small_maps_values_are_readable():
    """On a grid small enough for its values to be written in the cells, no contour label sits on
    them, and the base design's star does not hide its own cell's value."""
    from hdgear.study.figures import map_figure
    rows = _rows()
    fig = map_figure(rows, "tooth.rho_a", "tooth.rho_f", "profile_gap_23_mm", mark=(0.6, 0.64))
    ax = fig.axes[0]
    texts = [t for t in ax.texts if t.get_text() and "not evaluated" not in t.get_text()]
    assert len(texts) == 8                                  # the 8 evaluated cells, no contour labels
    star = (0.6, 0.64)
    under = [t for t in texts if abs(t.get_position()[0] - star[0]) < 1e-9]
    assert under and all(abs(t.get_position()[1] - star[1]) > 0.01 for t in under if
                         abs(t.get_position()[1] - star[1]) < 0.03)


def test_the_feasibility_legend_stays_off_the_designs():
    from hdgear.study.figures import feasibility_map
    fig = feasibility_map(_rows(), "tooth.rho_a", "tooth.rho_f", tolerance_mm=0.003, mark=(0.55, 0.59))
    fig.canvas.draw()
    ax = fig.axes[0]
    legend = ax.get_legend().get_window_extent()
    assert legend.y1 <= ax.get_window_extent().y0 + 1, "the legend overlaps the plot"
