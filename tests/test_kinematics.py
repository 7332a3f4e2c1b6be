"""Neutral curve and exact rotation relation (eqs. 3-8, 11), each against an independent computation."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import quad

from hdgear.geometry.neutral import Kinematics

# quad at 1e-14 reports round-off limits it cannot beat; the comparison bounds below decide
pytestmark = pytest.mark.filterwarnings("ignore::scipy.integrate.IntegrationWarning")


@pytest.fixture(scope="module", params=["default", "second"])
def kin(request, design, second_design):
    return Kinematics(design if request.param == "default" else second_design)


def test_perimeter_is_two_pi_r_m(kin):
    assert kin.perimeter / (2 * np.pi * kin.r_m) == pytest.approx(1.0, abs=1e-8)
    # and the exact perimeter by adaptive quadrature agrees with the series to round-off
    exact = 4 * quad(kin._g, 0, np.pi / 2, epsabs=1e-13, epsrel=1e-14, limit=200)[0]
    assert kin.perimeter == pytest.approx(exact, rel=1e-13)


@pytest.mark.parametrize("phi", [0.1, 0.5, 1.0, np.pi / 2, 2.0, 3.0, -0.8])
def test_phi1_matches_quadrature(kin, phi):
    exact = quad(kin._g, 0, phi, epsabs=1e-14, epsrel=1e-14, limit=200)[0] / kin.r_m
    assert kin.phi1(phi) == pytest.approx(exact, abs=1e-13)


def test_phi1_is_monotonic_odd_and_invertible(kin):
    phi = np.linspace(-np.pi, np.pi, 20001)
    phi1 = kin.phi1(phi)
    assert np.all(np.diff(phi1) > 0)
    assert np.all(kin.dphi1(phi) > 0)
    np.testing.assert_allclose(kin.phi1(-phi), -phi1, atol=1e-15)
    back = kin.phi_from_phi1(phi1)
    assert np.abs(back - phi).max() < 1e-12


def test_derivatives_match_finite_differences(kin):
    phi = np.linspace(-1.4, 1.4, 57)
    h = 1e-6
    rho, rho1, rho2 = kin.curve.radius(phi)
    rp, rm_ = kin.curve.radius(phi + h, 0)[0], kin.curve.radius(phi - h, 0)[0]
    np.testing.assert_allclose(rho1, (rp - rm_) / (2 * h), atol=1e-7)
    r1p, r1m = kin.curve.radius(phi + h, 1)[1], kin.curve.radius(phi - h, 1)[1]
    np.testing.assert_allclose(rho2, (r1p - r1m) / (2 * h), atol=1e-6)
    st, sp, sm = kin.state(phi), kin.state(phi + h), kin.state(phi - h)
    np.testing.assert_allclose(st.dbeta, (sp.beta - sm.beta) / (2 * h), atol=1e-8)
    np.testing.assert_allclose(st.dP, (sp.P - sm.P) / (2 * h), atol=1e-6)
    np.testing.assert_allclose(kin.dphi1(phi), (kin.phi1(phi + h) - kin.phi1(phi - h)) / (2 * h), atol=1e-9)


def test_mu_is_the_normal_deviation_of_the_ellipse(kin):
    # the ellipse x = a cos t, y = b sin t has its normal along (x/a², y/b²)
    a, b = kin.curve.a, kin.curve.b
    t = np.linspace(0.05, 1.5, 30)
    x, y = a * np.cos(t), b * np.sin(t)
    phi = np.arctan2(y, x)
    np.testing.assert_allclose(kin.curve.radius(phi, 0)[0], np.hypot(x, y), rtol=1e-14)
    normal_angle = np.arctan2(y / b**2, x / a**2)
    assert np.abs(kin.state(phi).mu - (normal_angle - phi)).max() < 1e-14


def test_tooth_on_the_major_axis_is_centred(kin):
    st = kin.state(np.array([0.0]))
    assert st.beta[0] == 0.0 and st.dphi[0] == 0.0
    np.testing.assert_allclose(st.P[0], [0.0, kin.curve.a], atol=1e-15)
