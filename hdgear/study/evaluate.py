"""One design → one result row: solve, check, the metrics asked for; never raises.

This module is what a Dask worker runs. It imports neither dask nor optuna (a worker needs only
hdgear), takes the design as TOML text (so a task pickles small and means the same on any
machine), and turns every outcome into a row: ``ok``, ``interference`` (exit 1),
``refused`` (2: the design or the envelope is refused), ``solver failed`` (3),
``kernel failed`` (4) or ``error`` (6: a bug, with the exception as reason). Metrics that are
not defined for a design (profile 2 or 3 absent, no tooth in mesh) are None, with the reason in
``notes``.
"""

from __future__ import annotations

import math
import os
import socket
import time
import tomllib

from .. import __version__
from ..errors import DesignError, HdgearError, KernelError, SolverError

__all__ = ["evaluate", "task_for", "flank_max_curvature", "status_of"]

_METRIC_NEEDS = {
    "engaged_teeth": "check", "engaged_min": "check", "min_clearance_mm": "check",
    "max_penetration_mm": "check", "interference": "check", "lost_motion_arcmin": "check",
    "profile_gap_23_mm": "solve", "cs_max_curvature_per_mm": "solve",
    "cs_conjugate_max_curvature_per_mm": "solve",
    "flexspline_volume_mm3": "solids", "circular_spline_volume_mm3": "solids",
    "wave_generator_volume_mm3": "solids",
}


def task_for(sample, study) -> dict:
    """The task a worker evaluates: plain data only (TOML text, names, flags)."""
    return {"key": sample.key, "index": sample.index, "design": sample.design.to_toml(),
            "metrics": list(study.metric_columns), "check_3d": bool(study.check_3d),
            "solids": bool(study.solids)}


def status_of(err: BaseException) -> tuple[str, int]:
    """(status, exit code) of an exception raised evaluating a design."""
    if isinstance(err, DesignError):
        return "refused", 2
    if isinstance(err, SolverError):
        return "solver failed", 3
    if isinstance(err, KernelError):
        return "kernel failed", 4
    if isinstance(err, HdgearError):
        code = int(getattr(err, "exit_code", 6))
        return {2: "refused", 3: "solver failed", 4: "kernel failed"}.get(code, "error"), code
    return "error", 6


def _number(x):
    """A metric value as a finite float, or None (None, NaN, a Quantity without value)."""
    if x is not None and hasattr(x, "value") and not isinstance(x, (int, float)):
        x = x.value
    if x is None:
        return None
    x = float(x)
    return x if math.isfinite(x) else None


def flank_max_curvature(flank, points: int = 401, kinds: tuple[str, ...] | None = None) -> float:
    """Largest |curvature| (1/mm) along the circular spline's flank, from exact points and tangents.

    Each smooth piece (envelope branch, tip- or root-corner path) is evaluated at ``points``
    parameters, cosine-spaced (dense at its ends); the curvature is the turn of the exact unit tangent per unit arc length between
    neighbours. Straight pieces (radial runs, bridges) have none; junctions between pieces (where
    the flank may have a corner) are not counted as curvature, and neither are pieces shorter than
    ``TOLERANCES.flank_bridge`` (0.1 µm): structure that fine is below what the flank resolves (the solver
    bridges it with a straight piece), and a corner path's near-cusp that short gave 10⁸/mm of noise.
    ``kinds`` limits it to some pieces (``("envelope",)``: the conjugate flank only, without the corners'
    paths).
    """
    import numpy as np

    from ..tolerances import TOLERANCES
    best = 0.0
    for piece in flank.pieces:
        if piece.kind in ("radial", "bridge") or piece.t0 == piece.t1:
            continue
        if kinds is not None and piece.kind not in kinds:
            continue
        u = 0.5 * (1.0 - np.cos(np.linspace(0.0, np.pi, points)))     # clustered at the ends, where the
        t = piece.t0 + (piece.t1 - piece.t0) * u                         # curvature peaks next to a corner
        X, T = flank.evaluate_piece(piece, t)
        ds = np.linalg.norm(np.diff(X, axis=0), axis=1)
        if ds.sum() < TOLERANCES.flank_bridge:
            continue
        cross = T[:-1, 0] * T[1:, 1] - T[:-1, 1] * T[1:, 0]
        dot = np.einsum("ij,ij->i", T[:-1], T[1:])
        turn = np.abs(np.arctan2(cross, dot))
        ok = ds > 1e-12
        if ok.any():
            best = max(best, float(np.max(turn[ok] / ds[ok])))
    return best


def evaluate(task: dict) -> dict:
    """Evaluate one design; returns its row (never raises an error of the design's making)."""
    t_start = time.perf_counter()
    c_start = time.process_time()
    metrics = list(task.get("metrics") or [])
    row: dict = {"key": task.get("key"), "status": None, "exit_code": None, "reason": None}
    row.update({m: None for m in metrics})
    row.update(solve_s=None, check_s=None, solids_s=None)
    notes: list[str] = []
    try:
        from ..design import Design
        from ..solution import solve
        design = Design.from_dict(tomllib.loads(task["design"]), source="study task")
        t = time.perf_counter()
        sol = solve(design)
        row["solve_s"] = time.perf_counter() - t
        if "profile_gap_23_mm" in metrics:
            row["profile_gap_23_mm"] = _gap(sol, notes)
        if "cs_max_curvature_per_mm" in metrics:
            row["cs_max_curvature_per_mm"] = flank_max_curvature(sol.flank)
        if "cs_conjugate_max_curvature_per_mm" in metrics:
            row["cs_conjugate_max_curvature_per_mm"] = flank_max_curvature(sol.flank, kinds=("envelope",))
        interference = False
        if any(_METRIC_NEEDS.get(m) == "check" for m in metrics):
            from ..analysis.check import run_check
            t = time.perf_counter()
            # 3D intersections in this process: a Dask worker is one core already
            result = run_check(sol, with_3d=bool(task.get("check_3d")), workers=0)
            row["check_s"] = time.perf_counter() - t
            j = result.to_json()
            interference = bool(j["interference"])
            values = {
                "engaged_teeth": j["engaged_teeth"],
                "engaged_min": j["engaged_over_period"]["min"],
                "min_clearance_mm": _number(j["min_clearance_mm"]),
                "max_penetration_mm": _number(j["max_penetration_mm"]),
                "interference": interference,
                "lost_motion_arcmin": _number(j["lost_motion_arcmin"]["max"]),
            }
            if values["lost_motion_arcmin"] is None and "lost_motion_arcmin" in metrics:
                notes.append("lost_motion_arcmin: not defined (no tooth in the toothed ring)")
            for m, v in values.items():
                if m in row:
                    row[m] = v
        if task.get("solids"):
            from ..analysis.interference2d import check_circular_spline
            from ..cad.parts import build_parts
            check_circular_spline(sol)          # a bore that crosses itself: exit 3, as build and check say
            t = time.perf_counter()
            parts = build_parts(sol)
            row["solids_s"] = time.perf_counter() - t
            for name, part in parts.items():
                row[f"{name}_volume_mm3"] = float(part.volume)
        row["status"], row["exit_code"] = ("interference", 1) if interference else ("ok", 0)
    except (KeyboardInterrupt, SystemExit):
        raise
    except BaseException as err:                 # noqa: BLE001 - every outcome is a row
        row["status"], row["exit_code"] = status_of(err)
        text = str(err) or type(err).__name__
        row["reason"] = text if isinstance(err, HdgearError) else f"{type(err).__name__}: {text}"
    row["notes"] = "; ".join(notes) or None
    row["time_s"] = time.perf_counter() - t_start
    row["cpu_s"] = time.process_time() - c_start
    row["worker"] = f"{socket.gethostname()}:{os.getpid()}"
    row["hdgear"] = __version__
    return row


def _gap(sol, notes: list[str]):
    """profile_gap_23 of :mod:`hdgear.report.figures` (the number the build report gives), or None."""
    from ..report.figures import profile_gap_23
    try:
        q = profile_gap_23(sol)
    except (KeyError, ValueError, HdgearError) as err:      # a profile missing: not defined
        notes.append(f"profile_gap_23_mm: not defined ({err})")
        return None
    value = _number(q)
    if value is None:
        note = getattr(q, "note", None)
        notes.append(f"profile_gap_23_mm: {note or 'not defined'}")
    return value
