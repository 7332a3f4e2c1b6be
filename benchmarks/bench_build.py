"""Benchmark: `hdgear build` end to end against its floor, stage by stage, wall and CPU.

Every run is a fresh process (imports included, as a user sees it), run one after
another in one invocation of this script so that they share the machine's state:

* **floor**: a process that imports cadquery, solves the design and writes the
  circular spline's STEP (the least any tool must do to hand a machinist the ring);
* **build**: ``hdgear build`` of the default design (the solids and files in their
  child process alongside the check and the figures, as the command does);
* **straight**: the same design with ``[flexspline] coning = "none"`` (a straight-toothed cup: no relief
  to solve or loft; the check still runs every section and the coned rim in 3D, and exits 1);
* **draft**: ``hdgear build --draft`` of the same design;
* with ``--in-process``, also the build with the solids made in-process after the figures.

For each build it prints the wall and CPU time of every stage (CPU of this process;
the children's CPU, the solids' process and the 3D check's workers, is the line
``children CPU``), the figure draws per file written, and the ratio of its wall time
to the floor's (the floor is run twice a round, before the builds). Medians over --repeat runs
(default 3). Not a test: these machines
are shared and noisy; the ratios are what to compare between machines.

    python benchmarks/bench_build.py [--repeat N] [--in-process] [--design FILE]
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

FLOOR = r"""
import json, sys, time, resource
t0 = time.perf_counter()
import cadquery  # noqa: F401  (what any cadquery-based tool loads)
from hdgear.design import default_design, load_design
from hdgear.solution import solve
from hdgear.cad.parts import circular_spline_solid
from hdgear.cad.export import write_step
t_imp = time.perf_counter() - t0
d = load_design(sys.argv[1]) if sys.argv[1] != "-" else default_design()
t = time.perf_counter(); sol = solve(d); t_solve = time.perf_counter() - t
t = time.perf_counter(); part = circular_spline_solid(sol); t_solid = time.perf_counter() - t
t = time.perf_counter(); write_step(part, __import__("pathlib").Path(sys.argv[2])); t_step = time.perf_counter() - t
r = resource.getrusage(resource.RUSAGE_SELF)
print(json.dumps({"imports": t_imp, "solve": t_solve, "ring solid": t_solid, "ring STEP": t_step,
                  "process total": time.perf_counter() - t0, "CPU": r.ru_utime + r.ru_stime}))
"""

BUILD = r"""
import json, sys, time, resource
t0 = time.perf_counter()
from matplotlib.figure import Figure
from hdgear.design import default_design, load_design
from hdgear.pipeline import build, draft_design
from hdgear.progress import Progress
t_imp = time.perf_counter() - t0
draws = {"n": 0}
_draw = Figure.draw
def counting_draw(self, *a, **k):
    draws["n"] += 1
    return _draw(self, *a, **k)
Figure.draw = counting_draw

class Timed(Progress):
    # the pipeline's own stage records, with this process's CPU time beside the wall time
    def __init__(self):
        super().__init__(silent=True)
        self.cpu = {}
    def start(self, stage):
        self._cpu0 = time.process_time()
        super().start(stage)
    def done(self, note=""):
        stage = self._stage
        self.cpu[stage] = self.cpu.get(stage, 0.0) + time.process_time() - self._cpu0
        return super().done(note)

d = load_design(sys.argv[1]) if sys.argv[1] != "-" else default_design()
if sys.argv[3] == "draft":
    d = draft_design(d)
if sys.argv[3] == "straight":
    d = d.with_changes(flexspline={"coning": "none"})
p = Timed()
r = build(d, sys.argv[2], progress=p, cad_process=sys.argv[3] != "in-process")
me, kids = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
figs = [f for f in r.files if f.endswith((".png", ".svg", ".pdf"))]
print(json.dumps({"wall": {"imports": t_imp, **p.times, "process total": time.perf_counter() - t0},
                  "cpu": {**p.cpu, "process total": me.ru_utime + me.ru_stime,
                          "children CPU": kids.ru_utime + kids.ru_stime},
                  "figure files": len(figs), "figure draws": draws["n"]}))
"""


def _run(code: str, *args) -> tuple[float, dict]:
    a = time.perf_counter()
    proc = subprocess.run([sys.executable, "-c", code, *map(str, args)], capture_output=True, text=True)
    wall = time.perf_counter() - a
    if proc.returncode not in (0, 1):
        raise SystemExit(f"benchmark run failed ({proc.returncode}):\n{proc.stderr[-3000:]}")
    return wall, json.loads(proc.stdout.strip().splitlines()[-1])


def _median(rows: list[dict], key: str) -> float:
    vals = [r[key] for r in rows if key in r]
    return statistics.median(vals) if vals else float("nan")


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--in-process", action="store_true", help="also build with the solids made in-process")
    ap.add_argument("--design", default="-", help="design file (default: the built-in wei2025)")
    args = ap.parse_args()
    modes = ["child", "straight", "draft"] + (["in-process"] if args.in_process else [])
    walls = {m: [] for m in ["floor", *modes]}
    stage_wall = {m: [] for m in modes}
    stage_cpu = {m: [] for m in modes}
    draws = {}
    floor_parts = []
    with tempfile.TemporaryDirectory() as tmp:
        for k in range(args.repeat):             # interleaved: a slow spell of the machine hits every kind
            # the floor before and after the builds of each round: its import of cadquery varied 2.8-8.4 s
            # between runs on this shared machine, so one floor a round made the ratio as noisy as that
            for j in range(2):
                w, f = _run(FLOOR, args.design, Path(tmp) / f"ring{k}-{j}.step")
                walls["floor"].append(w)
                floor_parts.append(f)
            for m in modes:
                w, t = _run(BUILD, args.design, Path(tmp) / f"out{k}{m}", m)
                walls[m].append(w)
                stage_wall[m].append(t["wall"])
                stage_cpu[m].append({**t["cpu"], "process wall": w})
                draws[m] = (t["figure draws"], t["figure files"])
    floor = statistics.median(walls["floor"])
    print(f"floor (import cadquery, solve, circular-spline solid and STEP), median of {len(walls['floor'])} "
          f"(two a round): {', '.join(f'{w:.2f}' for w in walls['floor'])} s")
    for key in floor_parts[0]:
        print(f"  {key:<22}{_median(floor_parts, key):8.2f} s")
    print(f"  {'process wall':<22}{floor:8.2f} s\n")
    names = {"child": "hdgear build", "straight": "build, coning = none", "draft": "build --draft",
             "in-process": "build, solids in-process"}
    stages = []
    for m in modes:
        for row in stage_wall[m]:
            stages += [s for s in row if s not in stages]
    head = "".join(f"{names[m] + ' wall':>22}{'CPU':>8}" for m in modes)
    print(f"{'stage (median, s)':<26}{head}")
    for s in stages + ["children CPU", "process wall"]:
        cells = ""
        for m in modes:
            wall = _median(stage_wall[m], s) if s not in ("children CPU", "process wall") else (
                statistics.median(walls[m]) if s == "process wall" else float("nan"))
            cpu = _median(stage_cpu[m], s) if s != "process wall" else float("nan")
            cells += f"{wall:22.2f}{cpu:8.2f}".replace("nan", "  —")
        print(f"{s:<26}{cells}")
    print()
    for m in modes:
        n_draws, n_files = draws[m]
        per = f"{n_draws} figure draws for {n_files} files" if n_files else "no figures"
        print(f"{names[m]:<26} {statistics.median(walls[m]):6.2f} s = {statistics.median(walls[m]) / floor:.2f}x "
              f"the floor (ratio of the medians); {per}")
    print("\naims (issue 13): the default build within 2.5x of the floor; every figure drawn once per format")


if __name__ == "__main__":
    main()
