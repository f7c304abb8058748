"""What must not be in a student's reach: the lines of the reference solutions, and the quiz answer key.

A *reference solution line* is a line inside a ``### BEGIN SOLUTION`` region of an instructor notebook that
says something: not blank, not only a comment or a bracket, at least ``MIN_LENGTH`` characters once
stripped, and not also a line of the student edition (a line the student is shown is not a secret).
"""

from __future__ import annotations

import re
from pathlib import Path

from lecture12.chapter import course_notebooks, read_chapter

ROOT = Path(__file__).resolve().parents[1]
NOTEBOOKS = ROOT / "notebooks"
MIN_LENGTH = 12
_TRIVIAL = re.compile(r"^(#.*|[\[\](){}:,\s]*|return \w+|pass|else:)$")


def solution_lines(notebooks: Path = NOTEBOOKS) -> dict[str, str]:
    """``{line: "<notebook>: <function>"}`` for every reference-solution line of the instructor notebooks."""
    from lecture12 import editions

    found = {}
    for path in course_notebooks(notebooks).values():
        chapter = read_chapter(path)
        import nbformat

        shown = {
            line.strip()
            for cell in editions.student_notebook(nbformat.read(path, as_version=4), name=path.name).cells
            for line in "".join(cell.source).splitlines()
        }
        for cell in chapter.cells:
            lines = cell.source.splitlines()
            for region in cell.regions:
                for line in lines[region.start + 1 : region.end]:
                    text = line.strip()
                    if len(text) >= MIN_LENGTH and not _TRIVIAL.match(text) and text not in shown:
                        found.setdefault(text, f"{path.name}, cell {cell.index}")
    return found
