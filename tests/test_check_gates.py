"""CI gate limits on `hdgear check`: each limit fails a design that is free of interference but unfit
(exit 1, naming the limit), and the JUnit report holds one test case per gate."""

from __future__ import annotations

import json
import xml.etree.ElementTree as ET

import pytest

from hdgear import cli
from hdgear.analysis.check import lost_motion
from hdgear.analysis.gates import evaluate
from hdgear.design import default_design


def _save(tmp_path, name, **changes):
    p = tmp_path / f"{name}.toml"
    default_design().with_changes(name=name, **changes).save(p)
    return p


def _check(capsys, *args) -> tuple[int, dict]:
    code = cli.main(["check", *args, "--json", "--no-3d", "--angles", "2"])
    return code, json.loads(capsys.readouterr().out)


def test_few_teeth_in_mesh_fail_the_gate(tmp_path, capsys):
    """w0* = 1.12 with its own circular spline is free of interference with about 30 teeth in mesh."""
    deep = _save(tmp_path, "deep", wave={"w0_coef": 1.12})
    code, data = _check(capsys, str(deep))
    assert code == 0 and data["engaged_over_period"]["min"] < 60
    code, data = _check(capsys, str(deep), "--min-teeth-in-mesh", "80")
    assert code == 1 and not data["interference"]
    failed = [g for g in data["gates"] if not g["passed"]]
    assert [g["option"] for g in failed] == ["--min-teeth-in-mesh"]
    cli.main(["check", str(deep), "--no-3d", "--angles", "2", "--min-teeth-in-mesh", "80"])
    assert "LIMIT FAILED: teeth in mesh" in capsys.readouterr().out


def test_lost_motion_fails_the_gate(tmp_path, capsys):
    """A flexspline tooth thinned on the pitch line (k 1.50 → 1.52) against the paper's circular spline
    turns freely by about twice the thinning over the pitch radius."""
    import math
    thin = _save(tmp_path, "thin", tooth={"k": 1.52})
    ring = _save(tmp_path, "ring")
    code, data = _check(capsys, str(thin), "--against", str(ring), "--max-backlash-arcmin", "0.2")
    lm = data["lost_motion_arcmin"]
    m = default_design().gear.module
    thinning = math.pi * m / 2 * (1 / 2.5 - 1 / 2.52)            # per flank, on the pitch line, mm
    expected = math.degrees(2 * thinning / (m * 160 / 2)) * 60
    assert lm["min"] == pytest.approx(expected, rel=0.1)
    assert code == 1 and not data["interference"]
    assert [g["option"] for g in data["gates"] if not g["passed"]] == ["--max-backlash-arcmin"]
    code, _ = _check(capsys, str(thin), "--against", str(ring), "--max-backlash-arcmin", str(lm["max"] + 0.01))
    assert code == 0


def test_least_clearance_fails_the_gate(capsys):
    code, data = _check(capsys, "--min-clearance-um", "0.5")       # conjugate flanks touch: ~0 µm
    assert code == 1 and abs(data["min_clearance_mm"]) < 1e-5
    assert [g["option"] for g in data["gates"] if not g["passed"]] == ["--min-clearance-um"]
    code, _ = _check(capsys, "--min-clearance-um", "-0.5")
    assert code == 0


def test_lost_motion_is_the_smallest_play_each_way():
    class C:
        play_ccw = [0.3, 0.1, float("nan")]
        play_cw = [0.05, 0.4, 0.0]
    assert lost_motion(C()) == pytest.approx(0.1 + 0.05)


def test_junit_report_has_one_case_per_gate(tmp_path, capsys):
    junit = tmp_path / "gates.xml"
    code, data = _check(capsys, "--min-teeth-in-mesh", "150", "--min-clearance-um", "-1",
                        "--max-backlash-arcmin", "1", "--junit", str(junit))
    assert code == 1
    root = ET.parse(junit).getroot()
    suite = root.find("testsuite")
    cases = suite.findall("testcase")
    assert len(cases) == len(data["gates"]) == 5            # interference (2D, across the face) and three limits
    assert int(suite.get("failures")) == 1 and int(suite.get("tests")) == 5
    failed = [c for c in cases if c.find("failure") is not None]
    assert [c.get("name") for c in failed] == ["teeth in mesh"]
    assert "--min-teeth-in-mesh" in failed[0].find("failure").get("message")


@pytest.mark.parametrize("args,needle", [(["--min-teeth-in-mesh", "-1"], "--min-teeth-in-mesh"),
                                         (["--min-teeth-in-mesh", "161"], "--min-teeth-in-mesh"),
                                         (["--max-backlash-arcmin", "nan"], "--max-backlash-arcmin"),
                                         (["--min-clearance-um", "inf"], "--min-clearance-um"),
                                         (["--junit", "/no/such/folder/x.xml"], "does not exist")])
def test_meaningless_limits_are_refused_before_the_check(args, needle, capsys):
    code = cli.main(["check", *args])
    assert code in (2, 5) and needle in capsys.readouterr().err


def test_gates_without_limits_are_just_the_interference_verdict():
    data = {"tolerance_mm": 1e-3, "interference_2d": False, "max_penetration_2d_mm": -1e-7,
            "interference_3d": None}
    gates = evaluate(data)
    assert len(gates) == 1 and gates[0].passed and "-0.000" not in gates[0].message


def test_the_readmes_ci_example_runs_as_written(tmp_path):
    """The README's pipeline lines, run in a fresh folder with this checkout's hdgear (the install line is
    replaced by this test's environment: `pip install .` of the same checkout)."""
    import os
    import re
    import subprocess
    import sys
    from pathlib import Path
    readme = (Path(__file__).resolve().parents[1] / "README.md").read_text()
    block = readme.split("### Gating a CI pipeline on it", 1)[1].split("```sh", 1)[1].split("```", 1)[0]
    lines = [l for l in block.strip().splitlines() if l.strip()]
    assert lines[0].startswith("python3 -m venv .venv && .venv/bin/pip install")
    bindir = Path(sys.executable).parent
    (tmp_path / ".venv").symlink_to(bindir.parent)          # this checkout's environment stands in
    for line in lines[1:]:
        r = subprocess.run(["bash", "-c", line], cwd=tmp_path, capture_output=True, text=True, timeout=300,
                           env=dict(os.environ, PATH=f"{bindir}:{os.environ['PATH']}"))
        assert r.returncode == 0, (line, r.stderr[-2000:])
    data = json.loads((tmp_path / "check.json").read_text())
    assert data["interference"] is False and len(data["gates"]) == 4    # the README example: one more, across the face
    ET.parse(tmp_path / "check.xml")
    assert re.search(r"--min-teeth-in-mesh 80", lines[-1])
