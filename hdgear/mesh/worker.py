"""A 3D check worker, started by :class:`~hdgear.mesh.interference3d.IntersectionPool`.

Command line (after :data:`hdgear.child.BOOTSTRAP`, which keeps the current directory off ``sys.path``):
``PARENT_PID LABEL``. Reads pickles from stdin one after another: first the ring,
``(bore, r_outer, width, tolerance)``, which it builds at once, then one job per pickle,
``(index, (theta, outline, wall, symmetric, teeth))``, each done as it arrives, until the end of
the file; a job whose outline and wall are None has them made by the object of the last
``("sections", obj)`` pickle (``obj.at(theta)``, such as :class:`hdgear.analysis.check.ConedSections`),
and a ``("preload", [module, ...])`` pickle has those modules imported at once (the parent sends it
right after the ring, so that the worker imports what the sections need while the parent prepares
them). The parent may still be computing the later jobs while the first run here. It writes to
the stdout it was given one frame per event, each an 8-byte little-endian length and a pickle:

* ``("ready", seconds)`` once the ring is built;
* ``("result", index, Intersection3D)`` per job, in the order received;
* ``("error", index, exception or text)`` on a failure, after which it exits; index None while
  building the ring, −1 while reading a job.

Anything else the process prints goes to stderr, never into the frames. SIGINT is ignored (the
parent handles Ctrl-C and kills its workers); the worker dies with its parent (see
:func:`hdgear.child.tie_to_parent`).
"""

from __future__ import annotations

import importlib
import pickle
import sys
import time

from ..child import exit_if_orphaned, serve


def main(argv: list[str]) -> int:
    index = None

    def body(send, parent) -> None:
        nonlocal index
        inbox = sys.stdin.buffer
        ring = pickle.load(inbox)
        from .interference3d import ManifoldCheck, with_sections
        t = time.perf_counter()
        check = ManifoldCheck(*ring)
        send(("ready", time.perf_counter() - t))
        sections = None
        while True:
            index = -1                                    # a failure to read the next job names no angle
            try:
                index, job = pickle.load(inbox)
            except EOFError:                              # the parent has sent every job
                break
            if index in ("sections", "preload"):
                kind, index = index, -1                   # a failure here names no angle either
                if kind == "sections":                    # what makes the sections of the jobs that follow
                    sections = job
                else:
                    for name in job:
                        importlib.import_module(name)
                continue
            exit_if_orphaned(parent)
            send(("result", index, check.intersect(*with_sections(job, sections))))
    return serve(argv, body, lambda err: ("error", index, err))


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
