"""One exception tree for hdgear; every class carries the CLI exit code it maps to.

| exit code | meaning                                                     |
|-----------|-------------------------------------------------------------|
| 0         | success; no tooth interferes                                |
| 1         | interference found (files and report are still written)     |
| 2         | invalid design file or command-line usage                   |
| 3         | a numerical solve did not converge or failed its residual   |
| 4         | a CAD-kernel or mesh operation failed                       |
| 5         | output could not be written                                 |
| 130       | interrupted (Ctrl-C)                                        |
"""

from __future__ import annotations

__all__ = [
    "HdgearError",
    "DesignError",
    "SolverError",
    "KernelError",
    "OutputError",
    "InterferenceFound",
    "EXIT_OK",
    "EXIT_INTERFERENCE",
    "EXIT_INTERRUPTED",
]

EXIT_OK = 0
EXIT_INTERFERENCE = 1
EXIT_INTERRUPTED = 130


class HdgearError(Exception):
    """Root of every error hdgear raises on purpose."""

    exit_code = 2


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

    exit_code = 2

    def __init__(self, parameter: str, value: object, reason: str):
        self.parameter = parameter
        self.value = value
        self.reason = reason
        super().__init__(f"{parameter} = {value!r}: {reason}")


class SolverError(HdgearError, RuntimeError):
    """A root finder or integration that did not converge or failed its residual check."""

    exit_code = 3


class KernelError(HdgearError, RuntimeError):
    """An OpenCascade or manifold3d operation that failed or returned an invalid result."""

    exit_code = 4


class OutputError(HdgearError, OSError):
    """A file or folder that could not be written."""

    exit_code = 5


class InterferenceFound(HdgearError):
    """Raised only where a caller asks for interference to be an error (the CLI maps it to 1)."""

    exit_code = EXIT_INTERFERENCE
