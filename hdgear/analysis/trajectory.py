"""The motion trajectory of one flexspline tooth in the circular spline's frame (the paper's Fig. 7).

Over one mesh cycle the tooth travels from one minor axis through the major
axis to the other (φ from −90° to 90°); eq. (11) carries it rigidly into S2, the
frame of the tooth space it meshes with. The tooth keeps its shape (the
deformation is in the wall); its tip corners A trace the paths that bound the
circular spline's flank where the envelope does not.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..solution import Solution

__all__ = ["Trajectory", "motion_trajectory"]


@dataclass(frozen=True)
class Trajectory:
    """S2 coordinates (mm): X2 across the tooth space, Y2 along its axis.

    Attributes
    ----------
    phi : ndarray, shape (n,)
        Tooth positions drawn, rad.
    outlines : ndarray, shape (n, K, 2)
        The tooth's outline at each of them.
    phi_path : ndarray, shape (m,)
        Dense angles of the tip paths, rad.
    tip_right, tip_left : ndarray, shape (m, 2)
        Paths of the right and left tip corners A.
    flank_right : ndarray, shape (p, 2)
        The circular spline's right flank (its left flank is the mirror x2 → −x2).
    """

    phi: np.ndarray
    outlines: np.ndarray
    phi_path: np.ndarray
    tip_right: np.ndarray
    tip_left: np.ndarray
    flank_right: np.ndarray


def motion_trajectory(solution: Solution, positions: int = 61, limit_deg: float = 90.0,
                      path_samples: int = 2001) -> Trajectory:
    """One tooth's outline at ``positions`` angles over (−limit, limit) and its tip paths."""
    lim = np.radians(limit_deg) * (1.0 - 1e-9)
    phi = np.linspace(-lim, lim, positions)
    outlines = np.stack([solution.flexspline_tooth_s2(float(p)) for p in phi])
    phi_path = np.linspace(-lim, lim, path_samples)
    A = solution.tooth.A
    kin = solution.kinematics
    tip_right = kin.to_s2(np.broadcast_to(A, (path_samples, 2)), phi_path)
    tip_left = kin.to_s2(np.broadcast_to(A * [-1.0, 1.0], (path_samples, 2)), phi_path)
    return Trajectory(phi, outlines, phi_path, tip_right, tip_left, solution.flank.polyline(2000.0))
