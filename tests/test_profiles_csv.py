"""profiles.csv, written a segment at a time, is byte for byte the file a row-by-row csv.writer makes
from the same points (the way it was written before, kept here as the reference)."""

from __future__ import annotations

import csv
import math

import numpy as np

from hdgear.cad.export import write_csv
from hdgear.cad.profile import ellipse_offset


def reference_csv(path, solution, per_mm=200.0, max_chord=0.005) -> None:
    with open(path, "w", newline="", encoding="utf-8") as fh:
        w = csv.writer(fh)
        w.writerow(["part", "segment", "tooth", "label", "x_mm", "y_mm"])
        for outline in (solution.circular_spline_outline(per_mm), solution.flexspline_outline()):
            for k, seg in enumerate(outline.segments):
                pts = seg.points if seg.kind == "curve" else seg.polyline(max_chord)
                for x, y in pts[:-1]:
                    w.writerow([outline.name, k, seg.tooth, seg.label, f"{x:.9f}", f"{y:.9f}"])
        d = solution.design
        off = -(d.flexspline.d / 2.0 + d.resolved_values()["wave"]["bearing_section"])
        n = int(math.ceil(2 * math.pi * d.derived.a / max_chord))
        t = np.linspace(0.0, 2.0 * np.pi, n, endpoint=False)
        for x, y in ellipse_offset(d.derived.a, d.derived.b, off, t)[0]:
            w.writerow(["wave_generator", 0, -1, "plug", f"{x:.9f}", f"{y:.9f}"])


def test_profiles_csv_is_the_row_by_row_file(solution, tmp_path):
    for sol in (solution,):
        write_csv(tmp_path / "new.csv", sol)
        reference_csv(tmp_path / "ref.csv", sol)
        new, ref = (tmp_path / "new.csv").read_bytes(), (tmp_path / "ref.csv").read_bytes()
        assert new.count(b"\r\n") > 10_000 and b"-0.0" in new     # many rows, negative values among them
        assert new == ref


def test_a_label_that_needs_quoting_is_quoted_as_csv_would(tmp_path, second_solution, monkeypatch):
    solution = second_solution
    """Fields are quoted by the csv module, not pasted: a comma or a % in a label stays one field."""
    import dataclasses
    from types import SimpleNamespace
    out = solution.flexspline_outline()
    fake = SimpleNamespace(name=out.name, segments=[dataclasses.replace(s, label="odd, 5% label")
                                                    for s in out.segments[:3]])
    monkeypatch.setattr(type(solution), "flexspline_outline", lambda self, *a, **k: fake)
    write_csv(tmp_path / "q.csv", solution)
    reference_csv(tmp_path / "ref.csv", solution)
    assert (tmp_path / "q.csv").read_bytes() == (tmp_path / "ref.csv").read_bytes()
    rows = list(csv.reader(open(tmp_path / "q.csv", newline="", encoding="utf-8")))
    assert any(r[3] == "odd, 5% label" and len(r) == 6 for r in rows[1:])
