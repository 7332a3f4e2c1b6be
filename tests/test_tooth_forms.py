"""Tooth forms (``[tooth] profile``): the involute, each check against a computation of its own.

The involute's flank is checked against the textbook parametric involute written here
(x, y) = r_b·(cos t + t·sin t, sin t − t·cos t), turned onto the tooth, with the fillet
tangencies solved here by a bracketing root finder; its arc spline against that
flank; the conjugate circular spline against the envelope condition at round-off,
an independent root scan and the swept flexspline tooth (shapely, no envelope); and
the classic failure: the same flexspline against a plain internal involute gear of the
same module and pressure angle interferes, while its envelope-derived circular spline
is clean.
"""

from __future__ import annotations

import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from scipy.optimize import brentq

from hdgear.design import default_design
from hdgear.errors import DesignError
from hdgear.geometry.circular_spline import CircularSplineFlank, FlankPiece
from hdgear.geometry.gears import circular_spline_outline
from hdgear.geometry.involute import InvoluteTooth
from hdgear.geometry.tooth import DoubleArcTooth, is_convex
from hdgear.solution import solve

sys.path.insert(0, str(Path(__file__).parent))
from test_circular_spline import _containment_and_tightness  # noqa: E402
from test_envelope import _independent_roots  # noqa: E402

UM = 1e-3

#: a modest involute design: 80/82 teeth, m = 0.5 mm, 20°, sharp tip corner, root fillet 0.25·m
INVOLUTE = dict(gear={"module": 0.5, "z_flex": 80, "z_circ": 82}, tooth={"profile": "involute"},
                flexspline={"d": 0.5}, wave={"w0_coef": 1.0})


def involute_design(name="involute80", **tooth):
    changes = {k: dict(v) for k, v in INVOLUTE.items()}
    changes["tooth"].update(tooth)
    return default_design().with_changes(name=name, **changes)


@pytest.fixture(scope="module")
def involute():
    return solve(involute_design())


@pytest.fixture(scope="module")
def filleted():
    return solve(involute_design("involute80-tip", tip_fillet_coef=0.1, pressure_angle_deg=25.0))


# ------------------------------------------------------------------ the textbook involute
class Textbook:
    """The right flank's involute and fillets from the design's keys, by the textbook formulas."""

    def __init__(self, design):
        g, t = design.gear, design.tooth
        m, z = g.module, g.z_flex
        self.alpha = math.radians(t.pressure_angle_deg or 20.0)
        r_p = m * z / 2
        self.rb = r_p * math.cos(self.alpha)
        self.ra, self.rf = r_p + t.ha_coef * m, r_p - t.hf_coef * m
        self.G = np.array([0.0, -(self.rf - design.flexspline.d / 2)])
        # half the tooth's angle on the base circle: half the pitch-circle thickness π·m/(1+k), plus inv α
        self.psi_b = (math.pi * m / (1 + t.k) / 2) / r_p + (math.tan(self.alpha) - self.alpha)
        self.r_tip = (t.tip_fillet_coef or 0.0) * m
        self.r_root = (0.25 if t.root_fillet_coef is None else t.root_fillet_coef) * m

    def point(self, t):
        """Points and unit tangents (toward growing t) of the involute, S1."""
        t = np.asarray(t, float)
        x, y = self.rb * (np.cos(t) + t * np.sin(t)), self.rb * (np.sin(t) - t * np.cos(t))
        turn = math.pi / 2 - self.psi_b        # the base point sits ψ_b from the axis, to the right
        c, s = math.cos(turn), math.sin(turn)
        P = self.G + np.stack([c * x - s * y, s * x + c * y], -1)
        T = np.stack([c * np.cos(t) - s * np.sin(t), s * np.cos(t) + c * np.sin(t)], -1)
        return P, T

    def normal(self, t):
        """Unit normal into the tooth space (the tangent turned clockwise)."""
        _, T = self.point(t)
        return np.stack([T[..., 1], -T[..., 0]], -1)

    def t_tip(self):
        """Roll angle where the involute meets the tip fillet (the tip circle when there is none)."""
        if self.r_tip == 0.0:
            return math.sqrt((self.ra / self.rb) ** 2 - 1)
        g = lambda t: np.linalg.norm(self.point(t)[0] - self.r_tip * self.normal(t) - self.G) - (self.ra - self.r_tip)
        return brentq(g, 1e-9, 2.0, xtol=1e-15)

    def t_root(self):
        g = lambda t: np.linalg.norm(self.point(t)[0] + self.r_root * self.normal(t) - self.G) - (self.rf + self.r_root)
        return brentq(g, 1e-9, self.t_tip(), xtol=1e-15)


def _span(tooth, name):
    return next(sp for sp in tooth.spans() if sp.name == name)


@pytest.mark.parametrize("which", ["involute", "filleted"])
def test_flank_is_the_textbook_involute_by_arc_length(which, request):
    sol = request.getfixturevalue(which)
    tooth, book = sol.tooth, Textbook(sol.design)
    t1, t2 = book.t_tip(), book.t_root()
    inv = _span(tooth, "involute")
    # arc length of the involute from the base circle is r_b·t²/2: here checked by a dense polyline
    tt = np.linspace(t2, t1, 200_001)
    P, _ = book.point(tt)
    chord = float(np.linalg.norm(np.diff(P, axis=0), axis=1).sum())
    assert abs((inv.s1 - inv.s0) - chord) < 1e-9
    # points, tangents and curvature at arc lengths, against the formula at the matching roll angle
    t = np.linspace(t2, t1, 41)
    s = inv.s0 + book.rb * (t1 ** 2 - t ** 2) / 2
    xy, dxy, ddxy = tooth.evaluate(s)
    P, T = book.point(t)
    assert np.abs(xy - P).max() < 1e-12
    assert np.abs(dxy + T).max() < 1e-12              # s runs toward the root: against growing t
    kappa = np.einsum("ij,ij->i", ddxy, -book.normal(t))   # convex: curving away from the space
    np.testing.assert_allclose(kappa, 1.0 / (book.rb * t), rtol=1e-12)


@pytest.mark.parametrize("which", ["involute", "filleted"])
def test_fillets_are_tangent_to_the_involute_and_the_circles(which, request):
    sol = request.getfixturevalue(which)
    tooth, book = sol.tooth, Textbook(sol.design)
    xy, dxy, _ = tooth.evaluate([0.0, tooth.l2])
    A, C = xy
    assert abs(np.linalg.norm(A - book.G) - book.ra) < 1e-12
    assert abs(np.linalg.norm(C - book.G) - book.rf) < 1e-12
    radial = (C - book.G) / np.linalg.norm(C - book.G)
    assert abs(dxy[1] @ radial) < 1e-12                  # the root fillet meets the root circle tangentially
    if book.r_tip > 0:
        radial = (A - book.G) / np.linalg.norm(A - book.G)
        assert abs(dxy[0] @ radial) < 1e-12              # and the tip fillet the tip circle
    # every piece boundary: one point, one tangent
    for sp in tooth.spans()[1:]:
        a, b = tooth.evaluate([sp.s0 - 1e-12, sp.s0 + 1e-12])[:2]
        assert np.abs(a[1] - a[0]).max() < 1e-11 and np.abs(b[1] - b[0]).max() < 1e-10
    # the fillets' radii are their keys
    for name, radius in (("root-fillet", book.r_root), ("tip-fillet", book.r_tip)):
        if radius == 0:
            continue
        sp = _span(tooth, name)
        _, _, dd = tooth.evaluate(np.linspace(sp.s0, sp.s1, 7)[1:-1])
        np.testing.assert_allclose(np.linalg.norm(dd, axis=1), 1.0 / radius, rtol=1e-12)


def _distance_to_polyline(P: np.ndarray, Q: np.ndarray) -> np.ndarray:
    """Distance of each point of P (n, 2) from the polyline Q (k, 2), on the segments next to its nearest vertex."""
    k = np.argmin(np.linalg.norm(P[:, None, :] - Q[None, ::50, :], axis=2), axis=1) * 50
    out = np.full(len(P), np.inf)
    for j in range(-60, 60):
        i = np.clip(k + j, 0, len(Q) - 2)
        a, d = Q[i], Q[i + 1] - Q[i]
        u = np.clip(np.einsum("ij,ij->i", P - a, d) / np.einsum("ij,ij->i", d, d), 0.0, 1.0)
        out = np.minimum(out, np.linalg.norm(P - a - u[:, None] * d, axis=1))
    return out


def test_the_arc_spline_stays_within_a_nanometre_of_the_involute(involute):
    tooth = involute.tooth
    assert 0 < tooth.arc_deviation <= 1e-6
    s = np.linspace(0.0, tooth.l2, 40_001)
    exact = tooth.point(s)
    worst = 0.0
    arcs = tooth.flank_arcs()
    for a, b in zip(arcs, arcs[1:]):                     # the chain is continuous and tangent
        end = np.asarray(a.center) + a.radius * np.array([math.cos(a.a1), math.sin(a.a1)])
        start = np.asarray(b.center) + b.radius * np.array([math.cos(b.a0), math.sin(b.a0)])
        assert np.linalg.norm(end - start) < 1e-12
    for a in arcs:
        ang = np.linspace(a.a0, a.a1, 50)
        pts = np.asarray(a.center) + a.radius * np.stack([np.cos(ang), np.sin(ang)], -1)
        worst = max(worst, float(_distance_to_polyline(pts, exact).max()))
    assert worst < 1.5e-6                  # the 1 nm fit, and the dense polyline's sag (below 1 pm)


def test_envelope_roots_are_at_round_off_and_labelled(involute, filleted):
    for sol in (involute, filleted):
        assert sol.domain.curves == (1, 2, 3, 4)
        for b in sol.domain.branches:
            assert np.abs(sol.envelope.f(b.s, b.phi)).max() <= 1e-13
            lo, hi = (0.0, sol.tooth.l1) if b.curve in (1, 2) else (sol.tooth.l1, sol.tooth.l2)
            assert lo <= b.s.min() and b.s.max() <= hi
        # f falls through the low root (curves 1, 3) and rises through the high one (2, 4)
        b1, b2 = sol.domain.branch(1), sol.domain.branch(2)
        h = 1e-6
        assert np.all(sol.envelope.f(b1.s, b1.phi + h) < sol.envelope.f(b1.s, b1.phi - h))
        assert np.all(sol.envelope.f(b2.s, b2.phi + h) > sol.envelope.f(b2.s, b2.phi - h))


@pytest.mark.parametrize("frac", [0.1, 0.5, 0.95])
def test_roots_agree_with_an_independent_scan(involute, frac):
    s = frac * involute.tooth.l2
    ours = sorted(float(np.interp(s, b.s, b.phi)) for b in involute.domain.branches if b.s.min() <= s <= b.s.max())
    theirs = _independent_roots(involute.envelope, s)
    assert len(ours) == len(theirs) == 2
    assert np.abs(np.subtract(ours, theirs)).max() < 1e-6


def test_tooth_space_contains_the_swept_involute_tooth(involute):
    worst, tight = _containment_and_tightness(involute, n_phi=601)
    assert worst < UM, f"the involute tooth leaves the tooth space by {worst * 1e3:.3f} µm"
    assert tight < UM, f"the envelope stands {tight * 1e3:.3f} µm off the swept region"


@pytest.mark.full
def test_tooth_space_contains_the_swept_filleted_tooth(filleted):
    worst, tight = _containment_and_tightness(filleted, n_phi=2001)
    assert worst < UM and tight < UM


#: the involute on the other wave generators, a 4-tooth difference, a standard full-depth tooth, fillets
VARIANTS = {
    "cam": dict(wave={"shape": "cam", "w0_coef": 1.0}),
    "cosine": dict(wave={"shape": "cosine", "w0_coef": 1.0}),
    "80/84": dict(gear={"module": 0.5, "z_flex": 80, "z_circ": 84}, tooth={"profile": "involute", "k": 1.2},
                  wave={"w0_coef": 2.0}),
    "full-depth": dict(tooth={"profile": "involute", "ha_coef": 1.0, "hf_coef": 1.25, "k": 1.0,
                              "root_fillet_coef": 0.38}, wave={"w0_coef": 1.3}),
    "m1 fillets": dict(gear={"module": 1.0, "z_flex": 60, "z_circ": 62}, flexspline={"d": 1.0},
                       tooth={"profile": "involute", "pressure_angle_deg": 25.0, "tip_fillet_coef": 0.15,
                              "root_fillet_coef": 0.3}),
}


@pytest.mark.parametrize("variant", ["cam"] + [pytest.param(v, marks=pytest.mark.full) for v in VARIANTS if v != "cam"])
def test_involute_variants_contain_and_touch_the_swept_tooth(variant):
    changes = {k: dict(v) for k, v in INVOLUTE.items()}
    for section, values in VARIANTS[variant].items():
        changes[section].update(values)
    sol = solve(default_design().with_changes(name="variant", **changes))
    assert sol.domain.curves == (1, 2, 3, 4)
    worst, tight = _containment_and_tightness(sol, n_phi=301)
    assert worst < UM and tight < UM


# ------------------------------------------------------------------ keys and refusals
@pytest.mark.parametrize("tooth, key", [
    ({"profile": "involute", "rho_a": 0.7}, "tooth.rho_a"),
    ({"profile": "involute", "x1": 0.3}, "tooth.x1"),
    ({"profile": "double-arc", "pressure_angle_deg": 20.0}, "tooth.pressure_angle_deg"),
    ({"profile": "double-arc", "root_fillet_coef": 0.2}, "tooth.root_fillet_coef"),
    ({"profile": "involute", "pressure_angle_deg": 40.0}, "tooth.pressure_angle_deg"),
    ({"profile": "involute", "ha_coef": 1.6}, "tooth.ha_coef"),                     # a pointed tooth
    ({"profile": "involute", "tip_fillet_coef": 0.6}, "tooth.tip_fillet_coef"),     # fillets cross at the tip
    ({"profile": "involute", "root_fillet_coef": 0.9}, "tooth.root_fillet_coef"),   # no root land
])
def test_keys_of_the_wrong_form_and_impossible_involutes_are_refused(tooth, key):
    changes = {k: dict(v) for k, v in INVOLUTE.items()}
    changes["tooth"] = tooth
    with pytest.raises(DesignError) as info:
        default_design().with_changes(**changes)
    assert info.value.parameter == key


def test_an_undercut_root_is_refused_naming_the_fillet():
    changes = {k: dict(v) for k, v in INVOLUTE.items()}
    changes["gear"] = {"module": 0.5, "z_flex": 24, "z_circ": 26}
    changes["tooth"] = {"profile": "involute", "root_fillet_coef": 0.05}
    with pytest.raises(DesignError, match="undercut root") as info:
        default_design().with_changes(**changes)
    assert info.value.parameter == "tooth.root_fillet_coef"


def test_the_double_arcs_numeric_defaults_are_ignored_and_not_written():
    d = involute_design(rho_a=0.6)                     # rho_a at its default: cannot be told from unset
    text = d.to_toml(resolved=True)
    assert "rho_a" not in text and "delta_deg" not in text and "x1" not in text
    assert "pressure_angle_deg = 20.0" in text and "root_fillet_coef = 0.25" in text
    from hdgear.design import Design
    import tomllib
    again = Design.from_dict(tomllib.loads(text))
    assert again.derived == d.derived


def test_the_double_arc_implements_the_interface_unchanged(solution):
    tooth = solution.tooth
    assert isinstance(tooth, DoubleArcTooth) and tooth.arc_deviation == 0.0
    (ca, ra, a_A, a_B), (cf, rf, f_B, f_C) = tooth.arcs()
    convex, concave = tooth.flank_arcs()
    assert (tuple(convex.center), convex.radius, convex.a0, convex.a1) == (ca, ra, a_A, a_B)
    assert (tuple(concave.center), concave.radius, concave.a0, concave.a1) == (cf, rf, f_B, f_C)
    assert is_convex(convex) and not is_convex(concave)
    assert [(sp.s0, sp.s1) for sp in tooth.spans()] == [(0.0, tooth.l1), (tooth.l1, tooth.l2)]


def run_cli(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "hdgear", *args], capture_output=True, text=True,
                          timeout=300, cwd=cwd)


def test_cli_refuses_an_impossible_involute_with_exit_2(tmp_path):
    path = tmp_path / "bad.toml"
    path.write_text('[gear]\nmodule = 0.5\nz_flex = 80\nz_circ = 82\n[tooth]\nprofile = "involute"\n'
                    'pressure_angle_deg = 50\n[flexspline]\nd = 0.5\n[wave]\nw0_coef = 1.0\n')
    res = run_cli("conjugate", str(path))
    assert res.returncode == 2
    assert "tooth.pressure_angle_deg" in res.stderr + res.stdout


def test_hdgear_check_passes_on_the_involutes_conjugate_design(tmp_path):
    path = tmp_path / "involute.toml"
    path.write_text(involute_design().to_toml())
    res = run_cli("check", str(path), "--angles", "8", "--no-3d")
    assert res.returncode == 0, res.stdout + res.stderr
    assert "no interference" in res.stdout


# ------------------------------------------------------------------ the classic failure
class InternalInvoluteFlank(CircularSplineFlank):
    """The right flank of a plain internal involute gear's tooth space in S2, by roll angle t.

    The space is ``space`` mm wide on the pitch circle m·Zc/2; at radius r its half angle is
    ψ(r) = ψ_p + inv α − inv α_r (the space narrows outward, as an internal gear's teeth widen).
    """

    def __init__(self, design, space: float, r_add: float, r_ded: float):
        m, zc = design.gear.module, design.gear.z_circ
        alpha = math.radians(design.tooth.pressure_angle_deg or 20.0)
        r_p = m * zc / 2
        self.rb = r_p * math.cos(alpha)
        self.psi_b = space / 2 / r_p + (math.tan(alpha) - alpha)
        roll = lambda r: math.sqrt((r / self.rb) ** 2 - 1)        # noqa: E731
        piece = FlankPiece(kind="involute", curve=0, t0=roll(r_add), t1=roll(r_ded))
        super().__init__(envelope=None, domain=None, pieces=[piece], r_add=r_add, r_ded=r_ded)

    def _evaluate_solved(self, piece, t):
        t = np.atleast_1d(np.asarray(t, float))
        r = self.rb * np.sqrt(1 + t * t)
        psi = self.psi_b - (t - np.arctan(t))
        dr, dpsi = self.rb * t / np.sqrt(1 + t * t), -t * t / (1 + t * t)
        X = np.stack([r * np.sin(psi), r * np.cos(psi)], -1)
        T = np.stack([dr * np.sin(psi) + r * np.cos(psi) * dpsi, dr * np.cos(psi) - r * np.sin(psi) * dpsi], -1)
        return X, T / np.linalg.norm(T, axis=1, keepdims=True)


class InternalInvoluteGear:
    """What the check needs of a circular spline, for a plain internal involute gear."""

    def __init__(self, design, flank):
        self.design, self.flank = design, flank

    def circular_spline_outline(self, per_mm: float = 1000.0):
        return circular_spline_outline(self.flank, self.design.gear.z_circ, per_mm)


def test_an_internal_involute_gear_interferes_where_the_conjugate_one_does_not():
    """The reason harmonic drives need a conjugate profile: a plain involute internal gear of the same
    module, pressure angle, tip and root circles, its spaces as wide as the flexspline's teeth are thick
    on the pitch circle plus the design's backlash, interferes with the involute flexspline."""
    from hdgear.analysis.check import run_check
    design = involute_design("involute80-k1", k=1.0)
    sol = solve(design)
    m = design.gear.module
    space = math.pi * m / (1 + design.tooth.k) + design.backlash
    plain = InternalInvoluteGear(design, InternalInvoluteFlank(design, space, sol.flank.r_add, sol.flank.r_ded))
    clean = run_check(sol, angles=4, with_3d=False, workers=0)
    assert not clean.interference
    bad = run_check(sol, angles=4, against=plain, with_3d=False, workers=0)
    assert bad.interference, "the plain internal involute gear should interfere"
    assert bad.max_penetration > 10 * UM


# ------------------------------------------------------------------ CAD
def test_cad_profiles_of_the_involute(involute):
    """The flexspline's profile is the arc chain (within 1 nm, reported), the circular spline's flank
    is fitted within export.spline_tol."""
    from hdgear.cad.profile import circular_spline_profile, flexspline_profile
    fs = flexspline_profile(involute)
    arcs = involute.tooth.flank_arcs()
    assert len(fs.pieces) == involute.design.gear.z_flex * (2 * len(arcs) + 2)   # flanks, tip land, root land
    assert {p.kind for p in fs.pieces} == {"arc"}
    assert 0 < fs.report["max_deviation_um"] <= 1e-3 and "biarcs" in fs.report["kind"]
    cs = circular_spline_profile(involute)
    assert cs.report["max_deviation_um"] <= involute.design.export.spline_tol * 1e3


@pytest.mark.full
def test_involute_parts_are_valid_solids_watertight_stls_and_closed_dxfs(involute, tmp_path):
    parts_battery(involute, tmp_path)


def shape_z_extent(shape):
    from OCP.Bnd import Bnd_Box
    from OCP.BRepBndLib import BRepBndLib
    box = Bnd_Box()
    BRepBndLib.Add_s(shape, box)
    lo, hi = box.CornerMin(), box.CornerMax()
    return lo.Z(), hi.Z()


def parts_battery(sol, tmp_path):
    """The flexspline and the circular spline of a solution: valid STEP solids of their exact volume,
    watertight STLs, closed arc DXFs within the spline tolerance."""
    import ezdxf
    import trimesh
    from OCP.BRepCheck import BRepCheck_Analyzer
    from OCP.BRepGProp import BRepGProp
    from OCP.GProp import GProp_GProps
    from OCP.STEPControl import STEPControl_Reader
    from scipy.spatial import cKDTree

    from hdgear.cad.export import _dxf_circles, dxf_outline, exact_curves, write_dxf, write_step, write_stl
    from hdgear.cad.parts import circular_spline_solid, flexspline_solid
    d = sol.design
    for name, make in (("flexspline", flexspline_solid), ("circular_spline", circular_spline_solid)):
        part = make(sol)
        write_step(part, tmp_path / f"{name}.step")
        reader = STEPControl_Reader()
        assert int(reader.ReadFile(str(tmp_path / f"{name}.step"))) == 1
        reader.TransferRoots()
        shape = reader.OneShape()
        assert BRepCheck_Analyzer(shape).IsValid()
        props = GProp_GProps()
        BRepGProp.VolumeProperties_s(shape, props, 1e-7, True)
        # the fitted or arc-spline profile may enclose up to its deviation × its length more or less area
        dev = part.profile.report["max_deviation_um"] * 1e-3
        perimeter = sum(p.length() for p in part.profile.pieces)
        width = abs(np.subtract(*np.asarray(shape_z_extent(shape))))
        assert props.Mass() == pytest.approx(part.exact_volume, abs=max(1e-6 * part.exact_volume,
                                                                          dev * perimeter * width))
        write_stl(part, tmp_path / f"{name}.stl", 0.01, 20.0)
        mesh = trimesh.load_mesh(tmp_path / f"{name}.stl")
        assert mesh.is_watertight and mesh.is_volume
        outline = dxf_outline(part.profile, "arcs", exact_curves(sol, name), d.export.spline_tol)
        write_dxf(tmp_path / f"{name}.dxf", part.profile, _dxf_circles(sol, name), outline=outline)
        assert outline[1]["max_deviation_um"] <= d.export.spline_tol * 1e3 + 1e-6
        ends = []
        for e in ezdxf.readfile(tmp_path / f"{name}.dxf").modelspace().query('*[layer=="PROFILE"]'):
            ends += [e.dxf.start, e.dxf.end] if e.dxftype() == "LINE" else [e.start_point, e.end_point]
        xy = np.array([(p.x, p.y) for p in ends])
        assert (np.array([len(n) for n in cKDTree(xy).query_ball_point(xy, 1e-6)]) == 2).all(), f"open {name} DXF"
