"""The student edition: every notebook with its exercise solutions replaced by stubs.

Each notebook is read once into a :class:`lecture12.chapter.Chapter`, and the edition is made from its
roles:

- In a solution code cell, each solution region (markers included) becomes
  ``raise NotImplementedError("<hint>")`` at the marker's indentation, with the hint of the exercise
  function that encloses it (``lecture12.checks.HINTS``). In a solution markdown or raw cell the region
  becomes a short note, and a whole-cell markdown solution (no region) becomes that note.
- Speaker notes and instructor-only cells are dropped.
- Check cells, and any cell that calls an exercise function, are tagged ``raises-exception``: until the
  student writes the function they fail with ``CheckFailed: not implemented yet: <hint>``, and Run All
  (JupyterLab, nbclient) carries on to the demos and the quiz after them.
- Outputs and execution counts are cleared, and cell and notebook metadata keep only what cannot hold
  solution text (slideshow, tags and nbgrader's cell metadata; kernelspec and language_info).
"""

from __future__ import annotations

import json
import textwrap
from pathlib import Path

import nbformat

from lecture12.chapter import (
    BEGIN,
    END,
    ChapterError,
    Role,
    enclosing_function,
    read_chapter,
    replace_regions,
    solution_regions,
)

__all__ = ["EditionError", "strip_solutions", "student_notebook", "write_student_edition"]

#: metadata kept on each cell and on the notebook; everything else (widget state, ...) is dropped.
#: nbgrader's cell metadata stays, so nbgrader's release and this edition agree on what is hidden.
CELL_METADATA = ("slideshow", "tags", "nbgrader")
NOTEBOOK_METADATA = ("kernelspec", "language_info")
#: what replaces a solution region in a markdown or raw cell
REMOVED_NOTE = "*(The solution is left for you to work out.)*"
#: the tag that lets JupyterLab's and nbclient's Run All carry on past a cell that raises
RAISES = "raises-exception"


class EditionError(ChapterError):
    """A notebook cannot be turned into its student edition (unbalanced markers, an unknown exercise)."""


def strip_solutions(
    source: str, *, code: bool = True, where: str = "a cell", hints: dict | None = None
) -> str:
    r"""Replace every solution region of ``source`` (markers included) by its stub.

    Parameters
    ----------
    source : str
        A cell's source.
    code : bool
        True for a code cell: the stub is ``raise NotImplementedError("<hint>")`` at the indentation of the
        BEGIN marker, with the hint of the enclosing function. False: the region becomes a short note.
    where : str
        How to name the cell in an error message.
    hints : dict, optional
        Exercise function name -> hint; default :data:`lecture12.checks.HINTS`.

    Raises
    ------
    EditionError
        If the markers are unbalanced or nested, or a code region is not inside a known exercise function.

    Examples
    --------
    >>> cell = "def f():\n    ### BEGIN SOLUTION\n    return 1, 2\n    ### END SOLUTION\n"
    >>> print(strip_solutions(cell, hints={"f": "two matrices"}))
    def f():
        raise NotImplementedError("two matrices")
    <BLANKLINE>
    """
    try:
        regions = solution_regions(source)
    except ChapterError as error:
        raise EditionError(error.problem, notebook=where) from None
    return _stubbed(source, regions, code=code, where=where, hints=hints)


def _stubbed(source: str, regions, *, code: bool, where: str, hints: dict | None) -> str:
    if hints is None:
        from lecture12.checks import HINTS as hints
    lines = source.splitlines()

    def stub(region, indent: str) -> str:
        if not code:
            return REMOVED_NOTE + "\n"
        name = enclosing_function(lines, region.start)
        if name is None:
            raise EditionError(
                f"the solution region on line {region.start + 1} is not inside a function; an exercise is "
                "a function whose body lies between the markers",
                notebook=where,
            )
        if name not in hints:
            raise EditionError(
                f"the solution region on line {region.start + 1} is in {name}(), which has no hint; add "
                f"HINTS[{name!r}] next to its checker in lecture12.checks "
                f"(known: {', '.join(sorted(hints))})",
                notebook=where,
            )
        return stub_line(hints[name], indent)

    return replace_regions(source, regions, stub)


#: the longest stub line the edition writes; a longer hint is split over lines of adjacent strings
STUB_WIDTH = 100


def stub_line(hint: str, indent: str) -> str:
    """``raise NotImplementedError("<hint>")`` at ``indent``, the hint over several lines when long.

    A long hint becomes adjacent string literals, one per line, inside the call's parentheses: Python
    joins them into the very same message, and the student reads it without scrolling sideways.

    >>> print(stub_line("short", "    "), end="")
        raise NotImplementedError("short")
    """
    one = f"{indent}raise NotImplementedError({json.dumps(hint, ensure_ascii=False)})\n"
    if len(one) <= STUB_WIDTH + 1:
        return one
    inner = indent + "    "
    for width in range(STUB_WIDTH - len(inner) - 2, 19, -1):  # narrower until every line fits
        pieces = _pieces(hint, width)
        lines = [f"{inner}{json.dumps(piece, ensure_ascii=False)}\n" for piece in pieces]
        if "".join(pieces) != hint:  # textwrap changed the whitespace: keep the hint exact on one line
            return one
        if all(len(line) <= STUB_WIDTH + 1 for line in lines):
            return f"{indent}raise NotImplementedError(\n{''.join(lines)}{indent})\n"
    return one


def _pieces(hint: str, width: int) -> list[str]:
    """Split ``hint`` into pieces of about ``width`` characters, each space ending a piece, none lost."""
    pieces = textwrap.wrap(hint, width, break_long_words=False, break_on_hyphens=False, drop_whitespace=False)
    for i in range(1, len(pieces)):  # a space that starts a line ends the line before instead
        stripped = pieces[i].lstrip(" ")
        pieces[i - 1] += pieces[i][: len(pieces[i]) - len(stripped)]
        pieces[i] = stripped
    return [piece for piece in pieces if piece]


def student_notebook(notebook: nbformat.NotebookNode, *, name: str = "notebook") -> nbformat.NotebookNode:
    """Make a student's copy of ``notebook``: solutions stubbed, notes dropped, outputs and metadata cleared.

    Raises
    ------
    EditionError
        If the notebook is malformed (see :func:`lecture12.chapter.read_chapter`) or a solution region
        is not inside a known exercise function.
    """
    try:
        chapter = read_chapter(notebook, name=name)
    except EditionError:
        raise
    except ChapterError as error:
        raise EditionError(error.problem, notebook=error.notebook, cell=error.cell) from None
    exercise_functions = {f for cell in chapter.cells_with(Role.SOLUTION) for f in cell.functions}
    student = nbformat.from_dict(json.loads(json.dumps(notebook)))
    student.metadata = nbformat.from_dict(
        {k: v for k, v in student.metadata.items() if k in NOTEBOOK_METADATA}
    )
    kept = []
    for cell, model in zip(student.cells, chapter.cells, strict=True):
        if model.instructor_only:
            continue
        cell.metadata = nbformat.from_dict({k: v for k, v in cell.metadata.items() if k in CELL_METADATA})
        if model.role is Role.SOLUTION:
            cell.source = _solution_stub(model, where=f"{name}, cell {model.index}")
        raises = model.role is Role.CHECK or (
            model.kind == "code" and model.role is not Role.SOLUTION and exercise_functions & model.names_used
        )
        if raises and RAISES not in model.tags:
            cell.metadata["tags"] = [*cell.metadata.get("tags", []), RAISES]
        if cell.cell_type == "code":
            cell.outputs = []
            cell.execution_count = None
        kept.append(cell)
    student.cells = kept
    nbformat.validate(student)
    return student


def _solution_stub(cell, *, where: str) -> str:
    if cell.regions:
        return _stubbed(cell.source, cell.regions, code=cell.kind == "code", where=where, hints=None)
    if cell.kind != "code":
        return REMOVED_NOTE  # nbgrader, too, replaces a whole-cell written answer
    raise EditionError(
        f"a solution cell without a {BEGIN!r} ... {END!r} region would be shown in full; mark the "
        "function body that students write",
        notebook=where,
    )


def write_student_edition(notebook_dir, outdir) -> list[Path]:
    """Write the student edition of every notebook in ``notebook_dir`` into ``outdir``.

    Returns the paths written, in name order. Only notebooks are written (not other files of the folder,
    which could hold solutions); checkpoints are skipped.

    Raises
    ------
    EditionError
        If a notebook has unbalanced solution markers or a region outside a known exercise function.
    """
    notebook_dir, outdir = Path(notebook_dir), Path(outdir)
    if not notebook_dir.is_dir():
        raise ValueError(f"notebook_dir must be a folder of notebooks, got {str(notebook_dir)!r}")
    if outdir.resolve() == notebook_dir.resolve():
        raise ValueError(
            "outdir must differ from notebook_dir: the student edition would overwrite the course"
        )
    sources = sorted(p for p in notebook_dir.glob("*.ipynb") if ".ipynb_checkpoints" not in p.parts)
    editions = []
    for path in sources:  # convert everything first, so that a bad notebook leaves no half-written edition
        notebook = nbformat.read(path, as_version=4)
        editions.append((outdir / path.name, student_notebook(notebook, name=path.name)))
    outdir.mkdir(parents=True, exist_ok=True)
    for target, notebook in editions:
        nbformat.write(notebook, target)
    return [target for target, _ in editions]
