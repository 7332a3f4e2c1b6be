"""One design → one row: every outcome becomes a status, never an exception; the metrics are the ones
`hdgear check` and `hdgear build`'s report give."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hdgear.design import default_design
from hdgear.errors import DesignError, KernelError, SolverError
from hdgear.study import evaluate as ev


def _task(design, metrics=("profile_gap_23_mm", "cs_max_curvature_per_mm"), **kw):
    return {"key": "k", "index": 0, "design": design.to_toml(), "metrics": list(metrics), "check_3d": False,
            "solids": False, **kw}


def test_the_gap_is_the_build_reports_number(solution):
    from hdgear.analysis.check import run_check
    from hdgear.report.report import report_data
    row = ev.evaluate(_task(default_design()))
    assert row["status"] == "ok" and row["exit_code"] == 0 and row["reason"] is None
    report = report_data(solution, run_check(solution, angles=1, with_3d=False))
    assert row["profile_gap_23_mm"] == report["conjugate"]["profile_gap_2_3_mm"]
    assert 1e-3 < row["profile_gap_23_mm"] < 2e-3                      # 1.5 µm (README)


def test_check_metrics_match_the_checks_json(solution):
    from hdgear.analysis.check import run_check
    design = default_design().with_changes(check={"angles": 2})
    metrics = ["engaged_teeth", "engaged_min", "min_clearance_mm", "max_penetration_mm", "interference",
               "lost_motion_arcmin"]
    row = ev.evaluate(_task(design, metrics))
    j = run_check(solution, angles=2, with_3d=False).to_json()
    assert row["engaged_teeth"] == j["engaged_teeth"] == 106
    assert row["engaged_min"] == j["engaged_over_period"]["min"]
    assert row["min_clearance_mm"] == j["min_clearance_mm"]
    assert row["max_penetration_mm"] == j["max_penetration_mm"]
    assert row["interference"] is False and row["status"] == "ok"
    assert row["lost_motion_arcmin"] == j["lost_motion_arcmin"]["max"]
    assert row["check_s"] > 0 and row["solve_s"] > 0 and row["time_s"] >= row["check_s"]


def test_an_interfering_design_is_status_interference():
    design = default_design().with_changes(circular_spline={"addendum_clearance": -0.06}, check={"angles": 1})
    row = ev.evaluate(_task(design, ["interference", "max_penetration_mm"]))
    assert row["status"] == "interference" and row["exit_code"] == 1 and row["interference"] is True
    assert row["max_penetration_mm"] > design.check.interference_tol


def _circle_curvature(P):
    """1/R of the circles through each three neighbouring points."""
    a, b, c = P[:-2], P[1:-1], P[2:]
    ab, bc, ca = np.linalg.norm(b - a, axis=1), np.linalg.norm(c - b, axis=1), np.linalg.norm(a - c, axis=1)
    cross = np.abs((b - a)[:, 0] * (c - a)[:, 1] - (b - a)[:, 1] * (c - a)[:, 0])
    ok = ab * bc * ca > 0
    return 2 * cross[ok] / (ab * bc * ca)[ok]


def test_flank_curvature_from_the_points_alone(solution):
    """The metric (turn of the exact tangents) against circles through exact points, which share nothing
    with the tangents."""
    f = solution.flank
    every, conjugate = [], []
    for p in f.pieces:
        if p.kind in ("radial", "bridge"):
            continue
        P, _ = f.evaluate_piece(p, np.linspace(p.t0, p.t1, 2001))
        k = [_circle_curvature(P).max()]
        if p.kind == "envelope":              # the curvature peaks at a piece's end: circles right there too
            L = p.t1 - p.t0
            for end in (1e-6, 1 - 1e-6):
                t = p.t0 + L * end
                Q, _ = f.evaluate_piece(p, [t - 1e-5 * L, t, t + 1e-5 * L])
                k.append(_circle_curvature(Q).max())
            conjugate.append(max(k))
        every.append(max(k))
    k_all = ev.flank_max_curvature(f)
    k_conj = ev.flank_max_curvature(f, kinds=("envelope",))
    assert k_all == pytest.approx(max(every), rel=0.01)
    assert k_conj == pytest.approx(max(conjugate), rel=0.01)
    assert 1.0 / 0.64 < k_conj < 10 < k_all      # the conjugate flank is smooth; the tip corner's path is not


@pytest.mark.parametrize("err, status, code", [
    (DesignError("wave.w0_coef", 1.0, "no envelope root"), "refused", 2),
    (SolverError("did not converge"), "solver failed", 3),
    (KernelError("manifold status"), "kernel failed", 4),
    (ZeroDivisionError("planted"), "error", 6),
    (MemoryError(), "error", 6),
])
def test_every_failure_is_a_row_never_an_exception(monkeypatch, err, status, code):
    import hdgear.solution as solution

    def broken(design, **kw):
        raise err
    monkeypatch.setattr(solution, "solve", broken)
    row = ev.evaluate(_task(default_design()))
    assert row["status"] == status and row["exit_code"] == code
    assert row["reason"] and row["profile_gap_23_mm"] is None and row["time_s"] >= 0
    if status == "error":
        assert row["reason"].startswith(type(err).__name__)


def test_a_gap_that_is_not_defined_is_a_missing_metric_with_a_note(monkeypatch):
    import hdgear.report.figures as figures
    monkeypatch.setattr(figures, "profile_gap_23", lambda sol: float("nan"))
    row = ev.evaluate(_task(default_design()))
    assert row["status"] == "ok" and row["profile_gap_23_mm"] is None and "profile_gap_23_mm" in row["notes"]
    monkeypatch.setattr(figures, "profile_gap_23", lambda sol: None)
    assert ev.evaluate(_task(default_design()))["profile_gap_23_mm"] is None


def test_a_bad_task_is_an_error_row():
    row = ev.evaluate({"key": "x", "design": "not = [toml", "metrics": ["profile_gap_23_mm"]})
    assert row["status"] == "error" and row["exit_code"] == 6 and "TOMLDecodeError" in row["reason"]


@pytest.mark.full
def test_solids_when_asked_give_the_parts_volumes():
    metrics = ["flexspline_volume_mm3", "circular_spline_volume_mm3", "wave_generator_volume_mm3"]
    row = ev.evaluate(_task(default_design(), metrics, solids=True))
    assert row["status"] == "ok" and row["solids_s"] > 0
    assert row["flexspline_volume_mm3"] == pytest.approx(7715.962, abs=0.01)       # README, Solids: Measured (relieved)
    assert row["circular_spline_volume_mm3"] == pytest.approx(13002.388, abs=0.01)
    assert row["wave_generator_volume_mm3"] == pytest.approx(15837.705, abs=0.01)
