"""Every report and figure quantity is a number or "not defined" with its reason, on any design that solves.

Issue 14: `hdgear build` crashed on about one design in seven that `hdgear check` passes. The gap
between profiles 2 and 3 (the paper's Fig. 6) came out NaN where the two profiles share no radius
("Out of range float values are not JSON compliant: nan"), and raised StopIteration where curve 2 or
3 does not exist. Both are legitimate outcomes of a design, so the gap is None in report.json with a
``*_note`` saying why, "not defined: …" in report.md and on the figure. The same holds for regions I
and II, the per-tooth values (backlash of a tooth outside the toothed ring, the tip clearance of a
tooth not under a root) and every other quantity the report and figures compute.
"""

from __future__ import annotations

import csv
import io
import json
import math
import random
import re

import numpy as np
import pytest

from hdgear.analysis.check import run_check
from hdgear.design import default_design
from hdgear.errors import HdgearError
from hdgear.report import figures as F
from hdgear.report.report import _csv, _markdown, report_data, write_report
from hdgear.solution import solve
from random_designs import random_design

#: issue 14's failing design: profiles 2 and 3 share no radius (the gap was NaN)
NO_SHARED_RADIUS = dict(gear=dict(module=1.0709, z_flex=260, z_circ=262),
                        tooth=dict(ha_coef=0.796, hf_coef=0.947, rho_a=1.9463, rho_f=2.056, delta_deg=9.76,
                                   k=1.59),
                        flexspline=dict(d=1.2164), wave=dict(w0_coef=0.846))
#: only curves 3 and 4 exist: no root of eq. (12) anywhere on the convex arc (StopIteration)
CONCAVE_ONLY = dict(gear=dict(module=1.3149, z_flex=52, z_circ=56),
                    tooth=dict(ha_coef=0.5339, hf_coef=1.1155, rho_a=3.052, rho_f=4.2336, delta_deg=1.7606,
                               k=1.6704),
                    flexspline=dict(d=0.5003), wave=dict(w0_coef=1.7935))
#: only curves 1 and 2 exist: none on the concave arc
CONVEX_ONLY = dict(gear=dict(module=0.7372, z_flex=294, z_circ=300),
                   tooth=dict(ha_coef=0.8284, hf_coef=0.7203, rho_a=0.9777, rho_f=1.6839, delta_deg=3.3859,
                              k=2.3651),
                   flexspline=dict(d=1.8071), wave=dict(w0_coef=2.2069))

CASES = {"no_shared_radius": NO_SHARED_RADIUS, "concave_only": CONCAVE_ONLY, "convex_only": CONVEX_ONLY}


def _design(name, values):
    return default_design().with_changes(name=name, **values)


@pytest.fixture(scope="module", params=list(CASES))
def case(request):
    sol = solve(_design(request.param, CASES[request.param]))
    return request.param, sol, run_check(sol, angles=1, with_3d=False)


def _finite_or_none(obj, path="") -> list[str]:
    """Paths of every float in a JSON-like tree that is NaN or infinite."""
    bad = []
    if isinstance(obj, float):
        if not math.isfinite(obj):
            bad.append(path)
    elif isinstance(obj, dict):
        for k, v in obj.items():
            bad += _finite_or_none(v, f"{path}.{k}")
    elif isinstance(obj, (list, tuple)):
        for k, v in enumerate(obj):
            bad += _finite_or_none(v, f"{path}[{k}]")
    return bad


def test_the_cases_are_what_they_claim():
    curves = {name: solve(_design(name, v)).domain.curves for name, v in CASES.items()}
    assert curves == {"no_shared_radius": (1, 2, 3, 4), "concave_only": (3, 4), "convex_only": (1, 2)}


def test_a_missing_curve_is_a_clear_absence_not_stopiteration():
    dom = solve(_design("c", CONCAVE_ONLY)).domain
    assert dom.get(2) is None and dom.get(3) is not None
    with pytest.raises(KeyError, match="curve 2 does not exist"):
        dom.branch(2)
    assert dom.region_notes == {} or all(v.startswith("not defined: ") for v in dom.region_notes.values())


def test_gap_is_none_with_a_reason(case):
    name, sol, _ = case
    gap = F.profile_gap_23(sol)
    assert gap.value is None and gap.note.startswith("not defined: ")
    want = {"no_shared_radius": "share no radius", "concave_only": "curve 2 does not exist",
            "convex_only": "curve 3 does not exist"}[name]
    assert want in gap.note


def test_report_json_md_csv_hold_no_nan_and_say_why(case):
    name, sol, result = case
    data = report_data(sol, result)
    assert not _finite_or_none(data), _finite_or_none(data)[:5]
    json.dumps(data, allow_nan=False)
    con = data["conjugate"]
    assert con["profile_gap_2_3_mm"] is None and con["profile_gap_2_3_note"].startswith("not defined")
    for v in data["smaller_arc_radii"]:
        assert (v["profile_gap_2_3_mm"] is None) == (v["profile_gap_2_3_note"] is not None)
    for k, rng in con["regions_deg"].items():
        assert (rng is None) == (k in con["regions_note"])
    md = _markdown(sol, result, data, [])
    assert "nan" not in md.lower().replace("nanometre", "")
    assert "not defined: " in md
    rows = list(csv.reader(io.StringIO(_csv(result))))
    assert rows[0][-1] == "note" and len(rows) == sol.design.gear.z_flex + 1
    for r in rows[1:]:
        blanks = [h for h, v in zip(rows[0][2:8], r[2:8]) if v == ""]
        assert bool(blanks) == bool(r[-1]), r          # a blank value always has its reason
        assert "nan" not in ",".join(r).lower()


def test_figures_render_with_their_notes(case, tmp_path):
    name, sol, result = case
    for drawer in (F._conjugate_domain, F._smaller_radii):
        fig = drawer(sol)
        texts = [t.get_text() for ax in fig.axes for t in ax.texts] + [ax.get_title() for ax in fig.axes]
        if drawer is F._smaller_radii:
            assert any("not defined" in t for t in texts)
        F.save_formats(fig, tmp_path, f"{name}_{drawer.__name__}", ("png",))
    assert (tmp_path / f"{name}__smaller_radii.png").stat().st_size > 10_000


@pytest.mark.full    # every figure at full size: test_analysis_report draws them for the paper's design
def test_whole_report_and_every_figure_on_issue14_design(tmp_path):
    sol = solve(_design("issue14a", NO_SHARED_RADIUS))
    result = run_check(sol, angles=2, with_3d=False)
    figs = F.write_figures(sol, result, tmp_path)
    files = write_report(sol, result, tmp_path, figures=figs)
    assert len(figs) == 2 * len(F.FIGURES)
    data = json.loads((tmp_path / "report.json").read_text())
    assert data["conjugate"]["profile_gap_2_3_mm"] is None
    assert "share no radius" in (tmp_path / "report.md").read_text()
    assert all(p.stat().st_size > 0 for p in files)


def test_the_paper_design_keeps_its_numbers(solution):
    gap = F.profile_gap_23(solution)
    assert gap.defined and 0.0 < gap.value < 0.05 and gap.note is None
    assert solution.domain.region_notes == {}


# ---------------------------------------------------------------------------- random designs
def _every_quantity(seed: int, figures: bool):
    try:
        sol = solve(random_design(random.Random(seed)))
    except HdgearError:
        pytest.skip("refused: the design's own error")
    result = run_check(sol, angles=1, with_3d=False)
    data = report_data(sol, result)
    assert not _finite_or_none(data), _finite_or_none(data)[:5]
    json.dumps(data, allow_nan=False)
    _markdown(sol, result, data, [])
    _csv(result)
    if figures:
        from hdgear.analysis.assembly import Assembly
        from hdgear.analysis.clearance import ClearanceEngine
        asm = Assembly(sol)
        st = asm.state(0.0)
        cl = ClearanceEngine(asm, sol.design.check.mesh_gap).evaluate(st)
        for fig in (F._conjugate_domain(sol), F._smaller_radii(sol), F._assembly_closeups(asm, st, cl),
                    F._backlash(st, cl), F._clearance_vs_theta(result)):
            fig.savefig(io.BytesIO(), format="png", dpi=50)


# seeds 15 and 28 of this stream gave NaN before the fix (profiles 2 and 3 sharing no radius)
@pytest.mark.parametrize("seed", [15, 28])
def test_random_designs_report(seed):
    _every_quantity(seed, figures=False)


@pytest.mark.slow
@pytest.mark.parametrize("seed", range(200, 320))
def test_random_designs_report_sweep(seed):
    _every_quantity(seed, figures=seed % 10 == 0)


#: Seed 5251 as the solver made it before it closed swallowtails next to B: its flank joined at B, where
#: curve 3, past a cusp, crosses curve 1 (:meth:`~hdgear.geometry.circular_spline._Evaluator.swallowtail`
#: off). No design of the 500-design sweep has a bore that crosses itself since; this is the test case of
#: the refusal, which stays for any flank that crosses itself.
_JOIN_AT_B = ("from hdgear.geometry import circular_spline as C; "
              "C._Evaluator.swallowtail = lambda self, *a, **k: None")


def _seed_5251():
    from random_designs import random_design
    return random_design(random.Random(5251))


@pytest.fixture
def joined_at_b(monkeypatch):
    """This process's solver with the swallowtail closure off (see :data:`_JOIN_AT_B`)."""
    from hdgear.geometry import circular_spline as C
    monkeypatch.setattr(C._Evaluator, "swallowtail", lambda self, *a, **k: None)


def test_seed_5251s_bore_is_simple_now_that_its_swallowtail_is_closed():
    """The sweep found seed 5251's bore crossing itself at r = 50.75 mm and every command refused it (exit 3).
    The crossing was a swallowtail: curve 3 runs past a cusp next to B and back, and curve 1 crosses it.
    Closed short of the cusp, the bore is simple, and the design is checked like any other."""
    from hdgear.analysis.interference2d import check_circular_spline
    from hdgear.solution import solve
    check_circular_spline(solve(_seed_5251()))                    # raised SolverError before


def test_a_circular_spline_that_crosses_itself_is_refused_alike_by_check_and_build(tmp_path):
    """A bore that is no simple polygon (seed 5251 joined at B, :data:`_JOIN_AT_B`): ``check`` refuses it with
    exit 3, and so must ``build``, although it solves the coning relief first (that relief, measured against
    the crossing bore, refused the design with exit 2, a disagreement the sweep found); the build writes
    nothing."""
    import subprocess
    import sys

    from random_designs import random_design_file
    path = tmp_path / "design.toml"
    random_design_file(random.Random(5251), path)
    cli = _JOIN_AT_B + "; import runpy, sys; sys.argv[0] = 'hdgear'; runpy.run_module('hdgear', run_name='__main__')"
    run = lambda *a: subprocess.run([sys.executable, "-c", cli, *a], capture_output=True, text=True,  # noqa: E731
                                    cwd=tmp_path, timeout=300)
    chk = run("check", str(path), "--angles", "2")
    build = run("build", str(path), "-o", str(tmp_path / "out"), "-q", "--angles", "2")
    assert chk.returncode == 3, chk.stderr[-500:]
    assert build.returncode == 3, build.stderr[-500:]
    for r in (chk, build):
        assert "the circular spline's outline is not a simple polygon" in r.stderr
        assert re.search(r"\(r = 50\.7\d* mm\): its flank crosses itself", r.stderr), r.stderr[-500:]  # where
        assert "change wave.w0_coef (now 2.242)" in r.stderr            # what to change, and its value
    assert not (tmp_path / "out").exists()


def test_every_stage_that_builds_on_a_crossing_bore_refuses_it_with_exit_3(joined_at_b):
    """A bore that crosses itself (seed 5251 joined at B): the coning relief (used by the build, the check's
    sections and the solids) and a study's solids refuse it as the check does, exit 3, not in a way of their
    own."""
    from hdgear.analysis.relief import relief_of
    from hdgear.errors import SolverError
    from hdgear.solution import solve
    from hdgear.study import evaluate as ev
    with pytest.raises(SolverError, match="not a simple polygon"):
        relief_of(solve(_seed_5251()))
    row = ev.evaluate({"key": "k", "index": 0, "design": _seed_5251().to_toml(), "metrics": [],
                       "check_3d": False, "solids": True})
    assert row["exit_code"] == 3 and "not a simple polygon" in row["reason"], row


def test_the_early_look_at_the_bore_uses_the_checks_polygons(monkeypatch):
    """The look at the circular spline that the build, the relief and a study's solids take before the
    check must see the check's polygons (its sag follows check.interference_tol), or they could refuse
    a design differently; it is taken once per solution."""
    from hdgear.analysis import interference2d
    from hdgear.analysis.check import check_sag
    from hdgear.design import default_design
    from hdgear.solution import solve
    seen = []
    real = interference2d.circular_spline_ring
    monkeypatch.setattr(interference2d, "circular_spline_ring", lambda asm: seen.append(asm.sag) or real(asm))
    sol = solve(default_design().with_changes(check={"interference_tol": 0.0025}))
    interference2d.check_circular_spline(sol)
    interference2d.check_circular_spline(sol)               # once per solution
    assert seen == [check_sag(sol.design)] and seen[0] == pytest.approx(0.0025 / 20.0)


def test_with_another_circular_spline_the_hint_names_its_design(joined_at_b):
    """``check --against``: the crossing bore is the other design's, so the hint names that design."""
    from hdgear.analysis.assembly import Assembly
    from hdgear.analysis.interference2d import circular_spline_ring
    from hdgear.errors import SolverError
    from hdgear.solution import solve
    cs = solve(_seed_5251())
    fs = solve(cs.design.with_changes(name="mine", wave={"w0_coef": 2.0}))
    with pytest.raises(SolverError, match=rf"change wave.w0_coef of the circular spline's design '{cs.design.name}' "
                                          r"\(now 2.242\)"):
        circular_spline_ring(Assembly(fs, cs, sag=1e-3 / 20.0))
