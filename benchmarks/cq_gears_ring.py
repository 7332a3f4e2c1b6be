"""The cq_gears side of bench_cad.py: its involute internal ring (RingGear), built and exported, timed.

cq_gears (github.com/meadiode/cq_gears, Apache-2.0) is not on PyPI; it is pure Python on cadquery,
so it runs in hdgear's own environment from a checkout: bench_cad.py passes ``--cq-gears PATH``
(default ``benchmarks/.cq_gears``, git-ignored; ``git clone https://github.com/meadiode/cq_gears
benchmarks/.cq_gears``). The ring is sized like hdgear's and bd_warehouse's: 162 teeth, module
0.4, 5 mm wide, outer diameter 75.6 mm (the rim width is what reaches it from cq_gears' root
circle), 20° pressure angle, straight teeth.

    python cq_gears_ring.py OUT_DIR CQ_GEARS_PATH [--teeth 162 --module 0.4 --width 5]

Prints one JSON line: seconds for import, build, STEP, STL, and the part's volume and validity.
"""

import argparse
import json
import sys
import time

t0 = time.perf_counter()
sys.path.insert(0, sys.argv[2] if len(sys.argv) > 2 else "")
import cadquery as cq  # noqa: E402
from cq_gears import RingGear  # noqa: E402

t_import = time.perf_counter() - t0


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("out_dir")
    ap.add_argument("cq_gears")
    ap.add_argument("--teeth", type=int, default=162)
    ap.add_argument("--module", type=float, default=0.4)
    ap.add_argument("--width", type=float, default=5.0)
    ap.add_argument("--outer-diameter", type=float, default=75.6)
    ap.add_argument("--stl-linear", type=float, default=2e-3)
    ap.add_argument("--stl-angular", type=float, default=0.2094)
    a = ap.parse_args()
    t = time.perf_counter()
    probe = RingGear(a.module, a.teeth, a.width, 1.0)
    gear = RingGear(a.module, a.teeth, a.width, a.outer_diameter / 2.0 - probe.rd)
    ring = cq.Workplane("XY").gear(gear)
    solid = ring.val()
    t_build = time.perf_counter() - t
    t = time.perf_counter()
    cq.exporters.export(ring, f"{a.out_dir}/cqg_ring.step")
    t_step = time.perf_counter() - t
    t = time.perf_counter()
    cq.exporters.export(ring, f"{a.out_dir}/cqg_ring.stl", tolerance=a.stl_linear, angularTolerance=a.stl_angular)
    t_stl = time.perf_counter() - t
    print(json.dumps({"import": t_import, "build": t_build, "step": t_step, "stl": t_stl,
                      "valid": solid.isValid(), "volume": solid.Volume(), "solids": len(ring.solids().vals())}))
    sys.stdout.flush()


if __name__ == "__main__":
    main()
