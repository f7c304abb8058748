"""Reading a collected tree the way the collection wrote it: relative to folder descriptors, so a path longer
than PATH_MAX (a chain of long folder names) can be checked too. Nothing here is a test.
"""

from __future__ import annotations

import os
import re
import stat
from pathlib import Path

_FOLDER = os.O_RDONLY | os.O_DIRECTORY | os.O_NOFOLLOW

#: what must never reach a terminal: C0 controls but the newline, DEL, C1, line separators, bidi overrides
TERMINAL_UNSAFE = re.compile("[\x00-\x09\x0b-\x1f\x7f-\x9f\u2028\u2029\u202a-\u202e\u2066-\u2069]")


def entries(root: Path) -> list[tuple[bytes, int, int]]:
    """Every entry under ``root`` as ``(relative path as bytes, st_mode, st_uid)``, by descriptors."""
    found = []
    stack = [(os.open(root, _FOLDER), b"", sorted(os.listdir(root), reverse=True))]
    try:
        while stack:
            fd, prefix, names = stack[-1]
            if not names:
                os.close(fd)
                stack.pop()
                continue
            name = names.pop()
            info = os.stat(name, dir_fd=fd, follow_symlinks=False)
            relative = prefix + os.fsencode(name)
            found.append((relative, info.st_mode, info.st_uid))
            if stat.S_ISDIR(info.st_mode):
                below = os.open(name, _FOLDER, dir_fd=fd)
                stack.append((below, relative + b"/", sorted(os.listdir(below), reverse=True)))
    finally:
        for fd, _, _ in stack:
            os.close(fd)
    return found


def read(root: Path, relative: str) -> bytes:
    """The bytes of ``root/relative``, opened one name at a time."""
    *folders, name = relative.split("/")
    fd = os.open(root, _FOLDER)
    try:
        for folder in folders:
            below = os.open(folder, _FOLDER, dir_fd=fd)
            os.close(fd)
            fd = below
        handle = os.open(name, os.O_RDONLY | os.O_NOFOLLOW, dir_fd=fd)
        with os.fdopen(handle, "rb") as file:
            return file.read()
    finally:
        os.close(fd)


__all__ = ["TERMINAL_UNSAFE", "entries", "read"]
