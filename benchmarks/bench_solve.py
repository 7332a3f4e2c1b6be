"""Benchmark: the solve at full resolution (conjugate domain and circular-spline tooth).

Prints a table of medians over repeated runs in one process (imports excluded,
reported separately). Not a test: these machines are shared and noisy.

    python benchmarks/bench_solve.py [--repeat N]
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import time


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeat", type=int, default=21)
    args = ap.parse_args()

    t0 = time.perf_counter()
    import numpy as np

    from hdgear.design import default_design
    from hdgear.geometry.circular_spline import build_flank
    from hdgear.geometry.envelope import Envelope
    from hdgear.geometry.neutral import Kinematics
    from hdgear.geometry.tooth import tooth_form
    t_import = time.perf_counter() - t0

    designs = {
        "wei2025 160/162": default_design(),
        "m0.4 200/202": default_design().with_changes(name="fine", gear={"module": 0.4, "z_flex": 200, "z_circ": 202},
                                                      flexspline={"d": 0.45}),
        "m1 60/62": default_design().with_changes(name="coarse", gear={"module": 1.0, "z_flex": 60, "z_circ": 62},
                                                  tooth={"rho_a": 1.5, "rho_f": 1.6}, flexspline={"d": 1.0},
                                                  wave={"w0_coef": 1.0}),
        "involute m0.5 80/82": default_design().with_changes(name="involute", gear={"module": 0.5, "z_flex": 80,
                                                                                    "z_circ": 82},
                                                             tooth={"profile": "involute"}, flexspline={"d": 0.5},
                                                             wave={"w0_coef": 1.0}),
        # the published common-tangent design (m 0.5, 100/102, cosine w0 = 0.5 mm, radii 0.685/0.785)
        "tangent m0.5 100/102": default_design().with_changes(
            name="tangent", gear={"module": 0.5, "z_flex": 100, "z_circ": 102},
            tooth={"profile": "double-arc-tangent", "rho_a": 0.685, "rho_f": 0.785, "line_length": 0.15},
            flexspline={"d": 0.5}, wave={"shape": "cosine", "w0_coef": 1.0}),
        # the paper's design on the other wave generators
        "wei2025 cosine": default_design().with_changes(name="cosine", wave={"shape": "cosine"}),
        "wei2025 cam": default_design().with_changes(name="cam", wave={"shape": "cam"}),
        "wei2025 2 rollers": default_design().with_changes(name="rollers2", wave={"shape": "rollers"}),
        "wei2025 4 rollers": default_design().with_changes(name="rollers4", wave={"shape": "rollers",
                                                                                   "roller_count": 4}),
    }
    from hdgear.geometry.tooth import forms
    from hdgear.geometry.wave import SHAPES
    missing = ((set(forms()) - {d.tooth.profile for d in designs.values()})
               | (set(SHAPES) - {d.wave.shape for d in designs.values()}))
    if missing:                                # every tooth form and wave generator is benchmarked
        sys.exit(f"bench_solve: no design here for {sorted(missing)}: add one")
    print(f"imports (numpy, scipy, hdgear): {t_import * 1e3:.0f} ms\n")
    print(f"{'design':<20} {'kinematics':>10} {'domain':>10} {'CS flank':>10} {'solve':>10} "
          f"{'CS outline':>11} {'roots':>6} {'÷ default':>10}   (median of {args.repeat}, ms)")
    base = None
    for name, d in designs.items():
        dv = d.derived
        rows = {k: [] for k in ("kin", "dom", "flank", "total", "outline")}
        for _ in range(args.repeat):
            a = time.perf_counter()
            tooth = tooth_form(d)
            kin = Kinematics(d)
            env = Envelope(tooth, kin)
            b = time.perf_counter()
            dom = env.domain(n_s=400, r_clip=dv.r_add_circ)
            c = time.perf_counter()
            flank = build_flank(env, dom, dv.r_add_circ, dv.r_ded_circ, np.pi / d.gear.z_circ)
            e = time.perf_counter()
            from hdgear.geometry.gears import circular_spline_outline
            circular_spline_outline(flank, d.gear.z_circ)
            f = time.perf_counter()
            rows["kin"].append(b - a)
            rows["dom"].append(c - b)
            rows["flank"].append(e - c)
            rows["total"].append(e - a)
            rows["outline"].append(f - e)
        med = {k: statistics.median(v) * 1e3 for k, v in rows.items()}
        n_roots = sum(br.s.size for br in dom.branches)
        base = med["total"] if base is None else base
        print(f"{name:<20} {med['kin']:>10.1f} {med['dom']:>10.1f} {med['flank']:>10.1f} {med['total']:>10.1f} "
              f"{med['outline']:>11.1f} {n_roots:>6} {med['total'] / base:>9.2f}x")
    # the rollers' elastica is solved once per design (cached): the table's kinematics reuses it, so time it cold
    from hdgear.geometry import rollers
    for name in ("wei2025 2 rollers", "wei2025 4 rollers"):
        d, runs = designs[name], []
        for _ in range(args.repeat):
            rollers.ring_on_rollers.cache_clear()
            a = time.perf_counter()
            Kinematics(d)
            runs.append(time.perf_counter() - a)
        med = statistics.median(runs) * 1e3
        print(f"{name}: kinematics with the elastica solved afresh {med:.1f} ms ({med / base:.2f}x the default's solve)")
    # whole CLI process, cold, for reference
    runs = []
    for _ in range(3):
        a = time.perf_counter()
        subprocess.run([sys.executable, "-m", "hdgear", "conjugate", "--json"], check=True,
                       stdout=subprocess.DEVNULL)
        runs.append(time.perf_counter() - a)
    print(f"\n`hdgear conjugate --json`, whole process (median of 3): {statistics.median(runs) * 1e3:.0f} ms")
    print("goals: solve < 100 ms for the default design (an existing open-source tool: ~4.7 s); every tooth form "
          "and wave generator within 3x of the default design's solve")


if __name__ == "__main__":
    main()
