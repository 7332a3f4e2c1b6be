"""The main job: design file → checked, manufacturable files (``hdgear build``).

validate → solve → analyse and check interference → solids and files →
figures → report → resolved design copy. Everything is written into a hidden
temporary folder beside the target and moved into place only when complete, so
a failed, refused or interrupted build leaves the output folder as it was.
"""

from __future__ import annotations

import os
import shutil
import time
from dataclasses import dataclass, field
from pathlib import Path

from .design import Design
from .errors import OutputError
from .fileio import atomic_text
from .progress import Progress

__all__ = ["BuildResult", "build", "default_output_dir"]


@dataclass
class BuildResult:
    design: Design
    out_dir: Path
    files: dict[str, Path]
    check: object                       # hdgear.analysis.check.CheckResult
    times: dict[str, float] = field(default_factory=dict)

    @property
    def interference(self) -> bool:
        return bool(self.check.interference)

    @property
    def exit_code(self) -> int:
        return 1 if self.interference else 0


def default_output_dir(design: Design, root: str | Path = "outputs") -> Path:
    return Path(root) / design.name


def build(design: Design, out_dir: str | Path | None = None, *, angles: int | None = None,
          with_3d: bool = True, progress: Progress | None = None) -> BuildResult:
    """Run the whole pipeline for ``design`` and write its folder.

    Parameters
    ----------
    out_dir : path, optional
        Target folder (default ``outputs/<design name>``); replaced as a whole on success.
    angles : int, optional
        Wave-generator angles over one mesh period (default ``design.check.angles``).
    with_3d : bool
        Also run the manifold3d check (2D always runs).
    """
    progress = progress or Progress(silent=True)
    out_dir = Path(out_dir) if out_dir is not None else default_output_dir(design)
    parent = out_dir.resolve().parent
    try:
        parent.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise OutputError(f"cannot create {parent}: {err}") from err
    tmp = parent / f".{out_dir.name}.partial-{os.getpid()}"
    if tmp.exists():
        shutil.rmtree(tmp)
    t_all = time.perf_counter()
    try:
        tmp.mkdir()
        result = _run_stages(design, tmp, angles, with_3d, progress)
        progress.start("move into place")
        _swap_into_place(tmp, out_dir)
        progress.done(str(out_dir))
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    files = {name: out_dir / p.relative_to(tmp) for name, p in result.files.items()}
    times = dict(progress.times)
    times["total"] = time.perf_counter() - t_all
    return BuildResult(design=design, out_dir=out_dir, files=files, check=result.check, times=times)


def _run_stages(design: Design, tmp: Path, angles, with_3d, progress: Progress) -> BuildResult:
    from .solution import solve

    progress.start("solve conjugate tooth")
    sol = solve(design)
    progress.done(f"{sum(b.s.size for b in sol.domain.branches)} envelope roots")

    from .analysis.check import run_check
    progress.start("mesh analysis and check")
    check = run_check(sol, angles=angles, with_3d=with_3d, progress=progress)
    progress.done("interference" if check.interference else "no interference")

    from .cad.export import export_all
    progress.start("solids and files")
    files = dict(export_all(sol, tmp, progress=progress))
    progress.done(f"{len(files)} files")

    from .report.figures import write_figures
    progress.start("figures")
    figures = list(write_figures(sol, check, tmp))
    progress.done(f"{len(figures)} files")
    for p in figures:
        files[p.name] = p

    design_copy = tmp / "design.toml"
    atomic_text(design_copy, design.to_toml(resolved=True))
    files["design.toml"] = design_copy

    from .report.report import write_report
    progress.start("report")
    for p in write_report(sol, check, tmp, files=dict(files), figures=figures):
        files[p.name] = p
    progress.done()
    return BuildResult(design=design, out_dir=tmp, files=files, check=check)


def _swap_into_place(tmp: Path, out_dir: Path) -> None:
    old = None
    try:
        if out_dir.exists():
            old = out_dir.with_name(f".{out_dir.name}.old-{os.getpid()}")
            os.replace(out_dir, old)
        os.replace(tmp, out_dir)
    except OSError as err:
        if old is not None and not out_dir.exists():
            os.replace(old, out_dir)          # put the previous folder back
        raise OutputError(f"cannot move the build into {out_dir}: {err}") from err
    if old is not None:
        shutil.rmtree(old, ignore_errors=True)
