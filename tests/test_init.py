"""`hdgear init`: a commented design file with every key that loads back as the paper's design."""

from __future__ import annotations

import subprocess
import sys

from hdgear.design import default_design, load_design, schema


def run(*args, cwd):
    return subprocess.run([sys.executable, "-m", "hdgear", *args], capture_output=True, text=True,
                          timeout=60, cwd=cwd)


def test_init_writes_every_key_commented(tmp_path):
    out = run("init", "joint", cwd=tmp_path)
    assert out.returncode == 0, out.stderr
    text = (tmp_path / "joint.toml").read_text()
    for section, _, flds in schema():
        assert f"[{section}]" in text
        for f in flds:
            line = next(l for l in text.splitlines() if l.lstrip("# ").startswith(f"{f.name} ="))
            assert "#" in line.split("=", 1)[1], f"{section}.{f.name} has no comment"
            if f.metadata["unit"]:
                assert f.metadata["unit"] in line
    d = load_design(tmp_path / "joint.toml")
    assert d.name == "joint"
    # the paper's values, except that a new drive gets the derived backlash allowance, not the paper's 0
    ref = default_design().with_changes(circular_spline={"backlash": None})
    for section, _, _ in schema():
        assert getattr(d, section) == getattr(ref, section)
    assert d.backlash == 0.02 * d.gear.module


def test_uncommenting_a_derived_key_overrides_it(tmp_path):
    run("init", "x", cwd=tmp_path)
    p = tmp_path / "x.toml"
    text = p.read_text().replace("# width = 7.5", "width = 9.0", 1)
    p.write_text(text)
    assert load_design(p).resolved_values()["flexspline"]["width"] == 9.0


def test_init_refuses_to_overwrite(tmp_path):
    assert run("init", "y", cwd=tmp_path).returncode == 0
    out = run("init", "y", cwd=tmp_path)
    assert out.returncode == 2 and "exists already" in out.stderr
    assert run("init", "y", "--force", cwd=tmp_path).returncode == 0


def test_init_from_another_design_shows_that_designs_derived_values(tmp_path):
    import os
    from hdgear.design import default_design
    other = default_design().with_changes(name="other", gear={"module": 0.5, "z_flex": 120, "z_circ": 122},
                                          flexspline={"d": 0.5})
    src = other.save(tmp_path / "other.toml")
    old = os.umask(0o027)
    try:
        out = run("init", "copy", "--from", str(src), cwd=tmp_path)
    finally:
        os.umask(old)
    assert out.returncode == 0, out.stderr
    path = tmp_path / "copy.toml"
    assert (path.stat().st_mode & 0o777) == 0o640                  # the user's umask, not mkstemp's 0600
    text = path.read_text()
    assert "Starting values: the design in" in text
    d = load_design(path)
    assert d.derived == other.derived
    for key, value in other.resolved_values()["flexspline"].items():
        if getattr(other.flexspline, key) is None and isinstance(value, str):
            assert f'# {key} = "{value}"' in text, key
        elif getattr(other.flexspline, key) is None:                 # derived: shown commented out
            assert f"# {key} = {value:.10g}".rstrip("0").rstrip(".") in text or f"# {key} = {value}" in text, key


def test_a_design_and_a_study_file_are_written_alike(tmp_path):
    """Both follow the umask (not mkstemp's 0600), leave no temporary behind, and a file that cannot be
    written is exit 5, named (one writer for both: hdgear.fileio.write_user_file)."""
    import os
    old = os.umask(0o027)
    try:
        assert run("init", "d", cwd=tmp_path).returncode == 0
        assert run("init", "s", "--study", cwd=tmp_path).returncode == 0
    finally:
        os.umask(old)
    for name in ("d.toml", "s.toml"):
        assert ((tmp_path / name).stat().st_mode & 0o777) == 0o640, name
    assert sorted(p.name for p in tmp_path.iterdir()) == ["d.toml", "s.toml"]
    for extra in ((), ("--study",)):                     # a folder that is not there cannot be written in
        out = run("init", "x", "-o", str(tmp_path / "missing" / "x.toml"), *extra, cwd=tmp_path)
        assert out.returncode == 5 and "cannot write" in out.stderr and "x.toml" in out.stderr, out.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == ["d.toml", "s.toml"]
