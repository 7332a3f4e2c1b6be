"""One exception tree for hdgear; every class carries the CLI exit code it maps to.

| exit code | meaning                                                          |
|-----------|------------------------------------------------------------------|
| 0         | success; for ``check`` and ``build``: no tooth interferes        |
| 1         | interference found (``build`` still writes its files and report) |
| 2         | invalid design file or command-line usage                        |
| 3         | a solve did not converge or failed its residual check, or its    |
|           | result is no part (a bore or an outline that crosses itself)     |
| 4         | a CAD-kernel or mesh operation failed                            |
| 5         | output could not be written                                      |
| 6         | internal error: a bug in hdgear (run with ``-v`` and report it)  |
| 130       | interrupted (Ctrl-C, SIGTERM or SIGHUP)                          |
"""

from __future__ import annotations

__all__ = [
    "HdgearError",
    "DesignError",
    "SolverError",
    "KernelError",
    "OutputError",
    "EXIT_OK",
    "EXIT_INTERFERENCE",
    "EXIT_USAGE",
    "EXIT_OUTPUT",
    "EXIT_INTERNAL",
    "EXIT_INTERRUPTED",
    "EXIT_CODES",
]

EXIT_OK = 0
EXIT_INTERFERENCE = 1
EXIT_USAGE = 2
EXIT_OUTPUT = 5
EXIT_INTERNAL = 6
EXIT_INTERRUPTED = 130

#: Every exit code hdgear's commands return, with its meaning (the CLI's help and the README show it).
EXIT_CODES: dict[int, str] = {
    EXIT_OK: "success (for check and build: no tooth interferes)",
    EXIT_INTERFERENCE: "interference found (build still writes its files and report)",
    EXIT_USAGE: "invalid design file or command-line usage",
    3: "a numerical solve did not converge or failed its residual check, or its result is no part "
       "(a circular-spline bore or deformed outline that crosses itself)",
    4: "a CAD-kernel or mesh operation failed",
    EXIT_OUTPUT: "output could not be written",
    EXIT_INTERNAL: "internal error: a bug in hdgear (run with -v and report it)",
    EXIT_INTERRUPTED: "interrupted (Ctrl-C, SIGTERM or SIGHUP)",
}


class HdgearError(Exception):
    """Root of every error hdgear raises on purpose."""

    exit_code = EXIT_USAGE


class DesignError(HdgearError, ValueError):
    """A design (file or object) that is malformed or cannot be built.

    Parameters
    ----------
    parameter : str
        Dotted name of the offending key, e.g. ``"tooth.rho_a"``.
    value : object
        The value found (``None`` when the key is missing).
    reason : str
        Why it is refused, ideally with a hint.
    """

    exit_code = EXIT_USAGE

    def __init__(self, parameter: str, value: object, reason: str):
        self.parameter = parameter
        self.value = value
        self.reason = reason
        super().__init__(f"{parameter} = {_show(value)}: {reason}")

    def __reduce__(self):
        # pickles as it was made (a child process's error is raised again in its parent)
        return (type(self), (self.parameter, self.value, self.reason))


class SolverError(HdgearError, RuntimeError):
    """A root finder or integration that did not converge or failed its residual check, or a result that
    is no part (a circular-spline bore or a deformed outline that crosses itself)."""

    exit_code = 3


class KernelError(HdgearError, RuntimeError):
    """An OpenCascade or manifold3d operation that failed or returned an invalid result."""

    exit_code = 4


class OutputError(HdgearError, OSError):
    """A file or folder that could not be written."""

    exit_code = EXIT_OUTPUT


def _show(value: object, limit: int = 80) -> str:
    """A value as the message shows it: repr, cut to ``limit`` characters, escapes visible, nested
    tables and lists shown only a few levels deep (a hostile file can nest thousands)."""
    import reprlib
    r = reprlib.Repr()
    r.maxlevel, r.maxdict, r.maxlist, r.maxstring, r.maxother = 3, 4, 4, limit, limit
    text = r.repr(value)
    return text if len(text) <= limit else text[: limit - 1] + "…"
