"""Gradebook exports for learning-management systems: Canvas's gradebook import and Moodle's CSV import.

Each chapter notebook is one assignment (grade item); its score is the sum of its exercises' scores in
``grades.csv``, and its points possible the sum of their maximum scores. Gradescope's per-student
``results.json`` files are already written by ``lecture12 grade`` (:mod:`lecture12.grade.report`).

- Canvas (Grades > Import): the header ``Student, ID, SIS User ID, SIS Login ID, Section`` and one column
  per assignment, then a ``Points Possible`` row whose first five cells are empty, then one row per student.
  Canvas matches a row to a student by ID, SIS User ID or SIS Login ID; the hub knows only the login name,
  so it fills both SIS columns with it and leaves ID and Section empty.
- Moodle (Grade administration > Import > CSV file): a header row, then one row per student. On import the
  ``username`` column is mapped to "Identify user by: username", and each chapter column to its grade item.

Every text cell goes through :func:`lecture12.untrusted.csv_cell`: a name a spreadsheet would run
(``=HYPERLINK(...)``, ``+cmd``, ``@x``, a leading tab) is written with a ``'`` before it, so that student's
row does not match on import (their trick costs them only) and nothing runs. Files are 0600.
"""

from __future__ import annotations

import csv
from pathlib import Path

from lecture12.report._out import open_private
from lecture12.untrusted import csv_cell

__all__ = ["CANVAS_FIXED", "canvas_csv", "moodle_csv"]

#: the columns Canvas's gradebook import reads before the assignments
CANVAS_FIXED = ("Student", "ID", "SIS User ID", "SIS Login ID", "Section")


def _table(data):
    scores = data.chapter_scores()
    notebooks = list(scores)
    possible = [max(top for _, top in scores[nb].values()) for nb in notebooks]
    return scores, notebooks, possible


def _number(value: float) -> str:
    return csv_cell(float(value))


def _items(notebooks) -> list[str]:
    return [csv_cell(f"lecture12 {nb.removesuffix('.ipynb')}") for nb in notebooks]


def canvas_csv(data, path) -> Path:
    """Write the class's chapter scores in Canvas's gradebook-import layout to ``path``; return it."""
    scores, notebooks, possible = _table(data)
    path = Path(path)
    with open_private(path, newline="", encoding="utf-8") as handle:
        writer = csv.writer(handle)
        writer.writerow([*CANVAS_FIXED, *_items(notebooks)])
        writer.writerow(["Points Possible", "", "", "", "", *map(_number, possible)])
        for student in data.students:
            row = [_number(scores[nb].get(student, (0.0, 0.0))[0]) for nb in notebooks]
            name = csv_cell(student)
            writer.writerow([name, "", name, name, "", *row])
    return path


def moodle_csv(data, path) -> Path:
    """Write the class's chapter scores in a layout Moodle's CSV grade import maps: ``username`` + items."""
    scores, notebooks, _ = _table(data)
    path = Path(path)
    with open_private(path, newline="", encoding="utf-8") as handle:
        writer = csv.writer(handle)
        writer.writerow(["username", *_items(notebooks)])
        for student in data.students:
            row = [_number(scores[nb].get(student, (0.0, 0.0))[0]) for nb in notebooks]
            writer.writerow([csv_cell(student), *row])
    return path
