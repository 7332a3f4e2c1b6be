"""The roller wave generator (``[wave] shape = "rollers"``) against computations of its own.

The neutral curve is the exact elastica of an inextensible ring on two or four point contacts. It is
checked here against what the model must satisfy, each computed without the solver's series:
the classical small-deflection ring (a Fourier series written here) as w0 → 0, the elastica's own
equilibrium (on every free span the curvature, taken from ρ by the polar formula, is linear in the
position), its length (quadrature of the arc-length integrand), and the contact (the wall touches
each roller at one point, at R_r + d/2 from its centre). Then the battery every wave generator
passes: envelope roots at round-off, the tooth space holding the swept tooth, a valid carrier solid
with its exact volume, a watertight STL, a closed DXF and a clean ``hdgear check``.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import shapely
from scipy.integrate import quad

from hdgear.design import default_design, load_design
from hdgear.errors import DesignError
from hdgear.geometry.neutral import Kinematics
from hdgear.geometry.wave import wave_generator
from hdgear.solution import solve
import test_wave_generators
from test_wave_generators import coarse, run_cli

pytestmark = pytest.mark.filterwarnings("ignore::scipy.integrate.IntegrationWarning")

VARIANTS = {"two": {}, "four": {"roller_count": 4, "roller_angle_deg": 30.0}}


def rollers(variant="two", **wave):
    return coarse("rollers", **VARIANTS[variant], **wave)


@pytest.fixture(scope="module", params=list(VARIANTS))
def wg(request):
    return wave_generator(rollers(request.param))


def _classical(phi, w0, beta, terms=20000):
    """Inextensible thin ring, equal radial point loads at ±β, π ± β: w ∝ Σ_{n even ≥ 2} cos nβ cos nφ/(n² − 1)²."""
    n = np.arange(2, 2 * terms + 1, 2, dtype=float)
    c = np.cos(n * beta) / (n * n - 1) ** 2
    return w0 * np.array([np.sum(c * np.cos(n * p)) for p in np.atleast_1d(phi)]) / c.sum()


@pytest.mark.parametrize("count, beta", [(2, 0.0), (4, math.radians(30.0))])
def test_small_deflections_tend_to_the_classical_ring(count, beta):
    """The elastica differs from the linear ring by O(w0²): halving w0 quarters the difference."""
    from hdgear.geometry.rollers import RollerWave
    r_m, Rr, half_wall = 29.0, 9.0, 0.5
    phi = np.linspace(0.0, np.pi, 181)
    gaps = []
    for w0 in (0.1, 0.05):
        g = RollerWave(r_m + w0, float("nan"), r_m, count, beta, Rr, half_wall)
        gaps.append(np.abs(g.radius(phi, 0)[0] - r_m - _classical(phi, w0, beta)).max() / w0)
    assert gaps[0] < 0.01                                      # within 1 % of w0 at w0 = 0.1 mm
    assert 1.8 < gaps[0] / gaps[1] < 2.2, gaps                 # relative to w0 first order: O(w0²) in mm
    print(f"{count} rollers: |elastica − classical ring| / w0 = {gaps[0]:.2e} (w0 = 0.1 mm), "
          f"{gaps[1]:.2e} (0.05 mm)")


def test_curvature_is_linear_in_position_on_every_free_span(wg):
    """EI·(κ − 1/r_m) = M, and M changes by F × t with F constant between rollers: κ = c0 + c1·x + c2·y."""
    ring = wg.ring
    for p0, p1, _ in ring.pieces:
        phi = np.linspace(p0, p1, 60)[1:-1]
        rho, r1, r2 = wg.radius(phi)
        kappa = (rho ** 2 + 2 * r1 ** 2 - rho * r2) / (rho ** 2 + r1 ** 2) ** 1.5
        A = np.column_stack([np.ones_like(phi), rho * np.cos(phi), rho * np.sin(phi)])
        coef, *_ = np.linalg.lstsq(A, kappa, rcond=None)
        assert np.abs(A @ coef - kappa).max() < 1e-9 * abs(kappa).max(), "not an elastica between rollers"
        assert np.ptp(kappa) > 1e-4 * abs(kappa).max()         # and it does bend


def test_length_is_two_pi_r_m_and_arc_length_is_the_integral(wg):
    def g(p):
        rho, r1 = wg.radius(np.array([p]), 1)
        return float(np.hypot(rho[0], r1[0]))
    quarter = sum(quad(g, p0, p1, epsabs=1e-13, epsrel=1e-14, limit=200)[0] for p0, p1, _ in wg.ring.pieces)
    assert 4 * quarter == pytest.approx(2 * np.pi * wg.r_m, abs=1e-9)
    for p in (0.2, 0.9, 2.0, -1.3, 4.0):
        ref = math.copysign(quad(g, 0.0, abs(p), epsabs=1e-13, epsrel=1e-14, limit=400)[0], p)
        assert wg.arc_length(np.array([p]))[0] == pytest.approx(ref, abs=1e-9)
    kin = Kinematics(rollers("two" if wg.count == 2 else "four"))
    assert kin.perimeter == pytest.approx(2 * np.pi * wg.r_m, abs=1e-9)
    phi = np.linspace(-np.pi, np.pi, 2001)
    assert np.abs(kin.phi_from_phi1(kin.phi1(phi)) - phi).max() < 1e-12


def test_derivatives_match_finite_differences_off_the_contacts(wg):
    kinks = [p for p0, p1, _ in wg.ring.pieces for p in (p0, p1)]
    phi = np.array([p for p in np.linspace(-3.1, 3.1, 97)
                    if min(abs((p - k + np.pi / 2) % np.pi - np.pi / 2) for k in kinks) > 1e-3])
    h = 1e-5
    rho, r1, r2 = wg.radius(phi)
    rp, rm = wg.radius(phi + h), wg.radius(phi - h)
    np.testing.assert_allclose(r1, (rp[0] - rm[0]) / (2 * h), atol=5e-9)
    np.testing.assert_allclose(r2, (rp[1] - rm[1]) / (2 * h), atol=5e-8)


def test_the_wall_touches_each_roller_at_one_point(wg):
    phi = np.linspace(0.0, 2 * np.pi, 200_001)
    rho = wg.radius(phi, 0)[0]
    P = np.stack([rho * np.cos(phi), rho * np.sin(phi)], -1)
    Rn = wg.roller_radius + wg.half_wall
    for c in wg.centres():
        d = np.linalg.norm(P - c, axis=1)
        assert d.min() == pytest.approx(Rn, abs=1e-7)          # touching (to the sampling)
        near = phi[d < Rn + 1e-4]
        assert np.ptp(np.unwrap(near)) < 0.05                  # at one place only
    assert wg.radius(np.array([0.0]), 0)[0][0] == pytest.approx(wg.r_m + rollers().derived.w0, abs=1e-12)


# --------------------------------------------------------------------------------- design keys
def test_resolved_design_writes_the_centre_radius_and_loads_again(tmp_path):
    d = rollers("four")
    path = d.save(tmp_path / "design.toml", resolved=True)
    text = path.read_text(encoding="utf-8")
    assert "roller_center_radius" in text and "bearing_section" not in text.split("[wave]")[1].split("[")[0]
    again = load_design(path)
    assert again.derived == d.derived
    assert again.roller_center_radius() == pytest.approx(d.roller_center_radius(), abs=1e-12)


@pytest.mark.parametrize("changes, key, needle", [
    ({"shape": "ellipse", "roller_diameter": 10.0}, "wave.roller_diameter", "only for wave.shape"),
    ({"shape": "rollers", "roller_angle_deg": 20.0}, "wave.roller_angle_deg", "is for four rollers"),
    ({"shape": "rollers", "roller_count": 3}, "wave.roller_count", "must be 2 or 4"),
    ({"shape": "rollers", "roller_count": 4, "roller_angle_deg": 70.0}, "wave.roller_angle_deg", "between 0 and 60"),
    ({"shape": "rollers", "roller_count": 4, "roller_angle_deg": 5.0}, "wave.roller_angle_deg", "rollers overlap"),
    ({"shape": "rollers", "bearing_section": 2.0}, "wave.bearing_section", "no flexible bearing"),
    ({"shape": "rollers", "roller_diameter": 40.0}, "wave.roller_diameter", "overlap at the axis"),
    ({"shape": "rollers", "roller_diameter": 50.0}, "wave.roller_diameter", "would wrap the rollers"),
    ({"shape": "rollers", "roller_center_radius": 20.0}, "wave.roller_center_radius", "disagrees"),
])
def test_roller_refusals_name_the_key(changes, key, needle):
    changes = dict(changes)
    with pytest.raises(DesignError, match=needle) as err:
        coarse(changes.pop("shape"), **changes)
    assert err.value.parameter == key


# ------------------------------------------------------------------------------------ the battery
@pytest.fixture(scope="module", params=list(VARIANTS))
def coarse_solution(request):
    """The rollers' solutions, under the fixture name the shared battery tests of test_wave_generators take."""
    return solve(rollers(request.param))


# the battery every wave generator passes, collected here against the rollers' coarse_solution:
# envelope roots at round-off, the tooth space holding the swept flexspline tooth to 1 µm
test_envelope_roots_are_at_round_off = test_wave_generators.test_envelope_roots_are_at_round_off
test_tooth_space_contains_the_swept_flexspline_tooth = \
    test_wave_generators.test_tooth_space_contains_the_swept_flexspline_tooth


def test_carrier_and_rollers_are_valid_solids_with_exact_volumes_watertight_stl_and_closed_dxf(coarse_solution,
                                                                                                 tmp_path):
    import ezdxf
    import trimesh
    from OCP.BRepCheck import BRepCheck_Analyzer
    from OCP.BRepGProp import BRepGProp
    from OCP.GProp import GProp_GProps
    from OCP.STEPControl import STEPControl_Reader
    from OCP.TopAbs import TopAbs_SOLID
    from OCP.TopExp import TopExp_Explorer
    from OCP.TopoDS import TopoDS
    from scipy.spatial import cKDTree

    from hdgear.cad.export import _dxf_circles, dxf_outline, exact_curves, write_dxf, write_step, write_stl
    from hdgear.cad.parts import wave_generator_solid
    from hdgear.geometry.rollers import PIN_FRACTION, POCKET_CLEARANCE
    sol = coarse_solution
    d = sol.design
    g = wave_generator(d)
    v = d.resolved_values()["wave"]
    R = 0.5 * v["roller_diameter"]
    c = POCKET_CLEARANCE * R
    part = wave_generator_solid(sol)
    write_step(part, tmp_path / "wg.step")
    reader = STEPControl_Reader()
    assert int(reader.ReadFile(str(tmp_path / "wg.step"))) == 1
    reader.TransferRoots()
    shape = reader.OneShape()
    assert BRepCheck_Analyzer(shape).IsValid()
    solids = []
    ex = TopExp_Explorer(shape, TopAbs_SOLID)
    while ex.More():
        solids.append(TopoDS.Solid_s(ex.Current()))
        ex.Next()
    assert len(solids) == 1 + g.count                      # the carrier and each roller, separate solids

    def props(s):
        p = GProp_GProps()
        BRepGProp.VolumeProperties_s(s, p, 1e-7, True)
        return p.Mass(), np.array([p.CentreOfMass().X(), p.CentreOfMass().Y()])

    # written here with shapely (0.1 µm polygons): the carrier is the hull of circles of radius R − c about
    # the centres, less pockets of radius R + c and the bore; a roller an annulus R, PIN_FRACTION·R
    disc = lambda centre, r: shapely.Point(*centre).buffer(r, quad_segs=4096)  # noqa: E731
    carrier = shapely.unary_union([disc(x, R - c) for x in g.centres()]).convex_hull
    carrier = carrier.difference(shapely.unary_union([disc(x, R + c) for x in g.centres()]))
    carrier = carrier.difference(disc((0, 0), 0.5 * v["bore_diameter"]))
    assert carrier.geom_type == "Polygon"                  # one plate, its pockets apart from the bore
    roller = math.pi * R * R * (1 - PIN_FRACTION ** 2)
    vols = sorted(props(s)[0] for s in solids)
    assert vols[-1] == pytest.approx(carrier.area * v["width"], rel=1e-6)
    assert vols[:-1] == pytest.approx([roller * v["width"]] * g.count, rel=1e-9)
    at = np.array(sorted(props(s)[1].tolist() for s in solids if props(s)[0] < vols[-1]))
    assert np.abs(at - np.array(sorted(g.centres().tolist()))).max() < 1e-9
    assert part.exact_volume == pytest.approx(sum(vols), rel=1e-9)
    # the rollers stand out of the carrier toward the wall, with the running clearance all round
    for x in g.centres():
        assert shapely.distance(carrier, disc(x, R)) == pytest.approx(c, abs=1e-6)
    hull = shapely.unary_union([disc(x, R) for x in g.centres()]).convex_hull
    assert shapely.distance(carrier, hull.exterior) > 0.9 * c        # nothing of the carrier reaches the envelope
    write_stl(part, tmp_path / "wg.stl", d.export.stl_linear, d.export.stl_angular_deg)
    mesh = trimesh.load_mesh(tmp_path / "wg.stl")
    assert mesh.is_watertight and mesh.is_volume and len(mesh.split(only_watertight=True)) == 1 + g.count
    assert mesh.volume == pytest.approx(sum(vols), rel=1e-3)
    outline = dxf_outline(part.profile, d.export.dxf, exact_curves(sol, "wave_generator"), d.export.spline_tol)
    write_dxf(tmp_path / "wg.dxf", part.profile, _dxf_circles(sol, "wave_generator"), outline=outline)
    doc = ezdxf.readfile(tmp_path / "wg.dxf")
    kinds, ends = [], []
    for e in doc.modelspace().query('*[layer=="PROFILE"]'):
        kinds.append(e.dxftype())
        if e.dxftype() == "ARC":                # a pocket about a roller's centre, exactly
            centre = np.array([e.dxf.center.x, e.dxf.center.y])
            assert np.linalg.norm(g.centres() - centre, axis=1).min() < 1e-9
            assert e.dxf.radius == pytest.approx(R + c, abs=1e-12)
            ends += [(p.x, p.y) for p in (e.start_point, e.end_point)]
        else:                                   # a tangent, moved in by the clearance
            assert e.dxftype() == "LINE"
            ends += [(e.dxf.start.x, e.dxf.start.y), (e.dxf.end.x, e.dxf.end.y)]
    assert sorted(kinds) == sorted(["ARC", "LINE"] * g.count)
    xy = np.array(ends)
    assert (np.array([len(n) for n in cKDTree(xy).query_ball_point(xy, 1e-6)]) == 2).all(), "open DXF chain"
    assert shapely.distance(shapely.points(xy), carrier.exterior).max() < 1e-6
    circles = doc.modelspace().query('CIRCLE[layer=="ROLLERS"]')
    assert sorted(round(e.dxf.radius, 12) for e in circles) == [round(R, 12)] * g.count
    assert {p.label for p in part.profile.pieces} == {"roller-pocket", "roller-carrier"}


@pytest.mark.parametrize("variant", list(VARIANTS))
def test_check_finds_no_interference_on_the_conjugate_design(variant, tmp_path):
    rollers(variant).save(tmp_path / "d.toml")
    out = run_cli("check", str(tmp_path / "d.toml"), "--angles", "4")
    assert out.returncode == 0, out.stdout + out.stderr
    assert "no interference" in out.stdout


def test_every_angle_folds_onto_the_quarter(wg):
    """Angles a rounding away from the minor axis (φ = kπ + π/2 computed in floating point) still get the
    minor-axis radius: an early version left such points unset, and the check's wall polygon crossed itself."""
    k = np.arange(-6, 7)
    phi = np.concatenate([k * np.pi + np.pi / 2, np.nextafter(k * np.pi + np.pi / 2, 10.0),
                          np.nextafter(k * np.pi + np.pi / 2, -10.0)])
    rho = wg.radius(phi, 0)[0]
    np.testing.assert_allclose(rho, wg.radius(np.array([np.pi / 2]), 0)[0][0], atol=1e-12)
    assert np.all(np.isfinite(wg.arc_length(phi)))


def test_the_shapes_are_named_only_in_their_own_modules():
    """Adding a wave generator is one module and its keys: no other module branches on a shape's name
    (the part, its keys, its report lines come through the WaveGenerator hooks)."""
    import re
    from pathlib import Path

    import hdgear
    root = Path(hdgear.__file__).parent
    own = {root / "geometry" / "wave.py", root / "geometry" / "rollers.py"}
    names = re.compile(r"""["'](cosine|cam|rollers)["']""")
    hits = []
    for path in sorted(root.rglob("*.py")):
        if path in own:
            continue
        for n, line in enumerate(path.read_text(encoding="utf-8").splitlines(), 1):
            if names.search(line) and "choices=" not in line:
                hits.append(f"{path.relative_to(root)}:{n}: {line.strip()}")
    assert not hits, "\n".join(hits)
