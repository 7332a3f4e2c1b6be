"""Least-squares B-spline fits of exact curves, with the deviation measured, not assumed.

This module is numpy/scipy only (no kernel): :mod:`hdgear.cad.wires` turns its
:class:`~hdgear.geometry.curves.Spline` into OCC curves. A fit is a clamped B-spline of degree
``degree`` with uniform interior knots whose end points are the exact end points
and whose end tangents are the exact end tangents (so pieces that meet
tangentially still do after fitting). Parameters are chord-length to start and
are then corrected toward the foot points (Hoschek's parameter correction),
which is what lets a handful of poles reach sub-micrometre deviation.

The number of poles is the smallest that meets the tolerance: it grows one pole
at a time from ``degree + 1`` until the deviation measured on a separate, denser
set of exact points (distance from each exact point to its foot point on the
fitted curve, found by Newton's method) is at most the tolerance.
"""

from __future__ import annotations

from typing import Callable

import numpy as np
from scipy.interpolate import BSpline

from ..errors import KernelError
from ..geometry.curves import Spline

__all__ = ["fit_curve", "foot_distances"]

#: Exact evaluator: parameters t (n,) → points (n, 2), unit tangents (n, 2).
Evaluator = Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]]


def _knots(n_poles: int, degree: int) -> np.ndarray:
    inner = np.linspace(0.0, 1.0, n_poles - degree + 1)[1:-1]
    return np.r_[np.zeros(degree + 1), inner, np.ones(degree + 1)]


def _basis(knots: np.ndarray, degree: int, u: np.ndarray) -> np.ndarray:
    """Collocation matrix (len(u), n_poles)."""
    return BSpline.design_matrix(np.clip(u, 0.0, 1.0), knots, degree).toarray()


def _solve_poles(X: np.ndarray, T0: np.ndarray, T1: np.ndarray, u: np.ndarray, knots: np.ndarray,
                 degree: int) -> np.ndarray:
    """Poles minimising Σ|C(u_i) − X_i|² with C(0) = X_0, C(1) = X_-1 and the end tangents along T0, T1.

    Unknowns: the two tangent lengths a, b (P1 = X0 + a·T0, P_{n-2} = X_-1 − b·T1) and
    the interior poles P2 … P_{n-3}, each coordinate separately except a, b which couple x and y.
    """
    N = _basis(knots, degree, u)
    n = N.shape[1]
    P0, Pn = X[0], X[-1]
    # residual r = X - N0 P0 - Nn Pn - N1 (P0 + a T0) - N_{n-2} (Pn - b T1) - Σ N_k P_k
    base = (np.outer(N[:, 0] + N[:, 1], P0) + np.outer(N[:, n - 1] + N[:, n - 2], Pn))
    rhs = (X - base).reshape(-1)                          # (2m,), x and y interleaved
    m = len(u)
    inner = list(range(2, n - 2))
    cols = 2 + 2 * len(inner)
    A = np.zeros((2 * m, cols))
    A[0::2, 0] = N[:, 1] * T0[0]
    A[1::2, 0] = N[:, 1] * T0[1]
    A[0::2, 1] = -N[:, n - 2] * T1[0]
    A[1::2, 1] = -N[:, n - 2] * T1[1]
    for j, k in enumerate(inner):
        A[0::2, 2 + 2 * j] = N[:, k]
        A[1::2, 3 + 2 * j] = N[:, k]
    sol, *_ = np.linalg.lstsq(A, rhs, rcond=None)
    P = np.empty((n, 2))
    P[0], P[-1] = P0, Pn
    P[1] = P0 + sol[0] * T0
    P[n - 2] = Pn - sol[1] * T1
    for j, k in enumerate(inner):
        P[k] = sol[2 + 2 * j: 4 + 2 * j]
    return P


def foot_distances(spline: BSpline, X: np.ndarray, u: np.ndarray, iters: int = 8) -> tuple[np.ndarray, np.ndarray]:
    """Distances from points X (m, 2) to their foot points on ``spline``, refined from guesses u (m,).

    Newton on g(u) = C'(u)·(C(u) − X) = 0, clamped to [0, 1].
    """
    d1, d2 = spline.derivative(1), spline.derivative(2)
    u = u.copy()
    for _ in range(iters):
        C, D1, D2 = spline(u), d1(u), d2(u)
        e = C - X
        g = np.einsum("ij,ij->i", D1, e)
        h = np.einsum("ij,ij->i", D1, D1) + np.einsum("ij,ij->i", D2, e)
        step = np.where(h > 0, g / np.where(h > 0, h, 1.0), 0.0)
        u = np.clip(u - step, 0.0, 1.0)
    return np.linalg.norm(spline(u) - X, axis=1), u


def _chord_params(X: np.ndarray) -> np.ndarray:
    L = np.r_[0.0, np.cumsum(np.linalg.norm(np.diff(X, axis=0), axis=1))]
    return L / L[-1]


def fit_curve(evaluate: Evaluator, t0: float, t1: float, tol: float, degree: int = 5,
              max_poles: int = 40, fit_samples: int = 120, check_samples: int = 1500) -> Spline:
    """Fit the exact curve ``evaluate`` on [t0, t1] with the fewest poles that keep it within ``tol``.

    Parameters
    ----------
    evaluate : callable
        t (n,) → (points (n, 2), unit tangents (n, 2)), exact, mm.
    t0, t1 : float
        Parameter range; the fit runs from ``evaluate(t0)`` to ``evaluate(t1)``.
    tol : float
        Largest allowed deviation, mm.
    degree : int
    fit_samples, check_samples : int
        Exact points used for the least squares, and the (denser, different) set
        on which the deviation is measured.

    Raises
    ------
    KernelError
        If ``max_poles`` poles do not reach ``tol``.
    """
    tf = np.linspace(t0, t1, fit_samples)
    X, T = evaluate(tf)
    # the check set interleaves the fit set and is much denser
    tc = np.linspace(t0, t1, check_samples)
    Xc, _ = evaluate(tc)
    T0, T1 = T[0], T[-1]
    u0 = _chord_params(X)
    uc0 = _chord_params(Xc)
    best = None
    for n in range(max(4, degree + 1), max_poles + 1):
        knots = _knots(n, degree)
        u = u0.copy()
        for _ in range(6):                               # parameter correction
            P = _solve_poles(X, T0, T1, u, knots, degree)
            spline = BSpline(knots, P, degree)
            _, u = foot_distances(spline, X, u, iters=4)
            u[0], u[-1] = 0.0, 1.0
        P = _solve_poles(X, T0, T1, u, knots, degree)
        spline = BSpline(knots, P, degree)
        # deviation on the check set, guesses from the fit set's corrected parameters
        dev, _ = foot_distances(spline, Xc, np.interp(uc0, u0, u), iters=10)
        fc = Spline(P, knots, degree, float(dev.max()), check_samples)
        if fc.deviation <= tol:
            return fc
        if best is None or fc.deviation < best.deviation:
            best = fc
    raise KernelError(f"a B-spline of {max_poles} poles deviates {best.deviation * 1e3:.3g} µm from the "
                      f"exact profile (allowed {tol * 1e3:.3g} µm); raise export.spline_tol or check the flank")
