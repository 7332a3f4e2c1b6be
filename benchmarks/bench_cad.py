"""Benchmark: solids and files for three designs, and hdgear's circular spline against bd_warehouse.

Not a test (these machines are shared and noisy): it prints tables.

1. For each design (the paper's 160/162, a coarse m = 1 60/62, a fine 200/202):
   the time of each stage of :func:`hdgear.cad.export.export_all` — the profile
   fits ("wires"), each solid (build and check), each STEP/STL/DXF/CSV — as
   recorded in its ``cad_report.json``, with the fit deviation, volumes and
   triangle counts.
2. The circular spline alone (162 teeth, module 0.4, 5 mm wide, no bolt holes,
   the outer diameter of the bd_warehouse ring): solid, STEP and STL, against
   bd_warehouse 0.4.0 building and exporting an involute internal ring of the same
   size (a cylinder minus its SpurGear, ``bd_warehouse_ring.py``). Both run as
   fresh processes, alternately, ``--repeat`` times; medians are printed, both
   without imports (the work itself) and for the whole process.

bd_warehouse 0.4.0 needs build123d 0.13 and OCP 8, which cannot share hdgear's
environment (cadquery 2.8 pins OCP 7.9), so its side runs in its own venv,
``benchmarks/.venv-bench`` (git-ignored), created on first use with
``python -m venv`` and ``pip install bd_warehouse==0.4.0``.

3. The same ring by cq_gears (``RingGear``, pure Python on cadquery, run in hdgear's environment from
   a checkout; ``cq_gears_ring.py``), in the same loop; the table puts every tool's times, volume
   and file sizes side by side, so that the work compared is seen to be the same.

    python benchmarks/bench_cad.py [--repeat 3] [--skip-bd] [--ring-only] [--cq-gears PATH]
                                   [--designs wei2025,coarse,fine]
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

HERE = Path(__file__).resolve().parent
BENCH_VENV = HERE / ".venv-bench"
BD_SCRIPT = HERE / "bd_warehouse_ring.py"
CQG_SCRIPT = HERE / "cq_gears_ring.py"
CQG_CHECKOUT = HERE / ".cq_gears"


def designs():
    from hdgear.design import default_design
    d = default_design()
    return {
        "wei2025 160/162": d,
        "coarse m1 60/62": d.with_changes(name="coarse", gear={"module": 1.0, "z_flex": 60, "z_circ": 62},
                                          tooth={"rho_a": 1.5, "rho_f": 1.6}, flexspline={"d": 1.0},
                                          wave={"w0_coef": 1.0}),
        "fine m0.4 200/202": d.with_changes(name="fine", gear={"module": 0.4, "z_flex": 200, "z_circ": 202},
                                            flexspline={"d": 0.45}),
    }


def ring_design():
    """hdgear's 162-tooth circular spline sized like the bd_warehouse ring (module 0.4, 5 mm, OD 75.6)."""
    from hdgear.design import default_design
    return default_design().with_changes(name="ring162", gear={"module": 0.4},
                                         circular_spline={"width": 5.0, "outer_diameter": 75.6, "bolt_count": 0})


# --------------------------------------------------------------- one design's stages
def bench_design(name, design) -> dict:
    from hdgear.cad.export import export_all
    from hdgear.solution import solve
    t = time.perf_counter()
    sol = solve(design)
    t_solve = time.perf_counter() - t
    with tempfile.TemporaryDirectory() as tmp:
        t = time.perf_counter()
        files = export_all(sol, Path(tmp))
        t_all = time.perf_counter() - t
        report = json.loads(files["cad_report.json"].read_text())
    return {"name": name, "solve": t_solve, "total": t_all, "report": report}


def print_design_table(rows: list[dict]) -> None:
    stages = []
    for r in rows:
        for k in r["report"]["times_s"]:
            if k not in stages:
                stages.append(k)
    names = [r["name"] for r in rows]
    w = max(len(s) for s in stages + ["wires (profile fits)"]) + 2
    print(f"\n{'stage (s)':<{w}}" + "".join(f"{n:>20}" for n in names))
    print(f"{'solve (not CAD)':<{w}}" + "".join(f"{r['solve']:>20.3f}" for r in rows))
    fit = [sum(p["times_s"].get("fit", 0.0) for p in r["report"]["parts"].values()) for r in rows]
    print(f"{'wires (profile fits)':<{w}}" + "".join(f"{f:>20.3f}" for f in fit))
    for part in ("flexspline", "circular_spline", "wave_generator"):
        for sub in ("build", "check"):
            vals = [r["report"]["parts"][part]["times_s"].get(sub, 0.0) for r in rows]
            print(f"{'  ' + part + ' ' + sub:<{w}}" + "".join(f"{v:>20.3f}" for v in vals))
    for s in stages:
        print(f"{s:<{w}}" + "".join(f"{r['report']['times_s'].get(s, 0.0):>20.3f}" for r in rows))
    print(f"{'ALL solids + files':<{w}}" + "".join(f"{r['total']:>20.3f}" for r in rows))
    print()
    print(f"{'measured':<{w}}" + "".join(f"{n:>20}" for n in names))
    cs = [r["report"]["parts"]["circular_spline"] for r in rows]
    print(f"{'CS fit deviation (µm)':<{w}}" + "".join(f"{c['profile']['max_deviation_um']:>20.4f}" for c in cs))
    print(f"{'CS poles per flank':<{w}}" + "".join(f"{c['profile']['poles_per_flank']:>20}" for c in cs))
    wg = [r["report"]["parts"]["wave_generator"]["profile"]["max_deviation_um"] for r in rows]
    print(f"{'WG fit deviation (µm)':<{w}}" + "".join(f"{v:>20.4f}" for v in wg))
    for part in ("flexspline", "circular_spline", "wave_generator"):
        ps = [r["report"]["parts"][part] for r in rows]
        print(f"{part + ' volume (mm³)':<{w}}" + "".join(f"{p['volume_mm3']:>20.3f}" for p in ps))
        print(f"{'  rel. to exact':<{w}}" + "".join(f"{p['volume_rel_error']:>20.2e}" for p in ps))
        print(f"{'  STL triangles':<{w}}" + "".join(f"{p['triangles']:>20}" for p in ps))


# ------------------------------------------------------------- circular spline alone
def cs_only(out_dir: str) -> None:
    """Child process: hdgear's ring → solid, STEP, STL; prints one JSON line."""
    t0 = time.perf_counter()
    from hdgear.cad.export import write_step, write_stl
    from hdgear.cad.parts import circular_spline_solid
    from hdgear.solution import solve
    t_import = time.perf_counter() - t0
    design = ring_design()
    t = time.perf_counter()
    sol = solve(design)
    t_solve = time.perf_counter() - t
    t = time.perf_counter()
    part = circular_spline_solid(sol)
    t_build = time.perf_counter() - t
    t = time.perf_counter()
    write_step(part, Path(out_dir) / "cs.step")
    t_step = time.perf_counter() - t
    t = time.perf_counter()
    _, tri = write_stl(part, Path(out_dir) / "cs.stl", design.export.stl_linear, design.export.stl_angular_deg)
    t_stl = time.perf_counter() - t
    print(json.dumps({"import": t_import, "solve": t_solve, "build": t_build, "step": t_step, "stl": t_stl,
                      "volume": part.volume, "triangles": tri}))


def ensure_bench_venv() -> Path:
    py = BENCH_VENV / "bin" / "python"
    if not py.exists():
        print(f"creating {BENCH_VENV} (bd_warehouse 0.4.0 needs build123d 0.13 / OCP 8) …", flush=True)
        subprocess.run([sys.executable, "-m", "venv", str(BENCH_VENV)], check=True)
        subprocess.run([str(py), "-m", "pip", "install", "--quiet", "bd_warehouse==0.4.0"], check=True)
    return py


def _timed(cmd: list[str]) -> tuple[float, dict]:
    """Run a child; (wall seconds, its JSON line with "cpu" = the child's user + system CPU seconds)."""
    import resource
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t = time.perf_counter()
    out = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    wall = time.perf_counter() - t
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if out.returncode != 0:
        raise RuntimeError(f"{cmd[1]} failed:\n{out.stderr[-2000:]}")
    row = json.loads(out.stdout.strip().splitlines()[-1])
    row["cpu"] = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return wall, row


def bench_ring(repeat: int, skip_bd: bool, cq_gears: Path | None) -> None:
    """hdgear's ring against cq_gears' and bd_warehouse's, each a fresh process, in turn, ``repeat`` times."""
    bd_py = None if skip_bd else ensure_bench_venv()
    runs = {"hdgear": [], "cq_gears": [], "bd_warehouse": []}
    files = {"hdgear": ("cs.step", "cs.stl"), "cq_gears": ("cqg_ring.step", "cqg_ring.stl"),
             "bd_warehouse": ("bd_ring.step", "bd_ring.stl")}
    with tempfile.TemporaryDirectory() as tmp:
        for _ in range(repeat):
            cmds = {"hdgear": [sys.executable, str(Path(__file__).resolve()), "--cs-only", tmp]}
            if cq_gears is not None:
                cmds["cq_gears"] = [sys.executable, str(CQG_SCRIPT), tmp, str(cq_gears)]
            if bd_py is not None:
                cmds["bd_warehouse"] = [str(bd_py), str(BD_SCRIPT), tmp]
            for tool, cmd in cmds.items():
                wall, row = _timed(cmd)
                row["step bytes"], row["stl bytes"] = (os.path.getsize(Path(tmp) / f) for f in files[tool])
                runs[tool].append((wall, row))
    runs = {k: v for k, v in runs.items() if v}
    med = lambda rows, key: statistics.median(r[1][key] for r in rows)  # noqa: E731
    wall = lambda rows: statistics.median(r[0] for r in rows)  # noqa: E731
    work = lambda rows: statistics.median(  # noqa: E731
        r[1].get("solve", 0.0) + r[1]["build"] + r[1]["step"] + r[1]["stl"] for r in rows)
    print(f"\n162-tooth internal ring, module 0.4, 5 mm wide, outer diameter 75.6 mm → solid, STEP, STL "
          f"(median of {repeat} fresh processes each, run in turn)")
    print(f"{'':<30}" + "".join(f"{k:>14}" for k in runs))
    for k in ("import", "build", "step", "stl"):
        print(f"{k + ' (s)':<30}" + "".join(f"{med(r, k):>14.3f}" for r in runs.values()))
    print(f"{'solve (s, hdgear only)':<30}{med(runs['hdgear'], 'solve'):>14.3f}")
    print(f"{'solve+build+STEP+STL (s)':<30}" + "".join(f"{work(r):>14.3f}" for r in runs.values()))
    print(f"{'whole process (s)':<30}" + "".join(f"{wall(r):>14.3f}" for r in runs.values()))
    print(f"{'whole process, CPU (s)':<30}" + "".join(f"{med(r, 'cpu'):>14.3f}" for r in runs.values()))
    print(f"{'volume (mm³)':<30}" + "".join(f"{med(r, 'volume'):>14.2f}" for r in runs.values()))
    print(f"{'STEP (kB)':<30}" + "".join(f"{med(r, 'step bytes') / 1e3:>14.0f}" for r in runs.values()))
    print(f"{'STL (kB)':<30}" + "".join(f"{med(r, 'stl bytes') / 1e3:>14.0f}" for r in runs.values()))
    ours = runs["hdgear"]
    for tool, goal in (("cq_gears", 1.5), ("bd_warehouse", 5.0)):
        if tool in runs:
            ratios = [b[0] / a[0] for a, b in zip(ours, runs[tool])]
            print(f"{tool} / hdgear: {statistics.median(ratios):.2f}x whole process (median of the paired runs), "
                  f"{work(runs[tool]) / work(ours):.2f}x the work itself, "
                  f"{med(runs[tool], 'cpu') / med(ours, 'cpu'):.2f}x CPU (goal ≥ {goal:g}x)")
        else:
            print(f"{tool}: not run" + (" (no checkout: git clone https://github.com/meadiode/cq_gears "
                                        "benchmarks/.cq_gears, or --cq-gears PATH)" if tool == "cq_gears" else ""))


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--skip-bd", action="store_true", help="leave out bd_warehouse")
    ap.add_argument("--cq-gears", default=str(CQG_CHECKOUT),
                    help="a cq_gears checkout (default benchmarks/.cq_gears; left out when missing)")
    ap.add_argument("--ring-only", action="store_true", help="only the ring comparison")
    ap.add_argument("--designs", default="all", help="comma-separated prefixes of the design names, or all")
    ap.add_argument("--cs-only", metavar="OUT_DIR", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.cs_only:
        cs_only(args.cs_only)
        return
    cqg = Path(args.cq_gears) if (Path(args.cq_gears) / "cq_gears" / "__init__.py").is_file() else None
    if not args.ring_only:
        t = time.perf_counter()
        import hdgear.cad.export  # noqa: F401  (OCP) — imports timed once, apart from the stages
        print(f"import hdgear.cad.export (OCP): {time.perf_counter() - t:.2f} s")
        chosen = designs()
        if args.designs != "all":
            pre = [p.strip() for p in args.designs.split(",")]
            chosen = {k: v for k, v in chosen.items() if any(k.startswith(p) for p in pre)}
        rows = [bench_design(k, v) for k, v in chosen.items()]
        print_design_table(rows)
    bench_ring(args.repeat, args.skip_bd, cqg)


if __name__ == "__main__":
    main()
