"""What must not be in a student's reach: the lines of the reference solutions, and the quiz answer key.

A *reference solution line* is a line inside a ``### BEGIN SOLUTION`` region of an instructor notebook that
says something: not blank, not only a comment or a bracket, at least ``MIN_LENGTH`` characters once
stripped, and not also a line of the student edition (a line the student is shown is not a secret).
"""

from __future__ import annotations

import re
from pathlib import Path

import nbformat

from lecture12.chapter import course_notebooks, read_chapter

ROOT = Path(__file__).resolve().parents[2]
NOTEBOOKS = ROOT / "notebooks"
MIN_LENGTH = 12
_TRIVIAL = re.compile(r"^(#.*|[\[\](){}:,\s]*|return \w+|pass|else:)$")


def solution_lines(notebooks: Path = NOTEBOOKS) -> dict[str, str]:
    """``{line: "<notebook>: <function>"}`` for every reference-solution line of the instructor notebooks."""
    from lecture12 import editions

    found = {}
    for path in course_notebooks(notebooks).values():
        chapter = read_chapter(path)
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


#: Reference-solution lines that are also lines of the package's own code, which every student's kernel
#: imports: the laws the course teaches and then uses (a student may call ``l12.laws.riccati_recursion``
#: anyway), the checkers' own reference (chapter 3's PID loop, the self-check's yardstick), and idioms.
#: They cannot be kept from a student whose kernel runs the package, so the search leaves them out; this
#: pin says exactly which, and a test fails when the set changes either way.
IN_THE_PACKAGE = {
    "Ad = np.array([[1.0, dt], [0.0, 1.0]])": "checks/_pid.py (the checker's reference loop)",
    "x = np.array([x0, v0], dtype=float)": "checks/_pid.py (the checker's reference loop)",
    "integral = 0.0": "checks/_pid.py (the checker's reference loop)",
    "for _ in range(steps):": "checks/_pid.py (the checker's reference loop)",
    "integral += x[0] * dt": "checks/_pid.py (the checker's reference loop)",
    "return np.array(positions), np.array(controls)": "checks/_pid.py (the checker's reference loop)",
    "return A - B @ K": "stability.py (closed_loop, public)",
    "if discrete:": "plots.py, checks/_stability.py (an idiom)",
    "return -kp * (x - x_d) - kd * (xdot - xdot_d) + xddot_d": "laws.py (the tracking law, public)",
    "n, m = B.shape": "laws.py, stability.py, ... (an idiom)",
    "for t in range(N - 1, -1, -1):": "laws.py (riccati_recursion, public), checks/_lqr.py",
}


#: Reference-solution lines that the course's own dependencies also hold, verbatim: textbook lines a
#: student's venv has whatever we do. Pinned like :data:`IN_THE_PACKAGE` (a test checks the set).
IN_THE_LIBRARIES = {
    "x = np.asarray(x, dtype=float)": "scipy/_lib/cobyqa/problem.py",
    "A = np.array([[0.0, 1.0], [0.0, 0.0]])": "scipy/signal/_ltisys.py (the double integrator)",
    "B = np.array([[0.0], [1.0]])": "scipy/signal/_ltisys.py (the double integrator)",
}
LIBRARIES = ("numpy", "scipy", "control", "matplotlib")


def library_coincidences(lines: dict[str, str]) -> set[str]:
    """The solution lines that occur in the Python source of the course's numerical dependencies."""
    import importlib

    found = set()
    for name in LIBRARIES:
        for path in Path(importlib.import_module(name).__file__).parent.rglob("*.py"):
            text = path.read_text(errors="replace")
            found |= {line for line in lines if line in text}
    return found


def package_coincidences(lines: dict[str, str]) -> set[str]:
    """The solution lines that occur in the package's Python source."""
    sources = [p.read_text() for p in (ROOT / "lecture12").rglob("*.py")]
    return {line for line in lines if any(line in text for text in sources)}


def secret_lines() -> dict[str, str]:
    """The reference-solution lines no student may read: all but those the package or its libraries hold."""
    shared = set(IN_THE_PACKAGE) | set(IN_THE_LIBRARIES)
    return {line: where for line, where in solution_lines().items() if line not in shared}


def quiz_key() -> dict[str, str]:
    """The quiz bank's key as text a student could search for: every choice's feedback (it says whether
    the choice is right), ``{feedback: "chapter N, question i"}``."""
    import json

    key = {}
    for path in sorted((ROOT / "lecture12" / "quizzes").glob("chapter_*.json")):
        for i, question in enumerate(json.loads(path.read_text())["questions"]):
            for choice in question["choices"]:
                key[choice["feedback"]] = f"{path.name}, question {i}"
    return key
