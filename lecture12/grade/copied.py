"""Whether a solution copies the source of a package function that already does the exercise's job.

The sandbox edition replaces every function an exercise's entry lists as ``delegated``
(:data:`lecture12.grade.exercises.EXERCISES`) by one that raises, so *calling* one is caught. Pasting its
source (``inspect.getsource``) into the solution cell is not: the copy runs on the package's private
helpers, which stay. This module compares the syntax trees instead. Both sides are normalised first:
docstrings, comments, annotations and decorators dropped, and every name (arguments, locals, the
function's own name, module aliases such as ``np``) renamed in order of first use, builtins kept. A
solution that differs from a package function only by such renaming is a copy.
"""

from __future__ import annotations

import ast
import builtins
import copy
import functools
import importlib
import inspect
import textwrap

from lecture12.grade.exercises import EXERCISES

__all__ = ["copied_from_package"]

_BUILTINS = frozenset(dir(builtins))
_DEFINITIONS = (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)


def copied_from_package(source: str, function: str) -> str | None:
    r"""Return the dotted name of the package function or class that ``source`` copies, or None.

    Parameters
    ----------
    source : str
        The student's solution cell, as text. A cell that does not parse copies nothing.
    function : str
        The exercise's function name, a key of ``EXERCISES``; only the package functions its entry
        lists as ``delegated`` are compared.

    Returns
    -------
    str or None
        The first name of ``EXERCISES[function].delegated`` whose normalised body equals the body of a
        function or class defined anywhere in ``source`` (under any name, nested or not), else None.

    Raises
    ------
    TypeError
        If ``source`` or ``function`` is not a string.
    ValueError
        If ``function`` is not an exercise of ``EXERCISES``.

    Notes
    -----
    Renaming is consistent, not free: ``x @ K @ x`` and ``y @ K @ y`` match, ``x @ K @ x`` and
    ``x @ K @ y`` do not. Builtins (``float``, ``range``) and attribute names (``np.linalg.solve``,
    ``_validate.square``) keep their names, so an honest solution that writes the same mathematics
    in its own words is not a copy.

    Examples
    --------
    >>> import inspect, lecture12
    >>> pasted = inspect.getsource(lecture12.closed_loop).replace("closed_loop(", "closed_loop_matrix(")
    >>> copied_from_package(pasted, "closed_loop_matrix")
    'lecture12.closed_loop'
    >>> own = "def closed_loop_matrix(A, B, K):\n    return A - B @ K\n"
    >>> copied_from_package(own, "closed_loop_matrix") is None
    True
    """
    if not isinstance(source, str):
        raise TypeError(f"source must be the solution's text (str), got {type(source).__name__}")
    if not isinstance(function, str):
        raise TypeError(f"function must be an exercise's name (str), got {type(function).__name__}")
    if function not in EXERCISES:
        raise ValueError(f"function must be one of the exercises {sorted(EXERCISES)}, got {function!r}")
    try:
        tree = ast.parse(source)
    except (SyntaxError, ValueError):  # ValueError: a NUL byte in the source
        return None
    mine = {_shape(node) for node in ast.walk(tree) if isinstance(node, _DEFINITIONS)}
    for dotted in EXERCISES[function].delegated:
        if _package_shape(dotted) in mine:
            return dotted
    return None


@functools.cache
def _package_shape(dotted: str) -> str | None:
    module, _, attr = dotted.rpartition(".")
    obj = getattr(importlib.import_module(module), attr)
    try:
        (node,) = ast.parse(textwrap.dedent(inspect.getsource(obj))).body
    except (OSError, TypeError, ValueError):  # no source to copy from (a builtin, a C extension)
        return None
    return _shape(node)


def _shape(definition: ast.AST) -> str:
    """Return the normalised dump of one definition's body (its kind, bases and statements)."""
    fresh = copy.deepcopy(definition)  # the renaming must not touch the tree it was given
    _Normalise().visit(fresh)
    bases = [ast.dump(base) for base in getattr(fresh, "bases", [])]
    body = [ast.dump(statement, annotate_fields=False) for statement in fresh.body]
    return f"{type(fresh).__name__}({bases}){body}"


class _Normalise(ast.NodeTransformer):
    """Drop docstrings, annotations and decorators; rename every non-builtin name by first use."""

    def __init__(self) -> None:
        self.names: dict[str, str] = {}

    def rename(self, name: str) -> str:
        if name in _BUILTINS:
            return name
        return self.names.setdefault(name, f"_{len(self.names)}")

    def _definition(self, node):
        node.name = self.rename(node.name)
        node.decorator_list = []
        body = node.body
        if body and isinstance(body[0], ast.Expr) and isinstance(body[0].value, ast.Constant):
            if isinstance(body[0].value.value, str):
                body = body[1:] or [ast.Pass()]
        node.body = body
        if hasattr(node, "returns"):
            node.returns = None
        return self.generic_visit(node)

    visit_FunctionDef = visit_AsyncFunctionDef = visit_ClassDef = _definition

    def visit_arg(self, node: ast.arg) -> ast.arg:
        node.arg = self.rename(node.arg)
        node.annotation = None
        return node

    def visit_Name(self, node: ast.Name) -> ast.Name:
        node.id = self.rename(node.id)
        return node

    def visit_AnnAssign(self, node: ast.AnnAssign):
        if node.value is None:
            return None
        return self.generic_visit(ast.Assign(targets=[node.target], value=node.value, lineno=node.lineno))

    def visit_alias(self, node: ast.alias) -> ast.alias:
        if node.asname is not None:
            node.asname = self.rename(node.asname)
        else:
            node.name = ".".join(
                self.rename(part) if i == 0 else part for i, part in enumerate(node.name.split("."))
            )
        return node

    def visit_Global(self, node: ast.Global) -> ast.Global:
        node.names = [self.rename(name) for name in node.names]
        return node

    visit_Nonlocal = visit_Global
