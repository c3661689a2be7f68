"""Every command's outputs: checked before any work starts, written all together or not at all.

``check_outputs`` refuses, in one line, an output path that cannot be written (its parent
is a file, it names an existing folder, its folder is not writable) or that names one of
the command's inputs (the scene, its pattern, the texture it names, the image or points a
pattern is made from).  It runs before any simulation, so a bad path costs nothing.

``Outputs`` stages every file in a hidden folder inside its target folder (same
filesystem, so the final move is a rename) and moves them all into place only when the
command finished: an error or Ctrl-C part way leaves every previous output as it was,
and no new one.
"""

from __future__ import annotations

import contextlib
import os
import shutil
import tempfile
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path

from paperpbd.core.files import place
from paperpbd.errors import PaperpbdError


class OutputError(PaperpbdError):
    """An output path that cannot or must not be written."""


@dataclass(frozen=True)
class Out:
    """One output: ``path`` given by option ``option``; ``folder`` for a folder of files
    (``--screenshots``)."""

    option: str
    path: Path | None
    folder: bool = False


def _nearest_existing(path: Path) -> Path:
    p = path
    while not p.exists() and p != p.parent:
        p = p.parent
    return p


def _writable_folder(folder: Path) -> str | None:
    """None when a file can be created in ``folder`` (which exists), else why not.

    Permission bits say nothing to root, and a read-only filesystem says nothing to
    them, so the test is the real thing: create a temporary file there and remove it.
    """
    try:
        fd, probe = tempfile.mkstemp(prefix=".paperpbd-probe-", dir=folder)
    except OSError as exc:
        return exc.strerror or type(exc).__name__
    os.close(fd)
    os.unlink(probe)
    return None


def _same(a: Path, b: Path) -> bool:
    if a.resolve() == b.resolve():
        return True
    try:
        return a.exists() and b.exists() and os.path.samefile(a, b)
    except OSError:
        return False


def check_outputs(outputs: Iterable[Out], inputs: Iterable[tuple[str, Path | None]]) -> None:
    """Raise OutputError (one line naming the option and path) for the first output that
    cannot or must not be written.

    Args:
        outputs: the command's outputs; those with ``path`` None are not asked for.
        inputs: (what, path) of every file the command reads ("the scene's texture", ...).
    """
    ins = [(what, Path(p)) for what, p in inputs if p is not None]
    seen: list[tuple[str, Path]] = []
    for out in outputs:
        if out.path is None:
            continue
        path = Path(out.path)
        where = f"{out.option} {path}"
        for what, p in ins:
            if _same(path, p):
                raise OutputError(f"{where}: refusing to overwrite an input file ({what})")
        for option, p in seen:
            if _same(path, p):
                raise OutputError(f"{where}: the same file as {option}; give each output "
                                  "its own name")
        seen.append((out.option, path))
        if out.folder:
            if path.exists() and not path.is_dir():
                raise OutputError(f"{where}: is a file, not a folder")
        elif path.is_dir():
            raise OutputError(f"{where}: is an existing folder; give a file name")
        folder = path if out.folder else path.parent
        existing = _nearest_existing(folder)
        if not existing.is_dir():
            raise OutputError(f"{where}: {existing} is a file, so it cannot hold a folder")
        why = _writable_folder(existing)
        if why is not None:
            raise OutputError(f"{where}: cannot write in {existing} ({why})")


class Outputs:
    """Stage a command's output files; move them into place together on success.

    Use as a context manager: ``with Outputs() as outs: write(outs.path(final))``.  On
    leaving without an exception every staged file is renamed onto its target; on an
    exception (Ctrl-C included) every staged file is deleted and the targets keep
    their old contents.  Writers get a path with the target's own file name (inside a
    hidden staging folder next to it), so formats picked by extension and files that
    name each other (an OBJ and its MTL) come out right.
    """

    def __init__(self):
        self._stages: dict[Path, Path] = {}  # target folder -> staging folder
        self._files: list[tuple[Path, Path]] = []  # (staged, final)
        self._folders: list[tuple[Path, Path]] = []  # (staged folder, final folder)
        self._made: list[Path] = []  # folders made for staging, removed again on discard

    def _stage(self, folder: Path) -> Path:
        folder = folder.resolve()
        if folder not in self._stages:
            missing = [p for p in (folder, *folder.parents) if not p.exists()]
            folder.mkdir(parents=True, exist_ok=True)
            self._made.extend(missing)  # deepest first
            self._stages[folder] = Path(tempfile.mkdtemp(prefix=".paperpbd-staged-",
                                                         dir=folder))
        return self._stages[folder]

    def path(self, final: str | Path) -> Path:
        """Where to write the file that will become ``final``."""
        final = Path(final)
        staged = self._stage(final.parent) / final.name
        self._files.append((staged, final))
        return staged

    def folder(self, final: str | Path) -> Path:
        """A staging folder whose files will be moved into the folder ``final``."""
        final = Path(final)
        staged = self._stage(final.parent) / final.name
        staged.mkdir(exist_ok=True)
        self._folders.append((staged, final))
        return staged

    def commit(self) -> list[Path]:
        """Move every staged file into place (a rename each); returns the paths written."""
        written = []
        for staged, final in self._files:
            if staged.exists():  # an output that turned out empty (a GIF of no frames)
                written.append(place(staged, final))
        for staged, final in self._folders:
            final.mkdir(parents=True, exist_ok=True)
            for f in sorted(staged.iterdir()):
                written.append(place(f, final / f.name))
        self.discard()
        return written

    def discard(self) -> None:
        """Delete everything staged."""
        for stage in self._stages.values():
            shutil.rmtree(stage, ignore_errors=True)
        for folder in self._made:
            with contextlib.suppress(OSError):  # not empty: a committed output lives there
                folder.rmdir()
        self._made.clear()
        self._stages.clear()
        self._files.clear()
        self._folders.clear()

    def __enter__(self) -> Outputs:
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        if exc_type is None:
            self.commit()
        else:
            self.discard()
