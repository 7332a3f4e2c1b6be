"""Issue 13: figures laid out once and drawn once per chosen format, shared intermediates, the draft profile."""

from __future__ import annotations

import subprocess
import sys
import tomllib

import pytest
from matplotlib.figure import Figure

import hdgear.report.figures as F
from hdgear.analysis.check import run_check
from hdgear.design import default_design
from hdgear.errors import DesignError
from hdgear.pipeline import DRAFT_ANGLES, DRAFT_STL_LINEAR, draft_design
from hdgear.solution import solve
from conftest import COARSE



@pytest.fixture(scope="module")
def coarse():
    sol = solve(default_design().with_changes(**COARSE))
    return sol, run_check(sol, angles=2, with_3d=False)


def test_each_figure_is_laid_out_once_and_drawn_once_per_format(coarse, tmp_path, monkeypatch):
    sol, result = coarse
    draws = []
    real = Figure.draw
    monkeypatch.setattr(Figure, "draw", lambda self, *a, **k: (draws.append(self), real(self, *a, **k))[1])
    files = F.write_figures(sol, result, tmp_path, formats=("svg", "pdf"))
    assert sorted(p.name for p in files) == sorted(f"{s}.{e}" for s in F.FIGURES for e in ("svg", "pdf"))
    # one layout pass and one render per format for each figure (savefig's "tight" would draw each file twice)
    assert len(draws) == len(F.FIGURES) * (1 + 2)
    assert len({id(f) for f in draws}) == len(F.FIGURES)
    for p in files:
        assert p.stat().st_size > 5_000, p.name
    assert (tmp_path / "fig04_conjugate_domain.pdf").read_bytes().startswith(b"%PDF")


def test_the_format_list_is_the_design_s_and_empty_means_none(coarse, tmp_path):
    sol, result = coarse
    only_svg = solve(sol.design.with_changes(export={"figures": ["svg"]}))
    files = F.write_figures(only_svg, result, tmp_path / "svg")
    assert {p.suffix for p in files} == {".svg"} and len(files) == len(F.FIGURES)
    none = solve(sol.design.with_changes(export={"figures": []}))
    assert F.write_figures(none, result, tmp_path / "none") == []
    assert not (tmp_path / "none").exists()


@pytest.mark.parametrize("value, why", [("png", "must be a list"), (["png", "jpg"], "must be one of"),
                                        (["svg", "svg"], "twice"), ([1], "must be one of")])
def test_bad_figure_formats_are_refused_naming_the_key(value, why):
    with pytest.raises(DesignError) as err:
        default_design().with_changes(export={"figures": value})
    assert err.value.parameter == "export.figures" and why in str(err.value)


def test_the_resolved_design_round_trips_the_formats():
    d = default_design().with_changes(export={"figures": ["pdf", "png"]})
    again = type(d).from_dict(tomllib.loads(d.to_toml(resolved=True)))
    assert again.export.figures == ("pdf", "png")
    empty = default_design().with_changes(export={"figures": []})
    assert type(d).from_dict(tomllib.loads(empty.to_toml())).export.figures == ()


def test_fig6_variants_are_solved_once_for_the_figure_and_the_report(coarse, monkeypatch):
    sol = solve(coarse[0].design)
    calls = []
    real = F.solve
    monkeypatch.setattr(F, "solve", lambda d: (calls.append(d), real(d))[1])
    first = F.smaller_radii_variants(sol)
    again = F.smaller_radii_variants(sol)
    assert len(calls) == 2                      # ρa − 0.05 and ρf − 0.05, once each
    assert [v[1] for v in again] == [v[1] for v in first] and again[1][1] is first[1][1]
    from hdgear.report.report import report_data
    report_data(sol, run_check(sol, angles=1, with_3d=False))
    assert len(calls) == 2


def test_the_figures_use_the_check_s_own_state_at_theta_zero(coarse, tmp_path, monkeypatch):
    sol, result = coarse
    assert result.assembly is not None and result.state_at_zero.theta == 0.0

    def no_new_assembly(*a, **k):
        raise AssertionError("the figures built an assembly the check already holds")
    monkeypatch.setattr(F, "Assembly", no_new_assembly)
    assert F.write_figures(sol, result, tmp_path, formats=("png",))


def test_the_circular_spline_outline_is_computed_once_per_density(coarse):
    sol = solve(coarse[0].design)
    assert sol.circular_spline_outline() is sol.circular_spline_outline()
    assert sol.circular_spline_outline(200.0) is not sol.circular_spline_outline()


def test_draft_design_settings():
    d = draft_design(default_design())
    assert d.check.angles == DRAFT_ANGLES and d.export.figures == ()
    assert d.export.stl_linear == DRAFT_STL_LINEAR and d.export.stl_angular_deg == 20.0
    # what is already coarser than the draft stays as the user set it
    coarse = default_design().with_changes(check={"angles": 4}, export={"stl_linear": 0.05})
    assert draft_design(coarse).check.angles == 4 and draft_design(coarse).export.stl_linear == 0.05
    assert d.derived == default_design().derived and d.export.spline_tol == default_design().export.spline_tol


def test_draft_build_from_the_command_line(tmp_path):
    path = default_design().with_changes(**COARSE).save(tmp_path / "coarse.toml")
    out = tmp_path / "out"
    r = subprocess.run([sys.executable, "-m", "hdgear", "build", str(path), "-o", str(out), "-q", "--draft",
                        "--no-3d"], capture_output=True, text=True, cwd=tmp_path)
    assert r.returncode == 0, r.stderr[-2000:]
    assert "draft" in r.stderr.splitlines()[0] and "figures" not in r.stderr
    names = {p.name for p in out.iterdir()}
    assert not {n for n in names if n.endswith((".png", ".svg", ".pdf"))}
    assert {"flexspline.step", "circular_spline.stl", "wave_generator.dxf", "report.md", "profiles.csv"} <= names
    resolved = tomllib.loads((out / "design.toml").read_text())
    assert resolved["check"]["angles"] == DRAFT_ANGLES and resolved["export"]["figures"] == []
    assert "No figures were drawn" in (out / "report.md").read_text()
    assert "over 8 angles" in r.stdout


def test_the_report_describes_an_involute_tooth_on_a_cam_as_what_it_is(tmp_path):
    """The report's first line names the tooth form and wave generator; Fig. 6's variants (the double
    arc's radii made smaller) are not offered for a tooth that has no arcs; the HTML calls the cam a cam."""
    from hdgear.report.report import write_report
    d = default_design().with_changes(name="inv", gear={"module": 0.5, "z_flex": 80, "z_circ": 82},
                                      tooth={"profile": "involute"}, flexspline={"d": 0.5},
                                      wave={"w0_coef": 1.0, "shape": "cam"})
    sol = solve(d)
    assert [v[1] for v in F.smaller_radii_variants(sol)] == [sol]
    write_report(sol, run_check(sol, angles=1, with_3d=False), tmp_path)
    first = (tmp_path / "report.md").read_text().splitlines()[2]
    assert "involute tooth (pressure_angle_deg = 20" in first and "wave generator cam" in first
    assert "ρa" not in first
    assert "cam bore diameter" in (tmp_path / "report.html").read_text()
    assert "not solvable" not in (tmp_path / "report.md").read_text()
