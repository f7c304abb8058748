"""One model of a chapter notebook: its cells read once, each with a role.

The student edition, the slides, the grader and the notebook tests all read a chapter through
:func:`read_chapter`; none of them looks at markers, tags or nbgrader metadata again.

A cell's role comes from one set of rules, in this order:

1. nbgrader's cell metadata (``metadata.nbgrader``, schema version 3), where present: ``solution: true``
   is a :attr:`Role.SOLUTION`, otherwise ``grade: true`` is a :attr:`Role.CHECK` (an autograded test).
   ``locked`` alone gives no role (a read-only cell).
2. The cell's tags: ``solution``, ``check``, ``demo``, ``quiz``, ``instructor`` (at most one of them). A tag
   and nbgrader metadata that both give a role must agree, so a notebook reads the same with and without
   the metadata. ``exercise`` marks an exercise's prompt, a lesson cell.
3. ``slideshow.slide_type == "notes"``: speaker notes (:attr:`Role.NOTES`).
4. The first code cell that only imports: :attr:`Role.SETUP`.
5. Everything else is a :attr:`Role.LESSON`.

A solution region runs from a ``### BEGIN SOLUTION`` line to a ``### END SOLUTION`` line (any number of
``#``, markers included), and only solution cells may hold one. Like nbgrader, any other line that
mentions ``BEGIN SOLUTION`` or ``END SOLUTION`` is refused, so the course and nbgrader agree on what is
hidden.
"""

from lecture12.chapter._model import INSTRUCTOR_ONLY, TAG_ROLES, Cell, Chapter, Exercise, Role
from lecture12.chapter._read import (
    NBGRADER_SCHEMA,
    SLIDE_TYPES,
    STUDENT_EDITION,
    course_notebooks,
    notebook_dir,
    read_chapter,
    read_chapter_tolerant,
    student_edition_dir,
)
from lecture12.chapter._source import (
    BEGIN,
    END,
    MARKER,
    ChapterError,
    Region,
    enclosing_function,
    replace_regions,
    solution_regions,
)

__all__ = [
    "BEGIN",
    "END",
    "INSTRUCTOR_ONLY",
    "MARKER",
    "NBGRADER_SCHEMA",
    "SLIDE_TYPES",
    "STUDENT_EDITION",
    "TAG_ROLES",
    "Cell",
    "Chapter",
    "ChapterError",
    "Exercise",
    "Region",
    "Role",
    "course_notebooks",
    "enclosing_function",
    "notebook_dir",
    "read_chapter",
    "read_chapter_tolerant",
    "replace_regions",
    "solution_regions",
    "student_edition_dir",
]
