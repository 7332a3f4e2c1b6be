"""Progress for long runs: a live line with a bar on a terminal, plain log lines elsewhere.

The library reports through a callable ``progress(stage, done, total)`` (the
signature the CAD and analysis stages take) and through the named logger
``hdgear``; this module turns those into what a person sees.
"""

from __future__ import annotations

import logging
import sys
import time

__all__ = ["Progress", "logger"]

logger = logging.getLogger("hdgear")
logger.addHandler(logging.NullHandler())


class Progress:
    """Stage-by-stage reporting.

    Parameters
    ----------
    stream : text stream (default stderr)
    live : bool or None
        Redraw one line with a progress bar; None means "if ``stream`` is a terminal".
    quiet : bool
        Plain log lines, one per finished stage, even on a terminal (no live bar).
    silent : bool
        Nothing at all (library use).
    verbose : bool
        Also show detail lines and per-unit progress.
    """

    def __init__(self, stream=None, live: bool | None = None, quiet: bool = False, verbose: bool = False,
                 silent: bool = False):
        self.stream = stream or sys.stderr
        tty = hasattr(self.stream, "isatty") and self.stream.isatty()
        self.live = (tty if live is None else live) and not quiet
        self.quiet = silent
        self.verbose = verbose
        self.times: dict[str, float] = {}
        self._stage: str | None = None
        self._t0 = 0.0
        self._last_draw = 0.0

    # ------------------------------------------------------------------ stages
    def start(self, stage: str) -> None:
        self._finish_line()
        self._stage, self._t0 = stage, time.perf_counter()
        if self.live and not self.quiet:
            self._write(f"\r\x1b[2K  … {stage}")
        logger.debug("start %s", stage)

    def done(self, note: str = "") -> float:
        dt = time.perf_counter() - self._t0
        stage = self._stage or "?"
        self.times[stage] = self.times.get(stage, 0.0) + dt
        if not self.quiet:
            text = f"  ✓ {stage:<28} {dt:7.2f} s" + (f"   {note}" if note else "")
            if self.live:
                self._write("\r\x1b[2K" + text + "\n")
            else:
                self._write(f"[hdgear] {stage}: done in {dt:.2f} s" + (f" ({note})" if note else "") + "\n")
        logger.info("%s done in %.2f s %s", stage, dt, note)
        self._stage = None
        return dt

    def __call__(self, stage: str, done: int, total: int) -> None:
        """The callback the library stages call as each unit of work finishes."""
        if self.quiet:
            return
        if self.live:
            now = time.perf_counter()
            if now - self._last_draw < 0.05 and done < total:
                return
            self._last_draw = now
            width = 24
            fill = int(width * done / max(total, 1))
            head = self._stage or stage
            self._write(f"\r\x1b[2K  … {head:<28} [{'#' * fill}{'.' * (width - fill)}] "
                        f"{done}/{total} {stage}")
        elif self.verbose:
            self._write(f"[hdgear]   {stage}: {done}/{total}\n")

    def detail(self, text: str) -> None:
        if self.verbose and not self.quiet:
            self._finish_line()
            self._write(f"    {text}\n")
        logger.debug(text)

    # ---------------------------------------------------------------- internals
    def _finish_line(self) -> None:
        if self.live and self._stage is not None and not self.quiet:
            self._write("\r\x1b[2K")

    def _write(self, text: str) -> None:
        try:
            self.stream.write(text)
            self.stream.flush()
        except (OSError, ValueError):
            pass
