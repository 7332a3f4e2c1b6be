"""Atomic file writes: every output goes to a hidden temporary beside its target first.

A failed or interrupted write leaves no partial file and keeps whatever was there.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Callable

from .errors import OutputError

__all__ = ["atomic_write", "atomic_text", "write_user_file"]


def atomic_write(path: Path, write: Callable[[Path], None]) -> Path:
    """Write through ``write(tmp)`` to a hidden temporary beside ``path``, then move it into place.

    Raises :class:`OutputError` when writing fails or produces an empty file.
    """
    path = Path(path)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.part")
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        write(tmp)
        if not tmp.is_file() or tmp.stat().st_size == 0:
            raise OutputError(f"writing {path.name} produced no data{_space_note(path.parent)}")
        os.replace(tmp, path)
    except OutputError as err:
        raise OutputError(f"{err}{_space_note(path.parent) if 'free' not in str(err) else ''}") from err
    except OSError as err:
        raise OutputError(f"cannot write {path.name}: {err.strerror or err}{_space_note(path.parent)}") from err
    finally:
        try:
            tmp.unlink(missing_ok=True)
        except OSError:
            pass
    return path


def _space_note(folder: Path) -> str:
    """'; no space left on the device (N kB free)' when the folder's file system is (nearly) full."""
    import shutil
    try:
        free = shutil.disk_usage(folder).free
    except OSError:
        return ""
    return f"; no space left on the device ({free // 1024} kB free)" if free < 16 * 1024 * 1024 else ""


def atomic_text(path: Path, text: str) -> Path:
    """Write UTF-8 text atomically."""
    return atomic_write(path, lambda tmp: tmp.write_text(text, encoding="utf-8"))


def write_user_file(path: Path, text: str, check: Callable[[Path], None] | None = None) -> Path:
    """Write a file the user asked for and will edit (``hdgear init``'s design and study files).

    The text goes to a hidden temporary beside ``path`` (``tempfile.mkstemp``), gets the permissions the
    umask gives a new file (mkstemp makes it 0600), is checked with ``check(tmp)`` (what is written must
    load back; it raises to refuse), and only then replaces ``path``. Raises :class:`OutputError` when it
    cannot be written; the temporary never stays behind.
    """
    import tempfile

    path = Path(path)
    tmp = None
    try:
        fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", dir=path.parent if str(path.parent) else ".")
        with os.fdopen(fd, "w", encoding="utf-8") as fh:
            fh.write(text)
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)
        if check is not None:
            check(Path(tmp))
        os.replace(tmp, path)
    except OSError as err:
        raise OutputError(f"cannot write {path}: {err.strerror or err}") from err
    finally:
        if tmp is not None and os.path.exists(tmp):
            os.unlink(tmp)
    return path
