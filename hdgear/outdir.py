"""The output folder belongs to the user: hdgear replaces only what it wrote itself.

A build writes everything into a hidden temporary folder beside the target
(``.hdgear-tmp-<pid>-<token>``), then moves it into place. What it leaves in the
target is listed, with a SHA-256 of each file, in the manifest
:data:`MANIFEST`; that is how a later build recognises the folder as one
hdgear made. The rules, all applied before any work starts:

* The target must not be the current folder or one of its ancestors (``-o .``),
  a file, or a symbolic link: refused (exit 2).
* A target that does not exist, is empty, or holds exactly the files its manifest
  lists with their hashes unchanged is **replaced as a whole**: the new folder is
  renamed into place in one step, and the old one removed after.
* A target holding anything else (a file hdgear did not write, a file of its own
  that was edited since, a folder it did not make) is **refused** (exit 2, naming
  the folder and the first such entry) unless ``force`` is given. With ``force``
  the build is **merged in**: each file hdgear writes replaces its namesake
  (one atomic rename each), files of an earlier build that this one no longer
  writes are removed only while their hash is unchanged, and everything else is
  left alone.
* Writing is proven before the solve: the temporary folder is created in the
  target's parent (for a merge, inside the target, so that every rename stays on
  one file system); any failure is an :class:`~hdgear.errors.OutputError` (exit 5).
* Temporary folders of builds whose process no longer runs (killed outright) are
  removed by the next build into the same parent.
"""

from __future__ import annotations

import hashlib
import json
import os
import secrets
import shutil
from dataclasses import dataclass, field
from pathlib import Path

from .errors import DesignError, OutputError

__all__ = ["MANIFEST", "OutputPlan", "plan_output", "read_manifest", "foreign_entries"]

#: The manifest hdgear writes into every output folder it makes.
MANIFEST = ".hdgear-manifest.json"
_TMP_PREFIX = ".hdgear-tmp-"
_OLD_PREFIX = ".hdgear-old-"
_MARK = ".hdgear-partial"             # inside a temporary folder: marks it as hdgear's


def sha256(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def read_manifest(folder: Path) -> dict[str, str] | None:
    """``{relative path: sha256}`` from ``folder``'s manifest, or None when it has no valid one."""
    try:
        data = json.loads((folder / MANIFEST).read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    files = data.get("files") if isinstance(data, dict) and "hdgear" in data else None
    if not isinstance(files, dict) or not all(isinstance(k, str) and isinstance(v, str)
                                              for k, v in files.items()):
        return None
    return files


def _entries(folder: Path) -> list[str]:
    """Every file and folder below ``folder`` as a relative POSIX path, sorted, folders before their contents."""
    out = []
    for root, dirs, files in os.walk(folder):
        dirs.sort()
        rel = Path(root).relative_to(folder)
        for d in dirs:
            out.append((rel / d).as_posix())
        for f in sorted(files):
            out.append((rel / f).as_posix())
    return sorted(out)


def foreign_entries(folder: Path) -> list[str]:
    """Entries of ``folder`` that hdgear did not write (or that changed since): relative paths.

    Every entry of a folder without a valid manifest is foreign; a folder is hdgear's when every
    file in it is.
    """
    manifest = read_manifest(folder)
    entries = [e for e in _entries(folder) if e != MANIFEST]
    if manifest is None:
        return entries
    foreign_files = []
    dirs_with_foreign: set[str] = set()
    for e in entries:
        p = folder / e
        if p.is_dir() and not p.is_symlink():
            continue
        ok = e in manifest and p.is_file() and not p.is_symlink() and sha256(p) == manifest[e]
        if not ok:
            foreign_files.append(e)
            parts = e.split("/")
            dirs_with_foreign.update("/".join(parts[:k]) for k in range(1, len(parts)))
    listed_dirs = {"/".join(k.split("/")[:n]) for k in manifest for n in range(1, len(k.split("/")))}
    foreign_dirs = [e for e in entries if (folder / e).is_dir() and not (folder / e).is_symlink()
                    and (e in dirs_with_foreign or e not in listed_dirs)]
    return sorted(set(foreign_files) | set(foreign_dirs))


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def clean_stale(parent: Path) -> list[Path]:
    """Remove hdgear's temporary folders in ``parent`` left by processes that no longer run."""
    removed = []
    try:
        names = os.listdir(parent)
    except OSError:
        return removed
    for name in names:
        for prefix in (_TMP_PREFIX, _OLD_PREFIX):
            if not name.startswith(prefix):
                continue
            try:
                pid = int(name[len(prefix):].split("-", 1)[0])
            except ValueError:
                continue
            path = parent / name
            hdgear_made = (path / _MARK).is_file() or read_manifest(path) is not None
            if pid != os.getpid() and not _pid_alive(pid) and hdgear_made and not path.is_symlink():
                shutil.rmtree(path, ignore_errors=True)
                removed.append(path)
    return removed


@dataclass
class OutputPlan:
    """Where a build goes and how it lands; made by :func:`plan_output`.

    Attributes
    ----------
    target : Path
        The output folder (absolute).
    tmp : Path
        The hidden temporary folder the build writes into (created by :func:`plan_output`).
    merge : bool
        True when the target holds foreign entries and ``force`` was given: files are moved in
        one by one and foreign entries stay; False: the folder is replaced as a whole.
    foreign : list of str
        The foreign entries found (left alone by a merge).
    """

    target: Path
    tmp: Path
    merge: bool = False
    foreign: list[str] = field(default_factory=list)

    def discard(self) -> None:
        """Remove the temporary folder (a failed, refused or interrupted build)."""
        shutil.rmtree(self.tmp, ignore_errors=True)

    def commit(self, design_name: str, version: str) -> None:
        """Write the manifest of what is in the temporary folder and move it into the target."""
        (self.tmp / _MARK).unlink(missing_ok=True)
        files = {e: sha256(self.tmp / e) for e in _entries(self.tmp) if (self.tmp / e).is_file()}
        manifest = {"hdgear": version, "design": design_name,
                    "note": "written by hdgear build: the files below are hdgear's and a later build "
                            "replaces them; anything else in this folder is left alone",
                    "files": files}
        try:
            (self.tmp / MANIFEST).write_text(json.dumps(manifest, indent=1) + "\n", encoding="utf-8")
        except OSError as err:
            raise OutputError(f"cannot write {self.tmp / MANIFEST}: {err}") from err
        if self.merge:
            self._merge(files)
        else:
            self._swap()

    def _swap(self) -> None:
        target = self.target
        old = None
        try:
            if target.exists():
                old = target.with_name(f"{_OLD_PREFIX}{os.getpid()}-{secrets.token_hex(4)}")
                os.replace(target, old)
            os.replace(self.tmp, target)
        except OSError as err:
            if old is not None and not target.exists():
                os.replace(old, target)          # put the previous folder back
            raise OutputError(f"cannot move the build into {target}: {err}") from err
        if old is not None:
            shutil.rmtree(old, ignore_errors=True)

    def _merge(self, files: dict[str, str]) -> None:
        target = self.target
        previous = read_manifest(target) or {}
        try:
            for rel in files:
                dest = target / rel
                dest.parent.mkdir(parents=True, exist_ok=True)
                os.replace(self.tmp / rel, dest)
            for rel, digest in previous.items():       # stale files of an earlier build, unchanged
                p = target / rel
                if rel not in files and p.is_file() and not p.is_symlink() and sha256(p) == digest:
                    p.unlink()
            os.replace(self.tmp / MANIFEST, target / MANIFEST)
        except OSError as err:
            raise OutputError(f"cannot move the build into {target}: {err}") from err
        finally:
            self.discard()


#: what a refused build target is told to give instead
BUILD_TARGET_HINT = "a build replaces its folder as a whole, so give a folder of its own (e.g. -o outputs/NAME)"


def check_target(target: str | Path, hint: str) -> Path:
    """``target`` as an absolute path, refused when it is the current folder or contains it (``hint``
    says what to give instead), a symbolic link, or an existing non-folder (exit 2), or when its name
    is too long to write (exit 5)."""
    given = str(target)
    path = Path(os.path.abspath(os.path.expanduser(given)))
    cwd = Path(os.path.abspath(os.getcwd()))
    if path == cwd or path in cwd.parents:
        raise DesignError("--output", given, f"is the current folder or contains it; {hint}")
    if path.is_symlink():
        raise DesignError("--output", given, "is a symbolic link; give the folder it points to")
    if path.exists() and not path.is_dir():
        raise DesignError("--output", given, "exists and is not a folder")
    if len(path.name.encode("utf-8", "surrogateescape")) > 200:
        raise OutputError(f"cannot write {given}: the folder name is longer than 200 bytes")
    return path


def plan_output(target: str | Path, force: bool = False) -> OutputPlan:
    """Check that ``target`` may receive a build and create the temporary folder for it.

    Raises
    ------
    DesignError
        (exit 2) The target is the current folder or contains it, is a file or a symbolic link,
        or holds entries hdgear did not write and ``force`` is not given.
    OutputError
        (exit 5) The target's parent cannot be created, or the temporary folder or a probe file
        cannot be written.
    """
    given = str(target)
    target = check_target(given, BUILD_TARGET_HINT)
    foreign: list[str] = []
    if target.is_dir():
        clean_stale(target)                 # a merge killed outright leaves its folder inside
        try:
            foreign = foreign_entries(target)
        except OSError as err:
            raise OutputError(f"cannot read {target}: {err}") from err
        if foreign and not force:
            raise DesignError("--output", given,
                              f"holds files hdgear did not write (first: {foreign[0]!r}; {len(foreign)} in all); "
                              "give an empty or hdgear-made folder, or --force to write hdgear's files "
                              "beside them (they are left alone)")
    parent = target.parent
    try:
        parent.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise OutputError(f"cannot create {parent}: {err.strerror or err}") from err
    merge = bool(foreign)
    # a replacement is built beside the target (one rename swaps it in); a merge inside it, so that
    # every file's rename stays on the target's own file system
    home = target if merge else parent
    clean_stale(parent)
    tmp = home / f"{_TMP_PREFIX}{os.getpid()}-{secrets.token_hex(4)}"
    try:
        tmp.mkdir()
        (tmp / _MARK).write_text(target.name + "\n", encoding="utf-8")
    except OSError as err:
        shutil.rmtree(tmp, ignore_errors=True)
        raise OutputError(f"cannot write in {home}: {err.strerror or err}") from err
    return OutputPlan(target=target, tmp=tmp, merge=merge, foreign=foreign)
