"""The output folder is the user's: foreign files survive every build, refusals come before any work,
write failures are exit 5 with one line, and a build killed outright is cleaned up by the next one.

Most tests run the real :func:`hdgear.pipeline.build` and CLI with the stages replaced by a stand-in
that writes a few files (the folder logic is what is under test; the real stages are exercised by
``test_build_e2e.py``). The write-failure tests use a real read-only bind mount and a real full
file system (tmpfs) when the test runs as root, since CI runs as root and chmod does not stop root.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from hdgear import cli, pipeline
from hdgear.design import default_design
from hdgear.outdir import MANIFEST, foreign_entries, read_manifest
from conftest import COARSE

HDGEAR = [sys.executable, "-m", "hdgear"]


class _Check:
    """What the build's summary reads of a check result."""

    interference = False

    def to_json(self):
        return {"engaged_teeth": 0, "engaged_first_quadrant": 0, "min_clearance_mm": 0.0, "angles_checked": 1,
                "tolerance_mm": 1e-3, "interference": False, "max_penetration_mm": 0.0}


def _fake_stages(files=("a.step", "report.md")):
    def run_stages(design, tmp, angles, with_3d, progress, cad_process=True):
        out = {}
        for name in files:
            p = Path(tmp) / name
            p.write_text(f"{name} of {design.name}\n")
            out[name] = p
        return pipeline.BuildResult(design=design, out_dir=tmp, files=out, check=_Check())
    return run_stages


@pytest.fixture
def fake(monkeypatch):
    """Replace the build's stages by a stand-in; returns a setter for the files it writes."""
    def use(files=("a.step", "report.md")):
        monkeypatch.setattr(pipeline, "_run_stages", _fake_stages(files))
    use()
    return use


def _cli(*args) -> int:
    return cli.main(list(args))


def _tree(folder: Path) -> dict[str, bytes]:
    return {p.relative_to(folder).as_posix(): (p.read_bytes() if p.is_file() else b"<dir>")
            for p in sorted(folder.rglob("*"))}


def _user_folder(tmp_path: Path) -> Path:
    mine = tmp_path / "mine"
    (mine / "sub").mkdir(parents=True)
    (mine / "notes.txt").write_text("my notes")
    (mine / "sub" / "data.csv").write_text("1,2,3")
    return mine


# ------------------------------------------------------------------------ foreign files
def test_foreign_folder_is_refused_before_any_work(tmp_path, monkeypatch, capsys):
    mine = _user_folder(tmp_path)
    before = _tree(mine)

    def must_not_run(*a, **k):
        raise AssertionError("the build started although the folder was refused")
    monkeypatch.setattr(pipeline, "_run_stages", must_not_run)
    assert _cli("build", "-o", str(mine), "-q") == 2
    err = capsys.readouterr().err
    assert f"--output = '{mine}'" in err and "'notes.txt'" in err and "--force" in err
    assert _tree(mine) == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["mine"]      # no temporary folder left


def test_force_writes_beside_foreign_files_and_leaves_them_alone(tmp_path, fake, capsys):
    mine = _user_folder(tmp_path)
    assert _cli("build", "-o", str(mine), "--force", "-q") == 0
    assert "3 entries hdgear did not write left alone" in capsys.readouterr().out
    assert (mine / "notes.txt").read_text() == "my notes"
    assert (mine / "sub" / "data.csv").read_text() == "1,2,3"
    assert (mine / "a.step").read_text() == "a.step of wei2025\n"
    manifest = read_manifest(mine)
    assert set(manifest) == {"a.step", "report.md"}
    assert set(foreign_entries(mine)) == {"notes.txt", "sub", "sub/data.csv"}
    # a second forced build: hdgear's files replaced, a stale unchanged one removed, an edited one kept
    (mine / "report.md").write_text("my edits")
    fake(files=("b.step",))
    assert _cli("build", "-o", str(mine), "--force", "-q") == 0
    assert not (mine / "a.step").exists()                          # stale, unchanged: hdgear's to remove
    assert (mine / "report.md").read_text() == "my edits"          # edited: now the user's
    assert (mine / "b.step").exists() and (mine / "notes.txt").exists()
    assert set(read_manifest(mine)) == {"b.step"}
    assert not [p for p in mine.iterdir() if p.name.startswith(".hdgear-tmp")]


def test_hdgear_made_folder_is_replaced_whole(tmp_path, fake):
    out = tmp_path / "out"
    assert _cli("build", "-o", str(out), "-q") == 0
    assert set(read_manifest(out)) == {"a.step", "report.md"}
    fake(files=("c.step",))
    assert _cli("build", "-o", str(out), "-q") == 0
    assert sorted(p.name for p in out.iterdir()) == [MANIFEST, "c.step"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]


def test_empty_folder_is_used_and_an_edited_hdgear_file_counts_as_the_users(tmp_path, fake, capsys):
    out = tmp_path / "out"
    out.mkdir()
    assert _cli("build", "-o", str(out), "-q") == 0
    (out / "report.md").write_text("annotated by hand")
    capsys.readouterr()
    assert _cli("build", "-o", str(out), "-q") == 2
    assert "'report.md'" in capsys.readouterr().err
    assert (out / "report.md").read_text() == "annotated by hand"


def test_a_forged_or_broken_manifest_does_not_make_a_folder_hdgears(tmp_path, fake):
    out = tmp_path / "out"
    out.mkdir()
    (out / "mine.txt").write_text("x")
    (out / MANIFEST).write_text("{not json")
    assert _cli("build", "-o", str(out), "-q") == 2
    (out / MANIFEST).write_text(json.dumps({"hdgear": "0", "files": {"mine.txt": "0" * 64}}))
    assert _cli("build", "-o", str(out), "-q") == 2                # the hash does not match
    assert (out / "mine.txt").read_text() == "x"


# ------------------------------------------------------------------------ refused targets
def test_dot_is_refused_before_any_numeric_library_loads(tmp_path):
    code = ("import sys, time; t = time.perf_counter(); from hdgear.cli import main; "
            "rc = main(['build', '-o', '.', '-q']); "
            "print(rc, 'numpy' in sys.modules, round(time.perf_counter() - t, 3))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=tmp_path, timeout=60)
    rc, numpy_loaded, seconds = out.stdout.split()
    assert rc == "2" and numpy_loaded == "False", out.stderr
    assert "current folder" in out.stderr and out.stderr.count("\n") == 1   # one error line, before the banner
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("target", ["file", "symlink", "parent-of-cwd", "empty"])
def test_unusable_targets_are_refused_with_exit_2(tmp_path, monkeypatch, fake, capsys, target):
    work = tmp_path / "work"
    work.mkdir()
    monkeypatch.chdir(work)
    if target == "file":
        (work / "f").write_text("x")
        arg = "f"
    elif target == "symlink":
        (work / "real").mkdir()
        (work / "link").symlink_to(work / "real")
        arg = "link"
    elif target == "parent-of-cwd":
        arg = ".."
    else:
        arg = ""
    assert _cli("build", "-o", arg, "-q") == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("hdgear build: error: --output = ")   # refused before the banner


# ------------------------------------------------------------------------ write failures: exit 5
def _one_error_line(stderr: str) -> str:
    lines = [l for l in stderr.splitlines() if "error:" in l]
    assert len(lines) == 1 and "Traceback" not in stderr, stderr
    return lines[0]


def test_parent_that_cannot_be_created_is_exit_5_before_the_solve(tmp_path, monkeypatch, capsys):
    monkeypatch.setattr(pipeline, "_run_stages", lambda *a: pytest.fail("the build started"))
    blocker = tmp_path / "plain-file"
    blocker.write_text("x")
    assert _cli("build", "-o", str(blocker / "sub" / "out"), "-q") == 5
    assert "cannot create" in _one_error_line(capsys.readouterr().err)


def test_name_too_long_is_exit_5(tmp_path, monkeypatch, capsys):
    monkeypatch.setattr(pipeline, "_run_stages", lambda *a: pytest.fail("the build started"))
    assert _cli("build", "-o", str(tmp_path / ("x" * 300)), "-q") == 5
    _one_error_line(capsys.readouterr().err)
    assert list(tmp_path.iterdir()) == []


@pytest.fixture
def mounts(tmp_path):
    """Make and remove real mounts (root only; skipped elsewhere)."""
    made = []

    def mount(*args):
        r = subprocess.run(["mount", *args], capture_output=True, text=True)
        if r.returncode:
            pytest.skip(f"cannot mount here: {r.stderr.strip()}")
        made.append(args[-1])
    if os.geteuid() != 0:
        pytest.skip("needs root to make a read-only or a full file system")
    yield mount
    for point in reversed(made):
        subprocess.run(["umount", "-l", point], capture_output=True)


def test_read_only_file_system_is_exit_5_before_the_solve(tmp_path, mounts, monkeypatch, capsys):
    src, ro = tmp_path / "src", tmp_path / "ro"
    src.mkdir()
    ro.mkdir()
    (src / "previous").mkdir()
    mounts("--bind", str(src), str(ro))
    mounts("-o", "remount,bind,ro", str(ro))
    monkeypatch.setattr(pipeline, "_run_stages", lambda *a: pytest.fail("the build started"))
    assert _cli("build", "-o", str(ro / "out"), "-q") == 5
    assert "Read-only file system" in _one_error_line(capsys.readouterr().err)
    assert sorted(p.name for p in src.iterdir()) == ["previous"]


def test_full_disk_is_exit_5_and_the_previous_output_stays(tmp_path, mounts):
    """A real build into a 1 MB file system: the first large file fills it."""
    disk = tmp_path / "disk"
    disk.mkdir()
    mounts("-t", "tmpfs", "-o", "size=1m", "tmpfs", str(disk))
    out = disk / "out"
    out.mkdir()
    (out / "old.txt").write_text("previous build")
    digest = __import__("hashlib").sha256(b"previous build").hexdigest()
    (out / MANIFEST).write_text(json.dumps({"hdgear": "0", "files": {"old.txt": digest}}))
    coarse = tmp_path / "coarse.toml"          # 60 teeth: the first STEP alone is larger than the disk
    default_design().with_changes(**COARSE).save(coarse)
    r = subprocess.run([*HDGEAR, "build", str(coarse), "-o", str(out), "--angles", "1", "--no-3d", "-q"],
                       capture_output=True, text=True, timeout=600, cwd=tmp_path)
    assert r.returncode == 5, r.stderr[-2000:]
    line = _one_error_line(r.stderr)
    assert "No space left on device" in line or "no space left on the device" in line, line
    assert sorted(p.name for p in disk.iterdir()) == ["out"]              # no temporary folder left
    assert (out / "old.txt").read_text() == "previous build"


# ------------------------------------------------------------------------ killed outright
def test_after_sigkill_mid_build_the_next_build_succeeds_and_cleans_up(tmp_path, fake):
    out = tmp_path / "out"
    proc = subprocess.Popen([*HDGEAR, "build", "-o", str(out), "--no-3d", "--angles", "4", "-q"],
                            cwd=tmp_path, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.monotonic() + 120
    while not list(tmp_path.glob(".hdgear-tmp-*")):
        assert proc.poll() is None and time.monotonic() < deadline, "the build never started writing"
        time.sleep(0.05)
    time.sleep(0.5)
    proc.send_signal(signal.SIGKILL)
    proc.wait(timeout=30)
    assert list(tmp_path.glob(".hdgear-tmp-*")), "the killed build left nothing to clean up"
    assert _cli("build", "-o", str(out), "-q") == 0                     # the next build (stand-in stages)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]
    assert set(read_manifest(out)) == {"a.step", "report.md"}


def test_sigterm_mid_build_exits_130_and_leaves_nothing(tmp_path):
    out = tmp_path / "out"
    env = dict(os.environ, TMPDIR=str(tmp_path / "tmp"))
    (tmp_path / "tmp").mkdir()
    proc = subprocess.Popen([*HDGEAR, "build", "-o", str(out), "--angles", "4", "-q"], cwd=tmp_path, env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 120
    while not list(tmp_path.glob(".hdgear-tmp-*")):
        assert proc.poll() is None and time.monotonic() < deadline
        time.sleep(0.05)
    time.sleep(1.0)
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, err[-2000:]
    assert "interrupted (SIGTERM)" in err and "Traceback" not in err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["tmp"]
    assert list((tmp_path / "tmp").iterdir()) == []
