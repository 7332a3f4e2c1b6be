"""The command line's contract: exit codes stay true whatever happens to stdout, the library's warnings
reach the user as one line, signals end every command cleanly, and the review's defects stay fixed."""

from __future__ import annotations

import logging
import os
import signal
import subprocess
import sys
import time
from dataclasses import fields

import numpy as np
import pytest

from hdgear import cli
from hdgear.design import ExportParams, CheckParams, default_design
from hdgear.errors import EXIT_CODES
from hdgear.tolerances import TOLERANCES

HDGEAR = [sys.executable, "-m", "hdgear"]


def _interfering(tmp_path):
    p = tmp_path / "tight.toml"
    default_design().with_changes(name="tight", circular_spline={"addendum_clearance": -0.06}).save(p)
    return p


def test_a_reader_closing_the_pipe_keeps_the_interference_exit_code(tmp_path):
    design = _interfering(tmp_path)
    cmd = " ".join(HDGEAR) + f" check {design} --json --no-3d --angles 1 | head -c1; exit ${{PIPESTATUS[0]}}"
    r = subprocess.run(["bash", "-c", cmd], capture_output=True, text=True, timeout=300)
    assert r.returncode == 1, r.stderr
    assert r.stdout == "{" and "Traceback" not in r.stderr and "Exception ignored" not in r.stderr


def test_a_full_stdout_is_exit_5_with_one_line():
    with open("/dev/full", "w") as full:
        r = subprocess.run([*HDGEAR, "conjugate"], stdout=full, stderr=subprocess.PIPE, text=True, timeout=120)
    assert r.returncode == 5
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and "cannot write to standard output" in lines[0], r.stderr


def test_a_closed_stdout_keeps_the_exit_code():
    r = subprocess.run(["bash", "-c", " ".join(HDGEAR) + " conjugate >&-"], capture_output=True, text=True,
                       timeout=120)
    assert r.returncode in (0, 5) and "Traceback" not in r.stderr


def test_library_warnings_reach_the_user_once_as_one_line(monkeypatch, capsys):
    import hdgear.solution as solution
    real = solution.solve

    def noisy(design, **kw):
        logging.getLogger("hdgear.geometry").warning("a warning from the library\nsecond line")
        return real(design, **kw)
    monkeypatch.setattr(solution, "solve", noisy)
    assert cli.main(["conjugate"]) == 0
    err = capsys.readouterr().err.splitlines()
    assert err == ["hdgear conjugate: warning: a warning from the library second line"]
    assert not logging.getLogger("hdgear").handlers[1:], "the CLI's handler stayed installed"


def _children(pid: int) -> set[int]:
    kids = set()
    for task in os.listdir(f"/proc/{pid}/task"):
        try:
            kids |= {int(k) for k in open(f"/proc/{pid}/task/{task}/children").read().split()}
        except OSError:
            pass
    return kids


def test_sigterm_ends_check_with_130_and_leaves_nothing(tmp_path):
    tmp = tmp_path / "tmp"
    tmp.mkdir()
    env = dict(os.environ, TMPDIR=str(tmp))
    proc = subprocess.Popen([*HDGEAR, "check", "--angles", "64"], env=env, cwd=tmp_path,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 120
    while not _children(proc.pid):                         # the 3D workers have started
        assert proc.poll() is None and time.monotonic() < deadline, proc.stderr.read() if proc.poll() else ""
        time.sleep(0.02)
    workers = _children(proc.pid)
    time.sleep(0.5)
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err
    assert err.strip().splitlines() == ["hdgear check: error: interrupted (SIGTERM); temporary files removed"]
    time.sleep(0.5)
    assert list(tmp.iterdir()) == [] and sorted(p.name for p in tmp_path.iterdir()) == ["tmp"]
    assert not [w for w in workers if os.path.exists(f"/proc/{w}")], "a 3D worker is still running"


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM, signal.SIGHUP])
def test_conjugate_handles_every_stop_signal(sig):
    code = ("import os, signal, sys, time; import hdgear.solution as s; real = s.solve\n"
            "def slow(d, **k):\n    os.kill(os.getpid(), %d); time.sleep(5); return real(d, **k)\n"
            "s.solve = slow\nfrom hdgear.cli import main; sys.exit(main(['conjugate']))\n" % int(sig))
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert r.returncode == 130 and "interrupted" in r.stderr and "Traceback" not in r.stderr


def test_an_unexpected_exception_is_exit_6_with_one_line(monkeypatch, capsys):
    import hdgear.solution as solution

    def broken(design, **kw):
        raise ZeroDivisionError("planted bug")
    monkeypatch.setattr(solution, "solve", broken)
    assert cli.main(["conjugate"]) == 6
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "internal error (ZeroDivisionError: planted bug)" in err[0]
    assert 6 in EXIT_CODES


def test_every_exit_code_is_in_the_help_and_the_readme():
    from pathlib import Path
    readme = (Path(__file__).resolve().parents[1] / "README.md").read_text()
    help_text = subprocess.run([*HDGEAR, "--help"], capture_output=True, text=True, timeout=60).stdout
    for code in EXIT_CODES:
        assert f"| {code} |" in readme, code
        assert f"\n  {code} " in help_text, code


# ------------------------------------------------------------------------ the review's defects
def test_with_changes_leaves_the_callers_mapping_alone():
    changes = {"w0_coef": 1}
    d = default_design().with_changes(wave=changes)
    assert changes == {"w0_coef": 1} and type(changes["w0_coef"]) is int
    assert d.wave.w0_coef == 1.0


def test_every_tolerance_default_is_defined_once():
    defaults = {f.name: f.default for f in fields(ExportParams)} | {f.name: f.default for f in fields(CheckParams)}
    assert defaults["spline_tol"] == TOLERANCES.spline_fit
    assert defaults["stl_linear"] == TOLERANCES.stl_linear
    assert defaults["stl_angular_deg"] == TOLERANCES.stl_angular_deg
    assert defaults["interference_tol"] == TOLERANCES.interference
    assert defaults["mesh_gap"] == TOLERANCES.mesh_gap
    assert not hasattr(TOLERANCES, "stl_angular")


def test_conjugate_shows_the_papers_values_by_geometry_not_by_name(tmp_path, capsys):
    other = tmp_path / "other.toml"
    default_design().with_changes(name="wei2025", wave={"w0_coef": 1.05}).save(other)
    assert cli.main(["conjugate", str(other)]) == 0
    assert "(paper:" not in capsys.readouterr().out
    same = tmp_path / "same.toml"
    default_design().with_changes(name="renamed").save(same)
    assert cli.main(["conjugate", str(same)]) == 0
    assert "(paper: -1.04536°" in capsys.readouterr().out


def test_no_dead_error_classes_or_skipped_commands():
    import hdgear.errors as errors
    assert not hasattr(errors, "InterferenceFound")
    import inspect
    assert "ModuleNotFoundError" not in inspect.getsource(cli)


def test_the_polygon_sag_follows_the_interference_tolerance():
    from hdgear.analysis.check import run_check
    from hdgear.solution import solve
    fine = default_design().with_changes(check={"interference_tol": 1e-4})
    r = run_check(solve(fine), angles=1, with_3d=False)
    assert r.sag == pytest.approx(1e-4 / 20)
    assert not r.interference and r.max_penetration < 1e-4          # contact slivers stay below it
    assert run_check(solve(default_design()), angles=1, with_3d=False).sag == pytest.approx(1e-3 / 20)


def test_a_3d_piece_names_its_tooth():
    from hdgear.analysis.assembly import Assembly
    from hdgear.analysis.check import _teeth_of_pieces
    from hdgear.solution import solve
    asm = Assembly(solve(default_design()))
    state = asm.state(0.013)
    glob = state.theta + state.phi
    picks = [7, 80, 159]
    pieces = [(1e-3, 31.0 * np.cos(glob[k] + 1e-3), 31.0 * np.sin(glob[k] + 1e-3)) for k in picks]
    assert _teeth_of_pieces(pieces, state) == picks


def test_interfering_teeth_include_what_3d_finds(tmp_path):
    from hdgear.analysis.check import run_check
    from hdgear.solution import solve
    tight = default_design().with_changes(circular_spline={"addendum_clearance": -0.06})
    r = run_check(solve(tight), angles=1, with_3d=True, workers=1)
    three_d = {p["tooth"] for p in r.to_json()["interferences_3d"]}
    assert three_d and three_d <= set(r.interfering_teeth)
    assert {o.tooth for o in r.interferences} <= set(r.interfering_teeth)


def test_sigterm_reaches_a_command_started_with_it_blocked(tmp_path):
    """A parent may hand its children a signal mask with SIGTERM blocked; the command unblocks it, so
    SIGTERM still ends it with 130."""
    code = ("import signal, subprocess, sys\n"
            "signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGTERM})\n"
            "p = subprocess.Popen([sys.executable, '-m', 'hdgear', 'check', '--angles', '64'],\n"
            "                     stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)\n"
            "import time; time.sleep(3); p.send_signal(signal.SIGTERM); _, err = p.communicate(timeout=120)\n"
            "print(p.returncode); print(err[-300:], file=sys.stderr)\n")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300, cwd=tmp_path)
    assert r.stdout.strip() == "130", r.stderr
