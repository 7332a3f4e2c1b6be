"""hdgear's command line: a thin face over the library.

Each command lives in :mod:`hdgear.commands` (argparse set-up only at import;
heavy modules load inside its ``run``), so ``hdgear --help`` is instant. Every
error hdgear raises on purpose maps to the exit code its class carries (see
:mod:`hdgear.errors`); no traceback is shown unless ``-v`` is given.
"""

from __future__ import annotations

import argparse
import importlib
import sys

from . import __version__
from .commands import COMMANDS

__all__ = ["main", "EXIT_CODES"]

EXIT_CODES = """exit codes:
  0    success (for check and build: no tooth interferes)
  1    interference found (build still writes its files and report)
  2    invalid design file or command-line usage
  3    a numerical solve did not converge
  4    a CAD-kernel or mesh operation failed
  5    output could not be written
  130  interrupted (Ctrl-C)
"""


def _parser() -> tuple[argparse.ArgumentParser, dict]:
    p = argparse.ArgumentParser(
        prog="hdgear",
        description="CAD generator for harmonic drives (strain wave gears): conjugate circular-spline "
                    "teeth for a double-circular-arc flexspline by the envelope method, mesh analysis, "
                    "interference check, STEP/STL/DXF export.",
        epilog=EXIT_CODES + "\nRun 'hdgear COMMAND --help' for a command's options.",
        formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--version", action="version", version=f"hdgear {__version__}")
    sub = p.add_subparsers(dest="command", metavar="COMMAND")
    modules = {}
    for name, modname in COMMANDS.items():
        try:
            mod = importlib.import_module(f".commands.{modname}", __package__)
        except ModuleNotFoundError as err:
            if err.name != f"{__package__}.commands.{modname}":
                raise
            continue                    # a command not built yet
        c = sub.add_parser(name, help=mod.HELP, description=getattr(mod, "DESCRIPTION", mod.HELP),
                           epilog=EXIT_CODES, formatter_class=argparse.RawDescriptionHelpFormatter)
        mod.add_arguments(c)
        if not any(a.dest == "verbose" for a in c._actions):
            c.add_argument("-v", "--verbose", action="store_true", help="show tracebacks and details")
        modules[name] = mod
    return p, modules


def main(argv: list[str] | None = None) -> int:
    parser, modules = _parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:           # argparse: 0 for --help/--version, 2 for usage errors
        return int(exc.code or 0)
    if args.command is None:
        parser.print_help()
        return 2
    from .errors import HdgearError
    try:
        return modules[args.command].run(args)
    except HdgearError as err:
        if getattr(args, "verbose", False):
            import traceback
            traceback.print_exc()
        print(f"hdgear {args.command}: error: {err}", file=sys.stderr)
        return err.exit_code
    except KeyboardInterrupt:
        print(f"hdgear {args.command}: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:             # output piped into e.g. `head`
        import os
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0
