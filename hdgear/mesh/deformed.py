"""The deformed flexspline as a 3D body: the undeformed part's mesh carried into the assembled state.

:class:`DeformationField` maps a point of the undeformed flexspline part (x, y, z in
part coordinates, mm; z = 0 the open end) to where it sits at wave-generator angle θ.
In every transverse section it is the 2D method's assembled state (docs/method.md §7,
:meth:`hdgear.analysis.assembly.Assembly.state`) at that section's own w0 (the coning
law of :class:`hdgear.geometry.coning.Coning`):

* **teeth** (undeformed radius ≥ the root corners', between tooth i's root corners C):
  rigid in tooth i's frame, ``O_i + x·t_i + y·n_i`` with (x, y) the point's S1
  coordinates: the 2D teeth to round-off;
* **root lands** (radius r_C; above it, where a land sector has no material, the land
  point carried out along the corners' radial lines, so the field stays continuous, between tooth i's right corner and tooth i+1's left one, at
  the fraction u of the angle between them): the 2D land, the neutral curve offset by
  d/2 at the neutral angle linear in u between the two land ends, blended linearly in u
  onto the two rigid corners;
* **below the root** (rim interior, inner wall, the cup wall): the shell map, the point
  on the deformed neutral curve offset along its normal by the point's height
  h = r − r_m, at a neutral angle piecewise linear in the polar angle (linear in u
  over a land as above, linear between the land ends on either side of a tooth), plus
  the correction that makes the root circle r_C land on the 2D lands and the rigid
  teeth, faded linearly to nothing at the inner wall r_i; the inner wall is therefore
  the 2D inner wall (the neutral curve offset by −d/2);
* **round** (inside the bore, the diaphragm's hub: radius below midway between hub and
  bore; every point at z ≥ the diaphragm's plane): the rigid rotation the kinematics give the flexspline at θ when
  w0 → 0, by θ·(1 − Zc/Zr).

Every piece meets its neighbours (the field is continuous), so a closed mesh stays
closed. Axially the field is sampled at :data:`LEVELS` z levels on [0, z_p]
(Chebyshev–Lobatto nodes: the open end and the diaphragm's plane are nodes) and each
vertex's position is the interpolating polynomial at its own z; at z_p the level is
the rigid rotation itself. The generatrix tilt moves a point at height h above the
neutral layer by −h·∂w/∂z along the axis (w the neutral layer's radial displacement at
the point's neutral angle, ∂w/∂z from the same polynomial); zero on and beyond z_p and
for the round region. A ring flexspline has one level and no tilt.

The levels away from the toothed face run at a w0 the design itself would refuse
(its teeth would never leave mesh there): the cup wall has no teeth, so only its
neutral curve is wanted, which :func:`_neutral_kinematics` makes without the mesh's
checks.

The undeformed part's triangles are long along the axis (ruled faces end to end):
:func:`refine_axially` cuts them at planes z = c so the deformed surface follows the
field between them (:data:`RIM_CUTS` over the face width, :data:`WALL_CUTS` along the cup
wall); the chord error that remains is measured by :func:`axial_chord_error`.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass, fields

import manifold3d as m3
import numpy as np
import trimesh

from ..errors import KernelError

__all__ = ["DeformationField", "DeformedBody", "BodyCheck", "deformed_body", "refine_axially", "axial_cuts",
           "axial_chord_error", "check_body", "fold_sections", "LEVELS", "RIM_CUTS", "WALL_CUTS"]

#: z levels of the field along [0, z_p] (Chebyshev–Lobatto nodes, both ends included).
LEVELS = 12
#: Points from which :class:`DeformationField` deforms on threads
THREADED_POINTS = 200_000
#: Axial cut planes over the toothed face (the face split into RIM_CUTS + 1 slabs).
RIM_CUTS = 1
#: Axial cut planes along the cup wall between the face and the diaphragm.
WALL_CUTS = 2
_ON_PLANE = 1e-9      # mm: a vertex this close to a cut plane lies on it


def _neutral_kinematics(design, w0_coef: float):
    """The exact rotation relation of ``design`` at ``w0_coef``, without the design's checks on the mesh.

    The design is copied field by field (its frozen dataclasses are not re-validated: at the small
    w0 of a cup wall's far sections the teeth would never leave mesh, which concerns the teeth, not
    the neutral curve); the cam's axes are derived again, as :meth:`Coning.section_design` does.
    """
    from ..design import Design
    from ..geometry.neutral import Kinematics
    if w0_coef == design.wave.w0_coef:
        return Kinematics(design)
    wave = copy.copy(design.wave)
    object.__setattr__(wave, "w0_coef", float(w0_coef))
    from ..geometry.wave import SHAPES
    for key in SHAPES[design.wave.shape].derived_keys:       # derived from w0 (the cam's axes ...)
        object.__setattr__(wave, key, None)
    d = object.__new__(Design)
    for f in fields(Design):
        object.__setattr__(d, f.name, getattr(design, f.name))
    object.__setattr__(d, "wave", wave)
    return Kinematics(d)


class DeformationField:
    """Where each point of the undeformed flexspline part sits at wave-generator angle θ.

    Parameters
    ----------
    solution : hdgear.solution.Solution
        The design's solution (its tooth and kinematics; the sections' kinematics are made here).
    levels : int
        z levels along [0, z_p] for a cup (see the module doc); a ring uses one.
    """

    def __init__(self, solution, levels: int = LEVELS):
        from ..geometry.coning import Coning
        from ..geometry.gears import flexspline_tooth_segments
        d = solution.design
        self.solution = solution
        self.coning = Coning.of(d)
        self.r_m = float(solution.kinematics.r_m)
        self.z_flex, self.z_circ = d.gear.z_flex, d.gear.z_circ
        self.y_root = float(solution.tooth.y_root)
        self.r_i = float(d.derived.r_inner_flex)
        # inside the bore only the diaphragm and its hub (r ≤ r_hub) have material: a point nearer the axis
        # than midway between hub and bore is round (the bore's own chord points, a little inside r_i, are not)
        hub = 0.5 * d.resolved_values()["flexspline"]["hub_diameter"]
        self.r_round = 0.5 * (hub + self.r_i) if self.coning.cup else 0.0
        corner = flexspline_tooth_segments(solution.tooth, self.r_m, 9)[0].points[0]   # the left root corner C
        self.corner = np.array([-abs(corner[0]), corner[1]])
        self.r_C = float(np.hypot(corner[0], corner[1] + self.r_m))
        self.beta_C = float(np.arctan2(abs(corner[0]), corner[1] + self.r_m))
        self.pitch = 2.0 * np.pi / self.z_flex
        if self.coning.cup:
            k = np.arange(levels)
            self.z_levels = 0.5 * self.coning.pivot * (1.0 - np.cos(np.pi * k / (levels - 1)))
            self.z_levels[-1] = self.coning.pivot
            w = self.coning.w0_coef_at(self.z_levels)
            self.kinematics = [_neutral_kinematics(d, float(v)) for v in w[:-1]] + [None]   # None: round
        else:
            self.z_levels = np.array([0.0])
            self.kinematics = [solution.kinematics]

    # ------------------------------------------------------------------ one level
    def rotation(self, theta: float) -> float:
        """The round flexspline's rigid rotation at θ (w0 → 0 in tooth_frames), rad."""
        return float(theta) * (1.0 - self.z_circ / self.z_flex)

    def _classify(self, xy: np.ndarray) -> dict:
        """Per point: tooth index, angle from its tooth's axis, radius, region, land fraction."""
        r = np.hypot(xy[:, 0], xy[:, 1])
        alpha = np.arctan2(xy[:, 1], xy[:, 0])
        i = np.rint(alpha / self.pitch).astype(int)
        beta = alpha - i * self.pitch
        i %= self.z_flex
        in_tooth = np.abs(beta) <= self.beta_C * (1.0 + 1e-12)
        region = np.where(r < self.r_round, 3, np.where(in_tooth, np.where(r >= self.r_C - 1e-9, 0, 1), 2))
        right = beta > 0.0                                 # a land point right of its nearest tooth: land i
        land = np.where(right, i, (i - 1) % self.z_flex)
        span = self.pitch - 2.0 * self.beta_C
        u = np.where(right, beta - self.beta_C, beta + self.pitch - self.beta_C) / span
        v = (beta + self.beta_C) / (2.0 * self.beta_C)     # across a tooth sector, left corner 0 → right 1
        local = np.stack([r * np.sin(beta), r * np.cos(beta) - self.r_m], -1)   # S1: x along t (ccw), y along n
        return {"r": r, "i": i, "beta": beta, "region": region, "land": land, "u": np.clip(u, 0.0, 1.0),
                "v": np.clip(v, 0.0, 1.0), "local": local}

    def _level(self, kin, theta: float, c: dict) -> tuple[np.ndarray, np.ndarray]:
        """(deformed xy (N, 2), neutral radial displacement w (N,)) of the points ``c`` (none round) at one level."""
        from ..geometry.gears import neutral_offset, tooth_frames
        O, n, phi = tooth_frames(kin, self.z_flex, theta)
        t = np.stack([-n[:, 1], n[:, 0]], -1)
        rig = lambda k, p: O[k] + p[:, 0, None] * t[k] + p[:, 1, None] * n[k]   # noqa: E731
        idx = np.arange(self.z_flex)
        right_c = np.array([-self.corner[0], self.corner[1]])
        CR = rig(idx, np.broadcast_to(right_c, (self.z_flex, 2)))
        CL = rig(idx, np.broadcast_to(self.corner, (self.z_flex, 2)))
        nxt = np.roll(idx, -1)
        # the land ends as deformed_root_land_points finds them (the same iteration, so the same lands)
        phi_a, phi_b = phi, np.roll(phi, -1)
        phi_b = np.where(phi_b < phi_a, phi_b + 2.0 * np.pi, phi_b)
        ends = []
        for C, guess in ((CR, phi_a), (CL[nxt], phi_b)):
            p = guess.copy()
            for _ in range(6):
                P, T = neutral_offset(kin, theta, self.y_root, p)
                rho = kin.curve.radius(p, order=0)[0]
                p = p + np.einsum("ij,ij->i", C - P, T) / rho
            ends.append(p)
        ea = CR - neutral_offset(kin, theta, self.y_root, ends[0])[0]
        eb = CL[nxt] - neutral_offset(kin, theta, self.y_root, ends[1])[0]
        region, r = c["region"], c["r"]
        land, u, i, v = c["land"], c["u"], c["i"], c["v"]
        # the neutral angle of every point: linear in u over a land, linear in v between a tooth's land ends
        prev = (i - 1) % self.z_flex
        left_end = ends[1][prev]
        left_end = ends[0][i] + (left_end - ends[0][i] + np.pi) % (2.0 * np.pi) - np.pi
        left_end = np.where(left_end > ends[0][i], left_end - 2.0 * np.pi, left_end)
        ph = np.where(region == 2, ends[0][land] + u * (ends[1][land] - ends[0][land]),
                      left_end + v * (ends[0][i] - left_end))
        rho = kin.curve.radius(ph, order=0)[0]
        # a point of a tooth (region 0) moves with its tooth's frame; only the others need the shell below
        rigid = region == 0
        X = np.empty((len(r), 2))
        X[rigid] = rig(i[rigid], c["local"][rigid])
        soft = ~rigid
        if soft.any():
            X[soft] = self._shell(kin, theta, ph[soft], rho[soft], r[soft], region[soft], land[soft], u[soft],
                                  i[soft], c["beta"][soft], ea, eb, t, n, nxt, rig)
        return X, rho - self.r_m

    def _shell(self, kin, theta, ph, rho, r, region, land, u, i, beta, ea, eb, t, n, nxt, rig) -> np.ndarray:
        """The deformed xy of the points off the teeth: the wall's shell, blended into the lands and the
        teeth's roots."""
        q, _ = kin.curve.log_slope(ph)
        mu = -np.arctan(q)
        base = rho[:, None] * np.stack([np.cos(theta + ph), np.sin(theta + ph)], -1)
        nrm = np.stack([np.cos(theta + ph + mu), np.sin(theta + ph + mu)], -1)
        h = r - self.r_m
        h_C = self.r_C - self.r_m
        shell = base + h[:, None] * nrm
        # where the root circle r_C goes: the 2D land, or the rigid tooth
        on_land = base + self.y_root * nrm + (1.0 - u)[:, None] * ea[land] + u[:, None] * eb[land]
        pc = np.stack([self.r_C * np.sin(beta), self.r_C * np.cos(beta) - self.r_m], -1)
        on_tooth = rig(i, pc)
        target = np.where((region == 2)[:, None], on_land, on_tooth)
        s = np.clip((r - self.r_i) / (self.r_C - self.r_i), 0.0, 1.0)
        X = shell + s[:, None] * (target - (base + h_C * nrm))
        # above the root circle in a land sector (no material; a flank chord's cut point may lie there): the
        # 2D land point carried out along the corners' radial lines, blended in u (continuous with the teeth)
        up = (region == 2) & (r > self.r_C)
        if up.any():
            sb, cb = np.sin(self.beta_C), np.cos(self.beta_C)
            j, uu = land[up], u[up][:, None]
            out_dir = (1.0 - uu) * (sb * t[j] + cb * n[j]) + uu * (-sb * t[nxt[j]] + cb * n[nxt[j]])
            X[up] = on_land[up] + (r[up] - self.r_C)[:, None] * out_dir
        return X

    # ------------------------------------------------------------------ the field
    def __call__(self, points: np.ndarray, theta: float, tilt: bool = True) -> np.ndarray:
        """The deformed points (N, 3) of undeformed part points ``points`` (N, 3) at θ (rad).

        Many points (a large cup's mesh: 2.3 million vertices, 11 s on one core) are deformed in chunks on
        threads, one per core (at most 4): numpy's array operations release the interpreter lock, and each
        point's arithmetic is its own, so the result is the same bit for bit (for a wave generator whose rho
        is ``pointwise``: not the cam's, which stays on one thread). The first chunk is done alone, so that
        whatever the kinematics compute once and keep is computed before the others run.
        """
        P = np.asarray(points, float)
        from ..child import MAX_WORKERS, usable_cores
        workers = usable_cores(MAX_WORKERS)
        pointwise = all(kin is None or kin.curve.pointwise for kin in self.kinematics)
        if workers < 2 or len(P) < THREADED_POINTS or not pointwise:
            return self._deform(P, theta, tilt)
        from ..child import thread_map
        chunks = np.array_split(P, 4 * workers)
        first = self._deform(chunks[0], theta, tilt)
        rest = thread_map(lambda c: self._deform(c, theta, tilt), chunks[1:], workers, name="hdgear-deform")
        return np.concatenate([first] + rest)

    def _deform(self, points: np.ndarray, theta: float, tilt: bool) -> np.ndarray:
        P = points
        out = P.copy()
        rot = self.rotation(theta)
        out[:, :2] = _rotate(P[:, :2], rot)
        c = self._classify(P[:, :2])
        z = P[:, 2]
        live = c["region"] != 3
        if self.coning.cup:
            live &= z < self.coning.pivot
        if not live.any():
            return out
        cl = {k: val[live] for k, val in c.items()}
        xy0 = P[live, :2]
        vals = []
        for kin in self.kinematics:
            if kin is None:
                vals.append((_rotate(xy0, rot), np.zeros(len(xy0))))
            else:
                vals.append(self._level(kin, theta, cl))
        if len(vals) == 1:
            out[live, :2] = vals[0][0]
            return out
        from numpy.polynomial import chebyshev as cheb
        Y = np.stack([np.column_stack([X, w]) for X, w in vals])            # (K, n, 3)
        K = len(vals)
        nodes = -np.cos(np.pi * np.arange(K) / (K - 1))
        # the interpolating polynomial through the K nodes: a square Chebyshev–Vandermonde system
        # (chebfit's least squares gives the same coefficients, four times slower on 20,000 vertices)
        coef = np.linalg.solve(cheb.chebvander(nodes, K - 1), Y.reshape(K, -1)).reshape(K, -1, 3)
        x = 2.0 * np.clip(z[live], 0.0, self.coning.pivot) / self.coning.pivot - 1.0
        for a in range(2):
            out[live, a] = cheb.chebval(x, coef[:, :, a], tensor=False)
        if tilt:
            dw_dz = cheb.chebval(x, cheb.chebder(coef[:, :, 2], axis=0), tensor=False) * 2.0 / self.coning.pivot
            out[live, 2] -= (cl["r"] - self.r_m) * dw_dz
        return out

    @property
    def tilt_size(self) -> float:
        """The largest axial displacement the tilt gives a tooth, mm: |dw/dz| on the major axis times the tip's
        height above the neutral layer."""
        A = np.asarray(self.solution.tooth.A, float)
        return float(abs(self.coning.slope) * (np.hypot(A[0], A[1] + self.r_m) - self.r_m))


def _rotate(xy: np.ndarray, angle: float) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    return np.stack([c * xy[:, 0] - s * xy[:, 1], s * xy[:, 0] + c * xy[:, 1]], -1)


# ---------------------------------------------------------------------------- tessellation
def axial_cuts(solution, rim: int = RIM_CUTS, wall: int = WALL_CUTS) -> np.ndarray:
    """The cut planes' z (mm): ``rim`` evenly inside the toothed face, ``wall`` along the cup wall (none for
    a ring)."""
    from ..geometry.coning import Coning
    c = Coning.of(solution.design)
    z = list(np.linspace(0.0, c.width, rim + 2)[1:-1])
    if c.cup:
        z += list(np.linspace(c.width, c.pivot, wall + 2)[1:-1])
    return np.array(z)


def refine_axially(vertices: np.ndarray, faces: np.ndarray, cuts) -> tuple[np.ndarray, np.ndarray]:
    """Split every triangle crossing a plane z = c (c in ``cuts``) along it; returns (vertices, faces).

    A new vertex is made once per crossed edge (so neighbours share it and the mesh stays closed), on
    the plane exactly; triangles keep their orientation."""
    V = np.asarray(vertices, float)
    F = np.asarray(faces, np.int64)
    for c in cuts:
        d = V[:, 2] - c
        side = np.where(np.abs(d) <= _ON_PLANE, 0, np.sign(d)).astype(int)
        S = side[F]                                                    # (F, 3)
        E = np.stack([F, np.roll(F, -1, axis=1)], -1)                  # edges k → k+1, (F, 3, 2)
        cross = S * np.roll(S, -1, axis=1) < 0                          # (F, 3)
        if not cross.any():
            continue
        e = np.sort(E[cross], axis=1)
        key, inv = np.unique(e, axis=0, return_inverse=True)
        a, b = V[key[:, 0]], V[key[:, 1]]
        tt = (c - a[:, 2]) / (b[:, 2] - a[:, 2])
        new = a + tt[:, None] * (b - a)
        new[:, 2] = c
        new_idx = np.full(cross.shape, -1, np.int64)
        new_idx[cross] = len(V) + inv.ravel()
        V = np.vstack([V, new])
        nc = cross.sum(axis=1)
        keep = [F[nc == 0]]
        # two crossed edges: the lone vertex k has edges (k-1 → k) and (k → k+1) crossed
        two = np.nonzero(nc == 2)[0]
        if len(two):
            cr = cross[two]
            lone = np.where(cr[:, 0] & cr[:, 2], 0, np.where(cr[:, 0] & cr[:, 1], 1, 2))
            A = F[two, lone]
            B = F[two, (lone + 1) % 3]
            C = F[two, (lone + 2) % 3]
            p = new_idx[two, lone]                      # on edge lone → lone+1
            q = new_idx[two, (lone + 2) % 3]            # on edge lone+2 → lone
            keep += [np.stack([A, p, q], -1), np.stack([p, B, C], -1), np.stack([p, C, q], -1)]
        one = np.nonzero(nc == 1)[0]
        if len(one):
            k = np.argmax(cross[one], axis=1)           # the crossed edge k → k+1; vertex k+2 is on the plane
            A = F[one, (k + 2) % 3]
            B = F[one, k]
            C = F[one, (k + 1) % 3]
            p = new_idx[one, k]
            keep += [np.stack([A, B, p], -1), np.stack([A, p, C], -1)]
        F = np.concatenate(keep)
    return V, F


def axial_chord_error(field: DeformationField, points: np.ndarray, cuts, theta: float = 0.0,
                      samples: int = 4) -> float:
    """Largest distance, mm, between the field and its chord between neighbouring cut planes, over ``points``
    (N, 2) in the undeformed section, every slab of the face and ``samples`` points inside each."""
    zs = np.concatenate([[0.0], np.asarray(cuts, float)[np.asarray(cuts) < field.coning.width + 1e-9],
                         [field.coning.width]])
    worst = 0.0
    P = np.asarray(points, float)
    for z0, z1 in zip(zs[:-1], zs[1:]):
        at = lambda z: field(np.column_stack([P, np.full(len(P), z)]), theta)   # noqa: E731
        X0, X1 = at(z0), at(z1)
        for f in np.arange(1, samples + 1) / (samples + 1):
            Xm = at(z0 + f * (z1 - z0))
            chord = X0 + f * (X1 - X0)
            worst = max(worst, float(np.abs(Xm[:, :2] - chord[:, :2]).max()))
    return worst


# ---------------------------------------------------------------------------- the body
@dataclass
class DeformedBody:
    """The deformed flexspline at one angle.

    Attributes
    ----------
    theta : float
        Wave-generator angle, rad.
    mesh : trimesh.Trimesh
        The deformed triangles (the undeformed mesh's, refined axially), part coordinates, mm.
    manifold : manifold3d.Manifold
        The same mesh as a manifold (status NoError).
    """

    theta: float
    mesh: trimesh.Trimesh
    manifold: m3.Manifold

    @property
    def volume(self) -> float:
        return float(self.manifold.volume())


def _manifold(V: np.ndarray, F: np.ndarray, what: str) -> m3.Manifold:
    solid = m3.Manifold(m3.Mesh64(np.ascontiguousarray(V, np.float64), np.ascontiguousarray(F, np.uint64)))
    status = solid.status()
    if status != m3.Error.NoError:
        raise KernelError(f"manifold3d: {what} is not a manifold (status {status.name}); report the design")
    return solid


def deformed_body(mesh, solution_or_field, theta: float, cuts=None, tilt: bool = True) -> DeformedBody:
    """The undeformed flexspline mesh ``mesh`` (trimesh, or (vertices, faces)) deformed to θ (rad).

    ``solution_or_field``: a Solution (a :class:`DeformationField` is made for it) or a field. ``cuts``:
    the axial cut planes (default :func:`axial_cuts`; ``()`` for none). Raises
    :class:`~hdgear.errors.KernelError` when the result is not a manifold.
    """
    field = solution_or_field if isinstance(solution_or_field, DeformationField) else \
        DeformationField(solution_or_field)
    V, F = _arrays(mesh)
    if cuts is None:
        cuts = axial_cuts(field.solution)
    V, F = refine_axially(V, F, cuts)
    X = field(V, theta, tilt=tilt)
    body = trimesh.Trimesh(vertices=X, faces=F, process=False)
    return DeformedBody(float(theta), body, _manifold(X, F, f"the deformed flexspline at θ = {theta:.6g} rad"))


def _arrays(mesh) -> tuple[np.ndarray, np.ndarray]:
    if isinstance(mesh, trimesh.Trimesh):
        return np.asarray(mesh.vertices, float), np.asarray(mesh.faces, np.int64)
    V, F = mesh
    return np.asarray(V, float), np.asarray(F, np.int64)


# ---------------------------------------------------------------------------- checks
@dataclass(frozen=True)
class BodyCheck:
    """What :func:`check_body` measured on one deformed body."""

    status: str
    watertight: bool
    winding_consistent: bool
    genus: int
    volume: float
    volume_change: float           # relative to the undeformed mesh's volume
    min_normal_dot: float          # smallest cos between a triangle's normal and its undeformed one (rotated),
    #                                over the triangles whose height is at least FOLD_TOL (a sliver's normal is noise)
    sections: int                  # transverse sections tested
    crossing_sections: int         # of those, how many had crossing edges (a self-intersection)

    @property
    def ok(self) -> bool:
        return (self.status == "NoError" and self.watertight and self.winding_consistent and self.volume > 0
                and self.min_normal_dot > 0.0 and self.crossing_sections == 0)


def check_body(body: DeformedBody, undeformed, field: DeformationField, section_z=None) -> BodyCheck:
    """Validity of a deformed body: manifold status, closed and consistently wound, positive volume within
    what inextensibility allows of the undeformed one, no triangle turned over, and no transverse section
    whose edges cross by more than :data:`FOLD_TOL` (a self-intersection of the surface shows in the sections
    through it).

    ``undeformed``: the undeformed mesh (trimesh or arrays), refined the same way (the vertex order must
    match ``body.mesh``). ``section_z``: z of the sections tested (default: at a quarter, half and three quarters
    between the undeformed mesh's vertex levels, where the tilt of a few µm brings no vertex onto the plane).
    """
    import shapely
    V0, F0 = _arrays(undeformed)
    m = body.mesh
    if len(F0) != len(m.faces):
        raise ValueError("the undeformed mesh is not the body's (refine it the same way)")
    vol0 = float(trimesh.Trimesh(V0, F0, process=False).volume)
    rot = field.rotation(body.theta)
    V0r = np.column_stack([_rotate(V0[:, :2], rot), V0[:, 2]])
    n0 = _normals(V0r, F0)
    n1 = _normals(np.asarray(m.vertices), F0)
    dots = np.einsum("ij,ij->i", n0, n1)
    # a sliver's normal means nothing: OCC's mesher leaves triangles some 10 nm high along the relieved rim's
    # strip edges, and a deformation of a few nm turns them over (cos -0.8 on the coarse test design) without
    # any fold of the surface; such a fold, if it were one, shows in the sections below
    dots = dots[_heights(V0, F0) >= FOLD_TOL]
    if section_z is None:
        section_z = fold_sections(V0[:, 2])
    V1 = np.asarray(m.vertices)
    Z = V1[F0, 2]
    lo, hi = Z.min(axis=1), Z.max(axis=1)
    crossing = sum(_fold(seg) > FOLD_TOL
                   for seg in (_section(V1, F0[(lo < z) & (hi > z)], float(z)) for z in section_z) if len(seg))
    return BodyCheck(status=body.manifold.status().name, watertight=bool(m.is_watertight),
                     winding_consistent=bool(m.is_winding_consistent), genus=int(body.manifold.genus()),
                     volume=body.volume, volume_change=body.volume / vol0 - 1.0,
                     min_normal_dot=float(dots.min()), sections=len(section_z), crossing_sections=crossing)


#: Most transverse sections :func:`check_body` tests by default (each costs a pass over every triangle and
#: a simplicity test of its edges; a large relieved cup's mesh has thousands of vertex levels)
MAX_SECTIONS = 240


def fold_sections(z) -> np.ndarray:
    """The z of the sections :func:`check_body` tests on a mesh whose vertices have these ``z``: at a
    quarter, half and three quarters between neighbouring vertex levels (where the tilt of a few µm brings
    no vertex onto the plane). Where that makes more than :data:`MAX_SECTIONS` (OCC's mesh of a large
    relieved cup puts its flank vertices at thousands of levels: 14,529 sections on a 220-tooth cup, 28
    minutes), the mesh's height is split into MAX_SECTIONS equal spans, and each span is tested
    midway across its widest gap between vertex levels."""
    lv = np.unique(np.round(np.asarray(z, float), 6))
    if len(lv) < 2:
        return np.zeros(0)
    gap = np.diff(lv)
    if 3 * len(gap) <= MAX_SECTIONS:
        return (lv[:-1, None] + np.array([0.25, 0.5, 0.75])[None] * gap[:, None]).ravel()
    mid = 0.5 * (lv[:-1] + lv[1:])
    span = np.minimum((mid - lv[0]) * MAX_SECTIONS // (lv[-1] - lv[0]), MAX_SECTIONS - 1).astype(int)
    out = []
    for k in np.unique(span):
        i = np.nonzero(span == k)[0]
        out.append(mid[i[np.argmax(gap[i])]])
    return np.array(out)


#: mm: a section's edges that cross by less than this are not counted as a fold (the checks' polygons are
#: good to 0.1 µm; where a sliver triangle at a sharp corner of the relieved rim leans with the tilt, its
#: section can cross its neighbour's by some 30 nm)
FOLD_TOL = 1e-4


def _fold(seg: np.ndarray) -> float:
    """How far the crossing edges of a section (n, 2, 2) cross: for each crossing pair the smallest distance
    of an end point of one to the other; the largest over the pairs (0: nothing crosses)."""
    import shapely
    n = len(seg)
    # one MultiLineString straight from the coordinates (a fifth of the cost of n LineStrings first)
    whole = shapely.from_ragged_array(shapely.GeometryType.MULTILINESTRING, seg.reshape(-1, 2),
                                      (np.arange(0, 2 * n + 1, 2), np.array([0, n])))[0]
    if shapely.is_simple(whole):
        return 0.0
    lines = shapely.linestrings(seg)
    a, b = shapely.STRtree(lines).query(lines, predicate="crosses")
    if a.size == 0:
        return float("inf")                     # not simple, but no two edges cross: a repeated edge
    ends_a, ends_b = shapely.points(seg[a].reshape(-1, 2)), shapely.points(seg[b].reshape(-1, 2))
    da = shapely.distance(ends_a, np.repeat(lines[b], 2)).reshape(-1, 2).min(axis=1)
    db = shapely.distance(ends_b, np.repeat(lines[a], 2)).reshape(-1, 2).min(axis=1)
    return float(np.minimum(da, db).max())


def _section(V: np.ndarray, F: np.ndarray, z: float) -> np.ndarray:
    """The plane z's section of a closed mesh as segments (n, 2, 2): one point per crossed edge, so
    neighbouring triangles' segments share their end points bit for bit (no vertex may lie on the plane)."""
    S = V[F, 2] > z                                                    # (F, 3)
    cross = S != np.roll(S, -1, axis=1)                                 # edge k → k+1 crosses
    hit = cross.sum(axis=1) == 2
    E = np.sort(np.stack([F, np.roll(F, -1, axis=1)], -1)[hit], axis=-1)   # (h, 3, 2)
    c = cross[hit]
    a, b = V[E[..., 0]], V[E[..., 1]]
    t = (z - a[..., 2]) / np.where(c, b[..., 2] - a[..., 2], 1.0)
    P = (a + t[..., None] * (b - a))[..., :2]                           # (h, 3, 2)
    return P[c].reshape(-1, 2, 2)


def _heights(V: np.ndarray, F: np.ndarray) -> np.ndarray:
    """Each triangle's smallest height (twice its area over its longest edge), mm."""
    T = V[F]
    longest = np.linalg.norm(np.roll(T, -1, axis=1) - T, axis=2).max(axis=1)
    return np.linalg.norm(np.cross(T[:, 1] - T[:, 0], T[:, 2] - T[:, 0]), axis=1) / np.maximum(longest, 1e-300)


def _normals(V: np.ndarray, F: np.ndarray) -> np.ndarray:
    n = np.cross(V[F[:, 1]] - V[F[:, 0]], V[F[:, 2]] - V[F[:, 0]])
    return n / np.linalg.norm(n, axis=1)[:, None]
