"""Benchmark: ``hdgear check`` on the default design, 32 angles, 2D and 3D together.

Four measurements, medians over ``--repeat`` runs:

* the whole command as a user runs it (a fresh process: imports, solve, check, verdict);
* the stages inside one process (the ``times`` the check records), plus the solve;
* the check across the face (the cup's coning: relief, sections, the coned rim in 3D) beside the
  check of the design section alone with a straight prism in 3D, as before coning was modelled
  (``run_check(..., sections=False)``), interleaved in one run, with their ratio: the work the
  coning adds, both on today's code;
* the check as it was before the coning issue (``--before``, default ff09623, the last commit
  before that work: the design section with a prism in 3D, on that day's code), each run a fresh
  process beside a fresh process of today's, alternately: the whole command and the check alone
  (timed inside the process, solve excluded), with their ratios. That commit is taken from this
  repository with ``git archive`` into a temporary folder (skipped outside a git checkout or with
  ``--before none``).

Not a test: these machines are shared and noisy; the goal is under 5 s for the command on 2 cores.

    python benchmarks/bench_check.py [--repeat N] [--angles N] [--before REV|none]
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
#: The last commit before the coning issue's work: the check its aim ("within 2x of today's") names.
BEFORE_CONING = "ff09623"

#: Run in a fresh process with the code under test first on sys.path: the check alone, solve excluded.
CHECK_ALONE = """
import json, sys, time
from hdgear.analysis.check import run_check
from hdgear.design import default_design
from hdgear.solution import solve
import hdgear
sol = solve(default_design())
t = time.perf_counter()
run_check(sol, angles=int(sys.argv[1]))
print(json.dumps({"check_s": time.perf_counter() - t, "file": hdgear.__file__}))
"""


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeat", type=int, default=7)
    ap.add_argument("--angles", type=int, default=32)
    ap.add_argument("--before", default=BEFORE_CONING,
                    help="the commit whose check to run beside today's (default: the last before coning), or none")
    args = ap.parse_args()

    wall = []
    for _ in range(args.repeat):
        t = time.perf_counter()
        out = subprocess.run([sys.executable, "-m", "hdgear", "check", "--angles", str(args.angles)],
                             capture_output=True, text=True)
        wall.append(time.perf_counter() - t)
        if out.returncode != 0:
            sys.exit(f"hdgear check failed ({out.returncode}):\n{out.stdout}\n{out.stderr}")

    t0 = time.perf_counter()
    from hdgear.analysis.check import run_check
    from hdgear.design import default_design
    from hdgear.solution import solve
    import manifold3d  # noqa: F401  (counted with the imports)
    t_import = time.perf_counter() - t0

    stages: dict[str, list[float]] = {}
    for _ in range(args.repeat):
        t = time.perf_counter()
        sol = solve(default_design())
        stages.setdefault("solve", []).append(time.perf_counter() - t)
        r = run_check(sol, angles=args.angles)
        for k, v in r.times.items():
            stages.setdefault(k, []).append(v)
        assert not r.interference

    print(f"hdgear check, default design, {args.angles} angles, 2D + 3D; {os.cpu_count()} cores; "
          f"medians of {args.repeat}")
    print()
    print(f"{'stage':<34} {'median s':>9} {'min s':>8}")
    print(f"{'whole command (fresh process)':<34} {statistics.median(wall):>9.3f} {min(wall):>8.3f}")
    print(f"{'  imports (once, this process)':<34} {t_import:>9.3f}")
    for k, v in stages.items():
        print(f"{'  ' + k:<34} {statistics.median(v):>9.3f} {min(v):>8.3f}")
    before, after = [], []
    for _ in range(args.repeat):
        for sections, out in ((False, before), (True, after)):
            sol = solve(default_design())            # a fresh solution: the relief is solved inside
            t = time.perf_counter()
            run_check(sol, angles=args.angles, sections=sections)
            out.append(time.perf_counter() - t)
    print()
    print(f"{'check (solve excluded)':<44} {'median s':>9} {'min s':>8}")
    print(f"{'design section only, prism in 3D (before)':<44} {statistics.median(before):>9.3f} {min(before):>8.3f}")
    print(f"{'across the face: relief, sections, coned 3D':<44} {statistics.median(after):>9.3f} {min(after):>8.3f}")
    print(f"{'ratio of medians':<44} {statistics.median(after) / statistics.median(before):>9.2f}")
    print()
    print("The 3D intersections run in worker processes while this process does the 2D work;")
    print("'3D manifold3d (waiting)' is the time left waiting for them after the 2D work is done.")
    if args.before != "none":
        before_coning(args.before, args.repeat, args.angles)


def _archive(rev: str, into: Path) -> Path | None:
    """``rev``'s tree of this repository unpacked in ``into`` (None when this is no git checkout)."""
    try:
        tar = subprocess.run(["git", "-C", str(ROOT), "archive", rev], capture_output=True, check=True).stdout
    except (OSError, subprocess.CalledProcessError) as err:
        print(f"\n(--before {rev}: no git archive of it here: {err}; skipped)")
        return None
    subprocess.run(["tar", "-x", "-C", str(into)], input=tar, check=True)
    return into


def before_coning(rev: str, repeat: int, angles: int) -> None:
    """Today's check beside the check of commit ``rev``, fresh processes in turn (see the module doc)."""
    with tempfile.TemporaryDirectory(prefix="hdgear-before-") as tmp:
        (Path(tmp) / "src").mkdir()
        old = _archive(rev, Path(tmp) / "src")
        if old is None:
            return
        work = Path(tmp) / "run"                 # neither checkout's folder: nothing imported from cwd
        work.mkdir()
        trees = {"today": ROOT, rev: old}
        command = {k: [] for k in trees}
        alone = {k: [] for k in trees}
        for _ in range(repeat):
            for key, tree in trees.items():
                env = dict(os.environ, PYTHONPATH=str(tree))
                t = time.perf_counter()
                out = subprocess.run([sys.executable, "-m", "hdgear", "check", "--angles", str(angles)],
                                     capture_output=True, text=True, cwd=work, env=env)
                command[key].append(time.perf_counter() - t)
                if out.returncode != 0:
                    sys.exit(f"hdgear check of {key} failed ({out.returncode}):\n{out.stdout}\n{out.stderr}")
                out = subprocess.run([sys.executable, "-c", CHECK_ALONE, str(angles)], capture_output=True,
                                     text=True, cwd=work, env=env, check=True)
                j = json.loads(out.stdout.splitlines()[-1])
                if not j["file"].startswith(str(tree)):
                    sys.exit(f"{key}: imported hdgear from {j['file']}, not from {tree}")
                alone[key].append(j["check_s"])
    med = {k: (statistics.median(command[k]), statistics.median(alone[k])) for k in trees}
    print()
    print(f"today's check beside the check before the coning issue ({rev}: the design section, a prism in 3D),")
    print(f"fresh processes in turn, medians of {repeat}")
    print(f"{'':<34} {'whole command s':>16} {'check alone s':>14}")
    for k in trees:
        label = "today (across the face)" if k == "today" else f"{k} (before coning)"
        print(f"{label:<34} {med[k][0]:>16.3f} {med[k][1]:>14.3f}")
    print(f"{'ratio, today / before':<34} {med['today'][0] / med[rev][0]:>16.2f} "
          f"{med['today'][1] / med[rev][1]:>14.2f}")


if __name__ == "__main__":
    main()
