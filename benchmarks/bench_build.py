"""Benchmark: `hdgear build` end to end, stage by stage, for the default and a 200/202 design.

Each build runs in a fresh process (imports included, as a user sees it); the
stage times come from the pipeline's own progress records. Each design is built
both ways, alternating: with the solids and files made in their child process
alongside the check and figures (as ``hdgear build`` does), and in-process after
them (``cad_process=False``); the ratio of the two wall times is printed. Prints
medians over --repeat runs (default 3). Not a test: these machines are shared
and noisy.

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
r = build(d, sys.argv[2], progress=p, cad_process=sys.argv[3] == "child")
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
            runs = {"child": [], "in-process": []}
            for k in range(args.repeat):
                for mode in runs:
                    out = Path(tmp) / f"out{k}{mode}"
                    a = time.perf_counter()
                    proc = subprocess.run([sys.executable, "-c", CHILD, design, str(out),
                                           "child" if mode == "child" else "here"],
                                          capture_output=True, text=True, check=True)
                    wall = time.perf_counter() - a
                    t = json.loads(proc.stdout.strip().splitlines()[-1])
                    t["wall"] = wall
                    runs[mode].append(t)
            for mode, rs in runs.items():
                keys = sorted({k for r in rs for k in r}, key=list(rs[0]).index)
                results[f"{name} {mode}"] = {k: statistics.median(r.get(k, float("nan")) for r in rs)
                                             for k in keys}
            ratios = [b["wall"] / a["wall"] for a, b in zip(runs["child"], runs["in-process"])]
            results[f"{name} {mode}"]["_ratio"] = statistics.median(ratios)
    names = list(results)
    stages = [k for k in results[names[1]] if k not in ("wall", "_ratio")]
    w = max(map(len, names)) + 2
    print(f"{'stage (median of %d, s)' % args.repeat:<24}" + "".join(f"{n:>{w}}" for n in names))
    for s in stages + ["wall"]:
        print(f"{s:<24}" + "".join(f"{results[n].get(s, float('nan')):>{w}.2f}" for n in names))
    for n in names:
        if "_ratio" in results[n]:
            print(f"{n.rsplit(' ', 1)[0]}: in-process / child-process wall time, median of the paired runs: "
                  f"{results[n]['_ratio']:.2f}x")
    print("\ngoal: default design end to end < 20 s on this 2-core machine")


if __name__ == "__main__":
    main()
