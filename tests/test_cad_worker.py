"""The solids-and-files stage in its child process (hdgear.cad.worker): same files, errors of the same
kind, and an interrupt that ends OCC's long calls at once instead of waiting for them."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from hdgear.cad.worker import CadJob
from hdgear.design import default_design
from hdgear.errors import OutputError
from hdgear.solution import solve
from conftest import COARSE



def _children(pid: int) -> list[int]:
    out = []
    for task in Path(f"/proc/{pid}/task").iterdir():
        text = (task / "children").read_text().split()
        out += [int(c) for c in text]
    return out


def _cmdline(pid: int) -> str:
    try:
        return Path(f"/proc/{pid}/cmdline").read_bytes().replace(b"\0", b" ").decode(errors="replace")
    except OSError:
        return ""


def _alive(pid: int) -> bool:
    try:
        return Path(f"/proc/{pid}/stat").read_text().split(") ")[1][0] not in "ZX"
    except OSError:
        return False


@pytest.mark.full    # the end-to-end build (make test-e2e) makes its files this way too
def test_the_child_writes_the_files_export_all_writes(tmp_path):
    sol = solve(default_design().with_changes(**COARSE))
    stages = []
    with CadJob(sol, tmp_path) as job:
        files = job.result(lambda stage, done, total: stages.append((stage, done, total)))
    assert {"flexspline.step", "circular_spline.stl", "wave_generator.dxf", "cad_report.json"} <= set(files)
    assert all(p.is_file() and p.parent == tmp_path for p in files.values())
    assert stages and stages[-1][1] == stages[-1][2]          # progress came through, to the last step
    assert job.proc.returncode == 0


def test_a_child_started_before_its_solution_imports_then_waits_for_it(tmp_path):
    """The build starts the solids process before the coning relief is solved: the child imports OCP and
    waits on its stdin; it writes nothing until it is sent the solution, and a result asked for before
    that is refused rather than waited for."""
    sol = solve(default_design().with_changes(**COARSE))
    blocker = tmp_path / "file"
    blocker.write_text("x")
    with CadJob(None, blocker / "out") as job:
        with pytest.raises(RuntimeError, match="never given its solution"):
            job.result()
        time.sleep(1.0)
        assert job.proc.poll() is None and job.status() == "starting"     # alive, waiting
        assert not (blocker / "out").exists()
        job.send(sol)
        with pytest.raises(RuntimeError, match="already has"):
            job.send(sol)
        with pytest.raises(OutputError, match="cannot create"):
            job.result()


def test_a_write_failure_in_the_child_is_the_same_output_error(tmp_path):
    """OutputError (exit 5) crosses the process boundary as itself, not as a kernel failure (exit 4)."""
    sol = solve(default_design().with_changes(**COARSE))
    blocker = tmp_path / "file"
    blocker.write_text("not a folder")
    with CadJob(sol, blocker / "out") as job, pytest.raises(OutputError, match="cannot create"):
        job.result()


@pytest.mark.full                # a 400-tooth build: make test-all
@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_an_interrupt_while_the_solids_are_made_ends_the_build_at_once(tmp_path, sig):
    """A 400-tooth design: the figures are done while the child is still making solids; the signal
    ends the build with 130 within seconds, the child is gone and no temporary folder is left."""
    design = tmp_path / "big.toml"
    default_design().with_changes(name="big", gear={"module": 0.25, "z_flex": 400, "z_circ": 402},
                                  tooth={"rho_a": 0.375, "rho_f": 0.4}, flexspline={"d": 0.25},
                                  wave={"w0_coef": 1.0}).save(design)
    out = tmp_path / "out"
    proc = subprocess.Popen([sys.executable, "-m", "hdgear", "build", str(design), "-o", str(out), "-q",
                             "--no-3d", "--angles", "1"], cwd=tmp_path, stdout=subprocess.DEVNULL,
                            stderr=subprocess.PIPE, text=True)
    try:
        seen = []
        for line in proc.stderr:                 # the -q progress lines
            seen.append(line)
            if line.startswith("[hdgear] figures: done"):
                break
        else:
            pytest.fail(f"the build ended before its figures: {proc.wait()} {''.join(seen)[-2000:]}")
        workers = [c for c in _children(proc.pid) if "hdgear.cad.worker" in _cmdline(c)]
        assert len(workers) == 1 and _alive(workers[0]), "the solids are not being made in a child"
        t0 = time.monotonic()
        proc.send_signal(sig)
        code = proc.wait(timeout=60)
        seconds = time.monotonic() - t0
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert code == 130, proc.stderr.read()[-2000:]
    assert seconds < 10, f"the build took {seconds:.1f} s to end"
    deadline = time.monotonic() + 5
    while _alive(workers[0]) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert not _alive(workers[0]), "the solids-and-files process outlived the build"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["big.toml"], "a folder was left behind"
    assert os.path.exists(design)


def test_a_failed_stage_in_the_child_leaves_the_previous_folder_and_no_process(tmp_path, monkeypatch):
    from hdgear import pipeline
    from hdgear.errors import KernelError
    target = tmp_path / "out"
    target.mkdir()
    (target / "keep.txt").write_text("previous build")
    jobs = []

    def failing(self, progress=None):
        jobs.append(self)
        raise KernelError("simulated OCC failure")
    monkeypatch.setattr(CadJob, "result", failing)
    import hdgear.report.figures as figures
    monkeypatch.setattr(figures, "write_figures", lambda *a, **k: [])     # not what this test is about
    with pytest.raises(KernelError):
        pipeline.build(default_design().with_changes(**COARSE), target, angles=1, with_3d=False, force=True)
    assert [p.name for p in tmp_path.iterdir()] == ["out"]
    assert [p.name for p in target.iterdir()] == ["keep.txt"]
    assert len(jobs) == 1 and jobs[0].proc.poll() is not None, "the child was left running"


def test_status_reports_the_child_s_stage_without_taking_its_result(tmp_path):
    """The build notes what the solids process is doing beside the check and the figures: status() never
    waits, and the frames it takes in (progress, the final result) are still there for result()."""
    sol = solve(default_design().with_changes(**COARSE))
    seen = []
    with CadJob(sol, tmp_path) as job:
        assert job.status() in ("starting",) or " of " in job.status()
        deadline = time.monotonic() + 300
        while time.monotonic() < deadline:
            s = job.status()
            seen.append(s)
            if s in ("done", "failed", "ended"):
                break
            time.sleep(0.05)
        assert seen[-1] == "done"
        assert any(" of " in s for s in seen)              # at least one stage seen on the way
        records = []
        files = job.result(lambda stage, done, total: records.append((stage, done, total)))
    assert records and records[-1][1] == records[-1][2]    # the last progress record passed on
    assert {"flexspline.step", "circular_spline.stl", "profiles.csv"} <= set(files)
    assert all(p.is_file() for p in files.values())
