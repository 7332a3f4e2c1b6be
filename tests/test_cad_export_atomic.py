"""Atomic writes: a failed or interrupted export leaves no partial file and keeps the old one."""

from __future__ import annotations

import pytest

from hdgear.design import default_design
from hdgear.errors import OutputError
from hdgear.solution import solve
from conftest import COARSE

pytest.importorskip("OCP")



@pytest.fixture(scope="module")
def coarse_solution():
    return solve(default_design().with_changes(**COARSE))


def test_a_writer_that_fails_half_way_leaves_nothing(tmp_path):
    from hdgear.cad.export import _atomic

    def half(tmp):
        tmp.write_bytes(b"solid half a file")
        raise OSError("disk full")

    target = tmp_path / "part.stl"
    with pytest.raises(OutputError, match="disk full"):
        _atomic(target, half)
    assert list(tmp_path.iterdir()) == []


def test_an_interrupt_keeps_the_previous_file(tmp_path):
    from hdgear.cad.export import _atomic
    target = tmp_path / "part.step"
    target.write_text("previous build")

    def interrupted(tmp):
        tmp.write_text("ISO-10303-21; half")
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        _atomic(target, interrupted)
    assert target.read_text() == "previous build"
    assert [p.name for p in tmp_path.iterdir()] == ["part.step"]


def test_export_all_failing_in_the_stl_writer_leaves_no_partial_stl(tmp_path, monkeypatch, coarse_solution):
    import hdgear.cad.export as export

    class BrokenWriter:
        ASCIIMode = False

        def Write(self, shape, path):                     # noqa: N802 (OCC's name)
            with open(path, "wb") as fh:
                fh.write(b"\0" * 84)                      # a header and no triangles
            raise OSError("device lost")

    (tmp_path / "circular_spline.stl").write_text("old")
    monkeypatch.setattr(export, "StlAPI_Writer", BrokenWriter)
    with pytest.raises(OutputError, match="device lost"):
        export.export_all(coarse_solution, tmp_path)
    names = sorted(p.name for p in tmp_path.iterdir())
    assert not [n for n in names if n.startswith(".")], names          # no temporary left
    assert "flexspline.stl" not in names                               # the one being written
    assert (tmp_path / "circular_spline.stl").read_text() == "old"     # untouched
    assert "flexspline.step" in names                                  # written before the failure, complete


def test_an_unwritable_folder_is_an_output_error(tmp_path, coarse_solution):
    from hdgear.cad.export import export_all
    blocker = tmp_path / "file"
    blocker.write_text("not a folder")
    with pytest.raises(OutputError):
        export_all(coarse_solution, blocker / "out")
