"""`hdgear study STUDY.toml [-o DIR] [--scheduler ADDRESS] [--workers N] [--force]`."""

from __future__ import annotations

HELP = "evaluate every design of a study file on Dask (resumable; Parquet and CSV results, figures)"
DESCRIPTION = (
    "Sample the designs of STUDY.toml (grids, lists, random, Sobol or Latin-hypercube samples around a base "
    "design), validate each like a design file (refused ones are recorded with the reason), and solve and "
    "check every one on a Dask LocalCluster (one worker process per core) or on the cluster at --scheduler. "
    "Results stream into DIR as one row per design (results.parquet/, results.csv, results.jsonl); a run "
    "again into DIR computes only the designs missing there. Needs the 'study' extra: "
    "pip install 'hdgear[study]'. Exit code 0 when every design has its row.")


def add_run_arguments(p, study_help: str, output_help: str, extra=None) -> None:
    """The arguments `hdgear study` and `hdgear optimize` share: the study file, -o DIR, --scheduler or
    --workers, --force, --no-figures, -q. ``extra(p)`` adds a command's own ones after --workers."""
    p.add_argument("study", metavar="STUDY.toml", help=study_help)
    p.add_argument("-o", "--output", metavar="DIR", help=output_help)
    g = p.add_mutually_exclusive_group()
    g.add_argument("--scheduler", metavar="ADDRESS",
                   help="a running Dask scheduler: tcp://host:8786, or a scheduler file (JSON)")
    g.add_argument("--workers", type=int, metavar="N",
                   help="worker processes of the local cluster (default: one per core)")
    if extra is not None:
        extra(p)
    p.add_argument("--force", action="store_true",
                   help="write into a folder that holds other files (they are left alone)")
    p.add_argument("--no-figures", dest="figures", action="store_false", help="skip the figures")
    p.add_argument("-q", "--quiet", action="store_true", help="no progress lines, only the summary")


def check_workers(args) -> None:
    """Refuse (exit 2) a --workers outside [1, 1024]."""
    from ..errors import DesignError
    if args.workers is not None and not 1 <= args.workers <= 1024:
        raise DesignError("--workers", args.workers, "must lie in [1, 1024]")


def add_arguments(p) -> None:
    add_run_arguments(p, "study file (`hdgear init --study` writes one)",
                      "results folder (default: outputs/studies/<study name>); resumed when it holds results")


def run(args) -> int:
    from ..study import require
    from ..study.spec import load_study
    from . import out

    study = load_study(args.study)
    study.check_sampling()
    check_workers(args)
    require("dask", "distributed", "pyarrow")
    from ..study.runner import StudyProgress, default_folder, run_study
    folder = args.output or default_folder(study)
    progress = StudyProgress(study.n_designs(), quiet=args.quiet)
    summary = run_study(study, folder, scheduler=args.scheduler, workers=args.workers, force=args.force,
                        progress=progress, figures=args.figures)
    out(summary.text(study.input_columns))
    return 0
