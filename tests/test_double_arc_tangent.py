"""The double circular arc with a common tangent line (``[tooth] profile = "double-arc-tangent"``).

With a zero-length line the form is the paper's double arc, to round-off. Its flank is
checked against a construction written here from the paper's centre offsets x1..y2
(docs/method.md §11: the line's middle on the pitch line, its arcs tangent to it), with
the arc length taken as a chord sum and the tangents and curvatures as finite
differences; its conjugate circular spline against the envelope condition at round-off,
an independent root scan and the swept flexspline tooth (shapely, no envelope); and
``hdgear check`` on a conjugate design with the cosine wave generator.
"""

from __future__ import annotations

import math
import subprocess
import sys
import tomllib
from pathlib import Path

import numpy as np
import pytest

from hdgear.design import Design, default_design
from hdgear.errors import DesignError
from hdgear.geometry.double_arc_tangent import LINE_SAG, DoubleArcTangentTooth
from hdgear.geometry.tooth import DoubleArcTooth, is_convex, tooth_form
from hdgear.solution import solve

sys.path.insert(0, str(Path(__file__).parent))
from test_circular_spline import _containment_and_tightness  # noqa: E402
from test_envelope import _independent_roots  # noqa: E402

UM = 1e-3

#: 100/102 teeth, m = 0.5 mm, the cosine wave generator with w0 = 0.5 mm, arc radii 0.685 and 0.785 mm
#: (the issue's published design; its line length is not given there: 0.15 mm here)
DAT = dict(gear={"module": 0.5, "z_flex": 100, "z_circ": 102},
           tooth={"profile": "double-arc-tangent", "rho_a": 0.685, "rho_f": 0.785, "line_length": 0.15},
           flexspline={"d": 0.5}, wave={"shape": "cosine", "w0_coef": 1.0})


def dat_design(name="dat100", **tooth):
    changes = {k: dict(v) for k, v in DAT.items()}
    changes["tooth"].update(tooth)
    return default_design().with_changes(name=name, **changes)


@pytest.fixture(scope="module")
def dat():
    return solve(dat_design())


@pytest.fixture(scope="module")
def steep():
    """The same with the line at 15° to the axis: no folds, the whole flank (the line too) in mesh."""
    return solve(dat_design("dat100-15", delta_deg=15.0))


# ------------------------------------------------------------------ the flank
@pytest.mark.parametrize("changes", [{}, DAT])
def test_a_zero_length_line_is_the_double_arc(changes):
    changes = {k: dict(v) for k, v in changes.items()}
    tooth = changes.pop("tooth", {})
    arc = default_design().with_changes(**changes, tooth={**tooth, "profile": "double-arc", "line_length": None})
    line = default_design().with_changes(**changes, tooth={**tooth, "profile": "double-arc-tangent",
                                                           "line_length": 0.0})
    da, dat = tooth_form(arc), tooth_form(line)
    assert isinstance(da, DoubleArcTooth) and isinstance(dat, DoubleArcTangentTooth)
    assert abs(da.l1 - dat.l1) < 1e-12 and abs(da.l2 - dat.l2) < 1e-12 and dat.lc == dat.l1
    s = np.linspace(0.0, da.l2, 2001)
    for a, b in zip(da.evaluate(s), dat.evaluate(s)):
        assert np.abs(a - b).max() < 1e-12
    assert dat.arc_deviation == 0.0 and [a.label for a in dat.flank_arcs()] == ["convex", "concave"]
    for a, b in zip(da.flank_arcs(), dat.flank_arcs()):
        assert np.abs(np.subtract(a.center, b.center)).max() < 1e-12
        assert abs(a.radius - b.radius) + abs(a.a0 - b.a0) + abs(a.a1 - b.a1) < 1e-12
    assert [sp.name for sp in dat.spans()] == ["convex", "concave"]


class Construction:
    """The flank built here from the paper's offsets x1..y2 with the line's middle at the pitch point."""

    def __init__(self, design):
        t, m, d = design.tooth, design.gear.module, design.flexspline.d
        ha, hf, L, dl = t.ha_coef * m, t.hf_coef * m, t.line_length, math.radians(t.delta_deg)
        s_half = math.pi * m / (2 * (1 + t.k))
        x1 = t.rho_a * math.cos(dl) - s_half + L / 2 * math.sin(dl)
        y1 = t.rho_a * math.sin(dl) - L / 2 * math.cos(dl)
        x2 = t.rho_f * math.cos(dl) + s_half - math.pi * m / 2 + L / 2 * math.sin(dl)
        y2 = t.rho_f * math.sin(dl) - L / 2 * math.cos(dl)
        self.Ca = np.array([-x1, d / 2 + hf - y1])
        self.Cf = np.array([math.pi * m / 2 + x2, d / 2 + hf + y2])
        self.rho_a, self.rho_f, self.L = t.rho_a, t.rho_f, L
        self.y_tip, self.y_root = d / 2 + hf + ha, d / 2
        self.P0 = np.array([s_half, d / 2 + hf])
        self.T = np.array([math.sin(dl), -math.cos(dl)])
        # A: the convex circle on the tip line, right of its centre; C: the concave circle on the root line
        self.A = self.Ca + [math.sqrt(t.rho_a ** 2 - (self.y_tip - self.Ca[1]) ** 2), self.y_tip - self.Ca[1]]
        self.C = self.Cf + [-math.sqrt(t.rho_f ** 2 - (self.Cf[1] - self.y_root) ** 2), self.y_root - self.Cf[1]]

    def distance(self, P):
        """Distance of points (n, 2) from the nearest of the convex circle, the line and the concave circle."""
        n = np.array([-self.T[1], self.T[0]])
        along = (P - self.P0) @ self.T
        to_line = np.where(np.abs(along) <= self.L / 2 + 1e-12, np.abs((P - self.P0) @ n), np.inf)
        return np.minimum.reduce([np.abs(np.linalg.norm(P - self.Ca, axis=1) - self.rho_a), to_line,
                                  np.abs(np.linalg.norm(P - self.Cf, axis=1) - self.rho_f)])


@pytest.mark.parametrize("L", [0.05, 0.15, 0.3])
def test_flank_against_an_independent_construction(L):
    design = dat_design(line_length=L)
    tooth, ref = tooth_form(design), Construction(design)
    s = np.linspace(0.0, tooth.l2, 20001)
    X, T, K = tooth.evaluate(s)
    assert ref.distance(X).max() < 1e-12
    assert np.abs(X[0] - ref.A).max() < 1e-12 and np.abs(X[-1] - ref.C).max() < 1e-12
    # arc length: the chord sum of the dense polyline (chord error below 1e-12 mm at this spacing)
    chords = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(X, axis=0), axis=1))])
    assert np.abs(chords - s).max() < 1e-9
    # the line runs from s = l1 to lc, its middle on the pitch point; it is L long
    assert abs(tooth.lc - tooth.l1 - L) < 1e-15
    assert np.abs(tooth.point(0.5 * (tooth.l1 + tooth.lc))[0] - ref.P0).max() < 1e-12
    # tangents and curvature vectors: central differences of the points, away from the junctions
    h = 1e-5
    away = np.all(np.abs(s[:, None] - [tooth.l1, tooth.lc]) > 2 * h, axis=1) & (s > h) & (s < tooth.l2 - h)
    sa = s[away]
    Xp, Xm = tooth.point(sa + h), tooth.point(sa - h)
    assert np.abs(np.linalg.norm(T, axis=1) - 1.0).max() < 1e-14
    assert np.abs((Xp - Xm) / (2 * h) - T[away]).max() < 1e-8
    assert np.abs((Xp - 2 * X[away] + Xm) / h ** 2 - K[away]).max() < 1e-4
    on_line = (s > tooth.l1) & (s <= tooth.lc)
    assert np.abs(K[on_line]).max() == 0.0 and np.abs(T[on_line] - ref.T).max() < 1e-15
    kappa = np.linalg.norm(K, axis=1)
    assert np.allclose(kappa[s <= tooth.l1], 1 / ref.rho_a) and np.allclose(kappa[s > tooth.lc], 1 / ref.rho_f)


def test_the_flank_is_tangent_continuous_at_both_junctions():
    tooth = tooth_form(dat_design())
    for s_j in (tooth.l1, tooth.lc):
        below, above = np.nextafter(s_j, -np.inf), np.nextafter(s_j, np.inf)
        (P0, P1), (T0, T1), _ = tooth.evaluate([below, above])
        assert np.abs(P1 - P0).max() < 1e-12 and np.abs(T1 - T0).max() < 1e-12
    spans = tooth.spans()
    assert [sp.name for sp in spans] == ["convex", "line", "concave"]
    assert [(sp.s0, sp.s1) for sp in spans] == [(0.0, tooth.l1), (tooth.l1, tooth.lc), (tooth.lc, tooth.l2)]


def test_the_arcs_are_exact_and_the_line_is_an_arc_within_its_sag():
    tooth = tooth_form(dat_design())
    arcs = tooth.flank_arcs()
    assert [a.label for a in arcs] == ["convex", "line", "concave"] and tooth.arc_deviation == LINE_SAG
    ends = [(np.asarray(a.center) + a.radius * np.array([[math.cos(a.a0), math.sin(a.a0)],
                                                        [math.cos(a.a1), math.sin(a.a1)]])) for a in arcs]
    assert np.abs(ends[0][0] - tooth.A).max() < 1e-12 and np.abs(ends[-1][1] - tooth.C).max() < 1e-12
    for e0, e1 in zip(ends[:-1], ends[1:]):          # each arc ends where the next starts
        assert np.abs(e0[1] - e1[0]).max() < 1e-10
    line = arcs[1]
    ang = np.linspace(line.a0, line.a1, 201)
    P = np.asarray(line.center) + line.radius * np.stack([np.cos(ang), np.sin(ang)], -1)
    ref = Construction(dat_design())
    dist = ref.distance(P)
    assert dist.max() <= LINE_SAG * (1 + 1e-6) and not is_convex(line)    # bows into the tooth, never out


# ------------------------------------------------------------------ the conjugate circular spline
def test_envelope_roots_are_at_round_off_and_labelled(dat, steep):
    for sol in (dat, steep):
        assert sol.domain.curves == (1, 2, 3, 4)
        t = sol.tooth
        for b in sol.domain.branches:
            assert np.abs(sol.envelope.f(b.s, b.phi)).max() <= 1e-13
            lo, hi = (0.0, t.l1) if b.curve in (1, 2) else (t.l1, t.l2)
            assert lo <= b.s.min() and b.s.max() <= hi
        # f falls through the low root (curves 1, 3) and rises through the high one (2, 4), short of a fold
        h = 1e-6
        for b in sol.domain.branches:
            keep = ~np.isin(b.s, [f.s for f in sol.domain.folds])
            fall = sol.envelope.f(b.s[keep], b.phi[keep] + h) - sol.envelope.f(b.s[keep], b.phi[keep] - h)
            assert np.all(fall < 0) if b.curve in (1, 3) else np.all(fall > 0)
    # at 6° the folds fall on the arcs and the line is out of mesh; at 15° there is no fold and
    # curves 3 and 4 run over the line and the concave arc, from B1 to C
    t = dat.tooth
    folds = {f.arc: f.s for f in dat.domain.folds}
    assert folds["convex"] < t.l1 and folds["concave"] > t.lc
    assert not steep.domain.folds
    for curve in (3, 4):
        b = steep.domain.branch(curve)
        assert b.s.min() == steep.tooth.l1 and b.s.max() == steep.tooth.l2


def test_the_concave_arcs_roots_run_onto_the_line_and_fold_there():
    """The paper's 160/162 design with a 0.1 mm line: the concave part's fold lies on the line.

    This is why the line is labelled with the concave arc (docs/method.md §11): its roots are the
    concave arc's, carried on; with the line on the convex side the convex roots would reappear
    after the convex fold.
    """
    sol = solve(default_design().with_changes(name="paper-line", tooth={"profile": "double-arc-tangent",
                                                                          "line_length": 0.1}))
    t = sol.tooth
    assert sol.domain.curves == (1, 2, 3, 4)
    folds = {f.arc: f for f in sol.domain.folds}
    assert folds["convex"].s < t.l1 < folds["concave"].s < t.lc
    assert abs(folds["concave"].residual) < 1e-13
    s = 0.5 * (folds["concave"].s + t.lc)                   # on the line, past the fold
    ours = np.sort(sol.envelope.roots_on_grid([s])[1])       # the solver's own roots at this s
    theirs = _independent_roots(sol.envelope, s)
    assert len(ours) == len(theirs) == 2 and np.abs(np.subtract(ours, theirs)).max() < 1e-6


@pytest.mark.parametrize("where", ["convex", "line", "concave"])
def test_roots_agree_with_an_independent_scan(steep, where):
    t = steep.tooth
    s = {"convex": 0.5 * t.l1, "line": 0.5 * (t.l1 + t.lc), "concave": 0.5 * (t.lc + t.l2)}[where]
    ours = np.sort(steep.envelope.roots_on_grid([s])[1])     # the solver's own roots at this s
    theirs = _independent_roots(steep.envelope, s)
    assert len(ours) == len(theirs) == 2
    assert np.abs(ours - theirs).max() < 1e-6
    # and the domain's branches hold them (linear interpolation between samples: 1e-5 rad)
    sampled = sorted(float(np.interp(s, b.s, b.phi)) for b in steep.domain.branches if b.s.min() <= s <= b.s.max())
    assert np.abs(np.subtract(sampled, theirs)).max() < 1e-5


@pytest.mark.parametrize("which", ["dat", "steep"])
def test_tooth_space_contains_the_swept_tooth(which, request):
    sol = request.getfixturevalue(which)
    worst, tight = _containment_and_tightness(sol, n_phi=601)
    assert worst < UM, f"the tooth leaves the tooth space by {worst * 1e3:.3f} µm"
    assert tight < UM, f"the envelope stands {tight * 1e3:.3f} µm off the swept region"


# ------------------------------------------------------------------ keys and refusals
@pytest.mark.parametrize("tooth, key, match", [
    ({"line_length": -0.1}, "tooth.line_length", "must lie in"),
    ({"line_length": None}, "tooth.line_length", "needs the length"),
    ({"line_length": 1.2}, "tooth.line_length", "past the tip line"),
    ({"rho_a": 0.3}, "tooth.rho_a", "cannot reach the tip line"),
    ({"rho_f": 0.3}, "tooth.rho_f", "cannot reach the root line"),
    ({"rho_a": 0.5, "k": 8.0}, "tooth.rho_a", "tip land has negative width"),
    ({"rho_f": 0.6, "k": 0.2}, "tooth.rho_f", "root land has negative width"),
    ({"pressure_angle_deg": 20.0}, "tooth.pressure_angle_deg", "involute"),
    ({"x1": 0.3, "y1": 0.1, "x2": 0.1, "y2": 0.1}, "tooth.x1", "double-arc tooth"),
])
def test_impossible_tangent_teeth_are_refused_naming_the_key(tooth, key, match):
    with pytest.raises(DesignError, match=match) as info:
        dat_design(**tooth)
    assert info.value.parameter == key


@pytest.mark.parametrize("profile", ["double-arc", "involute"])
def test_the_line_length_is_refused_on_the_other_forms(profile):
    with pytest.raises(DesignError, match="double-arc-tangent") as info:
        default_design().with_changes(tooth={"profile": profile, "line_length": 0.1})
    assert info.value.parameter == "tooth.line_length"


def test_the_resolved_design_keeps_the_arcs_and_the_line():
    d = dat_design()
    text = d.to_toml(resolved=True)
    assert "rho_a = 0.685" in text and "rho_f = 0.785" in text and "line_length = 0.15" in text
    assert "delta_deg = 6.0" in text and "x1 =" not in text and "pressure_angle_deg" not in text
    again = Design.from_dict(tomllib.loads(text))
    assert again.derived == d.derived and tooth_form(again) == tooth_form(d)


def run_cli(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "hdgear", *args], capture_output=True, text=True,
                          timeout=300, cwd=cwd)


def test_cli_refuses_a_negative_line_with_exit_2(tmp_path):
    path = tmp_path / "bad.toml"
    path.write_text(dat_design().to_toml().replace("line_length = 0.15", "line_length = -0.05"))
    res = run_cli("conjugate", str(path))
    assert res.returncode == 2
    assert "tooth.line_length" in res.stderr + res.stdout


@pytest.mark.parametrize("delta_deg", [6.0, 15.0])
def test_hdgear_check_passes_on_the_published_design(tmp_path, delta_deg):
    path = tmp_path / "dat100.toml"
    path.write_text(dat_design(delta_deg=delta_deg).to_toml())
    res = run_cli("check", str(path), "--angles", "4", "--no-3d")
    assert res.returncode == 0, res.stdout + res.stderr
    assert "no interference" in res.stdout


def test_the_report_names_the_form_and_its_keys():
    from hdgear.report.report import _tooth_summary
    assert _tooth_summary(dat_design()) == ("double-arc-tangent tooth (rho_a = 0.685, rho_f = 0.785, delta_deg = 6, "
                                            "line_length = 0.15)")


def test_tangent_form_parts_are_valid_solids_watertight_stls_and_closed_dxfs(dat, tmp_path):
    """The same CAD battery as the involute's (tests/test_tooth_forms.py::parts_battery): the flank's
    line is drawn as an arc of LINE_SAG sagitta in the flexspline's profile."""
    from test_tooth_forms import parts_battery
    parts_battery(dat, tmp_path)
