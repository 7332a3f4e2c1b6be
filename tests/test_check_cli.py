"""`hdgear check`: exit codes, the JSON keys, --against, --no-3d, and the firewall around manifold3d."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from hdgear.design import default_design

KEYS = {"interference", "tolerance_mm", "angles_checked", "max_penetration_mm", "overlap_volume_mm3",
        "min_clearance_mm", "engaged_teeth", "engaged_first_quadrant", "clearance_mm", "worst",
        "backlash_mm", "interfering_teeth", "verdicts_agree"}


def run(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "hdgear", "check", *args], capture_output=True, text=True,
                          timeout=300, cwd=cwd)


def test_default_design_json_exits_zero():
    out = run("--json", "--angles", "4")
    assert out.returncode == 0, out.stderr
    data = json.loads(out.stdout)
    assert KEYS <= set(data)
    assert data["interference"] is False and data["verdicts_agree"] is True
    assert data["angles_checked"] == 4 and data["tolerance_mm"] == 1e-3
    assert len(data["clearance_mm"]) == 160 and all(isinstance(x, float) for x in data["clearance_mm"])
    assert data["engaged_teeth"] == sum(data["engaged"])
    assert 0 <= data["max_penetration_mm"] < data["tolerance_mm"]
    assert data["overlap_volume_mm3"] >= 0


def test_text_verdict():
    out = run("--angles", "2", "--no-3d")
    assert out.returncode == 0, out.stderr
    assert "no interference" in out.stdout and "teeth in mesh" in out.stdout
    assert "3D check skipped" in out.stdout


@pytest.mark.full    # two 3D checks of a deeply interfering design; test_analysis_interference checks --against in-process
def test_against_a_made_circular_spline_exits_one_and_names_teeth(tmp_path):
    path = tmp_path / "bigger_w0.toml"
    default_design().with_changes(name="bigger_w0", wave={"w0_coef": 1.10}).save(path)
    ring = tmp_path / "ring.toml"
    default_design().save(ring)
    out = run(str(path), "--against", str(ring), "--json", "--angles", "2")
    assert out.returncode == 1, out.stderr
    data = json.loads(out.stdout)
    assert data["interference"] is True and data["interference_2d"] and data["interference_3d"]
    assert data["against"] == "wei2025" and data["design"] == "bigger_w0"
    worst = data["worst_interference"]
    assert worst["depth_mm"] > 0.01 and isinstance(worst["tooth"], int) and "theta_deg" in worst
    assert 0 in data["interfering_teeth"]
    text = run(str(path), "--against", str(ring), "--angles", "2", "--no-3d")
    assert text.returncode == 1 and "INTERFERENCE" in text.stdout and "deepest" in text.stdout


@pytest.mark.parametrize("args,needle", [
    (["--angles", "0"], "--angles = 0"),
    (["--angles", "many"], "invalid int"),
    (["missing.toml"], "no such file"),
])
def test_usage_and_design_errors_exit_two(args, needle, tmp_path):
    out = run(*args, cwd=tmp_path)
    assert out.returncode == 2
    assert needle in out.stderr and "Traceback" not in out.stderr


def test_against_other_tooth_numbers_exits_two(tmp_path):
    other = tmp_path / "other.toml"
    default_design().with_changes(name="other", gear={"z_flex": 120, "z_circ": 122}).save(other)
    out = run("--against", str(other), "--angles", "1")
    assert out.returncode == 2 and "cannot mesh" in out.stderr


def test_analysis_runs_with_mesh_kernels_blocked():
    code = """
import sys, importlib.abc
BLOCKED = ("OCP", "cadquery", "build123d", "trimesh", "manifold3d")
class Block(importlib.abc.MetaPathFinder):
    def find_spec(self, name, path, target=None):
        if name.split(".")[0] in BLOCKED:
            raise ImportError(name)
sys.meta_path.insert(0, Block())
from hdgear.design import default_design
from hdgear.solution import solve
from hdgear.analysis.check import run_check
r = run_check(solve(default_design()), angles=1, with_3d=False)
print(r.interference)
"""
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "False"
