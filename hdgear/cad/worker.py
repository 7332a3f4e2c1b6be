"""The solids-and-files stage of a build in a child process, where Ctrl-C can end OCC's long calls.

OCC's B-spline solids, its mesher (STL) and its STEP writer are C++ calls that hold the
interpreter for seconds on a large gear: run in the build's own process, a Ctrl-C or SIGTERM would
wait for each to return. :class:`CadJob` runs :func:`hdgear.cad.export.export_all` in a fresh
interpreter started by :mod:`hdgear.child` (the current directory off ``sys.path``, killed by the
kernel if the build's process dies). The build's process only waits, waking at least every
:data:`WAKE` seconds: an interrupt kills the child at once, and the build discards its temporary
folder as for any other failure.

The child starts as soon as the solution exists, so that its imports and solids overlap the mesh
check and the figures in the build's process (two cores do two things). What it sends back, one
frame each (:func:`hdgear.child.read_frame`):

* ``("progress", stage, done, total)`` after each part and file (replayed to the build's progress
  display when the build reaches this stage);
* ``("log", level, message)`` for each record of the ``hdgear`` logger (shown as the build's own);
* ``("done", {name: path})`` at the end, or ``("error", exception)``: the same exception the stage
  would have raised in-process (``KernelError``, ``OutputError``, ``OSError`` ...), re-raised here.

Command line of the child (after the bootstrap): ``PARENT_PID``; the job, ``{"solution": Solution,
"out_dir": str, "check_angles": int or None}``, is one pickle on its stdin.
"""

from __future__ import annotations

import contextlib
import logging
import os
import pickle
import queue
import subprocess
import sys
import threading
from pathlib import Path

from ..child import Inbox, child_command, pump, serve
from ..errors import KernelError

#: s: the longest the build's process waits for the child without looking at signals
WAKE = 0.5


class CadJob:
    """``export_all(solution, out_dir)`` running in a child process; :meth:`result` waits for it.

    Use as a context manager (or call :meth:`close`): leaving it kills a child still running.
    """

    def __init__(self, solution, out_dir: Path):
        self.out_dir = out_dir
        self._inbox = Inbox()
        self._held: list = []             # frames status() took in that result() must still see, in order
        self._last = None                 # the child's latest progress record (stage, done, total)
        self._done = False
        self._stderr: list[bytes] = []
        self.proc = subprocess.Popen(child_command("hdgear.cad.worker", os.getpid()), stdin=subprocess.PIPE,
                                     stdout=subprocess.PIPE, stderr=subprocess.PIPE)
        self._threads = [threading.Thread(target=self._drain, daemon=True)]
        self._threads[0].start()
        self._sent = False
        if solution is not None:
            self.send(solution)

    def send(self, solution, check_angles: int | None = None) -> None:
        """Hand the child its solution. A job made with ``solution=None`` starts the child at once, which
        imports OCP (seconds) while this process finishes what the solids need (the build: the coning
        relief), and waits for this."""
        if self._sent:
            raise RuntimeError("the solids process already has its solution")
        payload = pickle.dumps({"solution": solution, "out_dir": str(self.out_dir), "check_angles": check_angles},
                               protocol=pickle.HIGHEST_PROTOCOL)
        t = threading.Thread(target=pump, args=(self.proc, payload, self._inbox.put), daemon=True)
        self._threads.append(t)
        self._sent = True
        t.start()

    # threads: feed the job and read frames (hdgear.child.pump); keep the child's stderr (shown with -v,
    # and on a crash)
    def _drain(self) -> None:
        try:
            for line in self.proc.stderr:
                self._stderr.append(line)
        except (OSError, ValueError):
            pass

    def status(self) -> str:
        """What the child is doing now, e.g. ``"STEP circular_spline (5 of 15)"``, without waiting.

        The progress and log records that have arrived are taken in; a result, an error or the end
        of the stream is kept for :meth:`result`, which sees every frame in order.
        """
        from ..progress import logger
        while not self._held:
            try:
                body = self._inbox.get_nowait()
            except queue.Empty:
                break
            frame = None if body is None else pickle.loads(body)
            if frame is not None and frame[0] == "progress":
                self._last = frame[1:]
            elif frame is not None and frame[0] == "log":
                logger.log(frame[1], "%s", frame[2])
            else:
                self._held.append(body)
        if self._held:
            body = self._held[0]
            kind = "ended" if body is None else pickle.loads(body)[0]
            return {"done": "done", "error": "failed"}.get(kind, "ended")
        if self._last is None:
            return "starting"
        stage, done, total = self._last
        return f"{stage} ({done} of {total})"

    def result(self, progress=None) -> dict[str, Path]:
        """Wait for the files (name → path), passing progress and log records on as they come."""
        from ..progress import logger
        if not self._sent:
            raise RuntimeError("the solids process was never given its solution (CadJob.send)")
        if progress is not None and self._last is not None:
            progress(*self._last)
        while True:
            if self._held:
                body = self._held.pop(0)
            else:
                try:
                    body = self._inbox.get(timeout=WAKE)
                except queue.Empty:
                    continue
            if body is None:
                break
            frame = pickle.loads(body)
            if frame[0] == "progress" and progress is not None:
                progress(*frame[1:])
            elif frame[0] == "log":
                logger.log(frame[1], "%s", frame[2])
            elif frame[0] == "done":
                self._done = True
                return {name: Path(p) for name, p in frame[1].items()}
            elif frame[0] == "error":
                err = frame[1]
                if isinstance(err, BaseException):
                    raise err
                raise KernelError(f"the solids and files stage failed: {err}")
        code = self.proc.wait()
        for t in self._threads:
            t.join(timeout=5)
        last = b"".join(self._stderr).decode(errors="replace").strip().splitlines()[-1:]
        raise KernelError(f"the solids-and-files process ended with exit code {code} before its files "
                          f"were done" + (f": {last[0][:300]}" if last else ""))

    def close(self) -> None:
        if self._done:                  # it exits by itself right after its last frame
            with contextlib.suppress(subprocess.TimeoutExpired):
                self.proc.wait(timeout=10 * WAKE)
        if self.proc.poll() is None:
            self.proc.kill()
        self.proc.wait()
        from ..progress import logger
        for line in b"".join(self._stderr).decode(errors="replace").splitlines():
            logger.debug("solids-and-files process: %s", line)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


class _Forward(logging.Handler):
    def __init__(self, send):
        super().__init__()
        self.send = send

    def emit(self, record) -> None:
        try:
            self.send(("log", record.levelno, record.getMessage()))
        except Exception:                                 # noqa: BLE001 - a log line is not worth a crash
            pass


def main(argv: list[str]) -> int:
    def body(send, parent) -> None:
        log = logging.getLogger("hdgear")
        log.addHandler(_Forward(send))
        log.setLevel(logging.DEBUG)
        log.propagate = False
        from .export import export_all       # OCP's import, while the build's process may still be solving
        job = pickle.load(sys.stdin.buffer)
        files = export_all(job["solution"], Path(job["out_dir"]),
                           progress=lambda stage, done, total: send(("progress", stage, done, total)),
                           check_angles=job.get("check_angles"))
        send(("done", {name: str(p) for name, p in files.items()}))
        os._exit(0)         # every file is closed: skip tearing down the OCC shapes, which takes seconds
    return serve(argv, body)        # an error is sent to the build, which raises it again
