"""Benchmark: ``hdgear check`` on the default design, 32 angles, 2D and 3D together.

Three measurements, medians over ``--repeat`` runs:

* the whole command as a user runs it (a fresh process: imports, solve, check, verdict);
* the stages inside one process (the ``times`` the check records), plus the solve;
* the check across the face (the cup's coning: relief, sections, the coned rim in 3D) beside the
  check of the design section alone with a straight prism in 3D, as before coning was modelled
  (``run_check(..., sections=False)``), interleaved in one run, with their ratio.

Not a test: these machines are shared and noisy; the goal is under 5 s for the command on 2 cores.

    python benchmarks/bench_check.py [--repeat N] [--angles N]
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import time


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeat", type=int, default=7)
    ap.add_argument("--angles", type=int, default=32)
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


if __name__ == "__main__":
    main()
