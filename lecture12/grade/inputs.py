"""Finding the submissions: one folder per student, or nbgrader's ``submitted/<student>/<assignment>/``.

Every name below SUBMISSIONS is a student's (or was chosen by one): the layout is decided by the
instructor's own names and by where the notebooks lie, never by a student folder's name alone, and a
link below SUBMISSIONS (a student folder, an assignment folder, a notebook) is refused, never followed.
"""

from __future__ import annotations

import os
import stat
from dataclasses import dataclass, field
from pathlib import Path

__all__ = [
    "LAYOUTS",
    "NBGRADER_COURSE",
    "NBGRADER_FOLDER",
    "GradeError",
    "Submissions",
    "find_submissions",
    "students_folder",
]

#: how SUBMISSIONS is laid out: ``auto`` decides from the tree (see :func:`students_folder`)
LAYOUTS = ("auto", "folders", "nbgrader")
#: the folder of an nbgrader course that holds ``<student>/<assignment>/`` trees
NBGRADER_FOLDER = "submitted"
#: the other folders an nbgrader course holds (its ``CourseDirectory`` defaults, and the exchange's)
NBGRADER_COURSE = frozenset({"source", "release", "autograded", "feedback", "downloaded", "exchange"})


class GradeError(ValueError):
    """The grading run cannot start (a missing SUBMISSIONS folder, an unusable OUTDIR)."""


@dataclass
class Submissions:
    """What was found: ``students[name][notebook file name] = path``, and a message per skipped path."""

    root: Path
    students: dict[str, dict[str, Path]] = field(default_factory=dict)
    problems: list[str] = field(default_factory=list)


def _entries(folder: Path) -> list[tuple[Path, os.stat_result]]:
    """Return the entries of ``folder`` with their ``lstat`` (links not followed), sorted, not hidden."""
    found = []
    for entry in sorted(folder.iterdir()):
        if entry.name.startswith("."):
            continue
        try:
            found.append((entry, entry.lstat()))
        except OSError:
            continue  # gone since the listing
    return found


def _holds_notebooks(folder: Path, names: set[str]) -> bool:
    """Tell whether ``folder`` holds one of the course's notebooks itself (a regular file, not a link)."""
    try:
        return any(stat.S_ISREG(info.st_mode) and entry.name in names for entry, info in _entries(folder))
    except OSError:
        return False


def students_folder(root, course_names, *, layout: str = "auto") -> Path:
    """Return the folder whose subfolders are the students.

    Parameters
    ----------
    root : path
        SUBMISSIONS as the instructor gave it.
    course_names : iterable of str
        The course's notebook file names.
    layout : {'auto', 'folders', 'nbgrader'}
        ``folders``: ``root`` itself. ``nbgrader``: ``root`` if it is named ``submitted``, else
        ``root/submitted``. ``auto``: nbgrader's when ``root`` is named ``submitted``, or when
        ``root/submitted`` is a folder (not a link) that holds no course notebook itself and every other
        folder of ``root`` is one of nbgrader's own (:data:`NBGRADER_COURSE`), so ``root`` is an nbgrader
        course; otherwise ``root``. A student named ``submitted`` among others stays a student, wherever
        any of them put their notebooks.

    Raises
    ------
    GradeError
        If ``root`` is not a folder, ``layout`` is unknown, or ``nbgrader`` finds no ``submitted`` folder.
    """
    root = Path(root)
    if layout not in LAYOUTS:
        raise GradeError(f"--layout must be one of {', '.join(LAYOUTS)}, got {layout!r}")
    if not root.is_dir():
        raise GradeError(f"SUBMISSIONS {str(root)!r} is not a folder (expected one subfolder per student)")
    root = root.resolve()
    inner = root / NBGRADER_FOLDER
    inner_is_folder = inner.is_dir() and not inner.is_symlink()
    if layout == "folders" or root.name == NBGRADER_FOLDER:
        return root
    if layout == "nbgrader":
        if not inner_is_folder:
            raise GradeError(
                f"SUBMISSIONS {str(root)!r}: --layout nbgrader expects a folder {NBGRADER_FOLDER!r} in it"
            )
        return inner
    others = {entry.name for entry, info in _entries(root) if not stat.S_ISREG(info.st_mode)}
    others.discard(NBGRADER_FOLDER)
    if inner_is_folder and others <= NBGRADER_COURSE and not _holds_notebooks(inner, set(course_names)):
        return inner
    return root


def find_submissions(root, course_names, *, layout: str = "auto") -> Submissions:
    """Every student's chapter notebooks under ``root``.

    Parameters
    ----------
    root : path
        A folder with one subfolder per student holding chapter notebooks under their course names
        (``03_pid.ipynb``), directly or one folder down, or an nbgrader course's ``submitted`` folder
        (``<student>/<assignment>/``), or the course folder that holds it.
    course_names : iterable of str
        The course's notebook file names.
    layout : {'auto', 'folders', 'nbgrader'}
        See :func:`students_folder`.

    Raises
    ------
    GradeError
        If ``root`` is not a folder (or see :func:`students_folder`).
    """
    names = set(course_names)
    root = students_folder(root, names, layout=layout)
    found = Submissions(root)
    for entry, info in _entries(root):
        if stat.S_ISLNK(info.st_mode):
            found.problems.append(f"{entry}: a symbolic link, refused (not followed); not a student folder")
            continue
        if not stat.S_ISDIR(info.st_mode):
            found.problems.append(f"{entry}: not a student folder (skipped)")
            continue
        found.students[entry.name] = _student_notebooks(entry, names, found.problems)
    if not found.students:
        found.problems.append(f"{root}: no student folders")
    return found


def _student_notebooks(folder: Path, names: set[str], problems: list[str]) -> dict[str, Path]:
    """One student's course notebooks, in ``folder`` or one folder down; a link anywhere is refused."""
    candidates: list[Path] = []
    try:
        entries = _entries(folder)
    except OSError as error:
        problems.append(f"{folder}: cannot be read ({error.strerror}); every exercise missing")
        return {}
    below = []
    for entry, info in entries:
        if stat.S_ISLNK(info.st_mode):
            problems.append(f"{entry}: a symbolic link, refused (not followed)")
            if entry.name in names:  # its chapter says so too (the reader refuses it)
                candidates.append(entry)
        elif stat.S_ISDIR(info.st_mode):
            below.append(entry)
        elif entry.suffix == ".ipynb":
            candidates.append(entry)
    for sub in below:
        try:
            inner = _entries(sub)
        except OSError:
            continue
        for entry, info in inner:
            if entry.suffix != ".ipynb":
                continue
            if stat.S_ISLNK(info.st_mode):
                problems.append(f"{entry}: a symbolic link, refused (not followed)")
            candidates.append(entry)
    notebooks: dict[str, Path] = {}
    for path in candidates:
        if path.name not in names:
            problems.append(
                f"{path}: not a course notebook, skipped (expected one of {', '.join(sorted(names))})"
            )
        elif path.name in notebooks:
            problems.append(f"{path}: a second copy of {path.name} (graded {notebooks[path.name]})")
        else:
            notebooks[path.name] = path
    if not notebooks:
        problems.append(f"{folder}: empty student folder (no course notebooks); every exercise missing")
    return notebooks
