"""The sandbox edition of lecture12: the package as student code sees it while it is graded.

Built once per grading run in a temporary folder and mounted read-only inside every sandbox where
``import lecture12`` finds it (the real package is not mounted). It holds the package's computation
modules (the ones ``lecture12/__init__.py`` imports), with every function or class that already does the
job of an exercise (its entry's ``delegated`` in :data:`lecture12.grade.exercises.EXERCISES`) replaced by
one that raises :class:`NotAvailableWhileGrading`, and small stand-ins for ``checks``, ``quiz`` and
``widgets`` so that the course's import cell runs. It holds no checker, no reference solution, no quiz
answer, nothing of ``grade``, ``hub``, ``slides`` or the notebooks. Delegating an exercise then fails
however the call is spelled (``getattr`` strings, threads, ``exec``).

The stand-ins are files of the :mod:`l12sandbox` package (``standins/``), copied in; next to the edition
goes that package itself (without its stand-ins), the code the sandbox runs.
"""

from __future__ import annotations

import ast
import compileall
import importlib
import shutil
import subprocess
import sys
from pathlib import Path

from lecture12.grade.exercises import EXERCISES

__all__ = ["build"]


def _targets() -> dict[str, set[str]]:
    """Map each defining module's file name to the names to replace there (every entry's ``delegated``)."""
    found: dict[str, set[str]] = {}
    for exercise in EXERCISES.values():
        for dotted in exercise.delegated:
            module, _, attr = dotted.rpartition(".")
            obj = getattr(importlib.import_module(module), attr)
            defined = importlib.import_module(obj.__module__)
            found.setdefault(Path(defined.__file__).name, set()).add(obj.__qualname__)
    return found


class _Deny(ast.NodeTransformer):
    """Replace each named module-level function's body, and every method of each named class, by a refusal.

    A class gets a refusing ``__new__`` too, and every method of its own refuses, so that
    ``object.__new__(cls)`` followed by a method call computes nothing either.
    """

    def __init__(self, module: str, names: set[str]):
        self.module, self.names, self.done = module, names, set()

    def _call(self, name: str) -> list[ast.stmt]:
        dotted = f"lecture12.{self.module}.{name}" if self.module.startswith("_") else f"lecture12.{name}"
        return ast.parse(f"import lecture12._grading as _g\n_g.denied({dotted!r})").body

    def visit_FunctionDef(self, node):  # noqa: N802 - ast's visitor name
        if node.name in self.names and node.col_offset == 0:
            node.body = self._call(node.name)
            self.done.add(node.name)
        return node

    def visit_ClassDef(self, node):  # noqa: N802 - ast's visitor name
        if node.name in self.names and node.col_offset == 0:
            for item in node.body:
                if isinstance(item, ast.FunctionDef | ast.AsyncFunctionDef):
                    item.body = self._call(node.name)
            new = ast.parse("def __new__(cls, *args, **kwargs):\n    pass").body[0]
            new.body = self._call(node.name)
            node.body.append(new)
            self.done.add(node.name)
        return node


def _imports(path: Path) -> set[str]:
    """Return the lecture12 modules ``path`` imports (``from lecture12 import x``, ``lecture12.x``)."""
    found = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.ImportFrom) and node.module and node.module.startswith("lecture12"):
            parts = node.module.split(".")
            if len(parts) > 1:
                found.add(parts[1])
            else:
                found |= {alias.name for alias in node.names}
    return found


def _font_cache(folder: Path) -> None:
    """Write matplotlib's font list into ``folder``, once per run, for every sandbox to start from.

    A sandbox's matplotlib cache lives on its fresh ``/tmp``; without a list to copy, every sandbox's
    preload (python-control imports pyplot) would search the system's fonts again, about 0.3 CPU s each.
    """
    folder.mkdir()
    subprocess.run(
        [sys.executable, "-I", "-c", "import matplotlib.font_manager"],
        env={"MPLCONFIGDIR": str(folder), "MPLBACKEND": "Agg", "PATH": "/usr/bin:/bin"},
        check=False,
        capture_output=True,
        timeout=120,
    )


def build(folder) -> Path:
    """Write the sandbox edition into ``folder`` (``lecture12/`` and ``l12sandbox/``); return ``folder``."""
    import l12sandbox
    import lecture12

    source = Path(lecture12.__file__).parent
    inside = Path(l12sandbox.__file__).parent
    folder = Path(folder)
    package = folder / "lecture12"
    package.mkdir(parents=True)
    stand_ins = ("checks", "quiz", "widgets")
    wanted, todo = set(), ["__init__"]
    while todo:
        name = todo.pop()
        if name in wanted or name in stand_ins or not (source / f"{name}.py").is_file():
            continue
        wanted.add(name)
        todo += sorted(_imports(source / f"{name}.py"))
    targets = _targets()
    for name in sorted(wanted):
        path = source / f"{name}.py"
        names = targets.get(path.name, set())
        text = path.read_text(encoding="utf-8")
        if names:
            deny = _Deny(name, names)
            tree = deny.visit(ast.parse(text))
            missing = names - deny.done
            if missing:
                raise RuntimeError(f"the sandbox edition could not replace {sorted(missing)} in {path.name}")
            text = ast.unparse(ast.fix_missing_locations(tree))
        (package / path.name).write_text(text, encoding="utf-8")
    for name in ("_grading", *stand_ins):
        shutil.copy(inside / "standins" / f"{name}.py", package / f"{name}.py")
    runner = folder / "l12sandbox"
    runner.mkdir()
    for path in sorted(inside.glob("*.py")):
        shutil.copy(path, runner / path.name)
    compileall.compile_dir(folder, quiet=1)
    _font_cache(folder / "matplotlib")
    for path in folder.rglob("*"):
        path.chmod(0o755 if path.is_dir() else 0o644)
    folder.chmod(0o755)
    return folder
