"""Solution regions and what a cell's Python source says (its functions, its checker call).

One rule for a solution marker (:data:`MARKER`) serves the student edition, the slides and the grader.
"""

from __future__ import annotations

import ast
import re
from collections.abc import Callable, Iterable
from dataclasses import dataclass

#: the one rule for a solution marker line, used by everything that hides solutions
MARKER = re.compile(r"^(?P<indent>\s*)#+\s*(?P<which>BEGIN|END) SOLUTION\b")
BEGIN, END = "### BEGIN SOLUTION", "### END SOLUTION"
#: nbgrader takes any line containing these for a marker
_NBGRADER_WORDS = ("BEGIN SOLUTION", "END SOLUTION")
_DEF = re.compile(r"^(?P<indent>\s*)(?:async\s+)?def\s+(?P<name>\w+)\s*\(")
_MAGIC = re.compile(r"^\s*[%!]")


class ChapterError(ValueError):
    """A chapter notebook is malformed; the message names the notebook and the cell."""

    def __init__(self, message: str, *, notebook: str | None = None, cell: int | None = None):
        self.notebook, self.cell, self.problem = notebook, cell, message
        where = ", ".join(part for part in (notebook, None if cell is None else f"cell {cell}") if part)
        super().__init__(f"{where}: {message}" if where else message)


@dataclass(frozen=True)
class Region:
    """A solution region: the line indices (in ``source.splitlines()``) of its BEGIN and END markers."""

    start: int
    end: int


# --- solution regions ---------------------------------------------------------------------------


def solution_regions(source: str, *, where: str | None = None, cell: int | None = None) -> tuple[Region, ...]:
    r"""Find the solution regions of a cell's source.

    Raises
    ------
    ChapterError
        If a region is not closed, is nested in another, or ends without a start, or a line mentions
        ``BEGIN SOLUTION`` / ``END SOLUTION`` without being a marker (nbgrader would take it for one).

    Examples
    --------
    >>> solution_regions("def f():\n    ### BEGIN SOLUTION\n    return 1\n    ## END SOLUTION")
    (Region(start=1, end=3),)
    """
    regions, start = [], None
    lines = source.splitlines()
    for number, line in enumerate(lines):
        match = MARKER.match(line)
        if match is None:
            if any(word in line for word in _NBGRADER_WORDS):
                raise ChapterError(
                    f"line {number + 1} mentions a solution marker but is not one: {line.strip()!r} "
                    f"(a marker is a comment line such as {BEGIN!r}; nbgrader would take this for one)",
                    notebook=where,
                    cell=cell,
                )
            continue
        if match["which"] == "BEGIN":
            if start is not None:
                raise ChapterError(
                    f"line {number + 1} opens a solution region while the one opened on line {start + 1} is "
                    f"still open (add {END!r} before it)",
                    notebook=where,
                    cell=cell,
                )
            start = number
        else:
            if start is None:
                raise ChapterError(
                    f"line {number + 1} closes a solution region that was not opened: {END!r} has no "
                    f"{BEGIN!r} before it",
                    notebook=where,
                    cell=cell,
                )
            regions.append(Region(start, number))
            start = None
    if start is not None:
        raise ChapterError(
            f"line {start + 1} opens a solution region without closing it: {BEGIN!r} has no {END!r} after it",
            notebook=where,
            cell=cell,
        )
    return tuple(regions)


def _indent(line: str) -> str:
    return line[: len(line) - len(line.lstrip())]


def enclosing_function(lines: list[str], line: int) -> str | None:
    """Return the name of the innermost ``def`` among ``lines`` whose body holds line index ``line``."""
    depth = len(_indent(lines[line]).expandtabs())
    for text in reversed(lines[:line]):
        match = _DEF.match(text)
        if match and len(match["indent"].expandtabs()) < depth:
            return match["name"]
    return None


def replace_regions(source: str, regions: Iterable[Region], stub: Callable[[Region, str], str]) -> str:
    r"""Return ``source`` with each region's lines, markers included, replaced by ``stub(region, indent)``.

    ``indent`` is the BEGIN marker's indentation; the stub's text goes in as it is (end it with a newline
    to keep the next line apart).

    Examples
    --------
    >>> source = "def f():\n    ### BEGIN SOLUTION\n    return 1\n    ### END SOLUTION\n"
    >>> print(replace_regions(source, solution_regions(source), lambda r, i: i + "...\n"), end="")
    def f():
        ...
    """
    lines = source.splitlines(keepends=True)
    out, position = [], 0
    for region in regions:
        out.extend(lines[position : region.start])
        out.append(stub(region, _indent(lines[region.start])))
        position = region.end + 1
    out.extend(lines[position:])
    return "".join(out)


def _parse(source: str) -> ast.Module | None:
    """Parse a cell's Python (IPython magics blanked out); None if it does not parse."""
    text = "\n".join("" if _MAGIC.match(line) else line for line in source.splitlines())
    try:
        return ast.parse(text)
    except SyntaxError:
        return None


def imports_only(source: str) -> bool:
    tree = _parse(source)
    return bool(tree and tree.body) and all(isinstance(n, ast.Import | ast.ImportFrom) for n in tree.body)


def used_names(source: str) -> frozenset[str]:
    """Return the names a cell's code reads (empty if it does not parse)."""
    tree = _parse(source)
    if tree is None:
        return frozenset()
    return frozenset(n.id for n in ast.walk(tree) if isinstance(n, ast.Name) and isinstance(n.ctx, ast.Load))


def defined_functions(source: str) -> tuple[str, ...]:
    tree = _parse(source)
    if tree is None:  # a student's half-written cell: fall back to the def lines at the margin
        return tuple(m["name"] for m in map(_DEF.match, source.splitlines()) if m and not m["indent"])
    return tuple(n.name for n in tree.body if isinstance(n, ast.FunctionDef | ast.AsyncFunctionDef))


def _is_checks(node: ast.expr) -> bool:
    """Tell whether ``node`` is ``checks`` or ``<anything>.checks``, the module the checkers live in."""
    return (isinstance(node, ast.Name) and node.id == "checks") or (
        isinstance(node, ast.Attribute) and node.attr == "checks"
    )


def checker_call(source: str, error) -> tuple[str, tuple[str, ...]]:
    tree = _parse(source)
    calls = []
    if tree is not None:
        for node in ast.walk(tree):
            if (
                isinstance(node, ast.Call)
                and isinstance(node.func, ast.Attribute)
                and node.func.attr.startswith("check_")
                and _is_checks(node.func.value)
            ):
                args = tuple(arg.id for arg in node.args if isinstance(arg, ast.Name))
                calls.append((node.func.attr, args))
    if not calls:
        raise error(f"a check cell must call checks.check_<name>(<function>), got {source.strip()[:80]!r}")
    if len({name for name, _ in calls}) > 1:
        raise error(f"a check cell calls one checker, this one calls {sorted({n for n, _ in calls})}")
    return calls[0]
