"""nbgrader accepts the course: the notebooks carry its cell metadata, and its real commands run on them."""

from __future__ import annotations

import csv
import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import nbformat
import pytest

from lecture12.chapter import Role, course_notebooks, read_chapter

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "tools"))
import nbgrader_metadata  # noqa: E402

pytestmark = pytest.mark.slow  # nbgrader's commands on the course


def test_notebooks_carry_nbgrader_metadata_in_sync():
    assert nbgrader_metadata.main(["--check"]) == 0, "run: python tools/nbgrader_metadata.py"
    for path in course_notebooks().values():
        chapter = read_chapter(path)
        notebook = nbformat.read(path, as_version=4)
        ids = []
        for exercise in chapter.exercises:
            check = notebook.cells[exercise.check_cell.index].metadata["nbgrader"]
            assert check["grade"] and check["locked"] and check["points"] > 0 and check["schema_version"] == 3
            ids.append(check["grade_id"])
            for cell in exercise.solution_cells:
                solution = notebook.cells[cell.index].metadata["nbgrader"]
                assert solution["solution"] and not solution["grade"]
                ids.append(solution["grade_id"])
        assert len(ids) == len(set(ids)), f"{path.name}: grade_ids are not unique"


def test_check_fails_on_a_stale_notebook_and_the_script_fixes_it(tmp_path):
    for path in course_notebooks().values():
        shutil.copy(path, tmp_path / path.name)
    target = tmp_path / "03_pid.ipynb"
    notebook = nbformat.read(target, as_version=4)
    for cell in notebook.cells:
        cell.metadata.pop("nbgrader", None)
    nbformat.write(notebook, target)
    assert nbgrader_metadata.main(["--check", str(tmp_path)]) == 1
    assert nbgrader_metadata.main([str(tmp_path)]) == 0
    assert nbgrader_metadata.main(["--check", str(tmp_path)]) == 0
    assert target.read_text() == (ROOT / "notebooks" / "03_pid.ipynb").read_text()


def _nbgrader(course: Path, *args: str) -> subprocess.CompletedProcess:
    path = os.pathsep.join([str(Path(sys.executable).parent), os.environ.get("PATH", "")])
    env = dict(os.environ, OPENBLAS_NUM_THREADS="1", MPLBACKEND="Agg", PATH=path)  # nbgrader runs alembic
    result = subprocess.run(
        [sys.executable, "-m", "nbgrader", *args], cwd=course, env=env, capture_output=True, text=True
    )
    assert result.returncode == 0, f"nbgrader {' '.join(args)} failed:\n{result.stdout}\n{result.stderr}"
    return result


#: what nbgrader's release version puts where a solution was
NBGRADER_STUB = {"# YOUR CODE HERE", "raise NotImplementedError()"}


def _assert_same_hidden(path: Path, release_path: Path, edition_path: Path) -> None:
    """The student edition and nbgrader's release version hide the same lines and keep the same ones."""
    chapter = read_chapter(path)
    release = nbformat.read(release_path, as_version=4)
    edition = read_chapter(edition_path)
    hidden = set()
    for cell in chapter.cells_with(Role.SOLUTION):
        for region in cell.regions:
            hidden |= {line.strip() for line in cell.lines[region.start + 1 : region.end] if line.strip()}
    assert hidden, f"{path.name}: no solution lines"
    by_id = {cell.metadata.get("nbgrader", {}).get("grade_id"): cell for cell in release.cells}
    for cell in chapter.cells_with(Role.SOLUTION):
        inside = {i for region in cell.regions for i in range(region.start, region.end + 1)}
        visible = [line for i, line in enumerate(cell.lines) if i not in inside]
        released = [
            line for line in by_id[cell.grade_id].source.splitlines() if line.strip() not in NBGRADER_STUB
        ]
        (student,) = [c for c in edition.cells_with(Role.SOLUTION) if c.grade_id == cell.grade_id]
        stubbed = _without_stubs(student.lines)
        assert released == visible == stubbed, f"{path.name}: {cell.grade_id} differs"
        assert not hidden & {line.strip() for line in released + stubbed}
    shown_release = {line.strip() for cell in release.cells for line in cell.source.splitlines()}
    shown_edition = {line.strip() for cell in edition.cells for line in cell.lines}
    assert hidden & shown_release == hidden & shown_edition, f"{path.name}: they hide different lines"


def _without_stubs(lines: list[str]) -> list[str]:
    """A student cell's lines without its ``raise NotImplementedError(...)`` stubs (of one or more lines)."""
    kept, inside = [], False
    for line in lines:
        if not inside and line.strip().startswith("raise NotImplementedError("):
            inside = not line.rstrip().endswith(")")
            continue
        if inside:
            inside = line.strip() != ")"
            continue
        kept.append(line)
    return kept


def _with_solution(release: Path, function: str, body: str | None, target: Path) -> None:
    notebook = nbformat.read(release, as_version=4)
    chapter = read_chapter(notebook, name=release.name)
    for cell in chapter.cells_with(Role.SOLUTION):
        if function in cell.functions and body is not None:
            head = cell.source.splitlines()[0]
            notebook.cells[cell.index].source = head + "\n" + body
    target.parent.mkdir(parents=True, exist_ok=True)
    nbformat.write(notebook, target)


@pytest.mark.skipif(shutil.which("true") is None, reason="needs a POSIX shell")
def test_nbgrader_generates_autogrades_and_exports_the_course(tmp_path):
    pytest.importorskip("nbgrader")
    course = tmp_path / "course"
    (course / "source").mkdir(parents=True)
    (course / "nbgrader_config.py").write_text(
        "c = get_config()\nc.CourseDirectory.course_id = 'lecture12'\nc.ExecutePreprocessor.timeout = 120\n"
    )
    paths = course_notebooks()
    for path in paths.values():
        folder = course / "source" / path.stem
        folder.mkdir()
        shutil.copy(path, folder / path.name)
    # one command for the whole course: nbgrader globs the assignment id and adds each one to its database
    _nbgrader(course, "generate_assignment", "*", "--force")
    for path in paths.values():
        assert (course / "release" / path.stem / path.name).exists()
    wrong = {
        "pid_loop": "    return np.zeros(steps + 1), np.zeros(steps)",
        "closed_loop_matrix": "    return A + B @ K",
    }
    expected = {}
    for number in (3, 5):
        path = paths[number]
        release = course / "release" / path.stem / path.name
        functions = [ex.functions[0] for ex in read_chapter(path).exercises]
        points = float(len(functions))
        for student, kind in (("ref", "reference"), ("wrong", "wrong"), ("stub", "stub")):
            target = course / "submitted" / student / path.stem / path.name
            if kind == "reference":
                target.parent.mkdir(parents=True, exist_ok=True)
                shutil.copy(path, target)
                expected[(path.stem, student)] = (points, points)
            elif kind == "wrong":
                _with_solution(release, functions[0], wrong[functions[0]], target)
                expected[(path.stem, student)] = (points - 1, points)
            else:
                _with_solution(release, functions[0], None, target)
                expected[(path.stem, student)] = (0.0, points)
        if number == 5:  # the wrong student's second exercise is right: one of two points
            reference = read_chapter(path).exercises[1].solution_cells[0].source
            body = "\n".join(line for line in reference.splitlines()[1:] if "SOLUTION" not in line)
            wrong_target = course / "submitted" / "wrong" / path.stem / path.name
            _with_solution(wrong_target, functions[1], body, wrong_target)
            expected[(path.stem, "wrong")] = (1.0, 2.0)
        else:
            expected[(path.stem, "wrong")] = (0.0, 1.0)
    _nbgrader(course, "autograde", "*", "--create", "--force")  # every submitted chapter of every student
    _nbgrader(course, "export", "--to", str(course / "grades.csv"))
    with open(course / "grades.csv", newline="") as handle:
        exported = {
            (row["assignment"], row["student_id"]): (float(row["score"]), float(row["max_score"]))
            for row in csv.DictReader(handle)
            if row["assignment"] in ("03_pid", "05_eigenvalues")
        }
    assert exported == expected

    from lecture12 import grade

    rows = grade.grade(course / "submitted", tmp_path / "ours", log=lambda _: None)
    ours = {}
    for row in rows:
        if row.status != "missing":
            key = (Path(row.notebook).stem, row.student)
            score, total = ours.get(key, (0.0, 0.0))
            ours[key] = (score + row.score, total + row.max_score)
    assert ours == expected
    assert json.loads((tmp_path / "ours" / "ref" / "results.json").read_text())["score"] == 3.0
