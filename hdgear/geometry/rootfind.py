"""Vectorised, checked root refinement: every solve in hdgear goes through here.

``bracketed_roots`` refines many independent brackets [lo, hi] with a sign change
at once (Illinois regula falsi, which converges superlinearly and never leaves
its bracket), then *checks* each result: the bracket must have closed or the
residual must be at the requested level, else :class:`SolverError` is raised with
the worst case. ``newton`` does the same for smooth monotonic functions with a
known derivative.
"""

from __future__ import annotations

from typing import Callable

import numpy as np

from ..errors import SolverError
from ..tolerances import TOLERANCES

__all__ = ["bracketed_roots", "newton"]


def bracketed_roots(func: Callable[[np.ndarray, np.ndarray], np.ndarray], lo, hi, *, what: str,
                    ftol: float | None = None, xtol: float | None = None,
                    max_iter: int | None = None) -> np.ndarray:
    """Roots of ``func`` inside each bracket; ``func`` maps an (n,) array to (n,) values.

    Parameters
    ----------
    func : callable
        ``func(x, idx)``: values at points ``x`` that belong to brackets ``idx``
        (an index array into ``lo``/``hi``), so per-bracket data can be picked.
    lo, hi : ndarray, shape (n,)
        Brackets with ``func(lo) * func(hi) <= 0``.
    what : str
        Named in the error message when a root fails its check.
    ftol : float
        Accepted |func| at the root (default: ``TOLERANCES.envelope_residual``).
    """
    ftol = TOLERANCES.envelope_residual if ftol is None else ftol
    xtol = TOLERANCES.root_xtol if xtol is None else xtol
    max_iter = TOLERANCES.root_max_iter if max_iter is None else max_iter
    a = np.array(lo, dtype=float, copy=True)
    b = np.array(hi, dtype=float, copy=True)
    if a.size == 0:
        return a
    every = np.arange(a.size)
    fa, fb = func(a, every), func(b, every)
    if np.any(fa * fb > 0):
        bad = int(np.argmax(fa * fb > 0))
        raise SolverError(f"{what}: bracket [{a[bad]!r}, {b[bad]!r}] holds no sign change")
    side = np.zeros(a.shape, dtype=int)
    x = np.where(np.abs(fa) < np.abs(fb), a, b)
    fx = np.where(np.abs(fa) < np.abs(fb), fa, fb)
    active = (np.abs(fx) > 0) & (np.abs(b - a) > xtol * np.maximum(1.0, np.abs(a)))
    for _ in range(max_iter):
        if not active.any():
            break
        idx = np.nonzero(active)[0]
        ai, bi, fai, fbi = a[idx], b[idx], fa[idx], fb[idx]
        denom = fbi - fai
        xi = np.where(denom != 0, (ai * fbi - bi * fai) / np.where(denom != 0, denom, 1.0), 0.5 * (ai + bi))
        # keep strictly inside; fall back to bisection when the secant stalls at an end
        bad = ~((xi > np.minimum(ai, bi)) & (xi < np.maximum(ai, bi)))
        xi = np.where(bad, 0.5 * (ai + bi), xi)
        fxi = func(xi, idx)
        left = fai * fxi < 0          # root in [a, x]: replace b
        si = side[idx]
        nb = np.where(left, xi, bi)
        nfb = np.where(left, fxi, fbi)
        na = np.where(left, ai, xi)
        nfa = np.where(left, fai, fxi)
        # Illinois: halve the retained end's value when the same end is kept twice
        nfa = np.where(left & (si == -1), nfa * 0.5, nfa)
        nfb = np.where(~left & (si == 1), nfb * 0.5, nfb)
        side[idx] = np.where(left, -1, 1)
        a[idx], b[idx], fa[idx], fb[idx] = na, nb, nfa, nfb
        x[idx], fx[idx] = xi, fxi
        done = (fxi == 0) | (np.abs(nb - na) <= xtol * np.maximum(1.0, np.abs(na)))
        active[idx] = ~done
    # the true residual at the returned point (fa/fb may be Illinois-scaled)
    fx = func(x, every)
    worst = int(np.argmax(np.abs(fx)))
    if active.any() or np.abs(fx[worst]) > ftol:
        raise SolverError(f"{what}: root refinement did not converge "
                          f"(|residual| {abs(fx[worst]):.3g} > {ftol:.3g} at x = {x[worst]!r})")
    return x


def newton(func: Callable[[np.ndarray], np.ndarray], dfunc: Callable[[np.ndarray], np.ndarray],
           target: np.ndarray, x0: np.ndarray, *, what: str, ftol: float,
           max_iter: int = 50) -> np.ndarray:
    """Solve ``func(x) = target`` elementwise by Newton's method and check the residual."""
    x = np.array(x0, dtype=float, copy=True)
    target = np.asarray(target, dtype=float)
    for _ in range(max_iter):
        r = func(x) - target
        if np.all(np.abs(r) <= ftol):
            return x
        x = x - r / dfunc(x)
    r = func(x) - target
    worst = int(np.argmax(np.abs(r))) if r.ndim else 0
    if np.any(np.abs(r) > ftol):
        raise SolverError(f"{what}: Newton iteration did not converge "
                          f"(|residual| {np.abs(r).max():.3g} > {ftol:.3g} at index {worst})")
    return x
