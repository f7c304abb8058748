"""The chapter model's types: roles, cells, exercises, the chapter."""

from __future__ import annotations

import enum
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import nbformat

from lecture12.chapter._source import Region, enclosing_function, replace_regions, used_names


class Role(enum.Enum):
    """What a cell is for, in the student edition, the slides and the grader."""

    LESSON = "lesson"
    SETUP = "setup"
    DEMO = "demo"
    SOLUTION = "solution"
    CHECK = "check"
    QUIZ = "quiz"
    NOTES = "notes"
    INSTRUCTOR = "instructor"


#: tag -> role; a cell carries at most one of these tags
TAG_ROLES = {
    "solution": Role.SOLUTION,
    "check": Role.CHECK,
    "demo": Role.DEMO,
    "quiz": Role.QUIZ,
    "instructor": Role.INSTRUCTOR,
}
#: roles that only the instructor sees: the student edition drops these cells
INSTRUCTOR_ONLY = frozenset({Role.NOTES, Role.INSTRUCTOR})


@dataclass(frozen=True)
class Cell:
    """One cell of a chapter, with its role and what the role needs.

    Attributes
    ----------
    index : int
        Position in ``Chapter.notebook.cells``.
    kind : str
        ``'code'``, ``'markdown'`` or ``'raw'``.
    source : str
        The cell's source.
    role : Role
        What the cell is for (see the module docstring for the rules).
    tags : frozenset of str
        ``metadata.tags``.
    slide_type : str
        ``metadata.slideshow.slide_type``, ``'-'`` when absent.
    regions : tuple of Region
        The solution regions (only a solution cell has any).
    functions : tuple of str
        The top-level functions a solution cell defines, in order.
    checker : str or None
        The checker a check cell calls, e.g. ``'check_pid_loop'``.
    checker_args : tuple of str
        The names the check cell passes to its checker.
    grade_id : str or None
        nbgrader's ``grade_id``, or one derived from the functions or the checker for a solution or
        check cell without nbgrader metadata.
    points : float or None
        nbgrader's ``points`` of a check cell.
    locked : bool
        nbgrader's ``locked``.
    """

    index: int
    kind: str
    source: str
    role: Role
    tags: frozenset = frozenset()
    slide_type: str = "-"
    regions: tuple[Region, ...] = ()
    functions: tuple[str, ...] = ()
    checker: str | None = None
    checker_args: tuple[str, ...] = ()
    grade_id: str | None = None
    points: float | None = None
    locked: bool = False

    @property
    def lines(self) -> list[str]:
        """The source's lines, as the region indices count them."""
        return self.source.splitlines()

    @property
    def instructor_only(self) -> bool:
        """Whether the student edition drops this cell (speaker notes, instructor-only text)."""
        return self.role in INSTRUCTOR_ONLY

    @property
    def names_used(self) -> frozenset[str]:
        """The names a code cell reads, e.g. the exercise function a check cell passes on."""
        return used_names(self.source) if self.kind == "code" else frozenset()

    def enclosing_function(self, region: Region) -> str | None:
        """Return the innermost function whose body holds ``region``, or None."""
        return enclosing_function(self.lines, region.start)

    def replace_regions(self, stub: Callable[[Region, str], str]) -> str:
        """Return the source with each region (markers included) replaced by ``stub(region, indent)``."""
        return replace_regions(self.source, self.regions, stub)


@dataclass(frozen=True)
class Exercise:
    """One graded exercise: a check cell and the solution cells that define what it checks."""

    grade_id: str
    checker: str
    functions: tuple[str, ...]
    solution_cells: tuple[Cell, ...]
    check_cell: Cell
    points: float | None


@dataclass(frozen=True)
class Chapter:
    """A chapter notebook read once.

    Attributes
    ----------
    number : int or None
        The chapter number from the ``NN_slug.ipynb`` file name (None if the name has none).
    slug : str
        The rest of the file name, ``'pid'`` for ``03_pid.ipynb``.
    path : Path or None
        Where the notebook was read from.
    title : str
        The first ``# `` heading of a markdown cell.
    cells : tuple of Cell
        Every cell, in notebook order (``cells[i].index == i``).
    notebook : nbformat.NotebookNode
        The notebook as read; consumers that change it work on a copy.
    """

    number: int | None
    slug: str
    path: Path | None
    title: str
    cells: tuple[Cell, ...]
    notebook: nbformat.NotebookNode

    @property
    def name(self) -> str:
        """The file name, for messages."""
        return self.path.name if self.path else f"{self.slug}.ipynb"

    @property
    def setup(self) -> Cell | None:
        """The one import cell."""
        return next(iter(self.cells_with(Role.SETUP)), None)

    @property
    def exercises(self) -> tuple[Exercise, ...]:
        """The exercises, one per check cell, in notebook order."""
        solutions = self.cells_with(Role.SOLUTION)
        exercises = []
        for check in self.cells_with(Role.CHECK):
            wanted = set(check.checker_args)
            cells = tuple(cell for cell in solutions if wanted & set(cell.functions))
            defined = {name for cell in cells for name in cell.functions}
            functions = tuple(name for name in check.checker_args if name in defined)
            exercises.append(Exercise(check.grade_id, check.checker, functions, cells, check, check.points))
        return tuple(exercises)

    def cells_with(self, *roles: Role) -> tuple[Cell, ...]:
        """Return the cells with any of these roles, in notebook order."""
        return tuple(cell for cell in self.cells if cell.role in roles)
