"""Finding the submissions: one folder per student, or nbgrader's ``submitted/<student>/<assignment>/``."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

__all__ = ["GradeError", "Submissions", "find_submissions"]


class GradeError(ValueError):
    """The grading run cannot start (a missing SUBMISSIONS folder, an unusable OUTDIR)."""


@dataclass
class Submissions:
    """What was found: ``students[name][notebook file name] = path``, and a message per skipped path."""

    root: Path
    students: dict[str, dict[str, Path]] = field(default_factory=dict)
    problems: list[str] = field(default_factory=list)


def find_submissions(root, course_names) -> Submissions:
    """Every student's chapter notebooks under ``root``.

    Parameters
    ----------
    root : path
        A folder with one subfolder per student holding chapter notebooks under their course names
        (``03_pid.ipynb``), or an nbgrader course's ``submitted`` folder (``<student>/<assignment>/``), or
        the course folder that holds it.
    course_names : iterable of str
        The course's notebook file names.

    Raises
    ------
    GradeError
        If ``root`` is not a folder.
    """
    root = Path(root)
    if not root.is_dir():
        raise GradeError(f"SUBMISSIONS {str(root)!r} is not a folder (expected one subfolder per student)")
    if (root / "submitted").is_dir():
        root = root / "submitted"
    names = set(course_names)
    found = Submissions(root)
    for entry in sorted(root.iterdir()):
        if entry.name.startswith("."):
            continue
        if not entry.is_dir():
            found.problems.append(f"{entry}: not a student folder (skipped)")
            continue
        notebooks: dict[str, Path] = {}
        candidates = sorted(entry.glob("*.ipynb")) + sorted(entry.glob("*/*.ipynb"))
        for path in candidates:
            if ".ipynb_checkpoints" in path.parts:
                continue
            if path.name not in names:
                found.problems.append(
                    f"{path}: not a course notebook, skipped (expected one of {', '.join(sorted(names))})"
                )
            elif path.name in notebooks:
                found.problems.append(f"{path}: a second copy of {path.name} (graded {notebooks[path.name]})")
            else:
                notebooks[path.name] = path
        if not notebooks:
            found.problems.append(
                f"{entry}: empty student folder (no course notebooks); every exercise missing"
            )
        found.students[entry.name] = notebooks
    if not found.students:
        found.problems.append(f"{root}: no student folders")
    return found
