"""Finding a course's chapter notebooks and reading one into a :class:`~lecture12.chapter.Chapter`."""

from __future__ import annotations

import dataclasses
import re
from pathlib import Path

import nbformat

from lecture12.chapter._model import TAG_ROLES, Cell, Chapter, Role
from lecture12.chapter._source import (
    ChapterError,
    checker_call,
    defined_functions,
    imports_only,
    solution_regions,
)

SLIDE_TYPES = ("slide", "subslide", "fragment", "skip", "notes", "-")
NBGRADER_SCHEMA = 3
_NOTEBOOK_NAME = re.compile(r"^(?P<number>\d{1,3})_(?P<slug>[\w\-]+)\.ipynb$")


#: where a wheel ships the student edition (built from the chapter notebooks by ``setup.py``)
STUDENT_EDITION = "student_edition"


def notebook_dir() -> Path:
    """Return the folder of the instructor's chapter notebooks: the repository checkout's ``notebooks/``.

    The instructor notebooks (with their solutions) are never installed with the package: a wheel (``pip
    install .``, the hub's venv, the Docker image, Binder) carries only the student edition
    (:func:`student_edition_dir`). The folder returned may therefore not exist; :func:`course_notebooks`
    then says where it looked and how to point at the notebooks (``--notebooks DIR``).
    """
    return Path(__file__).resolve().parents[2] / "notebooks"


def student_edition_dir() -> Path | None:
    """Return the student edition that a wheel ships (``lecture12/student_edition/``), or None.

    None in a checkout or an editable install, which read the instructor notebooks (:func:`notebook_dir`).
    """
    packaged = Path(__file__).resolve().parents[1] / STUDENT_EDITION
    return packaged if packaged.is_dir() else None


def course_notebooks(directory=None) -> dict[int, Path]:
    """Find the chapter notebooks of a folder, ``{chapter number: path}``, by their ``NN_slug.ipynb`` names.

    Parameters
    ----------
    directory : path, optional
        The folder; default :func:`notebook_dir` (the instructor notebooks of a checkout). A
        ``NN_index.ipynb`` landing page is not a chapter when another notebook has the same number.

    Raises
    ------
    ValueError
        If the folder is missing, holds no chapter notebook, or two notebooks claim one chapter.
    """
    folder = Path(directory) if directory is not None else notebook_dir()
    if directory is None and not folder.is_dir():
        raise ValueError(
            f"notebook_dir: the instructor notebooks are not installed with the package (students get only "
            f"the student edition); expected them in a checkout of the repository at {str(folder)!r}: run "
            "from a clone, or pass the folder (--notebooks DIR)"
        )
    if not folder.is_dir():
        raise ValueError(f"notebook_dir: expected a folder of chapter notebooks, got {str(folder)!r}")
    found: dict[int, list[Path]] = {}
    for path in sorted(folder.glob("*.ipynb")):
        match = _NOTEBOOK_NAME.match(path.name)
        if match:
            found.setdefault(int(match["number"]), []).append(path)
    if not found:
        raise ValueError(f"notebook_dir: no chapter notebooks (NN_slug.ipynb) in {str(folder)!r}")
    chapters = {}
    for number, paths in found.items():
        if len(paths) > 1:
            paths = [p for p in paths if not p.stem.endswith("_index")]
        if len(paths) != 1:
            names = ", ".join(p.name for p in found[number])
            raise ValueError(f"notebook_dir: chapter {number} has more than one notebook: {names}")
        chapters[number] = paths[0]
    return dict(sorted(chapters.items()))


# --- reading one notebook -------------------------------------------------------------------------


def read_chapter(source, *, name: str | None = None) -> Chapter:
    """Read a chapter notebook into a :class:`Chapter`.

    Parameters
    ----------
    source : path or nbformat.NotebookNode
        The notebook file, or a notebook already read (nbformat version 4), kept as it is.
    name : str, optional
        The file name to use in messages and for the chapter number, for a notebook passed as a node.

    Raises
    ------
    ChapterError
        If the file is not a notebook, or a cell is malformed: an unclosed or nested solution region, a
        marker outside a solution cell, a check cell without a ``checks.check_<name>(...)`` call, an
        unknown slide type, conflicting roles or invalid nbgrader metadata.
    """
    path = None
    if isinstance(source, nbformat.NotebookNode):
        notebook = source
    elif isinstance(source, str | Path):
        path = Path(source)
        try:
            notebook = nbformat.read(path, as_version=4)
        except (OSError, ValueError) as error:  # nbformat's NotJSONError is a ValueError
            raise ChapterError(f"cannot read the notebook: {error}", notebook=str(path)) from None
    else:
        raise TypeError(f"source: expected a notebook path or an nbformat NotebookNode, got {source!r}")
    file_name = name or (path.name if path else None)
    match = _NOTEBOOK_NAME.match(file_name or "")
    number = int(match["number"]) if match else None
    slug = match["slug"] if match else Path(file_name or "notebook").stem
    where = file_name or "notebook"
    cells: list[Cell] = []
    setup_found = False
    for index, raw in enumerate(notebook.cells):
        cell = _read_cell(raw, index, where, setup_allowed=not setup_found)
        setup_found = setup_found or cell.role is Role.SETUP
        cells.append(cell)
    _check_grade_ids(cells, where)
    title = _title(cells, notebook, Path(file_name).stem if file_name else slug)
    return Chapter(number, slug, path, title, tuple(cells), notebook)


def read_chapter_tolerant(notebook, *, name: str, progress=None) -> tuple[Chapter, list[ChapterError]]:
    """Read a notebook someone else wrote: the cells that read, and why each other cell did not.

    One pass over the cells: a malformed cell (anything :func:`read_chapter` would refuse it for, or a
    cell the model cannot read at all, such as a ``metadata`` that is not a mapping) is dropped with its
    reason, and so is a cell whose ``grade_id`` an earlier cell already has. The chapter holds the kept
    cells, numbered anew (``cells[i].index == i``, and ``chapter.notebook`` holds just those cells); a
    problem's ``cell`` is the cell's index in ``notebook``.

    Parameters
    ----------
    notebook : nbformat.NotebookNode
        The notebook (nbformat version 4); it is not changed.
    name : str
        The file name, for messages and the chapter number.
    progress : callable, optional
        Called after each cell; it may raise to stop the reading (a caller's time budget).

    Returns
    -------
    chapter : Chapter
    problems : list of ChapterError
        One per dropped cell, in notebook order.
    """
    kept: list[Cell] = []
    raws, problems, grade_ids = [], [], {}
    setup_found = False
    for index, raw in enumerate(notebook.cells):
        try:
            cell = _read_cell(raw, index, name, setup_allowed=not setup_found)
        except ChapterError as error:
            problems.append(error)
        except Exception as error:  # noqa: BLE001 - any cell the model cannot read is dropped, with why
            problems.append(
                ChapterError(f"unreadable cell ({type(error).__name__})", notebook=name, cell=index)
            )
        else:
            if cell.grade_id is not None and cell.grade_id in grade_ids:
                problems.append(
                    ChapterError(
                        f"grade_id {cell.grade_id!r} is also the grade_id of cell {grade_ids[cell.grade_id]}",
                        notebook=name,
                        cell=index,
                    )
                )
            else:
                if cell.grade_id is not None:
                    grade_ids[cell.grade_id] = index
                setup_found = setup_found or cell.role is Role.SETUP
                kept.append(dataclasses.replace(cell, index=len(kept)))
                raws.append(raw)
        if progress is not None:
            progress()
    reduced = nbformat.from_dict({**notebook, "cells": raws})
    match = _NOTEBOOK_NAME.match(name)
    number = int(match["number"]) if match else None
    slug = match["slug"] if match else Path(name).stem
    return Chapter(number, slug, None, _title(kept, reduced, Path(name).stem), tuple(kept), reduced), problems


def _read_cell(raw, index: int, where: str, *, setup_allowed: bool) -> Cell:
    def error(message: str) -> ChapterError:
        return ChapterError(message, notebook=where, cell=index)

    kind = raw.get("cell_type", "")
    source = raw.get("source", "")
    source = source if isinstance(source, str) else "".join(source)
    metadata = raw.get("metadata", {})
    tags = frozenset(metadata.get("tags", []))
    slide_type = metadata.get("slideshow", {}).get("slide_type", "-")
    if slide_type not in SLIDE_TYPES:
        raise error(f"slideshow.slide_type {slide_type!r} is unknown; expected one of {list(SLIDE_TYPES)}")
    nbgrader = metadata.get("nbgrader", {})
    if not isinstance(nbgrader, dict):
        raise error(f"metadata.nbgrader must be a mapping, got {nbgrader!r}")
    from_nbgrader = _nbgrader_role(nbgrader, error)
    tagged = [TAG_ROLES[tag] for tag in sorted(tags) if tag in TAG_ROLES]
    if len(tagged) > 1:
        raise error(f"tags {sorted(t for t in tags if t in TAG_ROLES)} give it more than one role")
    from_tag = tagged[0] if tagged else None
    if from_nbgrader and from_tag and from_nbgrader is not from_tag:
        raise error(
            f"nbgrader metadata makes it a {from_nbgrader.value} cell but its tag makes it a "
            f"{from_tag.value} cell; make them agree"
        )
    role = from_nbgrader or from_tag
    if role is None:
        if slide_type == "notes":
            role = Role.NOTES
        elif kind == "code" and setup_allowed and imports_only(source):
            role = Role.SETUP
        else:
            role = Role.LESSON
    if role in (Role.CHECK, Role.DEMO, Role.QUIZ) and kind != "code":
        raise error(f"a {role.value} cell must be a code cell, this one is {kind}")

    regions = solution_regions(source, where=where, cell=index)
    if regions and role is not Role.SOLUTION:
        raise error(
            f"a solution marker on line {regions[0].start + 1} is outside a solution cell (tag the cell "
            "'solution' or give it nbgrader's solution: true)"
        )
    functions: tuple[str, ...] = ()
    checker, checker_args = None, ()
    if role is Role.SOLUTION and kind == "code":
        functions = defined_functions(source)
    if role is Role.CHECK:
        checker, checker_args = checker_call(source, error)
    grade_id = nbgrader.get("grade_id")
    if grade_id is None and role is Role.SOLUTION:
        grade_id = "-".join(functions) if functions else f"cell-{index}"
    elif grade_id is None and role is Role.CHECK:
        grade_id = checker
    return Cell(
        index=index,
        kind=kind,
        source=source,
        role=role,
        tags=tags,
        slide_type=slide_type,
        regions=regions,
        functions=functions,
        checker=checker,
        checker_args=checker_args,
        grade_id=grade_id,
        points=float(nbgrader["points"]) if "points" in nbgrader else None,
        locked=bool(nbgrader.get("locked", False)),
    )


def _nbgrader_role(nbgrader: dict, error) -> Role | None:
    if not nbgrader:
        return None
    version = nbgrader.get("schema_version", NBGRADER_SCHEMA)
    if version != NBGRADER_SCHEMA:
        raise error(f"metadata.nbgrader.schema_version is {version!r}; this course reads {NBGRADER_SCHEMA}")
    for flag in ("solution", "grade", "locked", "task"):
        if not isinstance(nbgrader.get(flag, False), bool):
            raise error(f"metadata.nbgrader.{flag} must be true or false, got {nbgrader[flag]!r}")
    grade_id = nbgrader.get("grade_id")
    if grade_id is not None and not (isinstance(grade_id, str) and re.fullmatch(r"[\w\-]+", grade_id)):
        raise error(f"metadata.nbgrader.grade_id must be letters, digits, '_' or '-', got {grade_id!r}")
    if "points" in nbgrader:
        points = nbgrader["points"]
        if isinstance(points, bool) or not isinstance(points, int | float) or points < 0:
            raise error(f"metadata.nbgrader.points must be a number >= 0, got {points!r}")
    if nbgrader.get("solution"):
        return Role.SOLUTION
    if nbgrader.get("grade"):
        return Role.CHECK
    return None


def _check_grade_ids(cells: list[Cell], where: str) -> None:
    seen: dict[str, int] = {}
    for cell in cells:
        if cell.grade_id is None:
            continue
        if cell.grade_id in seen:
            raise ChapterError(
                f"grade_id {cell.grade_id!r} is also the grade_id of cell {seen[cell.grade_id]}; each "
                "solution and check cell needs its own",
                notebook=where,
                cell=cell.index,
            )
        seen[cell.grade_id] = cell.index


def _title(cells: list[Cell], notebook, fallback: str) -> str:
    for cell in cells:
        if cell.kind == "markdown":
            for line in cell.lines:
                if line.startswith("# "):
                    return line[2:].strip()
    return notebook.metadata.get("title", fallback)
