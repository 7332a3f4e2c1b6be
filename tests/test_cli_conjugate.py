"""`hdgear conjugate`: the table, the JSON object, and the exit codes."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest


def run(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "hdgear", *args], capture_output=True, text=True,
                          timeout=120, cwd=cwd)


def test_table_for_the_default_design():
    out = run("conjugate")
    assert out.returncode == 0, out.stderr
    assert "region  I" in out.stdout and "region II" in out.stdout
    assert "(paper: -1.04536°" in out.stdout
    assert "fold of the convex arc" in out.stdout


def test_json_object():
    out = run("conjugate", "--json")
    assert out.returncode == 0, out.stderr
    data = json.loads(out.stdout)
    assert {b["curve"] for b in data["branches"]} == {1, 2, 3, 4}
    for b in data["branches"]:
        assert b["arc"] == ("convex" if b["curve"] in (1, 2) else "concave")
        assert len(b["s_mm"]) == len(b["phi_deg"]) > 100
    lo, hi = data["regions"]["I"]
    assert lo == pytest.approx(-1.028, abs=2e-3) and lo < hi
    assert data["regions"]["II"][1] == pytest.approx(53.741, abs=2e-3)
    assert data["max_residual"] < 1e-9


def test_design_file_argument_and_errors(tmp_path):
    good = tmp_path / "g.toml"
    from hdgear.design import default_design
    default_design().with_changes(name="g", wave={"w0_coef": 1.0}).save(good)
    out = run("conjugate", str(good), "--json")
    assert out.returncode == 0, out.stderr
    assert json.loads(out.stdout)["design"] == "g"
    bad = tmp_path / "b.toml"
    bad.write_text(good.read_text().replace("z_circ = 162", "z_circ = 163"))
    out = run("conjugate", str(bad))
    assert out.returncode == 2
    assert "gear.z_circ = 163" in out.stderr and "Traceback" not in out.stderr
    out = run("conjugate", str(tmp_path / "missing.toml"))
    assert out.returncode == 2 and "no such file" in out.stderr


def test_table_says_why_a_region_is_not_defined(monkeypatch, capsys):
    """A region missing from the domain gets its reason in the table, as report.json and the figure
    give it (the text mode once printed nothing for it)."""
    from hdgear import cli
    from hdgear.geometry.envelope import ConjugateDomain
    monkeypatch.setattr(ConjugateDomain, "region_notes", property(lambda self: {"II": "not defined: planted reason"}))
    assert cli.main(["conjugate"]) == 0
    assert "region II: not defined: planted reason" in " ".join(capsys.readouterr().out.split())
