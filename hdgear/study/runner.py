"""Run a study on Dask: a ``LocalCluster`` (one single-threaded worker process per core) by default,
or the cluster at ``--scheduler``; results stream into the results folder as they arrive.

* **Resume.** A design's identity is :func:`~hdgear.study.spec.design_key` (its resolved TOML and
  the hdgear version); designs whose key is already in the folder's journal are not computed
  again, so an interrupted study run again computes only what is missing.
* **Workers that die.** A task on a worker that dies is rescheduled on another by the scheduler;
  a task that raised is retried once (``retries=1``). A design that kills every worker it is
  given (``distributed.scheduler.allowed-failures`` + 1 of them; dask's ``KilledWorker``) is
  recorded as ``failed`` with the reason ``killed N workers``; the study goes on.
* **Order.** Rows are written in the order results arrive; each carries its sample ``index``.
"""

from __future__ import annotations

import contextlib
import logging
import math
import os
import secrets
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

from .. import __version__
from ..errors import DesignError, HdgearError
from . import require
from .evaluate import evaluate, task_for
from .spec import METRICS, STATUSES, TIME_COLUMNS, Sample, Study
from .store import check_store, open_store

__all__ = ["ClusterError", "Cluster", "connect", "run_study", "columns_for", "StudyProgress", "RunSummary",
           "default_folder"]


class ClusterError(HdgearError):
    """The Dask cluster went away during a run (the results so far are kept; run again to resume)."""

    exit_code = 4


def default_folder(study: Study, kind: str = "study") -> Path:
    return Path("outputs") / "studies" / (study.name if kind == "study" else f"{study.name}-{kind}")


def columns_for(study: Study, extra: list[tuple[str, str]] = ()) -> list[tuple[str, str]]:
    """The results' columns: identity, inputs, status, metrics, times, provenance."""
    metric_types = {m: METRICS[m][0] for m in study.metric_columns}
    cols = [("key", "str"), ("index", "int"), *extra]
    cols += list(study.input_kinds().items())
    cols += [("status", "str"), ("exit_code", "int"), ("reason", "str")]
    cols += list(metric_types.items())
    cols += [(t, "float") for t in TIME_COLUMNS]
    cols += [("worker", "str"), ("hdgear", "str"), ("notes", "str")]
    return cols


# ------------------------------------------------------------------ the cluster
@dataclass
class Cluster:
    client: object
    workers: int
    description: str
    local: object | None = None           # the LocalCluster we started, if any

    def close(self) -> None:
        with contextlib.suppress(Exception):
            self.client.close(timeout=10)
        if self.local is not None:
            with contextlib.suppress(Exception):
                self.local.close(timeout=10)


#: environment of the LocalCluster's worker processes: one BLAS thread each (one worker per core), and
#: not the nanny's MALLOC_TRIM_THRESHOLD_=65536, which cost 1.4x the CPU time per design here (numpy's
#: large temporaries went back to the kernel after each use)
WORKER_ENV = {"OMP_NUM_THREADS": 1, "MKL_NUM_THREADS": 1, "OPENBLAS_NUM_THREADS": 1}
#: Dask settings of the LocalCluster. The workers' statistical profiler samples every thread's stack every
#: 10 ms: on numerical work that holds the GIL it cost 40-60 % of the time per design here, so it is off.
#: The watchdogs and monitors tick less often: idle, a worker and the scheduler with its nannies cost
#: 29 and 54 ms of CPU a second with Dask's defaults, 5 and 10 ms with these (one design takes 1-3 s).
LOCAL_CONFIG = {
    "distributed.worker.profile.enabled": False,
    "distributed.admin.tick.interval": "1s",
    "distributed.admin.system-monitor.interval": "5s",
    "distributed.admin.system-monitor.gil.enabled": False,
    "distributed.worker.memory.monitor-interval": "2s",
    "distributed.scheduler.work-stealing": False,      # equal tasks, queued on the scheduler: nothing to steal
    # one task on a worker at a time (it has one thread): when a design kills its worker, no other design
    # waiting there is counted as a suspect (allowed-failures) for that death
    "distributed.scheduler.worker-saturation": 1.0,
}
_SLOW_HINT = ("start them with DASK_DISTRIBUTED__WORKER__PROFILE__ENABLED=False, and with dask worker "
              "--no-nanny (a nanny sets MALLOC_TRIM_THRESHOLD_ from distributed.nanny.pre-spawn-environ)")


def _warm() -> dict:
    """Import what an evaluation needs (run once on every worker before the first design); report the
    settings that slow it down."""
    import dask

    import hdgear.analysis.check  # noqa: F401
    import hdgear.report.figures  # noqa: F401
    import hdgear.solution  # noqa: F401
    return {"pid": os.getpid(), "malloc_trim": os.environ.get("MALLOC_TRIM_THRESHOLD_"),
            "profile": bool(dask.config.get("distributed.worker.profile.enabled", True))}


def _slow_settings(report: dict) -> str | None:
    """A warning when workers run with what slows hdgear's designs down (None when they do not)."""
    trim = sorted({str(v["malloc_trim"]) for v in report.values() if v.get("malloc_trim") is not None})
    prof = sum(1 for v in report.values() if v.get("profile"))
    why = []
    if trim:
        why.append(f"MALLOC_TRIM_THRESHOLD_={'/'.join(trim)} (1.4x the CPU time per design here)")
    if prof:
        why.append("the statistical profiler on (1.4-1.6x the time per design here)")
    if not why:
        return None
    return f"{len(report)} Dask workers run with " + " and ".join(why) + "; " + _SLOW_HINT


def _worker_count(client) -> int:
    info = client.scheduler_info()
    return max(1, sum(int(w.get("nthreads", 1)) for w in info.get("workers", {}).values()))


@contextlib.contextmanager
def connect(scheduler: str | None = None, workers: int | None = None, wait: float = 120.0):
    """A Dask client: to ``scheduler`` (``tcp://host:port`` or a scheduler file), else a new LocalCluster
    with ``workers`` single-threaded worker processes (default: one per core)."""
    require("dask", "distributed")
    from distributed import Client, LocalCluster
    local = None
    if scheduler:
        p = Path(scheduler)
        try:
            if p.is_file():
                client = Client(scheduler_file=str(p), timeout="20s")
            else:
                client = Client(scheduler, timeout="20s")
        except (OSError, TimeoutError, ValueError) as err:
            raise DesignError("--scheduler", scheduler, f"cannot connect to a Dask scheduler there ({err})") from None
        try:
            client.wait_for_workers(1, timeout=wait)
        except (TimeoutError, OSError):
            client.close()
            raise DesignError("--scheduler", scheduler, f"no worker joined the scheduler within {wait:g} s") from None
        description = f"scheduler {client.scheduler.address}"
    else:
        from ..child import usable_cores
        n = workers or usable_cores()
        import dask
        with dask.config.set({**LOCAL_CONFIG, "distributed.nanny.pre-spawn-environ": dict(WORKER_ENV)}):
            # the scheduler's HTTP server always starts: on a free port of this machine only, so that
            # clusters of other users (8787) are no conflict
            local = LocalCluster(n_workers=n, threads_per_worker=1, processes=True, host="127.0.0.1",
                                 dashboard_address="127.0.0.1:0", silence_logs=logging.ERROR)
        client = Client(local)
        description = f"LocalCluster ({n} worker process{'es' if n != 1 else ''}, 1 thread each)"
    cluster = Cluster(client, 0, description, local)
    try:
        slow = _slow_settings(client.run(_warm))
        if slow:
            logging.getLogger("hdgear.study").warning(slow)
        cluster.workers = _worker_count(client)
        if scheduler:
            cluster.description += f" ({cluster.workers} worker thread{'s' if cluster.workers != 1 else ''})"
        yield cluster
    finally:
        cluster.close()


# ------------------------------------------------------------------ progress
_DONE = ("ok", "interference")
_FAILED = ("failed", "error", "solver failed", "kernel failed")


class StudyProgress:
    """A live line on a terminal (done, failed, refused, rate, time left); plain lines elsewhere."""

    def __init__(self, total: int, stream=None, live: bool | None = None, quiet: bool = False,
                 every: float = 10.0, label: str = "designs"):
        self.stream = stream or sys.stderr
        tty = hasattr(self.stream, "isatty") and self.stream.isatty()
        self.live = (tty if live is None else live) and not quiet
        self.quiet = quiet
        self.total = total
        self.counts = {s: 0 for s in STATUSES}
        self.n = 0
        self.computed = 0
        self.t0 = time.monotonic()
        self.every = every
        self._last = 0.0
        self.label = label

    def add(self, row: dict, computed: bool = True) -> None:
        self.counts[row.get("status") or "error"] = self.counts.get(row.get("status") or "error", 0) + 1
        self.n += 1
        self.computed += bool(computed)
        self.draw()

    def line(self) -> str:
        c = self.counts
        done = sum(c.get(s, 0) for s in _DONE)
        failed = sum(c.get(s, 0) for s in _FAILED)
        dt = max(time.monotonic() - self.t0, 1e-9)
        rate = self.computed / dt
        left = self.total - self.n
        eta = _duration(left / rate) if rate > 0 and left else ("0 s" if not left else "?")
        width = 24
        fill = int(width * self.n / max(self.total, 1))
        return (f"[{'#' * fill}{'.' * (width - fill)}] {self.n}/{self.total} {self.label}: done {done}"
                f" (interference {c.get('interference', 0)}) · failed {failed} · refused {c.get('refused', 0)}"
                f" · {rate:.2f}/s · {eta} left")

    def draw(self, force: bool = False) -> None:
        if self.quiet:
            return
        now = time.monotonic()
        if self.live:
            if force or now - self._last > 0.1 or self.n == self.total:
                self._last = now
                self._write("\r\x1b[2K  " + self.line())
        elif force or now - self._last >= self.every or self.n == self.total:
            self._last = now
            self._write("[hdgear] " + self.line() + "\n")

    def finish(self) -> None:
        if self.live and not self.quiet:
            self._write("\r\x1b[2K  " + self.line() + "\n")

    def _write(self, text: str) -> None:
        try:
            self.stream.write(text)
            self.stream.flush()
        except (OSError, ValueError):
            pass


def _duration(s: float) -> str:
    if not math.isfinite(s):
        return "?"
    s = int(round(s))
    if s < 60:
        return f"{s} s"
    if s < 3600:
        return f"{s // 60}m{s % 60:02d}s"
    return f"{s // 3600}h{(s % 3600) // 60:02d}m"


# ------------------------------------------------------------------ rows
def refused_row(sample: Sample) -> dict:
    return {"key": sample.key, "index": sample.index, **sample.inputs, "status": "refused",
            "exit_code": STATUSES["refused"], "reason": sample.reason, "hdgear": __version__}


def failed_row(sample: Sample, reason: str) -> dict:
    return {"key": sample.key, "index": sample.index, **sample.inputs, "status": "failed", "exit_code": None,
            "reason": reason, "hdgear": __version__}


def _result_row(sample: Sample, future) -> dict:
    """The row a finished future gives: its result, or ``failed`` with why (never raises for a design)."""
    from distributed import KilledWorker
    try:
        row = future.result()
    except KilledWorker as err:
        return failed_row(sample, f"killed {err.allowed_failures + 1} workers")
    except Exception as err:               # noqa: BLE001 - recorded, the study goes on
        if "cancel" in type(err).__name__.lower():
            raise ClusterError(f"the Dask cluster was lost while evaluating design {sample.key} ({err}); the "
                               "results so far are kept: run the same command again to resume") from None
        return failed_row(sample, f"{type(err).__name__}: {err}")
    return {**row, "index": sample.index, **sample.inputs}


def dispatch(cluster: Cluster, study: Study, samples: list[Sample], on_row, window: int | None = None,
             fn=None) -> None:
    """Evaluate ``samples`` on the cluster, calling ``on_row(sample, row)`` as each one finishes.

    At most ``window`` tasks are in the scheduler at once (default 4 per worker thread), so a
    long study keeps the scheduler light and an interrupt cancels little. ``fn`` replaces
    :func:`~hdgear.study.evaluate.evaluate` (tests).
    """
    fn = fn or evaluate
    from distributed import as_completed
    client = cluster.client
    window = window or max(8, 4 * cluster.workers)
    token = secrets.token_hex(4)
    todo = iter(samples)
    live: dict[str, tuple[Sample, object]] = {}
    ac = as_completed()

    def submit_next() -> bool:
        s = next(todo, None)
        if s is None:
            return False
        f = client.submit(fn, task_for(s, study), key=f"hdgear-eval-{s.key}-{token}", pure=False, retries=1)
        live[f.key] = (s, f)
        ac.add(f)
        return True

    for _ in range(window):
        if not submit_next():
            break
    try:
        for f in ac:
            s, _ = live.pop(f.key)
            row = _result_row(s, f)
            f.release()
            on_row(s, row)
            submit_next()
    finally:
        if live:                               # interrupted: nothing is left running for us
            with contextlib.suppress(Exception):
                client.cancel([f for _, f in live.values()], force=True)


# ------------------------------------------------------------------ a study
@dataclass
class RunSummary:
    study: str
    folder: Path
    cluster: str
    total: int
    computed: int
    reused: int
    duplicates: int
    seconds: float
    counts: dict[str, int]
    rows: list[dict]
    extra_rows: int = 0                        # rows of earlier runs that this study no longer holds
    startup: float = 0.0                       # s before the first design was sent (cluster start)
    figures: list[Path] = field(default_factory=list)

    def slowest(self, n: int = 5) -> list[dict]:
        timed = [r for r in self.rows if isinstance(r.get("time_s"), (int, float))]
        return sorted(timed, key=lambda r: -r["time_s"])[:n]

    def text(self, inputs: list[str]) -> str:
        rate = self.computed / self.seconds if self.seconds > 0 else 0.0
        lines = [f"study {self.study}: {self.total} designs on {self.cluster}; {self.computed} computed now "
                 f"in {self.seconds:.1f} s ({rate:.2f} designs/s; {self.startup:.1f} s to start), "
                 f"{self.reused} from earlier runs"
                 + (f", {self.duplicates} duplicate samples" if self.duplicates else "")]
        lines.append("  " + " · ".join(f"{s} {self.counts.get(s, 0)}" for s in STATUSES))
        slow = self.slowest()
        if slow:
            lines.append("  slowest:")
            for r in slow:
                vals = ", ".join(f"{k} = {r.get(k)!r}" for k in inputs if r.get(k) is not None)
                lines.append(f"    {r['time_s']:7.2f} s  {r['status']:<13} {r['key']}  {vals}")
        if self.extra_rows:
            lines.append(f"  the folder also holds {self.extra_rows} rows of earlier runs that this study does "
                         "not sample (kept)")
        lines.append(f"results  {self.folder}/results.parquet (Parquet), results.csv, results.jsonl")
        if self.figures:
            lines.append("figures  " + ", ".join(str(p.relative_to(self.folder)) for p in self.figures))
        return "\n".join(lines)


def copy_study_file(study: Study, folder: Path) -> None:
    from ..fileio import atomic_text
    if study.path is not None:
        try:
            text = study.path.read_text(encoding="utf-8-sig")
        except OSError:
            return
        atomic_text(folder / "study.toml", text)


def run_study(study: Study, folder: str | Path, cluster: Cluster | None = None, *, scheduler: str | None = None,
              workers: int | None = None, force: bool = False, progress: StudyProgress | None = None,
              figures: bool = True, quiet: bool = True) -> RunSummary:
    """Evaluate every design of ``study`` into ``folder``, computing only what it does not hold yet.

    ``cluster`` is a :class:`Cluster` from :func:`connect` (else one is made from ``scheduler`` and
    ``workers``, and closed at the end).
    """
    require("pyarrow")
    study.check_sampling()
    samples = study.samples()
    first: dict[str, Sample] = {}
    for s in samples:
        first.setdefault(s.key, s)
    duplicates = len(samples) - len(first)
    # the folder rules first, then the cluster, then the folder: a refused folder or an unreachable
    # scheduler leaves nothing behind
    had = set(check_store(folder, "study", study.settings(), force=force))
    pending = [s for s in first.values() if not s.refused and s.key not in had]
    t0 = time.perf_counter()
    with contextlib.ExitStack() as stack:
        if pending and cluster is None:
            cluster = stack.enter_context(connect(scheduler, workers))
        startup = time.perf_counter() - t0
        store = open_store(folder, "study", study.name, study.settings(), columns_for(study), force=force)
        try:
            copy_study_file(study, store.folder)
            had = set(store.rows)
            pending = [s for s in first.values() if not s.refused and s.key not in had]
            reused = sum(1 for k in first if k in had)
            progress = progress or StudyProgress(len(first), quiet=quiet)
            progress.total = len(first)
            for k in first:
                if k in had:
                    progress.add(store.rows[k], computed=False)
            for s in first.values():             # refused by validation: recorded at once, with the reason
                if s.refused and s.key not in had:
                    row = refused_row(s)
                    store.add(row)
                    progress.add(row, computed=False)
            computed = 0

            def on_row(sample, row):
                nonlocal computed
                store.add(row)
                computed += 1
                progress.add(row)

            progress.t0 = time.monotonic()
            t_run = time.perf_counter()
            if pending:
                if cluster is None:               # the folder changed since it was checked
                    cluster = stack.enter_context(connect(scheduler, workers))
                dispatch(cluster, study, pending, on_row)
            seconds = time.perf_counter() - t_run            # the cluster's closing is not counted
            progress.finish()
            description = cluster.description if cluster is not None else "(nothing to compute)"
            rows = [store.rows[k] for k in first]
            counts = {s: 0 for s in STATUSES}
            for r in rows:
                counts[r.get("status") or "error"] = counts.get(r.get("status") or "error", 0) + 1
            summary = RunSummary(study.name, store.folder, description, len(first), computed, reused,
                                 duplicates, seconds, counts, rows, extra_rows=len(set(store.rows) - set(first)),
                                 startup=startup)
        finally:
            store.close()
    if figures:
        from .figures import study_figures
        summary.figures = study_figures(study, summary.rows, store.folder / "figures")
    return summary
