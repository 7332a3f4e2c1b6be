"""One function call in a child process: ``module:function(*args, **kwargs)``, its return value sent back.

Started by :class:`hdgear.child.ChildCall` (after :data:`hdgear.child.BOOTSTRAP`, which keeps the
current directory off ``sys.path``). Command line: ``PARENT_PID``. Reads one pickle from stdin,
``{"func": "module:name", "shared": bool, "args": (...), "kwargs": {...}}`` (and with ``shared``, a
second one: a tuple of arguments that go first), and writes one frame to the stdout it
was given: ``("done", value)``, or ``("error", exception or text)``. SIGINT is ignored (the parent
handles Ctrl-C and kills its children); the process dies with its parent
(:func:`hdgear.child.tie_to_parent`).
"""

from __future__ import annotations

import importlib
import pickle
import sys

from .child import serve


def main(argv: list[str]) -> int:
    def body(send, parent) -> None:
        job = pickle.load(sys.stdin.buffer)
        lead = pickle.load(sys.stdin.buffer) if job["shared"] else ()
        module, name = job["func"].split(":")
        send(("done", getattr(importlib.import_module(module), name)(*lead, *job["args"], **job["kwargs"])))
    return serve(argv, body)


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
