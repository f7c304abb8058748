"""Write nbgrader's cell metadata (schema version 3) on every exercise of the course notebooks.

Each exercise's solution cell becomes ``solution: true`` with its own ``grade_id`` (the function it
defines), and its check cell ``grade: true, locked: true`` with ``points``, so that an nbgrader course
can use ``notebooks/`` as its source unchanged. The cells are found through the chapter model
(``lecture12.chapter``: tags or existing metadata), never by position, so the script can be rerun after any
edit of the prose; it is idempotent.

Usage: ``python tools/nbgrader_metadata.py [--check] [NOTEBOOK_DIR]``. ``--check`` changes nothing and
exits 1 if a notebook is out of sync.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import nbformat

from lecture12.chapter import NBGRADER_SCHEMA, Role, course_notebooks, read_chapter

#: points of each exercise's check cell
POINTS = 1


def expected_metadata(chapter) -> dict[int, dict]:
    """Cell index -> the nbgrader metadata that cell must carry."""
    wanted = {}
    for exercise in chapter.exercises:
        for cell in exercise.solution_cells:
            wanted[cell.index] = {
                "grade": False,
                "grade_id": cell.grade_id,
                "locked": False,
                "schema_version": NBGRADER_SCHEMA,
                "solution": True,
                "task": False,
            }
        points = exercise.points if exercise.points is not None else POINTS
        points = int(points) if float(points).is_integer() else float(points)
        wanted[exercise.check_cell.index] = {
            "grade": True,
            "grade_id": exercise.check_cell.grade_id,
            "locked": True,
            "points": points,
            "schema_version": NBGRADER_SCHEMA,
            "solution": False,
            "task": False,
        }
    return wanted


def synced(path: Path) -> str:
    """The notebook's text with the metadata in place (and no nbgrader metadata on any other cell)."""
    chapter = read_chapter(path)
    notebook = nbformat.read(path, as_version=4)
    wanted = expected_metadata(chapter)
    for index, cell in enumerate(notebook.cells):
        if index in wanted:
            cell.metadata["nbgrader"] = wanted[index]
        elif cell.metadata.get("nbgrader") and chapter.cells[index].role not in (Role.SOLUTION, Role.CHECK):
            del cell.metadata["nbgrader"]
    return nbformat.writes(notebook) + "\n"


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("notebooks", nargs="?", help="the chapter notebooks (default: the course's)")
    parser.add_argument("--check", action="store_true", help="exit 1 if a notebook is out of sync")
    args = parser.parse_args(argv)
    stale = []
    for path in course_notebooks(args.notebooks).values():
        text = synced(path)
        if path.read_text(encoding="utf-8") != text:
            stale.append(path)
            if not args.check:
                path.write_text(text, encoding="utf-8")
    verb = "out of sync" if args.check else "updated"
    for path in stale:
        print(f"{path}: nbgrader metadata {verb}")
    return 1 if (args.check and stale) else 0


if __name__ == "__main__":
    sys.exit(main())
