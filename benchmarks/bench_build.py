"""Benchmark: `hdgear build` end to end, stage by stage, for the default and a 200/202 design.

Each build runs in a fresh process (imports included, as a user sees it); the
stage times come from the pipeline's own progress records. Prints medians over
--repeat runs (default 3). Not a test: these machines are shared and noisy.

    python benchmarks/bench_build.py [--repeat N]
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

CHILD = r"""
import json, sys, time
t0 = time.perf_counter()
from hdgear.design import default_design, load_design
from hdgear.pipeline import build
from hdgear.progress import Progress
t_imp = time.perf_counter() - t0
d = load_design(sys.argv[1]) if sys.argv[1] != "-" else default_design()
p = Progress(silent=True)
r = build(d, sys.argv[2], progress=p)
times = dict(p.times); times["imports"] = t_imp; times["process total"] = time.perf_counter() - t0
print(json.dumps(times))
"""


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    from hdgear.design import default_design
    fine = default_design().with_changes(name="fine200", gear={"module": 0.4, "z_flex": 200, "z_circ": 202},
                                         flexspline={"d": 0.45})
    with tempfile.TemporaryDirectory() as tmp:
        fine_path = fine.save(Path(tmp) / "fine200.toml")
        cases = {"wei2025 160/162": "-", "m0.4 200/202": str(fine_path)}
        results = {}
        for name, design in cases.items():
            runs = []
            for k in range(args.repeat):
                out = Path(tmp) / f"out{k}"
                a = time.perf_counter()
                proc = subprocess.run([sys.executable, "-c", CHILD, design, str(out)],
                                      capture_output=True, text=True, check=True)
                wall = time.perf_counter() - a
                t = json.loads(proc.stdout.strip().splitlines()[-1])
                t["wall"] = wall
                runs.append(t)
            results[name] = {k: statistics.median(r[k] for r in runs) for k in runs[0]}
    stages = [k for k in results[next(iter(results))] if k not in ("wall",)]
    print(f"{'stage (median of %d, s)' % args.repeat:<30}" + "".join(f"{n:>18}" for n in results))
    for s in stages + ["wall"]:
        print(f"{s:<30}" + "".join(f"{results[n].get(s, float('nan')):>18.2f}" for n in results))
    print("\ngoal: default design end to end < 20 s on this 2-core machine")


if __name__ == "__main__":
    main()
