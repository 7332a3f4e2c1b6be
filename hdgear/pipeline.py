"""The main job: design file → checked, manufacturable files (``hdgear build``).

validate → solve → analyse and check interference → figures → solids and files →
report → resolved design copy. The solids and their files are made in a child process started
right after the solve (:mod:`hdgear.cad.worker`): they overlap the check and the figures, and an
interrupt ends OCC's long calls at once. The figures that need only the 2D check are drawn while
the 3D check's workers run (:func:`hdgear.analysis.check.run_check`'s ``while_3d``); the one that
shows the 3D results after them. Before any of it, :func:`hdgear.outdir.plan_output`
checks that the output folder may be written (the user's own files are never
replaced; see :mod:`hdgear.outdir`); everything is written into a hidden
temporary folder and moved into place only when complete, so a failed, refused
or interrupted build leaves the output folder as it was.
"""

from __future__ import annotations

import contextlib
import json
import time
from dataclasses import dataclass, field
from pathlib import Path

from . import __version__
from .design import Design
from .dimensions import placements
from .fileio import atomic_text
from .outdir import MANIFEST, plan_output
from .progress import Progress

__all__ = ["BuildResult", "build", "default_output_dir", "draft_design", "DRAFT_ANGLES", "DRAFT_STL_LINEAR"]

#: ``hdgear build --draft``: at most this many wave-generator angles, no figures, STL chord and angle at
#: least these; every other file is made exactly as in a full build (README "Draft builds": its limits)
DRAFT_ANGLES = 8
DRAFT_STL_LINEAR = 0.01
DRAFT_STL_ANGULAR_DEG = 20.0


@dataclass
class BuildResult:
    design: Design
    out_dir: Path
    files: dict[str, Path]
    check: object                       # hdgear.analysis.check.CheckResult
    times: dict[str, float] = field(default_factory=dict)
    kept: list[str] = field(default_factory=list)   # foreign entries a --force build left alone
    parts_check: dict | None = None     # cad_report.json's "parts_check" (hdgear.mesh.parts_check), or None

    @property
    def interference(self) -> bool:
        """The check's verdict, or the parts' own tessellations interfering in 3D."""
        return bool(self.check.interference) or bool(self.parts_check and self.parts_check["interference"])

    @property
    def exit_code(self) -> int:
        return 1 if self.interference else 0


def default_output_dir(design: Design, root: str | Path = "outputs") -> Path:
    return Path(root) / design.name


def build(design: Design, out_dir: str | Path | None = None, *, angles: int | None = None,
          with_3d: bool = True, progress: Progress | None = None, force: bool = False,
          cad_process: bool = True) -> BuildResult:
    """Run the whole pipeline for ``design`` and write its folder.

    Parameters
    ----------
    out_dir : path, optional
        Target folder (default ``outputs/<design name>``). A folder hdgear made (or an empty
        one) is replaced as a whole on success; one holding anything else is refused unless
        ``force`` (see :mod:`hdgear.outdir`).
    angles : int, optional
        Wave-generator angles over one mesh period (default ``design.check.angles``).
    with_3d : bool
        Also run the manifold3d check (2D always runs).
    force : bool
        Write into a folder that holds files hdgear did not write, replacing only hdgear's.
    cad_process : bool
        Build the solids and write their files in a child process (:mod:`hdgear.cad.worker`),
        started right after the solve so that it overlaps the check and the figures, and where
        an interrupt ends OCC's long calls at once. False runs that stage here, after the check
        (for a debugger or a profiler; Ctrl-C then waits for each OCC call to return).

    Raises
    ------
    DesignError
        The output folder is refused (before any work starts).
    OutputError
        The output folder cannot be written (checked before the solve) or a write failed.
    """
    progress = progress or Progress(silent=True)
    out_dir = Path(out_dir) if out_dir is not None else default_output_dir(design)
    plan = plan_output(out_dir, force=force)
    t_all = time.perf_counter()
    try:
        result = _run_stages(design, plan.tmp, angles, with_3d, progress, cad_process)
        progress.start("move into place")
        plan.commit(design.name, __version__)
        progress.done(str(out_dir))
    except BaseException:
        plan.discard()
        raise
    files = {name: out_dir / p.relative_to(plan.tmp) for name, p in result.files.items()}
    files[MANIFEST] = out_dir / MANIFEST
    times = dict(progress.times)
    times["total"] = time.perf_counter() - t_all
    return BuildResult(design=design, out_dir=out_dir, files=files, check=result.check, times=times,
                       kept=list(plan.foreign), parts_check=result.parts_check)


def draft_design(design: Design) -> Design:
    """``design`` with the draft profile's settings (the resolved design.toml of a draft build holds them,
    so it rebuilds the same draft)."""
    ex = design.export
    return design.with_changes(check={"angles": min(design.check.angles, DRAFT_ANGLES)},
                               export={"figures": [], "stl_linear": max(ex.stl_linear, DRAFT_STL_LINEAR),
                                       "stl_angular_deg": max(ex.stl_angular_deg, DRAFT_STL_ANGULAR_DEG)})


def _run_stages(design: Design, tmp: Path, angles, with_3d, progress: Progress,
                cad_process: bool = True) -> BuildResult:
    from .solution import solve

    progress.start("solve conjugate tooth")
    sol = solve(design)
    progress.done(f"{sum(b.s.size for b in sol.domain.branches)} envelope roots")
    with contextlib.ExitStack() as stack:
        if cad_process:                     # the solids are made while this process checks and draws;
            from .cad.worker import CadJob  # the child imports OCP while this one solves the relief
            cad = stack.enter_context(CadJob(None, tmp))
        # the bore, in the order the check meets it: refused with its code (exit 3) before the relief
        # and before the solids process is sent the solution
        from .analysis.interference2d import check_circular_spline
        check_circular_spline(sol)
        _relief_before_solids(sol, progress)
        if cad_process:
            cad.send(sol, check_angles=_parts_angles(design, angles, with_3d))
        return _after_solve(design, sol, tmp, angles, with_3d, progress, cad if cad_process else None)


def _parts_angles(design: Design, angles, with_3d) -> int | None:
    """The angles at which the solids process intersects the parts themselves: the check's (None: no 3D)."""
    if not with_3d:
        return None
    return int(design.check.angles if angles is None else angles)


def _relief_before_solids(sol, progress: Progress) -> None:
    """A cup's coning relief, solved once here before the solids process starts.

    The relieved flexspline's surfaces and the sections of the check both need it (about 13 s on the
    default design): solved here it travels to the solids process in ``sol.cache`` with the pickled
    solution, and the check finds it there too, instead of both processes solving it side by side on
    two cores (measured: README, Solids).
    """
    from .analysis.relief import relief_of
    if sol.design.flexspline.type != "cup" or sol.design.coning != "relief":
        return
    progress.start("coning relief")
    relief = relief_of(sol)
    progress.done(f"{len(relief.sections)} sections, {max(s.depth for s in relief.sections) * 1e3:.1f} µm deepest")


def _after_solve(design: Design, sol, tmp: Path, angles, with_3d, progress: Progress, cad) -> BuildResult:
    from .analysis.check import run_check
    from .report.figures import FIGURES, NEEDS_3D, write_figures
    figures: list[Path] = []
    early = None
    def alongside() -> str:
        """The solids process's own stage, for the notes of the stages that run beside it."""
        return "" if cad is None else f"; solids alongside: {cad.status()}"

    if design.export.figures:
        def early(partial):
            # the 2D check is done and the 3D workers run on: the figures that need only the 2D result
            # are drawn now instead of after the wait (both stages' times add up over their two parts)
            progress.done(("2D done; figures while the 3D check runs" if with_3d else "2D done") + alongside())
            progress.start("figures")
            figures.extend(write_figures(sol, partial, tmp, only=[s for s in FIGURES if s not in NEEDS_3D]))
            progress.done(f"{len(figures)} files" + alongside())
            progress.start("mesh analysis and check")
    progress.start("mesh analysis and check")
    check = run_check(sol, angles=angles, with_3d=with_3d, progress=progress, while_3d=early)
    progress.done(("interference" if check.interference else "no interference") + alongside())
    if design.export.figures:
        progress.start("figures")
        figures += write_figures(sol, check, tmp, only=NEEDS_3D)
        progress.done(f"{len(figures)} files" + alongside())

    from .mesh.formats import write_mesh_formats
    progress.start("solids and files")
    if cad is not None:
        files = cad.result(progress)
    else:
        from .cad.export import export_all
        files = dict(export_all(sol, tmp, progress=progress,
                                check_angles=_parts_angles(design, angles, with_3d)))
    parts = json.loads(files["cad_report.json"].read_text(encoding="utf-8")).get("parts_check")
    where = placements(sol)
    # 3MF and GLB from the three parts' STLs (flexspline_deformed.stl has its own assembly_deformed.3mf)
    stl = {key[:-len(".stl")]: path for key, path in files.items() if key.endswith(".stl") and key[:-len(".stl")] in where}
    files.update(write_mesh_formats(stl, where, tmp))
    verdict = "" if parts is None else "; the parts in 3D: " + ("INTERFERENCE" if parts["interference"] else "clear")
    progress.done(f"{len(files)} files{verdict}")
    for p in figures:
        files[p.name] = p

    design_copy = tmp / "design.toml"
    atomic_text(design_copy, design.to_toml(resolved=True))
    files["design.toml"] = design_copy

    inspection, files["drawing_data.csv"] = _inspection(sol, tmp / "drawing_data.csv")

    from .report.report import write_report
    progress.start("report")
    for p in write_report(sol, check, tmp, files=dict(files), figures=figures, inspection=inspection):
        files[p.name] = p
    progress.done()
    return BuildResult(design=design, out_dir=tmp, files=files, check=check, parts_check=parts)


def _inspection(sol, path: Path):
    """The inspection dimensions and ``drawing_data.csv``; where the pin rule cannot be met on this
    profile, the file says so and why (a build never fails on a measuring aid)."""
    from .analysis.inspection import inspection_data, write_drawing_data
    from .errors import SolverError
    from .progress import logger
    try:
        data = inspection_data(sol)
    except SolverError as err:
        logger.warning("inspection dimensions not defined: %s", err)
        text = ("gear,quantity,symbol,value,unit\n"
                f'both,inspection dimensions,,"not defined: {str(err).replace(chr(34), chr(39))}",\n')
        return None, atomic_text(path, text)
    return data, write_drawing_data(path, data)

