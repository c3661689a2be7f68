"""Files written whole or not at all."""

from __future__ import annotations

import errno
import os
import shutil
import stat
import tempfile
from pathlib import Path


def place(staged: Path, final: Path) -> Path:
    """Move the finished file ``staged`` to ``final``; returns ``final``.

    A regular file (or none) is replaced by a rename, whole.  A symbolic link is
    followed: its target gets the file and the link stays.  Anything else that exists
    there (a device such as /dev/stdout or /dev/full, a named pipe) is written to, as
    ``open`` would, and its errors are raised (no space left, a closed pipe): renaming
    onto it would have replaced the device node itself.
    """
    try:
        mode = os.stat(final).st_mode  # through links
    except FileNotFoundError:
        mode = None
    if mode is not None and not stat.S_ISREG(mode):
        try:
            with open(staged, "rb") as src, open(final, "wb") as dst:
                shutil.copyfileobj(src, dst)
        except OSError as exc:
            raise OSError(exc.errno, exc.strerror, str(final)) from None
        finally:
            os.unlink(staged)
        return Path(final)
    target = Path(os.path.realpath(final)) if os.path.islink(final) else Path(final)
    try:
        os.replace(staged, target)
    except OSError as exc:
        if exc.errno != errno.EXDEV:  # a link's target on another filesystem: copy there
            raise
        fd, tmp = tempfile.mkstemp(prefix=f".{target.stem}.", suffix=target.suffix,
                                   dir=target.parent)
        os.close(fd)
        try:
            shutil.copyfile(staged, tmp)
            os.chmod(tmp, stat.S_IMODE(os.stat(staged).st_mode))
            os.replace(tmp, target)
        except BaseException:
            if os.path.exists(tmp):
                os.unlink(tmp)
            raise
        os.unlink(staged)
    return Path(final)


def atomic_write(path: str | Path, write) -> Path:
    """Call ``write(tmp_path)`` then rename the temporary file onto ``path``.

    The temporary file sits in the destination folder with the same extension (so
    writers that pick the format from the extension still work); an interrupted
    write leaves the old file, or none.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.stem}.", suffix=path.suffix, dir=path.parent)
    os.close(fd)
    try:
        write(Path(tmp))
        # mkstemp makes the file private (0600); give it the mode a plain open() would
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)
        place(Path(tmp), path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise
    return path
