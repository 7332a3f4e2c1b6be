"""`hdgear init [NAME] [--from DESIGN.toml]`: write a commented design file to start from."""

from __future__ import annotations

HELP = "write a design file to start from (every key, commented)"
DESCRIPTION = ("Write NAME.toml with every design key, commented with its meaning, unit and "
               "default; the paper's design (or the design given with --from) gives the starting "
               "values. Derived keys are shown commented out with the value hdgear derives for that "
               "design; uncomment one to override it. The file gets the permissions of your umask.")


def add_arguments(p) -> None:
    p.add_argument("name", nargs="?", default="my-drive",
                   help="design name; the file is NAME.toml (default: my-drive)")
    p.add_argument("-o", "--output", metavar="FILE", help="write to FILE instead of NAME.toml")
    p.add_argument("--from", dest="source", metavar="DESIGN.toml",
                   help="start from this design instead of the paper's")
    p.add_argument("--force", action="store_true", help="overwrite an existing file")
    p.add_argument("--study", action="store_true",
                   help="write a commented study file instead (for hdgear study/optimize; --from sets its base)")


def run(args) -> int:
    from pathlib import Path

    from ..design import load_design
    from ..errors import DesignError
    from ..fileio import write_user_file
    from ..template import design_template
    from . import out

    if args.study:
        from ..study.spec import write_template
        return write_template(args)
    name = args.name
    if name.endswith(".toml"):
        name = name[:-5]
    path = Path(args.output) if args.output else Path(f"{name}.toml")
    source = load_design(args.source)
    design = source.with_changes(name=Path(name).name)
    if args.source is None:          # a new drive gets the derived backlash allowance, not the paper's 0
        design = design.with_changes(circular_spline={"backlash": None})
    if path.is_dir():
        raise DesignError("output file", str(path), "is a folder; give a file name")
    if path.exists() and not args.force:
        raise DesignError("output file", str(path), "exists already; use --force to overwrite it")
    origin = None if args.source is None else str(args.source)
    text = design_template(design, origin=origin)
    write_user_file(path, text, check=load_design)    # what we write must load back as the same design
    out(f"wrote {path}: edit it, then run `hdgear build {path}`")
    return 0
