"""The student edition: every notebook with its exercise solutions replaced by stubs.

In a code cell, each solution region (from ``### BEGIN SOLUTION`` to ``### END SOLUTION``, the markers
included) becomes ``raise NotImplementedError("<hint>")`` at the marker's indentation, with the hint of the
exercise function that encloses it (``lecture12.checks.HINTS``). The student's check cell then fails with
``CheckFailed: not implemented yet: <hint>`` until they write the function. In a markdown or raw cell the
region becomes a short note. Outputs and execution counts are cleared, and cell and notebook metadata keep
only what cannot hold solution text (slideshow and tags; kernelspec and language_info).
"""

from __future__ import annotations

import json
import re
from pathlib import Path

import nbformat

__all__ = ["EditionError", "strip_solutions", "student_notebook", "write_student_edition"]

BEGIN = "### BEGIN SOLUTION"
END = "### END SOLUTION"
_BEGIN = re.compile(r"^\s*#+\s*BEGIN SOLUTION\b")
_END = re.compile(r"^\s*#+\s*END SOLUTION\b")
_DEF = re.compile(r"^(?P<indent>\s*)(?:async\s+)?def\s+(?P<name>\w+)\s*\(")

#: metadata kept on each cell and on the notebook; everything else (widget state, ...) is dropped
CELL_METADATA = ("slideshow", "tags")
NOTEBOOK_METADATA = ("kernelspec", "language_info")
#: what replaces a solution region in a markdown or raw cell
REMOVED_NOTE = "*(The solution is left for you to work out.)*"


class EditionError(ValueError):
    """A notebook cannot be turned into its student edition (unbalanced markers, an unknown exercise)."""


def _indent(line: str) -> str:
    return line[: len(line) - len(line.lstrip())]


def _enclosing_function(lines: list[str], marker: int) -> str | None:
    """The name of the innermost ``def`` that contains line ``marker``."""
    depth = len(_indent(lines[marker]).expandtabs())
    for line in reversed(lines[:marker]):
        match = _DEF.match(line)
        if match and len(match["indent"].expandtabs()) < depth:
            return match["name"]
    return None


def strip_solutions(
    source: str, *, code: bool = True, where: str = "a cell", hints: dict | None = None
) -> str:
    """Replace every solution region of ``source`` (markers included) by its stub.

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
    >>> cell = "def f():\\n    ### BEGIN SOLUTION\\n    return 1, 2\\n    ### END SOLUTION\\n"
    >>> print(strip_solutions(cell, hints={"f": "two matrices"}))
    def f():
        raise NotImplementedError("two matrices")
    <BLANKLINE>
    """
    if hints is None:
        from lecture12.checks import HINTS as hints
    lines = source.splitlines(keepends=True)
    out: list[str] = []
    start: int | None = None
    for number, line in enumerate(lines):
        if _BEGIN.match(line):
            if start is not None:
                raise EditionError(
                    f"{where}: '{BEGIN}' on line {number + 1} while the region opened on line {start + 1} is "
                    f"still open (add '{END}' before it)"
                )
            start = number
        elif _END.match(line):
            if start is None:
                raise EditionError(f"{where}: '{END}' on line {number + 1} has no '{BEGIN}' before it")
            out.append(_stub(lines, start, code=code, where=where, hints=hints))
            start = None
        elif start is None:
            out.append(line)
    if start is not None:
        raise EditionError(f"{where}: '{BEGIN}' on line {start + 1} has no '{END}' after it")
    return "".join(out)


def _stub(lines: list[str], start: int, *, code: bool, where: str, hints: dict) -> str:
    if not code:
        return REMOVED_NOTE + "\n"
    name = _enclosing_function(lines, start)
    if name is None:
        raise EditionError(
            f"{where}: the solution region on line {start + 1} is not inside a function; an exercise is a "
            "function whose body lies between the markers"
        )
    if name not in hints:
        raise EditionError(
            f"{where}: the solution region on line {start + 1} is in {name}(), which has no hint; add "
            f"HINTS[{name!r}] next to its checker in lecture12.checks (known: {', '.join(sorted(hints))})"
        )
    message = json.dumps(hints[name], ensure_ascii=False)
    return f"{_indent(lines[start])}raise NotImplementedError({message})\n"


def student_notebook(notebook: nbformat.NotebookNode, *, name: str = "notebook") -> nbformat.NotebookNode:
    """A copy of ``notebook`` with solutions stubbed, outputs cleared and metadata scrubbed."""
    student = nbformat.from_dict(json.loads(json.dumps(notebook)))
    student.metadata = nbformat.from_dict(
        {k: v for k, v in student.metadata.items() if k in NOTEBOOK_METADATA}
    )
    for index, cell in enumerate(student.cells):
        where = f"{name}, cell {index}"
        cell.metadata = nbformat.from_dict({k: v for k, v in cell.metadata.items() if k in CELL_METADATA})
        source = cell.source if isinstance(cell.source, str) else "".join(cell.source)
        cell.source = strip_solutions(source, code=cell.cell_type == "code", where=where)
        if cell.cell_type == "code":
            cell.outputs = []
            cell.execution_count = None
    nbformat.validate(student)
    return student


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
