"""Child processes for long native calls: how they are started, tied to their parent and talked to.

OCC's meshing and STEP writing and manifold3d's booleans are C++ calls that hold the interpreter:
a Ctrl-C in the process that runs them waits until they return. They therefore run in child
processes, which the parent (free to handle signals) kills on an interrupt, an error or a time
bound. Used by the 3D check's workers (:mod:`hdgear.mesh.worker`) and the solids-and-files stage
of a build (:mod:`hdgear.cad.worker`). This module imports nothing beyond the standard library.

**Start-up.** A child runs ``python -c BOOTSTRAP PKG MODULE ARGS...``, not ``python -m MODULE``:
-m (like -c) puts the current directory first on ``sys.path``, so a planted manifold3d.py /
numpy.py / pickle.py there would run. Nor ``python -I``: it would also drop PYTHONPATH and the user
site-packages, where hdgear's dependencies may live. ``sys`` and ``os`` are loaded by the
interpreter's start-up, before the current directory is on the path; every relative entry ('' is
the current directory) is dropped before anything else is imported; hdgear is then loaded from the
very directory the caller imported it from (by file location, so that directory's neighbours, e.g.
a source checkout's root, do not join the path), and ``MODULE.main(ARGS)`` runs. The caller's own
isolation flags (-I, -E, -s) are passed on, no weaker.

**Parent's death.** :func:`tie_to_parent`: on Linux the kernel sends the child SIGKILL when the
*thread* that started it ends (``prctl(PR_SET_PDEATHSIG)``); elsewhere :func:`exit_if_orphaned`
between jobs is the guard.

**Frames.** Results go back on the child's original stdout as frames, each an 8-byte
little-endian length and a pickle (:func:`frame_sender`, :func:`read_frame`); the child's fd 1 is
pointed at stderr, so a stray print never corrupts a frame.
"""

from __future__ import annotations

import os
import pickle
import queue
import signal
import sys

#: The queue a parent's pump threads fill and its main thread waits on. Not ``queue.Queue``: its
#: ``get(timeout=...)`` waits in a Python-level Condition, and a Ctrl-C that lands while that wait
#: re-acquires its lock raises ``RuntimeError: release unlocked lock`` in place of the
#: KeyboardInterrupt (measured: 11 of 3,000 interrupts; then the command would exit 6, not 130).
#: ``SimpleQueue`` waits in C and always lets the KeyboardInterrupt through (0 of 3,000).
Inbox = queue.SimpleQueue

BOOTSTRAP = """\
import sys, os
sys.path[:] = [p for p in sys.path if p and os.path.isabs(p)]
pkg = sys.argv[1]
if pkg:
    import importlib.util
    spec = importlib.util.spec_from_file_location("hdgear", os.path.join(pkg, "__init__.py"),
                                                  submodule_search_locations=[pkg])
    mod = importlib.util.module_from_spec(spec)
    sys.modules["hdgear"] = mod
    spec.loader.exec_module(mod)
import importlib
raise SystemExit(importlib.import_module(sys.argv[2]).main(sys.argv[3:]))
"""


#: The most worker processes or threads one stage starts (the 3D check's workers, the parts check's
#: children, the deformation field's threads): each holds its own meshes, so more cost memory for little
MAX_WORKERS = 4


def usable_cores(limit: int | None = None) -> int:
    """The cores this process may run on: its CPU affinity where the system reports one (a container or
    ``taskset`` may allow fewer than the machine has), else ``os.cpu_count()``; at least 1, and at most
    ``limit`` (e.g. :data:`MAX_WORKERS`) when given."""
    try:
        n = max(1, len(os.sched_getaffinity(0)))
    except (AttributeError, OSError):
        n = max(1, os.cpu_count() or 1)
    return n if limit is None else max(1, min(int(limit), n))


def thread_map(fn, items, threads: int, name: str = "hdgear") -> list:
    """``[fn(x) for x in items]``, on up to ``threads`` threads (named ``name``), for work whose time
    is mostly numpy or shapely with the interpreter lock released.

    The results come in the order of ``items``, and a failure is raised for the first item, in that
    order, that fails, as one thread would. With fewer than two threads (or items) it runs here. This
    thread waits on a ``SimpleQueue`` (:data:`Inbox`), which lets Ctrl-C through; the items not begun
    are then dropped, and one already running finishes on its thread.
    """
    items = list(items)
    threads = min(int(threads), len(items))
    if threads < 2:
        return [fn(x) for x in items]
    from concurrent.futures import ThreadPoolExecutor
    pool = ThreadPoolExecutor(threads, thread_name_prefix=name)
    done = Inbox()
    try:
        futures = [pool.submit(fn, x) for x in items]
        for f in futures:
            f.add_done_callback(done.put)
        for _ in futures:
            done.get()
        return [f.result() for f in futures]
    finally:
        pool.shutdown(wait=False, cancel_futures=True)


def child_command(module: str, *args) -> list[str]:
    """The command line that runs ``module.main(args)`` in a fresh interpreter, as described above."""
    import hdgear
    init = getattr(hdgear, "__file__", None)
    pkg = os.path.dirname(os.path.abspath(init)) if init and os.path.isfile(init) else ""
    flags = []
    if sys.flags.isolated:
        flags.append("-I")
    else:
        if sys.flags.ignore_environment:
            flags.append("-E")
        if sys.flags.no_user_site:
            flags.append("-s")
    return [sys.executable, *flags, "-c", BOOTSTRAP, pkg, module, *map(str, args)]


def tie_to_parent(parent: int) -> None:
    """End this process when ``parent`` dies (see the module doc). The parent may already have died
    before the request took effect: checked right after it."""
    if sys.platform.startswith("linux"):
        try:
            import ctypes
            libc = ctypes.CDLL(None, use_errno=True)
            libc.prctl(1, int(signal.SIGKILL), 0, 0, 0)      # 1 = PR_SET_PDEATHSIG
        except (OSError, AttributeError):
            pass
    exit_if_orphaned(parent)


def exit_if_orphaned(parent: int) -> None:
    if os.getppid() != parent:         # re-parented: the process that started us is gone
        os._exit(3)


def frame_sender():
    """In the child: keep the original stdout for frames, point fd 1 at stderr; returns ``send(obj)``."""
    frames = os.dup(1)
    os.dup2(2, 1)

    def send(obj) -> None:
        data = pickle.dumps(obj, protocol=pickle.HIGHEST_PROTOCOL)
        view = memoryview(len(data).to_bytes(8, "little") + data)
        while view:
            view = view[os.write(frames, view):]
    return send


def serve(argv: list[str], body, error_frame=None) -> int:
    """A child's ``main``: ignore SIGINT (the parent handles Ctrl-C and kills its children), tie this
    process to its parent (``argv[0]``, its pid), keep the original stdout for frames, then run
    ``body(send, parent)``. Returns the exit code: 0, or 1 after an error, which is sent to the parent as
    ``error_frame(err)`` (default ``("error", err)``) if the parent still listens."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    parent = int(argv[0])
    tie_to_parent(parent)
    send = frame_sender()                                 # stray prints go to stderr, not the frames
    try:
        body(send, parent)
    except BrokenPipeError:                               # the parent stopped listening
        return 1
    except BaseException as err:                          # noqa: BLE001 - sent to the parent
        try:
            send(sendable(("error", err) if error_frame is None else error_frame(err)))
        except OSError:
            pass
        return 1
    return 0


def sendable(frame: tuple) -> tuple:
    """``frame`` if it pickles and unpickles (some exception classes do not round-trip), else the
    same frame with each exception in it replaced by its type and text."""
    try:
        pickle.loads(pickle.dumps(frame))
        return frame
    except Exception:                                     # noqa: BLE001
        return tuple(f"{type(x).__name__}: {x}" if isinstance(x, BaseException) else x for x in frame)


def read_exact(fd: int, n: int) -> bytes | None:
    """``n`` bytes from ``fd``, or None at end of file."""
    chunks, left = [], n
    while left:
        b = os.read(fd, min(left, 1 << 20))
        if not b:
            return None
        chunks.append(b)
        left -= len(b)
    return b"".join(chunks)


def read_frame(fd: int) -> bytes | None:
    """One frame's pickle (still to be loaded), or None at end of file."""
    head = read_exact(fd, 8)
    return None if head is None else read_exact(fd, int.from_bytes(head, "little"))


def feed(proc, source) -> None:
    """Write ``source`` to the child's stdin and close it: bytes, a list of bytes, or a queue of bytes
    ended by None (a child fed while it works). A child that is gone ends the feed quietly (its
    exit code tells why); the rest of the queue is still taken, to its None."""
    fd = proc.stdin.fileno()
    if isinstance(source, (bytes, bytearray, memoryview)):
        chunks = [source]
    elif isinstance(source, (list, tuple)):
        chunks = source
    else:
        chunks = iter(source.get, None)
    alive = True
    try:
        for chunk in chunks:
            view = memoryview(chunk)
            while alive and view:
                try:
                    view = view[os.write(fd, view[: 1 << 20]):]
                except (OSError, ValueError):
                    alive = False
    finally:
        try:
            proc.stdin.close()
        except (OSError, ValueError):
            pass


def pump(proc, payload: bytes | None, deliver) -> None:
    """Thread body: write ``payload`` to the child's stdin and close it (:func:`feed`; None: another
    thread feeds it), then call ``deliver(body)`` for each frame it sends and ``deliver(None)`` at the
    end (end of file, or the child gone)."""
    try:
        if payload is not None:
            feed(proc, payload)
        fd = proc.stdout.fileno()
        while (body := read_frame(fd)) is not None:
            deliver(body)
    except (OSError, ValueError):
        pass
    finally:
        deliver(None)


class ChildCall:
    """``func(*args, **kwargs)`` (``func`` as ``"module:name"``) running in a child process
    (:mod:`hdgear.childcall`) while this one goes on; :meth:`result` waits for its value.

    ``shared``: the pickle of a tuple of leading arguments, made once by the caller for several calls
    (each child reads it after its own arguments; the caller holds one copy, not one per child).

    The child is started here, from the calling thread (on Linux it dies with that thread, see
    :func:`tie_to_parent`); :meth:`close` (or leaving the ``with`` block) kills it if it still runs.
    Waiting wakes every half second, so a Ctrl-C in this process ends the wait at once.
    """

    def __init__(self, func: str, *args, shared: bytes | None = None, **kwargs):
        import subprocess
        import tempfile
        import threading
        head = pickle.dumps({"func": func, "shared": shared is not None, "args": args, "kwargs": kwargs},
                            protocol=pickle.HIGHEST_PROTOCOL)
        self.func = func
        self._inbox = Inbox()
        self._thread = None
        self._err = tempfile.TemporaryFile(prefix="hdgear-call-")   # nameless on Linux, removed on close
        self.proc = subprocess.Popen(child_command("hdgear.childcall", os.getpid()), stdin=subprocess.PIPE,
                                     stdout=subprocess.PIPE, stderr=self._err, bufsize=0, close_fds=True)
        try:
            thread = threading.Thread(target=self._talk,
                                      args=(self.proc, [head] + ([shared] if shared is not None else [])),
                                      name=f"hdgear-call-{self.proc.pid}", daemon=True)
            thread.start()
            self._thread = thread
        except BaseException:
            self.close()
            raise

    def _talk(self, proc, chunks: list) -> None:
        """Thread body: feed the call, let go of it, then pass on the frames (``None`` at the end)."""
        try:
            feed(proc, chunks)
            chunks.clear()
        finally:
            pump(proc, None, self._inbox.put)

    def result(self):
        """The function's return value; raises what it raised (``KernelError`` if the child died)."""
        from .errors import KernelError
        while True:
            try:
                body = self._inbox.get(timeout=0.5)
            except queue.Empty:
                continue
            if body is None:
                code = self.proc.wait()
                self._err.seek(0)
                tail = self._err.read()[-1500:].decode(errors="replace").strip()
                how = f"was killed by signal {-code}" if code < 0 else f"ended with code {code}"
                raise KernelError(f"the child process running {self.func} {how}" + (f": {tail}" if tail else ""))
            kind, value = pickle.loads(body)
            if kind == "done":
                return value
            if isinstance(value, BaseException):
                raise value
            raise KernelError(f"the child process running {self.func} failed: {value}")

    def kill(self) -> None:
        """Kill the child if it still runs, without waiting (see :meth:`close`)."""
        try:
            if self.proc is not None and self.proc.poll() is None:
                self.proc.kill()
        except OSError:
            pass

    def close(self) -> None:
        """Kill the child if it still runs, reap it and release its pipes; safe to call twice."""
        self.kill()
        proc, self.proc = self.proc, None
        if proc is None:
            return
        try:
            proc.wait(timeout=10.0)
        except Exception:                                  # noqa: BLE001 - an unkillable child: leave it
            pass
        if self._thread is not None:
            self._thread.join(timeout=2.0)
        if self._thread is None or not self._thread.is_alive():
            for stream in (proc.stdin, proc.stdout):
                if stream is not None:
                    stream.close()
        self._err.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
        return False


def close_all(calls) -> None:
    """Close several :class:`ChildCall`: every child killed first (that does not block), then each reaped;
    an interrupt meanwhile is raised once all are done."""
    for call in calls:
        call.kill()
    pending = None
    for call in calls:
        try:
            call.close()
        except BaseException as exc:                      # noqa: BLE001 - finish cleaning, then raise it
            pending = pending or exc
    if pending is not None:
        raise pending
