"""Shared fixtures: the paper's design, a second unrelated design, and their solutions."""

from __future__ import annotations

import importlib.metadata as md

import pytest

from hdgear.design import default_design
from hdgear.solution import solve


def pytest_report_header(config):
    names = ["numpy", "scipy", "shapely", "cadquery", "build123d", "cadquery-ocp", "trimesh", "manifold3d"]
    vers = []
    for n in names:
        try:
            vers.append(f"{n} {md.version(n)}")
        except md.PackageNotFoundError:
            vers.append(f"{n} (not installed)")
    return "hdgear deps: " + ", ".join(vers)


SECOND = dict(  # other module, tooth numbers, arcs and deformation than the paper's
    name="second",
    gear=dict(module=0.5, z_flex=120, z_circ=122),
    tooth=dict(ha_coef=0.75, hf_coef=0.95, rho_a=0.8, rho_f=0.85, delta_deg=7.0, k=1.3),
    flexspline=dict(d=0.5),
    wave=dict(w0_coef=1.05),
)


#: a coarse design: module 1, 60/62 teeth (small meshes, quick to build); the tests that build files use it
COARSE = dict(name="coarse", gear={"module": 1.0, "z_flex": 60, "z_circ": 62},
              tooth={"rho_a": 1.5, "rho_f": 1.6}, flexspline={"d": 1.0}, wave={"w0_coef": 1.0})


@pytest.fixture(scope="session")
def design():
    return default_design()


@pytest.fixture(scope="session")
def solution(design):
    return solve(design)


@pytest.fixture(scope="session")
def second_design():
    return default_design().with_changes(**{k: dict(v) if isinstance(v, dict) else v for k, v in SECOND.items()})


@pytest.fixture(scope="session")
def second_solution(second_design):
    return solve(second_design)
