"""The sandbox edition of lecture12: the package as student code sees it while it is graded.

Built once per grading run in a temporary folder and mounted read-only inside every sandbox where
``import lecture12`` finds it (the real package is not mounted). It holds the package's computation
modules (the ones ``lecture12/__init__.py`` imports), with every function or class that already does the
job of an exercise (:data:`DELEGATION`) replaced by one that raises :class:`NotAvailableWhileGrading`, and
small stand-ins for ``checks``, ``quiz`` and ``widgets`` so that the course's import cell runs. It holds no
checker, no reference solution, no quiz answer, nothing of ``grade``, ``hub``, ``slides`` or the notebooks.
Delegating an exercise then fails however the call is spelled (``getattr`` strings, threads, ``exec``).

Next to it goes ``l12sandbox`` (:mod:`lecture12.grade.worker` and :mod:`lecture12.grade.plain`), the code
the sandbox runs.
"""

from __future__ import annotations

import ast
import compileall
import importlib
import shutil
from pathlib import Path

__all__ = ["DELEGATION", "build"]

#: exercise function -> the package functions and classes that already compute its answer
DELEGATION: dict[str, tuple[str, ...]] = {
    "hold_target": (
        "lecture12.PID",
        "lecture12.StateFeedback",
        "lecture12.tracking_law",
        "lecture12.pid_step",
    ),
    "double_integrator_matrices": ("lecture12.double_integrator", "lecture12.linearize"),
    "p_closed_loop": ("lecture12.simulate",),
    "pid_loop": ("lecture12.simulate", "lecture12.PID", "lecture12.pid_step"),
    "lyapunov_rate": (
        "lecture12.lyapunov_rate",
        "lecture12.lyapunov_decay_rate",
        "lecture12.lyapunov_certificate",
    ),
    "closed_loop_matrix": ("lecture12.closed_loop",),
    "is_exponentially_stable": ("lecture12.classify", "lecture12.lyapunov_certificate"),
    "tracking_control": ("lecture12.tracking_law", "lecture12.PID"),
    "effort_limited_lqr": (),
    "riccati_recursion": ("lecture12.riccati_recursion", "lecture12.dlqr", "lecture12.TimeVaryingFeedback"),
    "linearize_drone": ("lecture12.linearize",),
}

_GRADING = '''"""Raised in the grader's sandbox by the package functions that already compute an exercise."""

#: the denied functions student code called, in order (read by the sandbox worker)
DENIED = []


class NotAvailableWhileGrading(RuntimeError):
    """A package function that does an exercise's job was called while grading."""


def denied(name):
    """Record and refuse a call of ``name``."""
    if name not in DENIED:
        DENIED.append(name)
    raise NotAvailableWhileGrading(
        f"{name} computes the answer of an exercise, so it is not available while grading: "
        "write it yourself from the lecture's equations"
    )
'''

_STAND_IN = '''"""lecture12.{name} is not available while grading (only solution cells run there)."""

{extra}

def __getattr__(name):
    raise AttributeError(f"lecture12.{name}.{{name}} is not available while grading")
'''

_CHECKS_EXTRA = '''class CheckFailed(AssertionError):
    """An exercise check failed (checks do not run in the sandbox; the grader runs them)."""
'''


def _targets() -> dict[str, set[str]]:
    """Map each defining module's file name to the names to replace there (from :data:`DELEGATION`)."""
    found: dict[str, set[str]] = {}
    for names in DELEGATION.values():
        for dotted in names:
            module, _, attr = dotted.rpartition(".")
            obj = getattr(importlib.import_module(module), attr)
            defined = importlib.import_module(obj.__module__)
            found.setdefault(Path(defined.__file__).name, set()).add(obj.__qualname__)
    return found


class _Deny(ast.NodeTransformer):
    def __init__(self, module: str, names: set[str]):
        self.module, self.names, self.done = module, names, set()

    def _call(self, name: str) -> ast.stmt:
        return ast.parse(f"import lecture12._grading as _g\n_g.denied('lecture12.{name}')").body

    def visit_FunctionDef(self, node):  # noqa: N802 - ast's visitor name
        if node.name in self.names and node.col_offset == 0:
            node.body = [*self._call(node.name)]
            self.done.add(node.name)
        return node

    def visit_ClassDef(self, node):  # noqa: N802 - ast's visitor name
        if node.name in self.names and node.col_offset == 0:
            new = ast.parse("def __new__(cls, *args, **kwargs):\n    pass").body[0]
            new.body = [*self._call(node.name)]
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


def build(folder) -> Path:
    """Write the sandbox edition into ``folder`` (``lecture12/`` and ``l12sandbox/``); return ``folder``."""
    import lecture12
    from lecture12.grade import plain, worker

    source = Path(lecture12.__file__).parent
    folder = Path(folder)
    package = folder / "lecture12"
    package.mkdir(parents=True)
    stand_ins = {"checks": _CHECKS_EXTRA, "quiz": "", "widgets": ""}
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
    (package / "_grading.py").write_text(_GRADING, encoding="utf-8")
    for name, extra in stand_ins.items():
        (package / f"{name}.py").write_text(_STAND_IN.format(name=name, extra=extra), encoding="utf-8")
    runner = folder / "l12sandbox"
    runner.mkdir()
    (runner / "__init__.py").write_text('"""The code the grader\'s sandbox runs."""\n', encoding="utf-8")
    for module in (plain, worker):
        shutil.copy(module.__file__, runner / Path(module.__file__).name)
    compileall.compile_dir(folder, quiet=1)
    for path in folder.rglob("*"):
        path.chmod(0o755 if path.is_dir() else 0o644)
    folder.chmod(0o755)
    return folder
