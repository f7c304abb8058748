"""The report's output folder: the instructor's alone (0700, files 0600), since it holds every grade.

An existing folder that anyone else can enter, or that another user owns, is refused unless the caller
says so (``--allow-shared-out``): a student who can read it reads the class's grades. Files are written
never through a link and end up 0600 whatever they were before.
"""

from __future__ import annotations

import os
import stat
from pathlib import Path
from urllib.parse import quote

__all__ = ["SharedFolder", "href", "make_private", "open_private", "private_folder"]


class SharedFolder(ValueError):
    """The output folder is readable by others or not the caller's; the message names it and the way out."""


def private_folder(path, *, option: str, allow_shared: bool = False) -> Path:
    """Make ``path`` (mode 0700, parents too) or check an existing one is the caller's alone; return it.

    Parameters
    ----------
    path : path
        The folder.
    option : str
        How the user named it, for the messages (``--out``).
    allow_shared : bool
        Write into an existing folder that others may read, or that another user owns.

    Raises
    ------
    SharedFolder
        If the folder exists, is shared and ``allow_shared`` is false, or is not a folder.
    """
    path = Path(path)
    try:
        info = os.stat(path)
    except FileNotFoundError:
        old = os.umask(0o077)
        try:
            path.mkdir(mode=0o700, parents=True)
        finally:
            os.umask(old)
        return path
    if not stat.S_ISDIR(info.st_mode):
        raise SharedFolder(f"{option}: {path} exists and is not a folder")
    mode = stat.S_IMODE(info.st_mode)
    if not allow_shared and (mode & 0o077 or info.st_uid != os.geteuid()):
        whose = "" if info.st_uid == os.geteuid() else f", owned by uid {info.st_uid}"
        raise SharedFolder(
            f"{option}: {path} is mode {mode:04o}{whose}: others could read the class's grades in it. "
            f"Make it private (chmod 700 {path}), give a new folder, or pass --allow-shared-out"
        )
    return path


def make_private(folder) -> int:
    """Make every folder under ``folder`` that is ours mode 0700 and every regular file 0600; return how many.

    For outputs written by code that keeps the umask's modes (``lecture12 grade``'s reports): the top
    folder is already private (:func:`private_folder`), so nobody else can reach them meanwhile. Links are
    not followed (``os.fwalk`` with descriptors); entries of another owner are left alone.
    """
    changed, me = 0, os.geteuid()
    for _, folders, files, fd in os.fwalk(folder, follow_symlinks=False):
        for name, mode in [(name, 0o700) for name in folders] + [(name, 0o600) for name in files]:
            info = os.stat(name, dir_fd=fd, follow_symlinks=False)
            kind_ok = stat.S_ISDIR(info.st_mode) if mode == 0o700 else stat.S_ISREG(info.st_mode)
            if kind_ok and info.st_uid == me and stat.S_IMODE(info.st_mode) != mode:
                os.chmod(name, mode, dir_fd=fd)
                changed += 1
    return changed


def open_private(path, **text):
    """Open ``path`` for writing (truncated), mode 0600, never through a link; ``text`` as for ``open``."""

    def opener(name, flags):
        fd = os.open(name, flags | os.O_NOFOLLOW | os.O_CLOEXEC, 0o600)
        os.fchmod(fd, 0o600)
        return fd

    return open(path, "w", opener=opener, **text)


def href(path: Path, base: Path) -> str:
    """Return the address of ``path`` relative to the page in ``base``: ``./`` then each part URL-quoted.

    So no student's folder name (``javascript:alert(1)``, ``//host``, ``?x``) is read as a scheme, a host or
    a query.
    """
    parts = Path(os.path.relpath(path, base)).parts
    return "./" + "/".join(quote(part, safe="") for part in parts)
