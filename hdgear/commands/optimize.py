"""`hdgear optimize STUDY.toml [-o DIR] [--scheduler ADDRESS] [--workers N] [--trials N] [--force]`."""

from __future__ import annotations

from .study import add_run_arguments, check_workers

HELP = "search a study's parameters for the best designs (optuna on Dask; Pareto front, best design files)"
DESCRIPTION = (
    "Search the [parameters] of STUDY.toml for the designs that best meet its [optimize] objectives "
    "(one or several) under its constraints, with optuna; every trial is validated, solved and checked like a "
    "study's designs, on a Dask LocalCluster or the cluster at --scheduler, as many at once as there are "
    "workers. Writes the trials (results.parquet/, results.csv), the Pareto front (pareto.csv, pareto.png) "
    "and the best designs as design files (best/*.toml) into DIR; a run again into DIR resumes the search. "
    "Needs the 'study' extra: pip install 'hdgear[study]'.")


def add_arguments(p) -> None:
    def trials(p):
        p.add_argument("--trials", type=int, metavar="N",
                       help="trials in all (default: the study's optimize.trials)")
    add_run_arguments(p, "study file with [parameters] and [optimize]",
                      "results folder (default: outputs/studies/<study name>-optimize)", extra=trials)


def run(args) -> int:
    from ..errors import DesignError
    from ..study import require
    from ..study.spec import load_study
    from . import out

    study = load_study(args.study)
    check_workers(args)
    if args.trials is not None and not 1 <= args.trials <= 100_000:
        raise DesignError("--trials", args.trials, "must lie in [1, 100000]")
    require("optuna", "dask", "distributed", "pyarrow", command="optimize")
    from ..study.optimize import run_optimize
    from ..study.runner import StudyProgress, default_folder
    folder = args.output or default_folder(study, "optimize")
    progress = StudyProgress(args.trials or study.trials, quiet=args.quiet, label="trials")
    summary = run_optimize(study, folder, scheduler=args.scheduler, workers=args.workers, trials=args.trials,
                           force=args.force, progress=progress, figures=args.figures)
    out(summary.text(study))
    return 0
