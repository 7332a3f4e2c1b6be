"""Issue 14's sweep: 500 seeded random designs, each checked and built through the command line.

For every seed the design is drawn by :func:`random_designs.random_changes` (module 0.2-1.5 mm,
60-300 teeth, Zc = Zr + 2 or + 4, tooth arcs, wall and w0* varied) and saved as a design file,
valid or not: a design that validation refuses is one of the cases.

* ``hdgear check`` runs on it (:data:`ANGLES` wave-generator angles, 2D and 3D). A refusal (exit 2, the design; exit 3, a
  solve that did not converge) must be refused by ``hdgear build`` as well, with the same code and
  nothing written.
* A design ``check`` accepts (exit 0 or 1) must build: ``hdgear build`` ends with the same exit code,
  every STEP re-imports as one valid solid, every STL is watertight, every DXF is closed.
* Every tooth's clearance and backlash agree with the independent polygon computation of
  ``test_clearance_independent`` to 1 µm, at a seeded wave-generator angle.
* No command runs longer than :data:`BOUND` (a hang fails the test; the longest time is recorded).

``HDGEAR_SWEEP_LOG=FILE`` appends one JSON line per design (exit codes, times, teeth); ``python
tests/test_sweep_builds.py FILE`` prints the summary table the README quotes. It runs in the slow tier:
``make test-sweep`` (two designs at a time, pytest-xdist). A design's output folder is removed once
it has passed (the folders of a whole sweep would take tens of gigabytes); a failing design's is kept.
The whole sweep takes many hours on a 2-core machine: one at a time a design takes a median of about
a minute and a half (a build of about 50 s, then its files read back and its clearances), and a large
cup up to 15 minutes; it is run in parts with ``-k`` on the seeds.
"""

from __future__ import annotations

import json
import os
import random
import shutil
import subprocess
import sys
import time
from pathlib import Path

import pytest
from build_files import dxf_closed, step_solids, stl_watertight
from random_designs import random_changes, random_design_file

from hdgear.analysis.assembly import mesh_period
from hdgear.design import load_design

SEEDS = range(5000, 5500)
#: wave-generator angles of each check and build (the design's own 32 would double the sweep's time;
#: whether a design is accepted, and whether it builds, does not depend on the count)
ANGLES = 8
#: seconds a single ``check`` or ``build`` may take before the sweep calls it a hang
BOUND = 600


def _run(row: dict, *args, cwd):
    t = time.perf_counter()
    try:
        return subprocess.run([sys.executable, "-m", "hdgear", *map(str, args)], capture_output=True, text=True,
                              timeout=BOUND, cwd=cwd), time.perf_counter() - t
    except subprocess.TimeoutExpired:
        row[f"{args[0]}_timeout_s"] = BOUND
        _log(row)
        pytest.fail(f"hdgear {args[0]} ran past the {BOUND} s bound on seed {row['seed']}")


def _log(row: dict) -> None:
    path = os.environ.get("HDGEAR_SWEEP_LOG")
    if path:
        with open(path, "a", encoding="utf-8") as f:
            f.write(json.dumps(row) + "\n")


@pytest.mark.slow
@pytest.mark.parametrize("seed", SEEDS)
def test_random_design_checks_builds_and_agrees(seed, tmp_path):
    from test_clearance_independent import assert_agrees, compare

    from hdgear.solution import solve
    path = tmp_path / "design.toml"
    random_design_file(random.Random(seed), path)
    g = random_changes(random.Random(seed))["gear"]
    row = {"seed": seed, "module": g["module"], "z_flex": g["z_flex"], "z_circ": g["z_circ"]}

    chk, row["check_s"] = _run(row, "check", path, "--json", "--angles", ANGLES, cwd=tmp_path)
    row["check"] = chk.returncode
    assert "Traceback" not in chk.stderr, chk.stderr[-2000:]
    out = tmp_path / "out"
    if chk.returncode in (2, 3):
        build, row["build_s"] = _run(row, "build", path, "-o", out, "-q", "--angles", ANGLES, cwd=tmp_path)
        row["build"] = build.returncode
        row["reason"] = chk.stderr.strip().splitlines()[-1][:200] if chk.stderr.strip() else ""
        row["ok"] = build.returncode == chk.returncode and not out.exists()
        _log(row)
        assert build.returncode == chk.returncode, (chk.stderr[-500:], build.stderr[-500:])
        assert not out.exists(), "a refused build wrote its folder"
        return
    assert chk.returncode in (0, 1), chk.stderr[-2000:]
    verdict = json.loads(chk.stdout)
    row["min_clearance_um"] = verdict["min_clearance_mm"] * 1e3

    build, row["build_s"] = _run(row, "build", path, "-o", out, "-q", "--angles", ANGLES, cwd=tmp_path)
    row["build"] = build.returncode
    if build.returncode != chk.returncode:
        row["reason"] = build.stderr.strip().splitlines()[-1][:300] if build.stderr.strip() else ""
    try:
        assert build.returncode == chk.returncode, build.stderr[-2000:]
        assert "Traceback" not in build.stderr, build.stderr[-2000:]
        t = time.perf_counter()
        step_solids(out)
        stl_watertight(out)
        dxf_closed(out)
        assert json.loads((out / "report.json").read_text())   # the report is valid JSON (no NaN)
        row["files_s"] = time.perf_counter() - t

        t = time.perf_counter()
        sol = solve(load_design(path))
        theta = random.Random(seed).uniform(0.0, mesh_period(g["z_circ"]))
        rep = compare(sol, thetas=(theta,), backlash_teeth=10, seed=seed)
        row["clearance_worst_um"] = max(v for k, v in rep["worst"].items() if k != "backlash") * 1e3
        row["backlash_worst_um"] = rep["worst"]["backlash"] * 1e3
        row["clearance_s"] = time.perf_counter() - t
        assert_agrees(rep)
        row["ok"] = True
    finally:
        _log(row)
    # passed: its folder goes (a large cup's is over a gigabyte, and pytest keeps every test's tmp_path
    # until the session's end: a sweep in one session filled this machine's disk); a failure's stays
    shutil.rmtree(out)


def summary(*paths: str) -> str:
    """The README's table from ``HDGEAR_SWEEP_LOG`` files, read in order: each seed's last run counts."""
    rows = {}
    for path in paths:
        for line in Path(path).read_text(encoding="utf-8").splitlines():
            r = json.loads(line)
            rows[r["seed"]] = r                # a re-run of a seed replaces its row
    rows = list(rows.values())
    names = {0: "no interference", 1: "interference", 2: "refused: the design", 3: "refused: a solve"}

    def line(label, rs):
        worst = [r["clearance_worst_um"] for r in rs if "clearance_worst_um" in r]
        play = [r["backlash_worst_um"] for r in rs if "backlash_worst_um" in r]
        return (f"| {label} | {len(rs)} | {sum(bool(r.get('ok')) for r in rs)} | "
                f"{max(worst):.3f} | {max(play):.3f} | " if worst else f"| {label} | {len(rs)} | "
                f"{sum(bool(r.get('ok')) for r in rs)} | — | — | ") + (
                f"{max(r['check_s'] for r in rs):.0f} | {max(r.get('build_s', 0) for r in rs):.0f} |")
    out = ["| `hdgear check` | designs | passed | worst clearance difference µm | worst backlash difference µm "
           "| longest check s | longest build s |", "|---|---|---|---|---|---|---|"]
    for code in sorted({r["check"] for r in rows}):
        out.append(line(f"{code} ({names.get(code, '?')})", [r for r in rows if r["check"] == code]))
    out.append(line("all", rows))
    return "\n".join(out)


if __name__ == "__main__":
    print(summary(*sys.argv[1:]))
