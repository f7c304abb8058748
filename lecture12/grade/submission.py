"""Reading one submitted notebook, as the trusted side does: bounded, never through a link.

A submission is the student's file: its size, its cells, its JSON and every cell's source are theirs. The
trusted grader reads it into the chapter model (:func:`lecture12.chapter.read_chapter_tolerant`) with caps
checked before anything is parsed (bytes from ``fstat`` of the opened file, then the number of cells), in
one pass that drops each malformed cell, and under a budget of CPU seconds for the whole reading. A link
anywhere below SUBMISSIONS (the notebook, the student's folder, an assignment folder) is refused: the
file is opened with ``O_NOFOLLOW`` and the path the kernel opened must be the path that was found.
"""

from __future__ import annotations

import errno
import json
import os
import stat
import time
from pathlib import Path

__all__ = ["MAX_BYTES", "MAX_CELL_CHARS", "MAX_CELLS", "READ_SECONDS", "SubmissionError", "read_submission"]

#: bytes of one submitted notebook at most (the course's own are under 1 MB)
MAX_BYTES = 20 << 20
#: cells of one submitted notebook at most (the course's own have under 100)
MAX_CELLS = 2_000
#: characters of one cell's source at most; a longer cell is dropped as malformed
MAX_CELL_CHARS = 200_000
#: CPU seconds the trusted side may spend reading one submitted notebook
READ_SECONDS = 5.0


class SubmissionError(ValueError):
    """A submitted notebook cannot be read: a link, too large, not a notebook, or too slow to read."""


def read_submission(path, *, max_bytes=MAX_BYTES, max_cells=MAX_CELLS, seconds=READ_SECONDS):
    """Read a submitted notebook into a :class:`lecture12.chapter.Chapter`; malformed cells are dropped.

    Parameters
    ----------
    path : path
        The notebook, as :func:`lecture12.grade.inputs.find_submissions` found it (below a resolved
        SUBMISSIONS, so any link on the way makes the opened path differ).
    max_bytes, max_cells : int
        The caps, checked before the JSON and the cells are parsed.
    seconds : float
        CPU seconds for the whole reading; past them the notebook is refused.

    Raises
    ------
    SubmissionError
        If the file is a link or lies behind one, is not a regular file, passes a cap, is not a notebook,
        or its reading passes ``seconds``.
    """
    from lecture12.chapter import read_chapter_tolerant

    path = Path(path)
    start = time.thread_time()

    def progress() -> None:
        if time.thread_time() - start > seconds:
            raise SubmissionError(
                f"reading it took more than {seconds:g} CPU seconds (too many or too large cells)"
            )

    data = _load(path, max_bytes)
    cells = data.get("cells") if isinstance(data, dict) else None
    if not isinstance(cells, list):
        raise SubmissionError("not a notebook (no list of cells)")
    if len(cells) > max_cells:
        raise SubmissionError(f"{len(cells)} cells, more than the {max_cells} a notebook may have")
    progress()
    notebook = _notebook(data, cells)
    progress()
    chapter, _dropped = read_chapter_tolerant(notebook, name=path.name, progress=progress)
    return chapter


def _load(path: Path, max_bytes: int):
    """Return the file's JSON: opened without following a link, its size checked before it is read."""
    try:
        fd = os.open(path, os.O_RDONLY | os.O_NOFOLLOW | os.O_NONBLOCK | os.O_CLOEXEC)
    except OSError as error:
        if error.errno == errno.ELOOP:  # the notebook itself is a link
            raise SubmissionError("a symbolic link; refused (not followed)") from None
        raise SubmissionError(f"cannot be opened ({error.strerror})") from None
    with os.fdopen(fd, "rb") as handle:
        info = os.fstat(fd)
        if not stat.S_ISREG(info.st_mode):
            raise SubmissionError("not a regular file; refused")
        if _opened_path(fd) not in (None, os.path.abspath(path)):
            raise SubmissionError("lies behind a symbolic link (a folder on its way is one); refused")
        if info.st_size > max_bytes:
            raise SubmissionError(f"{info.st_size} bytes, more than the {max_bytes} a notebook may have")
        raw = handle.read(max_bytes + 1)
    if len(raw) > max_bytes:
        raise SubmissionError(f"more than the {max_bytes} bytes a notebook may have")
    try:
        return json.loads(raw)
    except (ValueError, RecursionError) as error:  # not UTF-8, not JSON, or nested past the parser
        raise SubmissionError(f"not a notebook (not JSON: {type(error).__name__})") from None


def _opened_path(fd: int) -> str | None:
    """Return the path the kernel opened for ``fd`` (None where ``/proc`` cannot tell)."""
    try:
        return os.readlink(f"/proc/self/fd/{fd}")
    except OSError:
        return None


def _notebook(data: dict, cells: list):
    """Return the notebook as nbformat 4 nodes; cells too long to parse are replaced by empty raw cells.

    A replaced cell keeps its place (so the others keep their numbers) and holds no role: the exercise
    it answered finds no solution there.
    """
    import nbformat

    if data.get("nbformat") != 4:
        raise SubmissionError(f"nbformat {data.get('nbformat')!r}; the grader reads version 4 notebooks")
    metadata = data.get("metadata")
    kept = []
    for cell in cells:
        source = cell.get("source", "") if isinstance(cell, dict) else ""
        size = (
            len(source)
            if isinstance(source, str)
            else sum(len(part) for part in source if isinstance(part, str))
        )
        if size > MAX_CELL_CHARS:
            cell = {"cell_type": "raw", "source": "", "metadata": {}}
        kept.append(cell)
    return nbformat.from_dict(
        {
            "nbformat": 4,
            "nbformat_minor": data.get("nbformat_minor", 5),
            "metadata": metadata if isinstance(metadata, dict) else {},
            "cells": kept,
        }
    )
