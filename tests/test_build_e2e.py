"""`hdgear build` end to end through the CLI: every file present and re-importable; exit codes;
the output folder untouched by refused, failed or interrupted builds."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest
from build_files import dxf_closed, step_solids, stl_watertight

from hdgear.design import default_design, load_design

EXPECTED = [
    "flexspline.step", "circular_spline.step", "wave_generator.step", "assembly.step",
    "flexspline.stl", "circular_spline.stl", "wave_generator.stl",
    "circular_spline.dxf", "flexspline.dxf", "wave_generator.dxf",
    "report.json", "report.md", "design.toml",
]


def run(*args, cwd=None, timeout=900):
    return subprocess.run([sys.executable, "-m", "hdgear", *args], capture_output=True, text=True,
                          timeout=timeout, cwd=cwd)


# the default build (one full CLI run) is the end-to-end job `.ci/run` runs once (`make test-e2e`)
e2e = pytest.mark.e2e


@pytest.fixture(scope="module")
def default_build(tmp_path_factory):
    root = tmp_path_factory.mktemp("build")
    out = run("build", cwd=root)          # no design, no -o: the built-in default into outputs/wei2025
    return root / "outputs" / "wei2025", out


@e2e
def test_default_build_exits_zero_and_prints_a_summary(default_build):
    folder, out = default_build
    assert out.returncode == 0, out.stderr[-3000:]
    for word in ("teeth in mesh", "min clearance", "interference", "files:"):
        assert word in out.stdout
    assert "none" in out.stdout.split("interference", 1)[1].splitlines()[0]
    assert "clear" in out.stdout.split("parts in 3D", 1)[1].splitlines()[0]


@e2e
def test_folder_holds_every_file(default_build):
    folder, _ = default_build
    names = {p.name for p in folder.iterdir()}
    for name in EXPECTED:
        assert name in names, f"{name} missing from {sorted(names)}"
    assert any(n.endswith(".csv") for n in names)
    pngs = [n for n in names if n.endswith(".png")]
    assert len(pngs) >= 8 and any(n.endswith(".svg") for n in names)
    assert not [p for p in folder.parent.iterdir() if p.name.startswith(".")], "temporary folder left behind"


@e2e
def test_step_files_reimport_as_valid_solids(default_build):
    folder, _ = default_build
    import cadquery as cq
    step_solids(folder)
    asm = cq.importers.importStep(str(folder / "assembly.step"))
    assert len(asm.solids().vals()) >= 3


@e2e
def test_stl_files_are_watertight(default_build):
    stl_watertight(default_build[0])


@e2e
def test_dxf_outlines_are_closed(default_build):
    dxf_closed(default_build[0])


@e2e
def test_report_and_resolved_design(default_build):
    folder, _ = default_build
    report = json.loads((folder / "report.json").read_text())
    assert report["check"]["interference"] is False if "check" in report else report["interference"] is False
    md = (folder / "report.md").read_text()
    assert "paper" in md.lower() and ".png" in md
    parts = json.loads((folder / "cad_report.json").read_text())["parts_check"]
    assert parts["angles"] == 32 and parts["interference"] is False      # the exported parts, deformed
    assert len(parts["deepest_by_angle_mm"]) == 32 and parts["max_depth_mm"] < parts["gate_mm"]
    d = load_design(folder / "design.toml")
    assert d.derived == default_design().derived


@pytest.mark.full
def test_interfering_design_still_writes_its_files_and_exits_1(tmp_path):
    bad = tmp_path / "tight.toml"
    default_design().with_changes(name="tight", circular_spline={"addendum_clearance": -0.06}).save(bad)
    out = run("build", str(bad), "-o", str(tmp_path / "tight"), "--angles", "4", "-q")
    assert out.returncode == 1, out.stderr[-3000:]
    report = json.loads((tmp_path / "tight" / "report.json").read_text())
    flat = json.dumps(report)
    assert '"interference": true' in flat
    assert (tmp_path / "tight" / "circular_spline.step").exists()


def test_invalid_design_exits_2_and_writes_nothing(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text(default_design().to_toml().replace("z_circ = 162", "z_circ = 163"))
    out = run("build", str(bad), "-o", str(tmp_path / "out"))
    assert out.returncode == 2
    assert "gear.z_circ" in out.stderr and "Traceback" not in out.stderr
    assert not (tmp_path / "out").exists()
    assert [p.name for p in tmp_path.iterdir()] == ["bad.toml"]


@pytest.mark.parametrize("failure", ["kernel", "interrupt"])
def test_failed_build_leaves_the_previous_folder_as_it_was(tmp_path, monkeypatch, failure):
    from hdgear import pipeline
    from hdgear.errors import KernelError
    target = tmp_path / "out"
    target.mkdir()
    (target / "keep.txt").write_text("previous build")
    import hdgear.report.figures as figures
    monkeypatch.setattr(figures, "write_figures", lambda *a, **k: [])     # not what this test is about

    def boom(*a, **k):
        raise KernelError("simulated OCC failure") if failure == "kernel" else KeyboardInterrupt()
    import hdgear.cad.export as export
    monkeypatch.setattr(export, "export_all", boom)
    with pytest.raises(KernelError if failure == "kernel" else KeyboardInterrupt):
        pipeline.build(default_design(), target, angles=2, with_3d=False, force=True, cad_process=False)
    assert [p.name for p in tmp_path.iterdir()] == ["out"]
    assert [p.name for p in target.iterdir()] == ["keep.txt"]
