"""A 3D check worker: ``python -m hdgear.mesh.worker JOBS.pickle K N``.

Reads the ring's arguments and the jobs that :class:`~hdgear.mesh.interference3d.IntersectionPool`
wrote, builds the ring, intersects every N-th job from the K-th, and writes
``("ok", results)`` or ``("error", exception)`` to stdout as a pickle.
"""

from __future__ import annotations

import pickle
import signal
import sys


def main(argv: list[str]) -> int:
    signal.signal(signal.SIGINT, signal.SIG_IGN)          # the parent handles Ctrl-C
    path, k, n = argv[0], int(argv[1]), int(argv[2])
    try:
        from .interference3d import ManifoldCheck
        with open(path, "rb") as f:
            data = pickle.load(f)
        check = ManifoldCheck(*data["ring"])
        result = ("ok", [check.intersect(*job) for job in data["jobs"][k::n]])
    except Exception as err:                              # noqa: BLE001 - sent to the parent
        result = ("error", err)
    try:
        payload = pickle.dumps(result)
    except Exception:                                     # noqa: BLE001
        payload = pickle.dumps(("error", f"{type(result[1]).__name__}: {result[1]}"))
    sys.stdout.buffer.write(payload)
    sys.stdout.flush()
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
