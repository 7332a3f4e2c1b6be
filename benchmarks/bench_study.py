"""Benchmark: a study's throughput on Dask with 1 and 2 workers, and the Dask path's per-design overhead.

The same designs (a seeded Sobol sample of the default design's neighbourhood, 2D check at a few
angles) are evaluated three ways, warm (imports and cluster start-up are reported apart):

* a plain loop in this process (``hdgear.study.evaluate.evaluate`` one after the other);
* a LocalCluster of 1 worker process, then of 2 (``hdgear.study.runner.dispatch``, as ``hdgear study``);
* the machine's ceiling without Dask: two plain loops at once in two processes, half the designs each
  (warm, one BLAS thread each). On a shared 2-vCPU machine two busy processes do not each run at the
  speed of one: the 2-worker / 1-worker ratio is judged against this pair's ratio, not against 2.

It prints designs per second for each, the 2-worker / 1-worker ratio, and the overhead of the Dask path
per design against the plain loop, in wall time and in CPU time (the workers' and this process's, which
also runs the scheduler). The machine is shared: wall times move with the other jobs' load (printed), CPU
times much less, so the overhead is given both ways. Runs alternate; medians are shown.

    python benchmarks/bench_study.py [--designs N] [--angles A] [--repeat R]
"""

from __future__ import annotations

import argparse
import os
import statistics
import time


def _study(n: int, angles: int):
    import tomllib

    from hdgear.study.spec import study_from_dict
    text = f"""
[study]
name = "bench"
sampling = "sobol"
samples = {n}
seed = 7
[parameters]
"tooth.rho_a" = {{ range = [0.57, 0.63] }}
"tooth.rho_f" = {{ range = [0.61, 0.67] }}
"wave.w0_coef" = {{ range = [1.02, 1.05] }}
[evaluate]
metrics = ["engaged_teeth", "engaged_min", "min_clearance_mm", "max_penetration_mm", "interference",
           "lost_motion_arcmin", "profile_gap_23_mm", "cs_max_curvature_per_mm"]
angles = {angles}
"""
    return study_from_dict(tomllib.loads(text))


def _cpu() -> float:
    t = os.times()
    return t.user + t.system


def _loop(study, samples):
    from hdgear.study.evaluate import evaluate, task_for
    w, c = time.perf_counter(), time.process_time()
    rows = [evaluate(task_for(s, study)) for s in samples]
    return time.perf_counter() - w, time.process_time() - c, rows


def _dask(study, samples, workers: int):
    from hdgear.study.runner import connect, dispatch
    t0 = time.perf_counter()
    with connect(workers=workers) as cluster:
        started = time.perf_counter() - t0
        rows = []
        before = cluster.client.run(_cpu)
        w, c = time.perf_counter(), time.process_time()
        dispatch(cluster, study, samples, lambda s, r: rows.append(r))
        wall, here = time.perf_counter() - w, time.process_time() - c
        after = cluster.client.run(_cpu)
    cpu = here + sum(after[k] - before[k] for k in after)
    return started, wall, cpu, rows


def _half(args):
    """One of the two plain loops of the ceiling run: warm up, wait for the common start, loop."""
    study_n, angles, part, start = args
    for k in ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS"):
        os.environ[k] = "1"
    from hdgear.study.evaluate import evaluate, task_for
    study = _study(study_n, angles)
    samples = [s for s in study.samples() if not s.refused]
    evaluate(task_for(samples[0], study))
    while time.time() < start:
        time.sleep(0.01)
    c = time.process_time()
    for s in samples[part::2]:
        evaluate(task_for(s, study))
    return time.time(), time.process_time() - c


def _pair(n: int, angles: int, start_in: float = 20.0):
    """Wall and CPU time of the two plain loops run at once (the hardware's 2-process ceiling)."""
    import multiprocessing as mp
    start = time.time() + start_in
    with mp.get_context("spawn").Pool(2) as pool:
        out = pool.map(_half, [(n, angles, 0, start), (n, angles, 1, start)])
    return max(t for t, _ in out) - start, sum(c for _, c in out)


def _key(rows):
    return {r["key"]: (r["engaged_teeth"], r["max_penetration_mm"], r["profile_gap_23_mm"]) for r in rows}


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--designs", type=int, default=16)
    ap.add_argument("--angles", type=int, default=4)
    ap.add_argument("--repeat", type=int, default=3, help="alternating repeats; medians are shown")
    args = ap.parse_args()

    t0 = time.perf_counter()
    from hdgear.study.evaluate import evaluate, task_for
    study = _study(args.designs, args.angles)
    samples = [s for s in study.samples() if not s.refused]
    evaluate(task_for(samples[0], study))                    # imports and caches warm in this process
    t_import = time.perf_counter() - t0
    load0 = os.getloadavg()[0]
    res = {k: [] for k in ("loop_w", "loop_c", "d1_s", "d1_w", "d1_c", "d2_s", "d2_w", "d2_c", "p_w", "p_c",
                           "ratio", "ceiling")}
    for r in range(args.repeat):
        w, c, rows = _loop(study, samples)
        res["loop_w"].append(w)
        res["loop_c"].append(c)
        for n in (1, 2):
            s, w, c, rows_n = _dask(study, samples, n)
            res[f"d{n}_s"].append(s)
            res[f"d{n}_w"].append(w)
            res[f"d{n}_c"].append(c)
            assert _key(rows_n) == _key(rows), "the Dask path gave other results"
        w, c = _pair(args.designs, args.angles)
        res["p_w"].append(w)
        res["p_c"].append(c)
        res["ratio"].append(res["d1_w"][-1] / res["d2_w"][-1])
        res["ceiling"].append(res["loop_w"][-1] / w)
        print(f"  run {r + 1}: loop {res['loop_w'][-1]:.1f} s, 1 worker {res['d1_w'][-1]:.1f} s, "
              f"2 workers {res['d2_w'][-1]:.1f} s, two plain loops at once {w:.1f} s "
              f"(load {os.getloadavg()[0]:.2f})", flush=True)
    load1 = os.getloadavg()[0]
    m = {k: statistics.median(v) for k, v in res.items()}
    n = len(samples)
    print(f"\n{n} designs (Sobol sample around the default design), 2D check at {args.angles} angles, "
          f"{os.cpu_count()} cores; load average {load0:.2f} before, {load1:.2f} after (other jobs); "
          f"imports and first design {t_import:.1f} s; median of {args.repeat}\n")
    print(f"{'path':<30} {'wall s':>8} {'designs/s':>10} {'wall s/design':>14} {'CPU s/design':>13} "
          f"{'start-up s':>11}")
    print(f"{'plain loop (this process)':<30} {m['loop_w']:8.2f} {n / m['loop_w']:10.3f} {m['loop_w'] / n:14.3f} "
          f"{m['loop_c'] / n:13.3f} {'—':>11}")
    for k in (1, 2):
        print(f"{f'Dask LocalCluster, {k} worker' + ('s' if k > 1 else ''):<30} {m[f'd{k}_w']:8.2f} "
              f"{n / m[f'd{k}_w']:10.3f} {m[f'd{k}_w'] / n:14.3f} {m[f'd{k}_c'] / n:13.3f} {m[f'd{k}_s']:11.2f}")
    print(f"{'two plain loops at once':<30} {m['p_w']:8.2f} {n / m['p_w']:10.3f} {m['p_w'] / n:14.3f} "
          f"{m['p_c'] / n:13.3f} {'—':>11}")
    print()
    print(f"2 workers / 1 worker, designs per second:   {m['d1_w'] / m['d2_w']:.2f}x  (goal ≥ 1.8x); "
          f"per run: {', '.join(f'{x:.2f}' for x in res['ratio'])}, median {m['ratio']:.2f}x")
    print(f"the machine's ceiling, two plain loops at once against one: {m['ceiling']:.2f}x; "
          f"per run: {', '.join(f'{x:.2f}' for x in res['ceiling'])}")
    print(f"Dask's 2-worker scaling as a share of that ceiling: {m['ratio'] / m['ceiling'] * 100:.0f} %; "
          f"Dask's 2 workers against two plain loops at once: wall {(m['d2_w'] - m['p_w']) / m['p_w'] * 100:+.1f} %")
    print(f"Dask (1 worker) against the plain loop:     wall {(m['d1_w'] - m['loop_w']) / m['loop_w'] * 100:+.1f} %, "
          f"CPU {(m['d1_c'] - m['loop_c']) / m['loop_c'] * 100:+.1f} % per design  (goal < 5 %)")
    print(f"Dask (2 workers) against the plain loop:    CPU {(m['d2_c'] - m['loop_c']) / m['loop_c'] * 100:+.1f} % "
          "per design")


if __name__ == "__main__":
    main()
