"""One function call in a child process: ``module:function(*args, **kwargs)``, its return value sent back.

Started by :class:`hdgear.child.ChildCall` (after :data:`hdgear.child.BOOTSTRAP`, which keeps the
current directory off ``sys.path``). Command line: ``PARENT_PID``. Reads one pickle from stdin,
``{"func": "module:name", "args": (...), "kwargs": {...}}``, and writes one frame to the stdout it
was given: ``("done", value)``, or ``("error", exception or text)``. SIGINT is ignored (the parent
handles Ctrl-C and kills its children); the process dies with its parent
(:func:`hdgear.child.tie_to_parent`).
"""

from __future__ import annotations

import importlib
import pickle
import signal
import sys

from .child import frame_sender, sendable, tie_to_parent


def main(argv: list[str]) -> int:
    signal.signal(signal.SIGINT, signal.SIG_IGN)          # the parent handles Ctrl-C
    tie_to_parent(int(argv[0]))
    send = frame_sender()                                 # stray prints go to stderr, not the frame
    try:
        job = pickle.load(sys.stdin.buffer)
        module, name = job["func"].split(":")
        value = getattr(importlib.import_module(module), name)(*job["args"], **job["kwargs"])
        send(("done", value))
    except BrokenPipeError:                               # the parent stopped listening
        return 1
    except Exception as err:                              # noqa: BLE001 - sent to the parent
        try:
            send(sendable(("error", err)))
        except OSError:
            pass
        return 1
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
