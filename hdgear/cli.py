"""hdgear's command line: a thin face over the library.

Each command lives in :mod:`hdgear.commands` (argparse set-up only at import;
heavy modules load inside its ``run``), so ``hdgear --help`` is instant. Every
outcome maps to one documented exit code (:data:`hdgear.errors.EXIT_CODES`):

* an error hdgear raises on purpose: the code its class carries;
* a failure to write (``OSError`` anywhere, e.g. a full disk): 5;
* SIGINT, SIGTERM or SIGHUP: 130, after the command has removed its temporary files;
* anything else is a bug: 6, with the traceback only under ``-v``.

Errors are one line on stderr, control characters escaped. Standard output
that the reader closes (``hdgear check --json | head -c1``) does not change the
exit code; standard output that cannot be written (a full disk) gives 5.
"""

from __future__ import annotations

import argparse
import contextlib
import importlib
import signal
import sys

from . import __version__
from .commands import COMMANDS

__all__ = ["main"]


def _exit_code_epilog() -> str:
    from .errors import EXIT_CODES
    return "exit codes:\n" + "".join(f"  {code:<4} {text}\n" for code, text in EXIT_CODES.items())


class _Parser(argparse.ArgumentParser):
    """argparse with usage errors as one line (the command, the error, where to look), exit 2."""

    def error(self, message):
        from .commands import safe_text
        self.exit(2, f"{self.prog}: error: {safe_text(message)} (see '{self.prog} --help')\n")


def _parser() -> tuple[argparse.ArgumentParser, dict]:
    epilog = _exit_code_epilog()
    p = _Parser(
        prog="hdgear",
        description="CAD generator for harmonic drives (strain wave gears): conjugate circular-spline "
                    "teeth for a double-circular-arc flexspline by the envelope method, mesh analysis, "
                    "interference check, STEP/STL/DXF export.",
        epilog=epilog + "\nRun 'hdgear COMMAND --help' for a command's options.",
        formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--version", action="version", version=f"hdgear {__version__}")
    sub = p.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    modules = {}
    for name, modname in COMMANDS.items():
        mod = importlib.import_module(f".commands.{modname}", __package__)
        c = sub.add_parser(name, help=mod.HELP, description=getattr(mod, "DESCRIPTION", mod.HELP),
                           epilog=epilog, formatter_class=argparse.RawDescriptionHelpFormatter)
        mod.add_arguments(c)
        if not any(a.dest == "verbose" for a in c._actions):
            c.add_argument("-v", "--verbose", action="store_true", help="show tracebacks and details")
        modules[name] = mod
    return p, modules


class _Interrupted(KeyboardInterrupt):
    """SIGTERM or SIGHUP, raised like Ctrl-C so that every ``finally`` cleans up."""


@contextlib.contextmanager
def _signals_interrupt():
    """SIGTERM and SIGHUP raise KeyboardInterrupt (as SIGINT does) while a command runs."""
    def handler(signum, frame):
        raise _Interrupted(signal.Signals(signum).name)

    previous = {}
    # a process started with these signals blocked (a mask inherited from its parent) would never see
    # them, and a SIGTERM would leave the command running to its end: unblock them in this thread
    if hasattr(signal, "pthread_sigmask"):
        with contextlib.suppress(OSError, ValueError):
            signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT, signal.SIGTERM, signal.SIGHUP})
    for sig in (signal.SIGTERM, signal.SIGHUP):
        try:
            previous[sig] = signal.signal(sig, handler)
        except (ValueError, OSError):     # not the main thread: leave signals alone
            pass
    try:
        yield
    finally:
        for sig, old in previous.items():
            signal.signal(sig, old)


@contextlib.contextmanager
def _logging_to_stderr(command: str, verbose: bool):
    """The library's named logger ``hdgear`` printed as one line per record on stderr."""
    import logging
    log = logging.getLogger("hdgear")

    class OneLine(logging.Formatter):
        def format(self, record):
            text = super().format(record).replace("\n", " ")
            return f"hdgear {command}: {record.levelname.lower()}: {text}"

    handler = logging.StreamHandler(sys.stderr)
    handler.setFormatter(OneLine("%(message)s"))
    old_level = log.level
    log.addHandler(handler)
    log.setLevel(logging.DEBUG if verbose else logging.WARNING)
    try:
        yield
    finally:
        log.removeHandler(handler)
        log.setLevel(old_level)


def _error_line(command: str, text: str) -> None:
    from .commands import safe_text
    try:
        print(f"hdgear {command}: error: {safe_text(text)}", file=sys.stderr)
    except (OSError, ValueError):          # stderr gone too: nothing left to tell
        pass


def main(argv: list[str] | None = None) -> int:
    """Run one command; returns its exit code (see :data:`hdgear.errors.EXIT_CODES`)."""
    parser, modules = _parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:           # argparse: 0 for --help/--version, 2 for usage errors
        return int(exc.code or 0)
    if args.command is None:
        print("hdgear: error: give a command: " + ", ".join(modules) + " (see 'hdgear --help')",
              file=sys.stderr)
        return 2
    from . import commands
    from .errors import EXIT_INTERNAL, EXIT_INTERRUPTED, EXIT_OUTPUT, HdgearError
    verbose = bool(getattr(args, "verbose", False))
    commands.reset_stdout()
    try:
        with _signals_interrupt(), _logging_to_stderr(args.command, verbose):
            code = modules[args.command].run(args)
    except HdgearError as err:
        _traceback(verbose)
        _error_line(args.command, str(err))
        code = err.exit_code
    except KeyboardInterrupt as err:
        why = f" ({err.args[0]})" if isinstance(err, _Interrupted) and err.args else ""
        _error_line(args.command, f"interrupted{why}; temporary files removed")
        code = EXIT_INTERRUPTED
    except OSError as err:               # a write the command did not wrap: still "could not write"
        _traceback(verbose)
        _error_line(args.command, f"output could not be written: {err}")
        code = EXIT_OUTPUT
    except MemoryError:
        _error_line(args.command, "out of memory; try a coarser tolerance or fewer angles")
        code = EXIT_INTERNAL
    except Exception as err:             # noqa: BLE001 - a bug: one line and its own code
        _traceback(verbose)
        _error_line(args.command, f"internal error ({type(err).__name__}: {err}); "
                                  "run again with -v for the traceback and please report it")
        code = EXIT_INTERNAL
    stdout_error = commands.flush_stdout()
    if stdout_error is not None and code != EXIT_INTERRUPTED:
        _error_line(args.command, f"cannot write to standard output: {stdout_error}")
        code = EXIT_OUTPUT
    return code


def _traceback(verbose: bool) -> None:
    if verbose:
        import traceback
        traceback.print_exc()
