"""Wave generators (``[wave] shape``): ellipse, cosine and cam, each against computations of its own.

Every shape's neutral curve is checked from its defining formula, not from the solver's
radius: the perimeter from a dense polyline of points made here, the cam from the offset
of its ellipse point by point and its semi-axes from a quadrature and a root finder written
here. Each new shape then gets the paper design's battery on a modest 60-tooth design:
envelope roots at round-off, the circular spline's tooth space holding the swept flexspline
tooth, a valid wave-generator solid, a watertight STL, a closed DXF and a clean `hdgear check`.
"""

from __future__ import annotations

import math
import subprocess
import sys

import numpy as np
import pytest
import shapely
from scipy.integrate import quad
from scipy.optimize import brentq

from hdgear.design import Design, default_design, load_design
from hdgear.errors import DesignError
from hdgear.geometry.neutral import Kinematics
from hdgear.solution import solve
from test_circular_spline import _swept_teeth, _worst_outside

# quad at 1e-14 reports round-off limits it cannot beat; the comparison bounds below decide
pytestmark = pytest.mark.filterwarnings("ignore::scipy.integrate.IntegrationWarning")

UM = 1e-3
SHAPES = ("ellipse", "cosine", "cam")

#: a modest design (60/62 teeth, m = 1 mm) that is conjugate with every shape
COARSE = dict(gear={"module": 1.0, "z_flex": 60, "z_circ": 62}, tooth={"rho_a": 1.5, "rho_f": 1.6},
              flexspline={"d": 1.0}, wave={"w0_coef": 1.0})

#: the issue's cam: neutral layer 77.5 mm across (r_m = 40 − hf − d/2), q = bearing + d/2 = 6.25 mm,
#: teeth 40/42, w0 = m = 2 mm
CAM_775 = dict(name="cam775", gear={"module": 2.0, "z_flex": 40, "z_circ": 42},
               tooth={"ha_coef": 0.5, "hf_coef": 0.5, "rho_a": 3.0, "rho_f": 3.2},
               flexspline={"d": 0.5}, wave={"shape": "cam", "w0_coef": 1.0, "bearing_section": 6.0})


def coarse(shape: str, **wave) -> Design:
    changes = {k: dict(v) for k, v in COARSE.items()}
    changes["wave"].update(shape=shape, **wave)
    return default_design().with_changes(name=f"coarse-{shape}", **changes)


def run_cli(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "hdgear", *args], capture_output=True, text=True,
                          timeout=300, cwd=cwd)


def neutral_points(design: Design, n: int) -> np.ndarray:
    """n points of the deformed neutral curve from the shape's defining formula, counter-clockwise."""
    dv, shape = design.derived, design.wave.shape
    t = np.linspace(0.0, 2.0 * np.pi, n, endpoint=False)
    if shape == "ellipse":
        return np.stack([dv.a * np.cos(t), dv.b * np.sin(t)], -1)
    if shape == "cosine":
        r0, w = (dv.a + dv.b) / 2, (dv.a - dv.b) / 2
        rho = r0 + w * np.cos(2 * t)
        return np.stack([rho * np.cos(t), rho * np.sin(t)], -1)
    A, B = design.cam_axes()
    q = design.resolved_values()["wave"]["bearing_section"] + design.flexspline.d / 2
    N = np.stack([B * np.cos(t), A * np.sin(t)], -1)
    N /= np.linalg.norm(N, axis=1, keepdims=True)
    return np.stack([A * np.cos(t), B * np.sin(t)], -1) + q * N


def polyline_perimeter(design: Design) -> float:
    """Closed-polyline length, Richardson-extrapolated from n and 2n points (error O(n⁻⁴))."""
    def length(n):
        P = neutral_points(design, n)
        return float(np.linalg.norm(np.roll(P, -1, axis=0) - P, axis=1).sum())
    L1, L2 = length(100_000), length(200_000)
    return L2 + (L2 - L1) / 3.0


# --------------------------------------------------------------------- the issue's cam
def test_cam_semi_axes_solve_the_perimeter_condition_independently():
    d = default_design().with_changes(**CAM_775)
    assert 2 * d.derived.r_m == pytest.approx(77.5, abs=1e-12)
    q = 6.25
    cam_a, cam_b = d.cam_axes()
    assert cam_a == pytest.approx(38.75 + 2.0 - q, abs=1e-12)          # major-axis deformation w0 = m

    def offset_length(b):          # 4·∫0^{π/2} |E'(t)| dt + 2π·q, by adaptive quadrature
        arc = quad(lambda t: math.hypot(cam_a * math.sin(t), b * math.cos(t)), 0, math.pi / 2,
                   epsabs=1e-13, epsrel=1e-14, limit=200)[0]
        return 4 * arc + 2 * math.pi * q
    b_ref = brentq(lambda b: offset_length(b) - math.pi * 77.5, 0.5 * cam_a, cam_a, xtol=1e-14, rtol=1e-15)
    assert cam_b == pytest.approx(b_ref, abs=1e-9)
    print(f"cam for 77.5 mm: cam_a = {cam_a:.9f}, cam_b = {cam_b:.9f} mm (quad + brentq {b_ref:.9f})")
    # the neutral curve's radii on the axes are the cam's plus q
    assert d.derived.a == pytest.approx(cam_a + q, abs=1e-12)
    assert d.derived.b == pytest.approx(cam_b + q, abs=1e-12)


# ---------------------------------------------------------------- the neutral curves
@pytest.fixture(scope="module", params=SHAPES)
def shaped(request):
    d = default_design().with_changes(wave={"shape": request.param})
    return d, Kinematics(d)


def test_radius_derivatives_match_finite_differences(shaped):
    _, kin = shaped
    phi = np.linspace(-3.1, 3.1, 81)
    h = 1e-5
    rho, rho1, rho2 = kin.curve.radius(phi)
    rp, rm = kin.curve.radius(phi + h), kin.curve.radius(phi - h)
    # central differences: error h²/6·rho''' ≈ 1e-10·(w0-sized third derivative)
    np.testing.assert_allclose(rho1, (rp[0] - rm[0]) / (2 * h), atol=2e-9)
    np.testing.assert_allclose(rho2, (rp[1] - rm[1]) / (2 * h), atol=2e-9)
    q, dq = kin.curve.log_slope(phi)
    np.testing.assert_allclose(q, rho1 / rho, atol=1e-15)
    qp, qm = kin.curve.log_slope(phi + h)[0], kin.curve.log_slope(phi - h)[0]
    np.testing.assert_allclose(dq, (qp - qm) / (2 * h), atol=1e-10)
    st, sp, sm = kin.state(phi), kin.state(phi + h), kin.state(phi - h)
    np.testing.assert_allclose(st.dbeta, (sp.beta - sm.beta) / (2 * h), atol=1e-9)
    np.testing.assert_allclose(st.dP, (sp.P - sm.P) / (2 * h), atol=1e-7)


def test_radius_is_the_defining_curve(shaped):
    d, kin = shaped
    P = neutral_points(d, 997)
    phi = np.arctan2(P[:, 1], P[:, 0])
    np.testing.assert_allclose(kin.curve.radius(phi, 0)[0], np.hypot(P[:, 0], P[:, 1]), rtol=2e-15)


def test_perimeter_is_two_pi_r_m_measured_on_a_polyline(shaped):
    d, kin = shaped
    r_m = d.derived.r_m
    err = polyline_perimeter(d) / (2 * np.pi * r_m) - 1
    # the paper's ellipse (eq. 4) is short by 1.4e-9; the cosine and the cam are solved exactly
    bound = 2e-9 if d.wave.shape == "ellipse" else 1e-13
    assert abs(err) < bound, f"{d.wave.shape}: perimeter error {err:.3g}"
    assert kin.perimeter / (2 * np.pi * r_m) - 1 == pytest.approx(err, abs=1e-13)
    print(f"{d.wave.shape}: polyline perimeter / 2π·r_m − 1 = {err:.2e}")


def test_rotation_relation_closes_and_inverts(shaped):
    d, kin = shaped
    tol = 2e-9 if d.wave.shape == "ellipse" else 1e-13
    assert kin.phi1(2 * np.pi) == pytest.approx(2 * np.pi, abs=tol * 2 * np.pi)
    assert kin.phi1(np.pi / 2) == pytest.approx(np.pi / 2, abs=tol * 2 * np.pi)   # symmetric quarters
    phi = np.linspace(-np.pi, np.pi, 4001)
    phi1 = kin.phi1(phi)
    assert np.all(np.diff(phi1) > 0)
    assert np.abs(kin.phi_from_phi1(phi1) - phi).max() < 1e-12
    # φ1 against adaptive quadrature of eq. (6)
    for p in (0.3, 1.1, 2.5):
        ref = quad(kin._g, 0, p, epsabs=1e-14, epsrel=1e-14, limit=200)[0] / kin.r_m
        assert kin.phi1(p) == pytest.approx(ref, abs=1e-13)


def test_major_axis_radius_is_r_m_plus_w0(shaped):
    d, kin = shaped
    dv = d.derived
    assert kin.curve.radius(0.0, 0)[0] == pytest.approx(dv.r_m + dv.w0, abs=1e-12)
    assert kin.curve.radius(np.pi, 0)[0] == pytest.approx(dv.r_m + dv.w0, abs=1e-12)
    assert kin.curve.radius(np.pi / 2, 0)[0] == pytest.approx(dv.b, abs=1e-12)
    assert dv.a == dv.r_m + dv.w0


def test_cosine_inextensibility_correction_is_second_order():
    """r0 + w·cos 2φ with r0 + w = r_m + w0: r0 lies w²/r_m (to second order) below r_m."""
    d = default_design().with_changes(wave={"shape": "cosine"})
    dv = d.derived
    r0, w = (dv.a + dv.b) / 2, (dv.a - dv.b) / 2
    assert dv.r_m - r0 == pytest.approx(w * w / dv.r_m, rel=2e-2)
    print(f"cosine on the paper's design: r_m − r0 = {(dv.r_m - r0) * 1e3:.3f} µm, "
          f"w − w0 = {(w - dv.w0) * 1e3:.3f} µm")


def test_the_default_design_is_untouched():
    d = default_design()
    dv = d.derived
    r_m, a = dv.r_m, dv.r_m + dv.w0
    assert dv.b == (12.0 * r_m - 7.0 * a + 4.0 * math.sqrt(a * (3.0 * r_m - 2.0 * a))) / 9.0     # eq. (4)
    assert d.cam_axes() is None
    assert "cam_a" not in d.to_toml(resolved=True)


# ------------------------------------------------------------------ design keys
def test_resolved_cam_design_loads_again_with_the_same_semi_axes(tmp_path):
    d = coarse("cam")
    path = d.save(tmp_path / "design.toml", resolved=True)
    again = load_design(path)
    assert again.wave.cam_a == d.cam_axes()[0] and again.wave.cam_b == d.cam_axes()[1]
    assert again.cam_axes() == d.cam_axes()
    assert again.derived == d.derived


def test_an_inconsistent_cam_axis_is_refused_naming_it(tmp_path):
    d = coarse("cam")
    cam_a = d.cam_axes()[0]
    with pytest.raises(DesignError, match=r"wave\.cam_a.*disagrees with the derived value") as err:
        d.with_changes(wave={"cam_a": cam_a + 1e-5})
    assert f"{cam_a:.9f}" in str(err.value)
    d.with_changes(wave={"cam_a": cam_a + 5e-7})                         # within 1 nm: accepted
    text = d.to_toml(resolved=True).replace(f"cam_b = {d.cam_axes()[1]!r}", "cam_b = 20.0")
    (tmp_path / "bad.toml").write_text(text, encoding="utf-8")
    out = run_cli("conjugate", str(tmp_path / "bad.toml"))
    assert out.returncode == 2
    assert "wave.cam_b" in out.stderr and "20.0" in out.stderr and f"{d.cam_axes()[1]:.9f}" in out.stderr


@pytest.mark.parametrize("changes, key, needle", [
    ({"shape": "ellipse", "cam_a": 25.0}, "wave.cam_a", "only for wave.shape"),
    ({"shape": "cam", "bearing_section": 0.0}, "wave.bearing_section", "must be positive"),
    ({"shape": "cam", "bearing_section": -1.0}, "wave.bearing_section", "must be positive"),
    ({"shape": "cam", "bearing_section": 27.0}, "wave.bearing_section", "no cam keeps the neutral layer's length"),
    ({"shape": "cam", "bearing_section": 30.0}, "wave.bearing_section", "semi-major axis"),
    ({"shape": "roller"}, "wave.shape", "must be one of 'ellipse', 'cosine', 'cam', 'rollers'"),
])
def test_wave_refusals_name_the_key(changes, key, needle):
    changes = dict(changes)
    with pytest.raises(DesignError, match=needle) as err:
        coarse(changes.pop("shape"), **changes)
    assert err.value.parameter == key


@pytest.mark.parametrize("shape", ["ellipse", "cosine"])
def test_a_plug_with_cusps_is_refused(shape):
    """d/2 + bearing_section = 30.0 mm is past the neutral curve's least radius of curvature (29.9 mm)."""
    with pytest.raises(DesignError, match="would have cusps") as err:
        default_design().with_changes(wave={"shape": shape, "bearing_section": 29.8, "bore_diameter": 0.1})
    assert err.value.parameter == "wave.bearing_section"


def test_a_cosine_too_deep_for_a_convex_curve_is_refused():
    d = default_design().with_changes(gear={"module": 1.0, "z_flex": 20, "z_circ": 22},
                                      tooth={"rho_a": 1.5, "rho_f": 1.6}, flexspline={"d": 1.0})
    with pytest.raises(DesignError, match="not convex at the minor axis") as err:
        d.with_changes(wave={"shape": "cosine", "w0_coef": 1.8})
    assert err.value.parameter == "wave.w0_coef"


def test_an_unknown_shape_exits_two(tmp_path):
    (tmp_path / "d.toml").write_text('[wave]\nshape = "elipse"\n', encoding="utf-8")
    out = run_cli("conjugate", str(tmp_path / "d.toml"))
    assert out.returncode == 2 and "wave.shape" in out.stderr and "did you mean 'ellipse'" in out.stderr


# -------------------------------------------------------- the battery, per new shape
@pytest.fixture(scope="module", params=["cosine", "cam"])
def coarse_solution(request):
    return solve(coarse(request.param))


def test_envelope_roots_are_at_round_off(coarse_solution):
    sol = coarse_solution
    assert sol.domain.branches
    for b in sol.domain.branches:
        assert np.abs(b.residual).max() <= 1e-11
        assert np.abs(sol.envelope.f(b.s, b.phi)).max() <= 1e-11


def test_tooth_space_contains_the_swept_flexspline_tooth(coarse_solution):
    sol = coarse_solution
    bore = shapely.Polygon(sol.circular_spline_outline(per_mm=1000).polygon(max_chord=0.002))
    assert bore.is_valid
    worst = _worst_outside(bore, _swept_teeth(sol, np.radians(np.linspace(-89.0, 89.0, 1781))))   # every 0.1°
    assert worst < UM, f"flexspline tooth leaves the tooth space by {worst * 1e3:.3f} µm"


@pytest.mark.full    # 160 teeth, 4451 angles: the paper's tooth on each new wave generator
@pytest.mark.parametrize("shape", ["cosine", "cam"])
def test_paper_design_tooth_space_contains_the_swept_tooth(shape):
    sol = solve(default_design().with_changes(wave={"shape": shape}))
    bore = shapely.Polygon(sol.circular_spline_outline(per_mm=1000).polygon(max_chord=0.002))
    worst = _worst_outside(bore, _swept_teeth(sol, np.radians(np.linspace(-89.0, 89.0, 4451))))   # every 0.04°
    assert worst < UM, f"flexspline tooth leaves the tooth space by {worst * 1e3:.3f} µm"


def test_wave_generator_part_is_a_valid_solid_watertight_stl_and_closed_dxf(coarse_solution, tmp_path):
    import ezdxf
    import trimesh
    from OCP.BRepCheck import BRepCheck_Analyzer
    from OCP.BRepGProp import BRepGProp
    from OCP.GProp import GProp_GProps
    from OCP.STEPControl import STEPControl_Reader
    from scipy.spatial import cKDTree

    from hdgear.cad.export import _dxf_circles, dxf_outline, exact_curves, write_dxf, write_step, write_stl
    from hdgear.cad.parts import wave_generator_solid
    sol = coarse_solution
    d = sol.design
    part = wave_generator_solid(sol)
    write_step(part, tmp_path / "wg.step")
    reader = STEPControl_Reader()
    assert int(reader.ReadFile(str(tmp_path / "wg.step"))) == 1
    reader.TransferRoots()
    shape = reader.OneShape()
    assert BRepCheck_Analyzer(shape).IsValid()
    props = GProp_GProps()
    BRepGProp.VolumeProperties_s(shape, props, 1e-7, True)
    # the exact volume, written here: the cam is an ellipse; the cosine plug the offset of r0 + w cos 2φ
    v = d.resolved_values()["wave"]
    dv = d.derived
    if d.wave.shape == "cam":
        A, B = d.cam_axes()
        area = math.pi * A * B
    else:
        delta = d.flexspline.d / 2 + v["bearing_section"]
        r0, w = (dv.a + dv.b) / 2, (dv.a - dv.b) / 2
        area = math.pi * (r0 ** 2 + w ** 2 / 2) - 2 * math.pi * dv.r_m * delta + math.pi * delta ** 2
    exact = (area - math.pi * v["bore_diameter"] ** 2 / 4) * v["width"]
    # the cam plate is exact (elliptical edges); the plug's contour is fitted within spline_tol
    assert props.Mass() == pytest.approx(exact, rel=1e-8 if d.wave.shape == "cam" else 1e-5)
    if d.wave.shape == "cam":
        from OCP.BRepAdaptor import BRepAdaptor_Curve
        from OCP.GeomAbs import GeomAbs_Ellipse
        from OCP.TopAbs import TopAbs_EDGE
        from OCP.TopExp import TopExp_Explorer
        from OCP.TopoDS import TopoDS
        radii, exp = [], TopExp_Explorer(shape, TopAbs_EDGE)
        while exp.More():
            c = BRepAdaptor_Curve(TopoDS.Edge_s(exp.Current()))
            if c.GetType() == GeomAbs_Ellipse:
                radii.append((c.Ellipse().MajorRadius(), c.Ellipse().MinorRadius()))
            exp.Next()
        assert len(radii) >= 8                                     # four quarters, top and bottom
        np.testing.assert_allclose(radii, [d.cam_axes()] * len(radii), atol=1e-9)
    assert part.exact_volume == pytest.approx(exact, rel=1e-12)
    write_stl(part, tmp_path / "wg.stl", d.export.stl_linear, d.export.stl_angular_deg)
    mesh = trimesh.load_mesh(tmp_path / "wg.stl")
    assert mesh.is_watertight and mesh.is_volume
    assert mesh.volume == pytest.approx(exact, rel=1e-3)
    outline = dxf_outline(part.profile, d.export.dxf, exact_curves(sol, "wave_generator"), d.export.spline_tol)
    write_dxf(tmp_path / "wg.dxf", part.profile, _dxf_circles(sol, "wave_generator"), outline=outline)
    assert outline[1]["max_deviation_um"] <= d.export.spline_tol * 1e3 + 1e-6
    doc = ezdxf.readfile(tmp_path / "wg.dxf")
    ends, pts = [], []
    for e in doc.modelspace().query('*[layer=="PROFILE"]'):
        ends += [e.start_point, e.end_point]
        pts += [(p.x, p.y) for p in e.flattening(1e-3)]
    xy = np.array([(p.x, p.y) for p in ends])
    assert (np.array([len(n) for n in cKDTree(xy).query_ball_point(xy, 1e-6)]) == 2).all(), "open DXF chain"
    r = np.hypot(*np.array(pts).T)
    r_major, r_minor = (d.cam_axes() if d.wave.shape == "cam"
                        else (dv.a - d.flexspline.d / 2 - v["bearing_section"],
                              dv.b - d.flexspline.d / 2 - v["bearing_section"]))
    assert r.max() == pytest.approx(r_major, abs=1e-3) and r.min() == pytest.approx(r_minor, abs=1e-3)
    assert part.profile.pieces[0].label == ("cam" if d.wave.shape == "cam" else "plug")
    if d.wave.shape == "cam":             # dxf = "splines" writes the cam as four exact ELLIPSE entities
        outline = dxf_outline(part.profile, "splines")
        write_dxf(tmp_path / "wg-splines.dxf", part.profile, [], outline=outline)
        ents = list(ezdxf.readfile(tmp_path / "wg-splines.dxf").modelspace())
        assert [e.dxftype() for e in ents] == ["ELLIPSE"] * 4
        A, B = d.cam_axes()
        P = np.array([(p.x, p.y) for e in ents for p in e.flattening(1e-4)])
        assert np.abs((P[:, 0] / A) ** 2 + (P[:, 1] / B) ** 2 - 1).max() < 1e-13


@pytest.mark.parametrize("shape", ["cam", pytest.param("cosine", marks=pytest.mark.full)])
def test_check_finds_no_interference_on_the_conjugate_design(shape, tmp_path):
    coarse(shape).save(tmp_path / "d.toml")
    out = run_cli("check", str(tmp_path / "d.toml"), "--angles", "4")
    assert out.returncode == 0, out.stdout + out.stderr
    assert "no interference" in out.stdout
