"""The deformed flexspline body (hdgear.mesh.deformed): every section is the 2D assembled state at its own
w0, the field is continuous and round at the diaphragm, and the deformed mesh is a valid manifold at every
checked angle, for the paper's design and two others."""

from __future__ import annotations

import numpy as np
import pytest

from hdgear.analysis.assembly import Assembly, mesh_period
from hdgear.analysis.relief import section_solution
from hdgear.design import default_design
from hdgear.mesh.deformed import (DeformationField, axial_chord_error, axial_cuts, check_body, deformed_body,
                                  refine_axially)
from hdgear.solution import solve

#: the paper's design, and two others: another module and tooth numbers and arcs with a longer cup; a coarse
#: module-1 gear with a short cup and the cosine wave generator
OTHERS = {
    "second": dict(gear=dict(module=0.5, z_flex=120, z_circ=122),
                   tooth=dict(ha_coef=0.75, hf_coef=0.95, rho_a=0.8, rho_f=0.85, delta_deg=7.0, k=1.3),
                   flexspline=dict(d=0.5, cup_length=45.0), wave=dict(w0_coef=1.05)),
    "coarse": dict(gear={"module": 1.0, "z_flex": 60, "z_circ": 62}, tooth={"rho_a": 1.5, "rho_f": 1.6},
                   flexspline={"d": 1.0, "cup_length": 30.0}, wave={"w0_coef": 1.0, "shape": "cosine"}),
}


def _placed_teeth(field: DeformationField, local: np.ndarray, z: float) -> np.ndarray:
    """Every undeformed tooth's S1 points ``local`` (K, 2) in part coordinates at ``z``, (Zr·K, 3)."""
    ang = 2.0 * np.pi * np.arange(field.z_flex) / field.z_flex
    n = np.stack([np.cos(ang), np.sin(ang)], -1)
    t = np.stack([-n[:, 1], n[:, 0]], -1)
    P = field.r_m * n[:, None] + local[None, :, 0, None] * t[:, None] + local[None, :, 1, None] * n[:, None]
    return np.column_stack([P.reshape(-1, 2), np.full(P.size // 2, z)])


@pytest.fixture(scope="module")
def field(solution):
    return DeformationField(solution)


@pytest.mark.parametrize("z", [0.0, 1.3, 3.75, 6.1, 7.5])
def test_each_section_is_the_2d_assembled_state_at_its_w0(solution, field, z):
    """Teeth and root lands of the body's section at z against Assembly(section_solution(z)).state(θ):
    z = 0 is a level of the field, the others are interpolated between levels."""
    asm = Assembly(section_solution(solution, field.coning, z))
    for theta in (0.0, 0.37 * mesh_period(asm.z_circ), 1.1):
        st = asm.state(theta)
        X = field(_placed_teeth(field, asm.local_tooth, z), theta, tilt=False)[:, :2]
        assert np.abs(X.reshape(st.teeth.shape) - st.teeth).max() < 1e-5          # 0.01 µm
        nl = st.lands.shape[1]
        beta = field.beta_C + np.linspace(0.0, 1.0, nl) * (field.pitch - 2.0 * field.beta_C)
        a = 2.0 * np.pi * np.arange(field.z_flex)[:, None] / field.z_flex + beta[None]
        Q = field.r_C * np.stack([np.cos(a), np.sin(a)], -1).reshape(-1, 2)
        XL = field(np.column_stack([Q, np.full(len(Q), z)]), theta, tilt=False)[:, :2]
        assert np.abs(XL.reshape(st.lands.shape) - st.lands).max() < 1e-5


def test_inner_wall_lies_on_the_2d_inner_wall(solution, field):
    """The bore r_i goes onto the neutral curve offset by −d/2 (the 2D inner wall)."""
    from hdgear.geometry.gears import neutral_offset
    theta, z = 0.21, 2.0
    sol_z = section_solution(solution, field.coning, z)
    a = np.linspace(0.0, 2.0 * np.pi, 2000, endpoint=False)
    X = field(np.column_stack([field.r_i * np.cos(a), field.r_i * np.sin(a), np.full(len(a), z)]), theta,
              tilt=False)[:, :2]
    kin = sol_z.kinematics
    phi = np.arctan2(X[:, 1], X[:, 0]) - theta                   # a first guess; then the nearest point
    for _ in range(8):
        P, T = neutral_offset(kin, theta, -solution.tooth.y_root, phi)
        phi = phi + np.einsum("ij,ij->i", X - P, T) / kin.curve.radius(phi, order=0)[0]
    P, _ = neutral_offset(kin, theta, -solution.tooth.y_root, phi)
    assert np.linalg.norm(X - P, axis=1).max() < 1e-6


def test_field_is_continuous_across_the_tooth_and_land_sectors(field):
    """Just inside and outside a root corner's radial line, and across the root circle under a tooth."""
    theta, eps = 0.3, 1e-9
    pts = []
    for r in (field.r_i + 0.05, 0.5 * (field.r_i + field.r_C), field.r_C, field.r_C + 0.1):
        for b in (field.beta_C - eps, field.beta_C + eps, -field.beta_C - eps, -field.beta_C + eps):
            pts.append((r * np.cos(b + 7 * field.pitch), r * np.sin(b + 7 * field.pitch), 3.0))
    for b in (0.3 * field.beta_C, -0.8 * field.beta_C):
        for r in (field.r_C - eps, field.r_C + eps):
            pts.append((r * np.cos(b), r * np.sin(b), 3.0))
    X = field(np.array(pts), theta)
    assert np.abs(X[0::2] - X[1::2]).max() < 1e-6


def test_round_at_and_beyond_the_diaphragm(field):
    theta = 0.4
    rot = theta * (1.0 - field.z_circ / field.z_flex)
    a = np.linspace(0.0, 2.0 * np.pi, 50)
    for r, z in ((field.r_i + 0.1, field.coning.pivot), (field.r_i, field.coning.pivot + 0.5), (8.0, 33.0)):
        P = np.column_stack([r * np.cos(a), r * np.sin(a), np.full(len(a), z)])
        X = field(P, theta)
        R = np.column_stack([r * np.cos(a + rot), r * np.sin(a + rot), P[:, 2]])
        assert np.abs(X - R).max() < 1e-9


def test_tilt_and_axial_chord_on_the_paper_design(field, solution):
    """The tilt's size (stated in the README) and the chord error between the cut planes on the flanks."""
    assert field.tilt_size == pytest.approx(abs(field.coning.slope) * 0.8332, rel=0.01)   # ≈ 9.2 µm
    local = Assembly(solution).local_tooth
    err = axial_chord_error(field, _placed_teeth(field, local, 0.0)[::5, :2], axial_cuts(solution)[:1])
    assert err < 2e-5                                           # 0.011 µm, under the STL chord by 200×


# ---------------------------------------------------------------------------------- the bodies
def _flexspline_mesh(sol, tmp_path):
    """The flexspline's STEP, re-imported with OCC and triangulated as its STL is."""
    from hdgear.cad.export import write_step
    from hdgear.cad.parts import flexspline_solid
    from hdgear.cad.tessellate import step_triangulation
    path = write_step(flexspline_solid(sol), tmp_path / "flexspline.step")
    ex = sol.design.export
    return step_triangulation(path, ex.stl_linear, ex.stl_angular_deg)


@pytest.fixture(scope="module", params=["wei2025", "second", "coarse"])
def case(request, tmp_path_factory, solution):
    if request.param == "wei2025":
        sol = solution
    else:
        sol = solve(default_design().with_changes(name=request.param, **OTHERS[request.param]))
    V, F = _flexspline_mesh(sol, tmp_path_factory.mktemp(request.param))
    return sol, (V, F)


def test_deformed_body_is_a_valid_manifold_at_every_checked_angle(case):
    import manifold3d as m3
    import trimesh
    sol, (V, F) = case
    field = DeformationField(sol)
    V1, F1 = refine_axially(V, F, axial_cuts(sol))
    genus0 = m3.Manifold(m3.Mesh64(V1, F1.astype(np.uint64))).genus()
    vol0 = trimesh.Trimesh(V1, F1, process=False).volume
    # In a section the inextensible neutral layer keeps the wall's area and the teeth are rigid: without
    # the tilt the volume changes only by the land blends and the chords (measured 1.1e-5 on the paper's
    # design, 1.5e-5 on the coarse one). The tilt is a shear of the generatrix by β = dw/dz (not its exact
    # rotation), which thickens the horizontal section by up to β² (measured 2e-5 and 2.6e-4 of the volume
    # on those two, where β² is 1.2e-4 and 1.3e-3).
    flat = deformed_body((V, F), field, 0.0, tilt=False)
    assert abs(flat.volume / vol0 - 1.0) < 5e-5
    allowed = 5e-5 + field.coning.slope ** 2
    n = sol.design.check.angles
    for theta in np.arange(n) * mesh_period(sol.design.gear.z_circ) / n:
        body = deformed_body((V, F), field, theta)
        check = check_body(body, (V1, F1), field)
        assert check.ok, check
        assert check.genus == genus0 and check.sections >= 15
        assert 0.0 < check.volume_change < allowed, check


def test_the_check_finds_a_fold(case):
    """A tooth pushed a pitch sideways into its neighbour: the sections cross (the check can fail)."""
    sol, (V, F) = case
    field = DeformationField(sol)
    V1, F1 = refine_axially(V, F, axial_cuts(sol))
    body = deformed_body((V, F), field, 0.0)
    X = np.asarray(body.mesh.vertices).copy()
    r = np.hypot(V1[:, 0], V1[:, 1])
    a = np.arctan2(V1[:, 1], V1[:, 0])
    tooth0 = (r > field.r_C + 1e-6) & (np.abs(a) < field.beta_C) & (V1[:, 2] < field.coning.width)
    X[tooth0, 1] += 0.7 * field.pitch * field.r_m
    import trimesh
    from hdgear.mesh.deformed import DeformedBody, _manifold
    folded = DeformedBody(0.0, trimesh.Trimesh(X, F1, process=False), _manifold(X, F1, "folded"))
    assert check_body(folded, (V1, F1), field).crossing_sections > 0
    # and with the sections capped (as on a large cup's mesh, whose vertices sit at thousands of levels)
    import hdgear.mesh.deformed as D
    capped = D.fold_sections(V1[:, 2])
    few = capped[np.linspace(0, len(capped) - 1, 12).astype(int)]
    assert check_body(folded, (V1, F1), field, section_z=few).crossing_sections > 0


def test_the_fold_sections_are_capped_and_stay_off_the_vertex_levels():
    """Few vertex levels: a quarter, half and three quarters between each pair. Thousands (a large relieved
    cup): at most MAX_SECTIONS, one midway across the widest gap of each equal span of the height."""
    from hdgear.mesh.deformed import MAX_SECTIONS, fold_sections
    z = np.array([0.0, 1.0, 3.0, 3.0, 7.0])
    assert np.allclose(fold_sections(z), [0.25, 0.5, 0.75, 1.5, 2.0, 2.5, 4.0, 5.0, 6.0])
    rng = np.random.default_rng(3)
    z = np.concatenate([rng.uniform(0.0, 38.0, 20_000), [0.0, 38.0]])
    got = fold_sections(z)
    lv = np.unique(np.round(z, 6))
    k = np.searchsorted(lv, got)
    assert MAX_SECTIONS - 5 <= len(got) <= MAX_SECTIONS and np.all(np.diff(got) > 0)
    assert np.allclose(got, 0.5 * (lv[k - 1] + lv[k]))               # midway between two levels
    span = 38.0 / MAX_SECTIONS
    assert np.diff(got).max() < 2.5 * span                           # spread over the height
    # each is the widest gap of its span
    for g in got[::20]:
        j = int(g // span)
        inside = (0.5 * (lv[:-1] + lv[1:]) >= j * span) & (0.5 * (lv[:-1] + lv[1:]) < (j + 1) * span)
        i = np.searchsorted(lv, g)
        assert lv[i] - lv[i - 1] == pytest.approx(np.diff(lv)[inside].max())


def test_a_ring_flexspline_is_deformed_alike_in_every_section(tmp_path):
    """``[flexspline] type = "ring"``: one level, no tilt, the same 2D state at both faces; a valid body."""
    from conftest import COARSE
    sol = solve(default_design().with_changes(**{**COARSE, "flexspline": {**COARSE["flexspline"], "type": "ring"}}))
    field = DeformationField(sol)
    assert len(field.z_levels) == 1
    V, F = _flexspline_mesh(sol, tmp_path)
    body = deformed_body((V, F), field, 0.05)
    V1, F1 = refine_axially(V, F, axial_cuts(sol))
    assert check_body(body, (V1, F1), field).ok
    local = Assembly(sol).local_tooth
    ends = [field(_placed_teeth(field, local, z), 0.05) for z in (0.0, field.coning.width)]
    assert np.abs(ends[0][:, :2] - ends[1][:, :2]).max() == 0.0
    assert np.abs(ends[1][:, 2] - field.coning.width).max() == 0.0


def test_interpolation_between_the_z_levels(solution, field):
    """The field at any z against the same construction made at that z's own w0: under a nanometre on the
    face (measured 0.0002 µm), under 10 nm along the cup wall (0.002 µm at most, 2 mm from the diaphragm)."""
    from hdgear.mesh.deformed import _neutral_kinematics
    rng = np.random.default_rng(0)
    r = rng.uniform(field.r_i, field.r_C + 0.6, 5000)
    a = rng.uniform(-np.pi, np.pi, 5000)
    xy = np.column_stack([r * np.cos(a), r * np.sin(a)])
    c = field._classify(xy)
    for z in (0.4, 2.9, 5.3, 7.2, 12.0, 25.0, 35.0):
        kin = _neutral_kinematics(solution.design, float(field.coning.w0_coef_at(z)))
        X = field(np.column_stack([xy, np.full(len(xy), z)]), 0.7, tilt=False)[:, :2]
        Y, _ = field._level(kin, 0.7, c)
        assert np.abs(X - Y).max() < (1e-6 if z <= field.coning.width else 1e-5), z


def test_the_field_on_threads_is_the_field(field, monkeypatch):
    """Many points are deformed in chunks on threads: the same numbers, bit for bit, as all at once."""
    import hdgear.mesh.deformed as D
    rng = np.random.default_rng(11)
    n = 30_000
    a = rng.uniform(0.0, 2.0 * np.pi, n)
    r = field.r_m + rng.uniform(-1.0, 1.5, n)
    P = np.column_stack([r * np.cos(a), r * np.sin(a), rng.uniform(0.0, field.coning.pivot, n)])
    whole = field._deform(P, 0.37, True)
    monkeypatch.setattr(D, "THREADED_POINTS", 1000)
    monkeypatch.setattr("hdgear.child.os.sched_getaffinity", lambda pid: {0, 1}, raising=False)
    assert np.array_equal(field(P, 0.37), whole)


def test_a_cam_wave_generator_is_deformed_on_one_thread(monkeypatch):
    """The cam's rho comes from a Newton iteration run until the whole batch converges, so a chunk's last bits
    depend on the chunk: its field stays on one thread, and so gives the same numbers on any machine."""
    import hdgear.mesh.deformed as D
    from conftest import COARSE
    sol = solve(default_design().with_changes(**COARSE).with_changes(wave={"shape": "cam", "w0_coef": 1.0}))
    field = D.DeformationField(sol)
    rng = np.random.default_rng(2)
    n = 20_000
    a = rng.uniform(0.0, 2.0 * np.pi, n)
    r = field.r_m + rng.uniform(-1.0, 1.5, n)
    # in order of angle, as a mesh's vertices come: chunks of it converge in different numbers of steps
    P = np.column_stack([r * np.cos(a), r * np.sin(a), rng.uniform(0.0, field.coning.pivot, n)])[np.argsort(a)]
    whole = field._deform(P, 0.21, True)
    monkeypatch.setattr(D, "THREADED_POINTS", 1000)
    monkeypatch.setattr("hdgear.child.os.sched_getaffinity", lambda pid: {0, 1, 2, 3}, raising=False)
    assert np.array_equal(field(P, 0.21), whole)
