"""The 3D check's worker processes: they never import from the current directory, they die with
their parent (SIGKILL included) and leave no file behind, Ctrl-C while the caller waits kills them,
a worker over its time bound is stopped with the angle named, and the contours manifold3d gets are
checked first (the cause of the hang in issue 14: a bore of 1.9 million vertices)."""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest

from hdgear.analysis.check import run_check
from hdgear.design import default_design
from hdgear.errors import KernelError
from hdgear.mesh import interference3d as i3
from hdgear.mesh.interference3d import MAX_VERTICES, IntersectionPool, clean_contour
from hdgear.solution import solve

m3 = pytest.importorskip("manifold3d")

ROOT = Path(__file__).resolve().parents[1]


def circle(r: float, n: int, wave: float = 0.0) -> np.ndarray:
    a = np.linspace(0.0, 2.0 * np.pi, n, endpoint=False)
    rr = r + wave * np.sin(37 * a)
    return np.stack([rr * np.cos(a), rr * np.sin(a)], -1)


def gone(pid: int) -> bool:
    """The process no longer runs (absent, or a zombie nobody has reaped yet)."""
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except (FileNotFoundError, ProcessLookupError):
        return True
    except OSError:
        try:
            os.kill(pid, 0)
        except ProcessLookupError:
            return True
        return False
    return state in ("Z", "X")


def wait_gone(pids, seconds: float) -> list[int]:
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        left = [p for p in pids if not gone(p)]
        if not left:
            return []
        time.sleep(0.1)
    return [p for p in pids if not gone(p)]


def kill_leftovers(pids) -> None:
    for p in pids:
        if not gone(p):
            try:
                os.kill(p, signal.SIGKILL)
            except OSError:
                pass


@pytest.fixture(scope="module")
def w0_110():
    return solve(default_design().with_changes(name="w0-110", wave={"w0_coef": 1.10}))


# ------------------------------------------------------------------ 1. the current directory
PLANT = """\
import os
open(os.path.join({dir!r}, "imported-" + __name__.replace(".", "_")), "w").close()
raise ImportError("planted {name} imported")
"""


def test_workers_do_not_import_from_the_current_directory(tmp_path, monkeypatch, w0_110, solution):
    marks = tmp_path / "marks"
    marks.mkdir()
    cwd = tmp_path / "cwd"
    (cwd / "hdgear").mkdir(parents=True)
    for name in ("manifold3d", "numpy", "pickle", "shapely", "importlib"):
        (cwd / f"{name}.py").write_text(PLANT.format(dir=str(marks), name=name))
    (cwd / "hdgear" / "__init__.py").write_text(PLANT.format(dir=str(marks), name="hdgear"))
    monkeypatch.chdir(cwd)
    r = run_check(w0_110, angles=2, against=solution, with_3d=True, workers=2, sections=False)
    assert sorted(os.listdir(marks)) == []
    assert r.interference_3d
    for a in r.angles:
        assert a.volume_3d == pytest.approx(a.overlap_area * r.width, rel=0.02, abs=1e-6)


def test_a_child_call_returns_its_value_and_raises_its_error_without_the_current_directory(tmp_path, monkeypatch):
    """hdgear.child.ChildCall (the build's parts check runs in it): the value comes back, the function's
    own exception is raised here, and planted modules in the current directory are not imported."""
    from hdgear.child import ChildCall
    from hdgear.errors import DesignError
    marks = tmp_path / "marks"
    marks.mkdir()
    cwd = tmp_path / "cwd"
    (cwd / "hdgear").mkdir(parents=True)
    for name in ("numpy", "pickle", "importlib", "tomllib"):
        (cwd / f"{name}.py").write_text(PLANT.format(dir=str(marks), name=name))
    (cwd / "hdgear" / "__init__.py").write_text(PLANT.format(dir=str(marks), name="hdgear"))
    monkeypatch.chdir(cwd)
    with ChildCall("hdgear.design:default_design") as call:
        assert call.result() == default_design()
    with ChildCall("hdgear.design:load_design", str(tmp_path / "missing.toml")) as call:
        with pytest.raises(DesignError, match="missing.toml"):
            call.result()
    assert sorted(os.listdir(marks)) == []


def test_workers_load_the_callers_hdgear_wherever_it_is(tmp_path):
    """A copy of the package on PYTHONPATH (as a normal install would be, outside the editable
    checkout), run from an unrelated directory: the workers load that very copy."""
    site = tmp_path / "site"
    shutil.copytree(ROOT / "hdgear", site / "hdgear", ignore=shutil.ignore_patterns("__pycache__"))
    log = tmp_path / "imports.log"
    init = site / "hdgear" / "__init__.py"
    init.write_text(init.read_text() + textwrap.dedent(f"""
        import os as _os
        with open({str(log)!r}, "a") as _f:
            _f.write(f"{{_os.getpid()}} {{__file__}}\\n")
    """))
    script = textwrap.dedent(f"""
        import numpy as np, hdgear
        assert hdgear.__file__.startswith({str(site)!r}), hdgear.__file__
        from hdgear.mesh.interference3d import IntersectionPool
        def circle(r, n):
            a = np.linspace(0, 2 * np.pi, n, endpoint=False)
            return np.stack([r * np.cos(a), r * np.sin(a)], -1)
        with IntersectionPool((circle(10, 400), 12, 5.0, 1e-3), workers=1) as pool:
            pool.submit(0.0, circle(10.05, 400), circle(9, 100))
            pool.start()
            print(pool.results()[0].volume)
    """)
    run = tmp_path / "elsewhere"
    run.mkdir()
    env = dict(os.environ, PYTHONPATH=str(site))
    p = subprocess.run([sys.executable, "-c", script], cwd=run, env=env, capture_output=True, text=True,
                       timeout=300)
    assert p.returncode == 0, p.stderr
    assert float(p.stdout) == pytest.approx(np.pi * (10.05 ** 2 - 10 ** 2) * 5.0, rel=1e-3)
    lines = log.read_text().split()
    pids, files = set(lines[0::2]), set(lines[1::2])
    assert len(pids) == 2 and files == {str(init)}          # the caller and its worker, one package


# ------------------------------------------------------------------ 2./3. death and interrupts
# run_check on the paper's design with its ring's bore swapped for a wavy circle of 150,000
# vertices: the workers spend tens of seconds in one native call (extruding the ring) while the
# caller, done with its 2D work, waits for them.
CHECK_SCRIPT = """\
import json, os, sys
import numpy as np
from hdgear.analysis.check import run_check
from hdgear.design import default_design
from hdgear.mesh import interference3d as i3
from hdgear.solution import solve

def circle(r, n, wave):
    a = np.linspace(0, 2 * np.pi, n, endpoint=False)
    rr = r + wave * np.sin(37 * a)
    return np.stack([rr * np.cos(a), rr * np.sin(a)], -1)

init, start, results = i3.IntersectionPool.__init__, i3.IntersectionPool.start, i3.IntersectionPool.results
pids = []
def slow_init(self, ring_args, *a, **k):
    init(self, (circle(ring_args[1] - 1.5, 150_000, 0.05),) + tuple(ring_args[1:]), *a, **k)
def loud_start(self, *a, **k):
    start(self, *a, **k)
    pids.extend(self.pids)
    print(json.dumps({"pids": self.pids}), flush=True)
def loud_results(self, progress=None):
    print(json.dumps({"waiting": True}), flush=True)
    return results(self, progress)
i3.IntersectionPool.__init__, i3.IntersectionPool.start = slow_init, loud_start
i3.IntersectionPool.results = loud_results
sol = solve(default_design())
try:
    run_check(sol, angles=2, workers=2)
    print(json.dumps({"finished": True}), flush=True)
except KeyboardInterrupt:
    alive = []
    for p in pids:
        try:
            os.kill(p, 0)
            alive.append(p)
        except ProcessLookupError:
            pass
    print(json.dumps({"interrupted": True, "alive": alive}), flush=True)
"""


def _start_check(tmp_path):
    tmp = tmp_path / "tmp"
    tmp.mkdir()
    env = dict(os.environ, TMPDIR=str(tmp), PYTHONWARNINGS="ignore")
    proc = subprocess.Popen([sys.executable, "-c", CHECK_SCRIPT], cwd=tmp_path, env=env, text=True,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    return proc, tmp


def _read_until(proc, key: str, seconds: float = 240.0) -> dict:
    """The next JSON line from the check's stdout that has ``key`` (a thread reads the lines)."""
    import queue
    import threading
    if not hasattr(proc, "lines"):
        proc.lines = queue.Queue()

        def pump():
            for line in proc.stdout:
                proc.lines.put(line)
            proc.lines.put(None)
        threading.Thread(target=pump, daemon=True).start()
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        try:
            line = proc.lines.get(timeout=1.0)
        except queue.Empty:
            continue
        if line is None:
            break
        msg = json.loads(line)
        if key in msg:
            return msg
    proc.kill()
    raise AssertionError(f"no {key!r} from the check: {proc.stderr.read()[-2000:]}")


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc; PR_SET_PDEATHSIG is Linux's")
def test_sigkill_of_the_caller_ends_its_workers_and_leaves_no_file(tmp_path):
    proc, tmp = _start_check(tmp_path)
    pids = []
    try:
        pids = _read_until(proc, "pids")["pids"]
        assert len(pids) == 2
        _read_until(proc, "waiting")
        time.sleep(1.0)                                   # the workers are inside the ring's extrusion
        assert all(not gone(p) for p in pids)
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=30)
        # the extrusion alone would take them tens of seconds more
        assert wait_gone(pids, 5.0) == []
        assert [f for f in os.listdir(tmp) if f.startswith("hdgear-3d-")] == []
    finally:
        proc.kill()
        proc.wait()
        kill_leftovers(pids)


@pytest.mark.skipif(sys.platform == "win32", reason="POSIX signals")
def test_sigint_while_the_caller_waits_kills_the_workers(tmp_path):
    proc, tmp = _start_check(tmp_path)
    pids = []
    try:
        pids = _read_until(proc, "pids")["pids"]
        _read_until(proc, "waiting")
        time.sleep(1.0)
        t = time.monotonic()
        proc.send_signal(signal.SIGINT)
        msg = _read_until(proc, "interrupted", 30.0)
        assert time.monotonic() - t < 10.0
        assert msg["alive"] == []                  # killed and reaped by the pool's close()
        proc.wait(timeout=30)
        assert wait_gone(pids, 2.0) == []
        assert os.listdir(tmp) == []
    finally:
        proc.kill()
        proc.wait()
        kill_leftovers(pids)


def test_keyboard_interrupt_during_the_2d_work_kills_the_workers(monkeypatch, solution):
    seen = {}
    start = IntersectionPool.start

    def recording_start(self, *a, **k):
        start(self, *a, **k)
        seen["pool"], seen["pids"] = self, list(self.pids)
    monkeypatch.setattr(IntersectionPool, "start", recording_start)

    def progress(stage, done, total):
        if stage == "2D angles" and done == 2:
            signal.raise_signal(signal.SIGINT)
    with pytest.raises(KeyboardInterrupt):
        run_check(solution, angles=4, workers=2, progress=progress)
    assert len(seen["pids"]) == 2
    assert seen["pool"].pids == []
    assert wait_gone(seen["pids"], 2.0) == []


# ------------------------------------------------------------------ 4. time bound, contours
def test_a_worker_over_its_time_bound_is_stopped_and_the_angle_named(monkeypatch):
    ring = circle(10.0, 2000)
    pool = IntersectionPool((ring, 12.0, 5.0, 1e-3), workers=1)
    ring_v, real = pool.ring_vertices, i3.time_bound
    # the ring gets the usual bound, each angle none at all
    monkeypatch.setattr(i3, "time_bound", lambda v: real(v) if v == ring_v else 0.0)
    pool.submit(np.radians(1.25), circle(10.05, 60_000, 0.02), circle(9.0, 500))
    try:
        pool.start()
        pids = pool.pids
        with pytest.raises(KernelError, match=r"θ = 1\.2500°.*did not finish within 0 s"):
            pool.results()
    finally:
        pool.close()
    assert wait_gone(pids, 2.0) == []


def test_building_the_ring_has_a_bound_too():
    pool = IntersectionPool((circle(10.0, 2000), 12.0, 5.0, 1e-3), workers=1, time_scale=1e-9)
    pool.submit(0.0, circle(10.05, 2000), circle(9.0, 500))
    with pool:
        pool.start()
        with pytest.raises(KernelError, match="building the circular-spline ring did not finish"):
            pool.results()


def test_in_process_pool_gives_the_same_result():
    ring = (circle(10.0, 2000), 12.0, 5.0, 1e-3)
    jobs = [(0.0, circle(10.05, 2000), circle(9.0, 500)), (0.1, circle(10.02, 1500), circle(9.0, 500))]
    out = []
    for workers in (0, 2):
        with IntersectionPool(ring, workers=workers) as pool:
            for job in jobs:
                pool.submit(*job)
            pool.start()
            out.append([(r.volume, r.depth) for r in pool.results()])
    assert out[0] == out[1]


def test_jobs_submitted_after_the_start_give_the_same_results():
    """Streaming: the workers start (and build the ring) before any job exists, and take each job as it is
    submitted; one more expected than submitted leaves a worker with nothing to do, which ends cleanly."""
    ring = (circle(10.0, 2000), 12.0, 5.0, 1e-3)
    jobs = [(0.0, circle(10.05, 2000), circle(9.0, 500)), (0.1, circle(10.02, 1500), circle(9.0, 500)),
            (0.2, circle(10.03, 1800), circle(9.0, 400))]
    with IntersectionPool(ring, workers=0) as pool:
        for job in jobs:
            pool.submit(*job)
        here = [(r.theta, r.volume, r.depth) for r in pool.results()]
    for expected in (3, 4):
        with IntersectionPool(ring, workers=2) as pool:
            pool.start(expected=expected)
            pids = pool.pids
            assert len(pids) == 2                           # running before the first job
            for job in jobs:
                time.sleep(0.2)                             # the caller still making the next band
                pool.submit(*job)
            got = [(r.theta, r.volume, r.depth) for r in pool.results()]
        assert got == here
        assert wait_gone(pids, 5.0) == []


def test_a_job_submitted_after_the_workers_were_told_no_job_follows_is_refused():
    with IntersectionPool((circle(10.0, 2000), 12.0, 5.0, 1e-3), workers=1) as pool:
        pool.submit(0.0, circle(10.05, 2000), circle(9.0, 500))
        pool.start()                                        # every job known: the feed is ended
        with pytest.raises(RuntimeError, match="no job follows"):
            pool.submit(0.1, circle(10.05, 2000), circle(9.0, 500))
        assert len(pool.results()) == 1


def test_a_child_call_takes_shared_leading_arguments_pickled_once():
    import pickle

    from hdgear.child import ChildCall, close_all
    shared = pickle.dumps((3, 9))
    calls = [ChildCall("builtins:max", k, shared=shared) for k in (5, 12)]
    try:
        assert [c.result() for c in calls] == [9, 12]
    finally:
        close_all(calls)
    assert all(c.proc is None for c in calls)


def test_closing_a_pool_still_waiting_for_jobs_ends_its_workers():
    pool = IntersectionPool((circle(10.0, 2000), 12.0, 5.0, 1e-3), workers=2)
    pool.start(expected=5)
    pool.submit(0.0, circle(10.05, 2000), circle(9.0, 500))
    pids = pool.pids
    pool.close()                                            # four jobs never came (an error upstream)
    assert pool.pids == [] and wait_gone(pids, 2.0) == []


def test_repeated_points_are_dropped():
    P = circle(10.0, 100)
    Q = np.repeat(P, 3, axis=0)
    assert np.array_equal(clean_contour(Q, "a circle"), P)


def test_the_hang_of_issue_14_a_bore_far_too_fine_is_refused_at_once():
    # the bore of issue 14's design: 1.9 M vertices, 16,440 points repeating their predecessor
    P = circle(54.0, MAX_VERTICES + 1000, 0.3)
    P = np.insert(P, np.arange(0, len(P), 1000), P[::1000], axis=0)
    t = time.perf_counter()
    with pytest.raises(KernelError, match=r"bore has 501,000 vertices.*limit of 500,000.*repeat"):
        IntersectionPool((P, 56.0, 12.5, 1e-3), workers=2)
    assert time.perf_counter() - t < 5.0


@pytest.mark.parametrize("points,match", [
    (np.array([[0, 0], [4, 0], [4, 4], [0, 4], [2, -1.0]]), "crosses itself"),
    (circle(10.0, 100)[::-1], "counter-clockwise"),
    (np.array([[0, 0], [1, 0], [2, 0.0]]), "signed area of 0"),
    (np.array([[0, 0], [1, 0], [np.nan, 1.0]]), "non-finite"),
    (np.array([[0, 0], [0, 0], [1, 0.0]]), "2 distinct points"),
])
def test_bad_contours_raise_kernel_error(points, match):
    with pytest.raises(KernelError, match=match):
        clean_contour(points, "a test contour")


def test_an_interrupt_while_waiting_on_the_inbox_is_always_a_keyboard_interrupt():
    """The parent waits for its children's frames on :data:`hdgear.child.Inbox` while pump threads fill
    it. A SIGINT at any moment of that wait must surface as KeyboardInterrupt (exit 130), never as the
    ``RuntimeError: release unlocked lock`` that queue.Queue's Python-level wait can raise when the
    signal lands while it re-acquires its lock (seen in the fast suite; 11 of 3,000 here with
    queue.Queue). 3,000 interrupts at staggered times, a thread putting all the while."""
    import queue
    import threading
    from hdgear.child import Inbox
    old = signal.signal(signal.SIGALRM, signal.default_int_handler)
    other = 0
    try:
        for i in range(3000):
            inbox, stop = Inbox(), threading.Event()

            def feed(inbox=inbox, stop=stop):
                while not stop.is_set():
                    inbox.put(1)
                    time.sleep(0.00005)
            t = threading.Thread(target=feed, daemon=True)
            t.start()
            try:
                # armed inside the try: on a loaded machine the timer can fire before the next statement
                signal.setitimer(signal.ITIMER_REAL, 0.0005 + (i % 50) * 0.00003)
                while True:
                    try:
                        inbox.get(timeout=0.01)
                    except queue.Empty:          # the feeder starved on a loaded machine: wait on (an
                        continue                 # Empty escaping here let the timer fire outside the try)
            except KeyboardInterrupt:
                pass
            except Exception:                    # noqa: BLE001 - what must never happen
                other += 1
            finally:
                stop.set()
                t.join()
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, old)
    assert other == 0


def _band(contour: np.ndarray, levels: int = 3) -> np.ndarray:
    """``contour`` (n, 2) stacked at z = 0, 1, 2 ...: (levels, n, 3)."""
    return np.stack([np.column_stack([contour, np.full(len(contour), float(z))]) for z in range(levels)])


@pytest.mark.parametrize("bad,match", [
    (np.array([[0, 0], [4, 0], [4, 4], [0, 4], [2, -1.0]]), "the flexspline's tooth top at z = 1 mm crosses itself"),
    (np.array([[0, 0], [4, 0], [4, 4], [0, 4]])[::-1], "tooth top at z = 1 mm encloses a signed area of -16"),
    (np.array([[0, 0], [4, 0], [4, 0], [4, 4], [0, 4.0]]), "tooth top at z = 1 mm repeats a point"),
    (np.array([[0, 0], [4, 0], [np.nan, 4], [0, 4.0]]), "tooth top at z = 1 mm has 1 non-finite"),
])
def test_a_band_section_that_fails_is_named_by_its_z(bad, match):
    """The ruled band's sections are checked all at once; a bad one is still named, the first in order."""
    good = circle(10.0, len(bad)) / 5.0 + 20.0
    P = _band(good)
    P[1, :, :2] = bad
    pieces = [((_band(circle(10.0, 50)), "outline"), []), ((P, "tooth top"), [])]
    with pytest.raises(KernelError, match=match):
        i3._ruled_mesh(pieces)


def test_a_ruled_band_is_the_closed_loft_of_its_sections():
    """Two tooth tops and a holed ring, lofted: one closed manifold of the volume the sections give."""
    ring = ((_band(circle(10.0, 400)), "outline"), [(_band(circle(9.0, 300)), "inner wall")])
    tops = [((_band(circle(1.0, 60) + [30.0 * k, 0.0]), "tooth top"), []) for k in (1, 2)]
    solid = i3._checked(m3.Manifold(i3._ruled_mesh([ring] + tops)), "a test band")
    area = lambda r, n: 0.5 * n * r * r * np.sin(2 * np.pi / n)          # noqa: E731 - a regular n-gon
    assert solid.volume() == pytest.approx(2.0 * (area(10.0, 400) - area(9.0, 300) + 2 * area(1.0, 60)), rel=1e-9)
    assert len(solid.decompose()) == 3
    assert solid.genus() == -1                    # 1 − χ/2 over all: the ring's χ = 0, each top's 2


def test_the_cores_counted_are_those_this_process_may_use(monkeypatch):
    """A container or ``taskset`` may give a process fewer cores than the machine has: the 3D workers, the
    parts check's children and the field's threads count those (CPU affinity), not the machine's."""
    from hdgear import child
    from hdgear.cad.export import parts_check_children
    monkeypatch.setattr(child.os, "sched_getaffinity", lambda pid: {3}, raising=False)
    monkeypatch.setattr(child.os, "cpu_count", lambda: 64)
    assert child.usable_cores() == 1 and parts_check_children() == 1
    monkeypatch.delattr(child.os, "sched_getaffinity", raising=False)
    assert child.usable_cores() == 64 and parts_check_children() == 4
    assert child.usable_cores(child.MAX_WORKERS) == 4 and child.usable_cores(0) == 1


def test_a_check_on_one_allowed_core_starts_one_worker(monkeypatch, solution):
    from hdgear import child
    seen = {}
    start = IntersectionPool.start

    def recording_start(self, *a, **k):
        start(self, *a, **k)
        seen["pids"] = list(self.pids)
    monkeypatch.setattr(IntersectionPool, "start", recording_start)
    monkeypatch.setattr(child.os, "sched_getaffinity", lambda pid: {0}, raising=False)
    run_check(solution, angles=2, sections=False)
    assert len(seen["pids"]) == 1


def test_workers_that_make_the_coned_sections_find_what_sections_made_here_find(monkeypatch):
    """A cup's coned sections are made in the workers (:class:`ConedSections`, sent once, and the
    modules they need preloaded): each angle's intersection must be the one the same sections, made in
    this process and sent whole, give. The cup is the coarse one with the fault that only the 3D check
    sees (its relief interpolated along the axis by a cubic, no allowance; ``test_coning``), so that
    the volumes, depths and pieces compared are not zero."""
    from conftest import COARSE
    from scipy.interpolate import PchipInterpolator

    from hdgear.analysis import relief as RL
    from hdgear.analysis.assembly import Assembly, mesh_period
    from hdgear.analysis.check import ConedSections, check_sag, half_turn_symmetric
    from hdgear.analysis.interference2d import Overlap2D

    def pchip_tooth_at(self, z):
        P = PchipInterpolator(self.zs, np.stack([s.points for s in self.sections]), axis=0)(z)
        return P, (0.0, 0.0)

    monkeypatch.setattr(RL.Relief, "tooth_at", pchip_tooth_at)     # made here: the workers get its teeth
    sol = solve(default_design().with_changes(**COARSE).with_changes(flexspline={"relief_clearance": 0.0}))
    d = sol.design
    asm = Assembly(sol, sag=check_sag(d))
    ring = (asm.cs_outline, Overlap2D(asm, d.check.interference_tol).r_out,
            d.resolved_values()["flexspline"]["width"], d.check.interference_tol)
    coned = ConedSections.of(sol, asm)
    states = [asm.state(k * mesh_period(asm.z_circ) / 4) for k in range(4)]
    here = IntersectionPool(ring, workers=0)
    with IntersectionPool(ring, workers=1, preload=("hdgear.analysis.check",)) as there:
        there.start(expected=len(states))
        there.set_sections(coned, 1)
        for st in states:
            outline, wall = coned.at(st.theta)
            here.submit(st.theta, outline, wall, half_turn_symmetric(st), asm.z_flex)
            there.submit(st.theta, None, None, half_turn_symmetric(st), asm.z_flex)
        made_there = there.results()
    made_here = here.results()
    assert any(r.pieces for r in made_here)
    for a, b in zip(made_here, made_there):
        assert (a.theta, a.volume, a.depth, a.pieces) == (b.theta, b.volume, b.depth, b.pieces)
    with pytest.raises(RuntimeError, match="set_sections"):
        IntersectionPool(ring, workers=0).submit(0.0, None, None)


def test_a_worker_making_the_coned_sections_imports_no_scipy(tmp_path):
    """The 3D check's workers import :mod:`hdgear.analysis.check` to make a cup's coned sections, and
    nothing on that path uses scipy, whose interpolate, spatial and special modules cost a worker
    0.6 s of its CPU to import (more than a second angle's intersection): a module-level scipy import
    brought back into that chain fails here. The worker's whole path runs in a fresh process."""
    import pickle

    from conftest import COARSE

    from hdgear.analysis.assembly import Assembly
    from hdgear.analysis.check import ConedSections, check_sag
    from hdgear.analysis.interference2d import Overlap2D

    sol = solve(default_design().with_changes(**COARSE))
    d = sol.design
    asm = Assembly(sol, sag=check_sag(d))
    ring = (asm.cs_outline, Overlap2D(asm, d.check.interference_tol).r_out,
            d.resolved_values()["flexspline"]["width"], d.check.interference_tol)
    (tmp_path / "job.pkl").write_bytes(pickle.dumps((ring, ConedSections.of(sol, asm), asm.z_flex)))
    script = textwrap.dedent("""
        import pickle, sys
        import hdgear.mesh.worker, hdgear.analysis.check
        from hdgear.mesh.interference3d import ManifoldCheck
        ring, sections, teeth = pickle.loads(open(sys.argv[1], "rb").read())
        outline, wall = sections.at(0.0)
        result = ManifoldCheck(*ring).intersect(0.0, outline, wall, True, teeth)
        print(result.triangles > 0, sorted(m for m in sys.modules if m.split(".")[0] == "scipy"))
    """)
    out = subprocess.run([sys.executable, "-c", script, str(tmp_path / "job.pkl")], capture_output=True,
                         text=True, check=True).stdout.split(maxsplit=1)
    assert out == ["True", "[]\n"]
