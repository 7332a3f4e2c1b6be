"""Whole-gear outlines: the circular spline, and the flexspline undeformed or deformed.

See :mod:`hdgear.geometry.outline` for the frame and the segment conventions.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from .circular_spline import CircularSplineFlank
from .neutral import Kinematics
from .curves import Arc, Curve, Samples, chain, place
from .outline import Outline, arc_segment, mirror_s2
from .tooth import ToothForm

__all__ = ["circular_spline_outline", "flexspline_tooth_segments", "flexspline_outline",
           "tooth_frames", "neutral_offset", "deformed_root_land_points"]


# ------------------------------------------------------------------ circular spline
def circular_spline_space(flank: CircularSplineFlank, per_mm: float = 1000.0) -> list[Curve]:
    """One tooth space on the +X axis: left flank up, root arc, right flank down (gear frame)."""
    right = []
    for piece, X, T in flank.sample(per_mm):
        label = piece.label
        # every flank piece, the straight radial one included, is a sampled 'curve'
        right.append(Samples(mirror_s2(X), mirror_s2(T), label=label))
    left = [s.transformed(np.diag([1.0, -1.0])) for s in right]
    psi_ded = flank.psi_ded
    root = arc_segment((0.0, 0.0), flank.r_ded, -psi_ded, psi_ded, n=5, label="root-land")
    # snap the root arc's ends onto the flank ends (identical up to round-off)
    root = root.with_ends(left[-1].end, right[-1].end)
    down = [s.reversed() for s in reversed(right)]
    return left + [root] + down


def circular_spline_outline(flank: CircularSplineFlank, z_circ: int, per_mm: float = 1000.0) -> Outline:
    """The circular spline's toothed inner boundary, counter-clockwise, ``z_circ`` spaces."""
    unit = circular_spline_space(flank, per_mm)
    pitch = 2.0 * np.pi / z_circ
    psi_add = flank.psi_add
    segs: list[Curve] = []
    for j in range(z_circ):
        ang = j * pitch
        segs.extend(place(s, ang).with_tooth(j) for s in unit)
        tip = arc_segment((0.0, 0.0), flank.r_add, ang + psi_add, ang + pitch - psi_add, n=5,
                          label="tip-land", tooth=j)
        segs.append(tip)
    # exact closure: each tip land runs from its space's right flank to the next space's left flank
    nxt = segs[1:] + segs[:1]
    segs = [s.with_ends(segs[k - 1].end, nxt[k].start) if s.label == "tip-land" else s
            for k, s in enumerate(segs)]
    return Outline(segs, name="circular_spline", teeth=z_circ,
                   meta={"r_add": flank.r_add, "r_ded": flank.r_ded})


# ------------------------------------------------------------------------ flexspline
def flexspline_tooth_segments(tooth: ToothForm, r_center: float, n_arc: int = 9) -> list[Arc]:
    """One flexspline tooth in S1, left root corner C to right root corner C.

    Flanks are the tooth form's arcs (:meth:`ToothForm.flank_arcs`: exact for the double
    arc, within :attr:`ToothForm.arc_deviation` of the exact flank otherwise); the tip
    land is the arc through both A points about (0, -r_center), the gear centre of the
    undeformed flexspline.
    """
    arcs = tooth.flank_arcs()
    mirror = np.diag([-1.0, 1.0])
    right = [replace(a, nodes=n_arc, label=f"flank:{a.label}") for a in arcs]
    left = [a.transformed(mirror).reversed() for a in reversed(right)]
    A = tooth.A
    c_tip = np.array([0.0, -r_center])
    r_tip = float(np.hypot(A[0], A[1] + r_center))
    half = float(np.arctan2(A[0], A[1] + r_center))
    tip = arc_segment(c_tip, r_tip, np.pi / 2 + half, np.pi / 2 - half, 5, "tip-land")
    return chain(left + [tip] + right, closed=False)          # shared junctions exactly


def tooth_frames(kin: Kinematics, z_flex: int, theta: float | None):
    """Origin (Zr, 2), outward axis (Zr, 2) and polar angle φ of every flexspline tooth.

    ``theta=None`` is the undeformed flexspline (circle r_m, tooth i at 2πi/Zr);
    otherwise tooth i sits at φ1 = 2πi/Zr − θ·Zc/Zr from the major axis at angle θ (§7).
    """
    i = np.arange(z_flex)
    if theta is None:
        ang = 2.0 * np.pi * i / z_flex
        O = kin.r_m * np.stack([np.cos(ang), np.sin(ang)], -1)
        return O, np.stack([np.cos(ang), np.sin(ang)], -1), ang
    phi1 = 2.0 * np.pi * i / z_flex - theta * kin.z_circ / z_flex
    phi1 = (phi1 + np.pi) % (2.0 * np.pi) - np.pi
    phi = kin.phi_from_phi1(phi1)
    rho = kin.curve.radius(phi, order=0)[0]
    q, _ = kin.curve.log_slope(phi)
    mu = -np.arctan(q)
    O = rho[:, None] * np.stack([np.cos(theta + phi), np.sin(theta + phi)], -1)
    n = np.stack([np.cos(theta + phi + mu), np.sin(theta + phi + mu)], -1)
    return O, n, phi


def neutral_offset(kin: Kinematics, theta: float, offset: float, phi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Points and unit tangents of the deformed neutral curve offset by ``offset`` along its normal."""
    return _neutral_offset(kin, theta, offset, phi)[:2]


def _neutral_offset(kin, theta, offset, phi):
    """:func:`neutral_offset`'s points and tangents, and the neutral curve's radius ρ(φ) there."""
    rho = kin.curve.radius(phi, order=0)[0]
    q, _ = kin.curve.log_slope(phi)
    mu = -np.arctan(q)
    ang = theta + phi
    P = rho[:, None] * np.stack([np.cos(ang), np.sin(ang)], -1)
    nrm = np.stack([np.cos(ang + mu), np.sin(ang + mu)], -1)
    tan = np.stack([-nrm[:, 1], nrm[:, 0]], -1)
    return P + offset * nrm, tan, rho


def flexspline_outline(tooth: ToothForm, kin: Kinematics, z_flex: int, theta: float | None = None,
                       n_arc: int = 9, n_land: int = 9) -> Outline:
    """The flexspline's toothed outer boundary, counter-clockwise.

    Undeformed (``theta=None``): every land is an exact arc about the axis.
    Deformed: teeth are carried rigidly by the neutral curve (the paper's model);
    the root lands follow the neutral curve offset by d/2, blended over their
    length onto the rigid teeth's root corners (a correction of a few µm).
    All teeth are placed at once (vectorised over the ring).
    """
    O, n, phi = tooth_frames(kin, z_flex, theta)
    local = flexspline_tooth_segments(tooth, kin.r_m, n_arc)
    # S1 → gear frame for every tooth: columns (ccw tangent, outward axis)
    R = np.stack([np.stack([-n[:, 1], n[:, 0]], -1), n], -1)          # (Z, 2, 2)
    placed = []
    for s in local:
        P = np.einsum("zij,kj->zki", R, s.points) + O[:, None, :]
        T = np.einsum("zij,kj->zki", R, s.tangents)
        C = np.einsum("zij,j->zi", R, s.center) + O
        placed.append((s, P, T, C))
    C_right = placed[-1][1][:, -1, :]
    C_left = placed[0][1][:, 0, :]
    nxt = np.roll(np.arange(z_flex), -1)
    if theta is None:
        lands = _undeformed_root_lands(C_right, C_left[nxt])
    else:
        lands = _deformed_root_lands(kin, theta, tooth.y_root, phi, phi[nxt], C_right, C_left[nxt], n_land)
    flip = bool(np.linalg.det(R[0]) < 0)                         # S1 → gear frame is a mirror
    segs: list[Curve] = []
    for i in range(z_flex):
        # each placed arc's nodes are the rotated nodes of the tooth's arc (computed for all teeth at once)
        for s, P, T, C in placed:
            segs.append(Arc(C[i], s.radius, P[i, 0], P[i, -1], s.ccw != flip, nodes=s.nodes, label=s.label,
                            tooth=i).seeded(P[i], T[i]))
        segs.append(lands[i])
    name = "flexspline" if theta is None else f"flexspline@{np.degrees(theta):.6g}deg"
    return Outline(segs, name=name, teeth=z_flex, meta={"theta": theta})


def _undeformed_root_lands(Ca: np.ndarray, Cb: np.ndarray) -> list[Arc]:
    out = []
    for i, (p, q) in enumerate(zip(Ca, Cb)):
        r = float(np.hypot(*p))
        a0 = np.arctan2(p[1], p[0])
        a1 = a0 + (np.arctan2(q[1], q[0]) - a0) % (2 * np.pi)
        out.append(arc_segment((0.0, 0.0), r, a0, a1, 5, "root-land", i).with_ends(p, q))
    return out


def deformed_root_land_points(kin, theta, offset, phi_a, phi_b, Ca, Cb, n, tangents=True):
    """Root lands between the rigid teeth, all at once: the neutral curve offset by d/2,
    blended over each land onto the root corners C of the two teeth it joins.

    Parameters
    ----------
    phi_a, phi_b : ndarray, shape (Z,)
        Polar angles of the teeth on either side of each land.
    Ca, Cb : ndarray, shape (Z, 2)
        The right root corner of the first tooth, the left one of the next.
    n : int
        Points per land.

    Returns
    -------
    points : ndarray, shape (Z, n, 2); tangents : same shape (unit), or None.
    """
    phi_b = np.where(phi_b < phi_a, phi_b + 2.0 * np.pi, phi_b)
    # neutral-curve angles whose offset points are nearest the two root corners: six Newton steps for
    # both corners of every land at once (the radius is the one the offset points were made with)
    C = np.concatenate([Ca, Cb])
    p = np.concatenate([phi_a, phi_b])
    for _ in range(6):
        P, T, rho = _neutral_offset(kin, theta, offset, p)
        p = p + np.einsum("ij,ij->i", C - P, T) / rho
    ends = np.split(p, 2)
    u = np.linspace(0.0, 1.0, n)
    span = ends[1] - ends[0]                                        # (Z,)
    phi = ends[0][:, None] + u[None, :] * span[:, None]             # (Z, n)
    P, _ = neutral_offset(kin, theta, offset, phi.ravel())
    P = P.reshape(*phi.shape, 2)
    ea, eb = Ca - P[:, 0], Cb - P[:, -1]
    pts = P + (1.0 - u)[None, :, None] * ea[:, None, :] + u[None, :, None] * eb[:, None, :]
    pts[:, 0], pts[:, -1] = Ca, Cb
    if not tangents:
        return pts, None
    h = 1e-6
    Pp = neutral_offset(kin, theta, offset, (phi + h * span[:, None]).ravel())[0].reshape(P.shape)
    Pm = neutral_offset(kin, theta, offset, (phi - h * span[:, None]).ravel())[0].reshape(P.shape)
    d = (Pp - Pm) / (2 * h) + (eb - ea)[:, None, :]
    d /= np.linalg.norm(d, axis=2, keepdims=True)
    return pts, d


def _deformed_root_lands(kin, theta, offset, phi_a, phi_b, Ca, Cb, n) -> list[Samples]:
    pts, d = deformed_root_land_points(kin, theta, offset, phi_a, phi_b, Ca, Cb, n)
    return [Samples(pts[i], d[i], label="root-land", tooth=i) for i in range(len(Ca))]
