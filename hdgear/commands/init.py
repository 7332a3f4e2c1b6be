"""`hdgear init [NAME]`: write a commented design file to start from."""

from __future__ import annotations

HELP = "write a design file to start from (every key, commented)"
DESCRIPTION = ("Write NAME.toml with every design key, commented with its meaning, unit and "
               "default; the paper's design gives the starting values. Derived keys are shown "
               "commented out with the value hdgear derives; uncomment one to override it.")


def add_arguments(p) -> None:
    p.add_argument("name", nargs="?", default="my-drive",
                   help="design name; the file is NAME.toml (default: my-drive)")
    p.add_argument("-o", "--output", metavar="FILE", help="write to FILE instead of NAME.toml")
    p.add_argument("--force", action="store_true", help="overwrite an existing file")


def run(args) -> int:
    import os
    import tempfile
    from pathlib import Path

    from ..design import default_design, load_design
    from ..errors import DesignError, OutputError
    from ..template import design_template

    name = args.name
    if name.endswith(".toml"):
        name = name[:-5]
    path = Path(args.output) if args.output else Path(f"{name}.toml")
    design = default_design().with_changes(name=Path(name).name)
    if path.exists() and not args.force:
        raise DesignError("output file", str(path), "exists already; use --force to overwrite it")
    text = design_template(design)
    try:
        fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", dir=path.parent if str(path.parent) else ".")
        with os.fdopen(fd, "w", encoding="utf-8") as fh:
            fh.write(text)
        load_design(tmp)                     # what we write must load back as the same design
        os.replace(tmp, path)
    except OSError as err:
        raise OutputError(f"cannot write {path}: {err}") from err
    finally:
        if "tmp" in locals() and os.path.exists(tmp):
            os.unlink(tmp)
    print(f"wrote {path}: edit it, then run `hdgear build {path}`")
    return 0
