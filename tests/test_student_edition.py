"""The student edition: solutions stubbed with hints, nothing of them left, and every check cell failing
with the checker's "not implemented yet" hint (not a traceback from inside the package)."""

from __future__ import annotations

import functools
import re
import shutil
from pathlib import Path

import nbformat
import numpy as np
import pytest
import support
from nbclient import NotebookClient

from lecture12 import checks, cli, editions

pytestmark = pytest.mark.slow  # runs the student edition in kernels

ROOT = Path(__file__).resolve().parent.parent
NOTEBOOKS = ROOT / "notebooks"
LECTURER_NOTE = "stress that the eigenvalues decide"
SOLUTION = re.compile(r"^\s*#+\s*BEGIN SOLUTION.*?^\s*#+\s*END SOLUTION[^\n]*$", re.S | re.M)


# --- a small synthetic course, built here so that the tests do not depend on the chapter notebooks ----


_cell = functools.partial(
    support.cell, slide_type="slide"
)  # every cell its own slide unless it says otherwise


SOLUTION_CELL = '''\
def closed_loop_matrix(A, B, K):
    """The closed-loop matrix of xdot = A x + B u under u = -K x."""
    ### BEGIN SOLUTION
    closed = A - B @ K
    return closed
    ### END SOLUTION


def is_exponentially_stable(A_cl, discrete=False):
    """Whether every eigenvalue is strictly inside the stable region."""
    eigenvalues = np.linalg.eigvals(A_cl)
    if discrete:
        ### BEGIN SOLUTION
        return bool(np.all(np.abs(eigenvalues) < 1.0))
        ### END SOLUTION
    ### BEGIN SOLUTION
    return bool(np.all(eigenvalues.real < 0.0))
    ### END SOLUTION
'''


def synthetic_notebook() -> nbformat.NotebookNode:
    notebook = nbformat.v4.new_notebook()
    notebook.metadata["kernelspec"] = {"name": "python3", "display_name": "Python 3", "language": "python"}
    notebook.metadata["widgets"] = {"state": {"leak": "closed = A - B @ K"}}
    notebook.metadata["solution_notes"] = "return bool(np.all(eigenvalues.real < 0.0))"
    solution = _cell("code", SOLUTION_CELL, slide_type="subslide", tags=["solution"], collapsed=True)
    solution.outputs = [nbformat.v4.new_output("stream", name="stdout", text="closed = A - B @ K\n")]
    solution.execution_count = 7
    written_answer = _cell(
        "markdown",
        "Why it works:\n### BEGIN SOLUTION\nThe eigenvalues of closed = A - B @ K decide everything.\n"
        "### END SOLUTION\n",
        slide_type="fragment",
        tags=["solution"],
        jupyter={"source_hidden": True},
    )
    graded = {"grade": True, "grade_id": "loop", "locked": True, "points": 2, "schema_version": 3}
    notebook.cells = [
        _cell("markdown", "# A tiny chapter\nLearning goals: build A - BK and test it."),
        _cell("code", "import numpy as np\nimport lecture12 as l12\nfrom lecture12 import checks"),
        _cell("markdown", "Write `closed_loop_matrix` and `is_exponentially_stable`.", tags=["exercise"]),
        solution,
        written_answer,
        _cell(
            "code",
            "checks.check_closed_loop_matrix(closed_loop_matrix)",
            slide_type="fragment",
            tags=["check"],
            nbgrader=graded | {"solution": False},
        ),
        _cell("code", "checks.check_is_exponentially_stable(is_exponentially_stable)", tags=["check"]),
        _cell("markdown", f"Lecturer: {LECTURER_NOTE}, the answer is A - B @ K.", slide_type="notes"),
        _cell("markdown", f"For the instructor only: {LECTURER_NOTE}.", tags=["instructor"]),
        _cell("code", "print('after the checks')", slide_type="skip"),
    ]
    nbformat.validate(notebook)
    return notebook


@pytest.fixture
def synthetic_course(tmp_path) -> Path:
    folder = tmp_path / "course"
    folder.mkdir()
    nbformat.write(synthetic_notebook(), folder / "05_tiny.ipynb")
    (folder / "solutions.py").write_text("closed = A - B @ K\n")  # not a notebook: never copied
    return folder


# --- helpers ------------------------------------------------------------------------------------------


def solution_lines(notebook: nbformat.NotebookNode) -> set[str]:
    """The non-trivial lines inside the solution regions of a notebook."""
    lines = set()
    for cell in notebook.cells:
        for region in SOLUTION.findall(cell.source):
            for line in region.splitlines()[1:-1]:
                text = line.strip()
                if len(text) >= 8 and not text.startswith("#") and text not in {"return K, P", "return A, B"}:
                    lines.add(text)
    return lines


def execute(notebook: nbformat.NotebookNode, folder: Path, *, allow_errors=True) -> nbformat.NotebookNode:
    """Run every cell; with ``allow_errors=False`` only cells tagged raises-exception may fail (Run All)."""
    client = NotebookClient(
        notebook,
        timeout=600,
        kernel_name="python3",
        allow_errors=allow_errors,
        resources={"metadata": {"path": str(folder)}},
    )
    client.execute()
    return notebook


def check_cells(notebook):
    return [cell for cell in notebook.cells if "check" in cell.metadata.get("tags", [])]


def errors(cell):
    return [output for output in cell.get("outputs", []) if output.output_type == "error"]


def checked_name(cell) -> str:
    match = re.search(r"check_(\w+)\(", cell.source)
    assert match, f"a check cell must call checks.check_<name>(...): {cell.source!r}"
    return match.group(1)


def assert_fails_with_hint(cell):
    name = checked_name(cell)
    found = errors(cell)
    assert found, f"the student's check cell for {name} did not fail: {cell.source!r}"
    error = found[0]
    assert error.ename == "CheckFailed", f"{name}: expected CheckFailed, got {error.ename}: {error.evalue}"
    assert error.evalue == "not implemented yet: " + checks.HINTS[name]
    shown = "\n".join(error.traceback)
    assert "File " not in shown and "lecture12/checks" not in shown, f"a raw traceback was shown:\n{shown}"


# --- the synthetic course -----------------------------------------------------------------------------


def test_solutions_become_hinted_stubs(synthetic_course, tmp_path):
    written = editions.write_student_edition(synthetic_course, tmp_path / "student")
    assert [p.name for p in written] == ["05_tiny.ipynb"]
    student = nbformat.read(written[0], as_version=4)
    source = student.cells[3].source
    assert "    raise NotImplementedError(\n" in source
    assert "        raise NotImplementedError(\n" in source  # the region's own indentation
    assert source.count("raise NotImplementedError") == 3
    added = set(source.splitlines()) - set(SOLUTION_CELL.splitlines())
    assert max(len(line) for line in added) <= editions.STUB_WIDTH  # the stubs need no sideways scrolling
    namespace = {"np": np}
    exec(compile(source, "student cell", "exec"), namespace)  # the stubs raise each hint, word for word
    with pytest.raises(NotImplementedError) as raised:
        namespace["closed_loop_matrix"](np.eye(2), np.ones((2, 1)), np.ones((1, 2)))
    assert str(raised.value) == checks.HINTS["closed_loop_matrix"]
    assert "BEGIN SOLUTION" not in source and "END SOLUTION" not in source
    assert '"""The closed-loop matrix of xdot = A x + B u under u = -K x."""' in source  # the prompt stays
    compile(source, "student cell", "exec")
    assert editions.REMOVED_NOTE in student.cells[4].source


def test_no_solution_text_anywhere(synthetic_course, tmp_path):
    instructor = synthetic_notebook()
    hidden = solution_lines(instructor)
    assert {"closed = A - B @ K", "return bool(np.all(eigenvalues.real < 0.0))"} <= hidden
    written = editions.write_student_edition(synthetic_course, tmp_path / "student")
    assert not (tmp_path / "student" / "solutions.py").exists()
    text = written[0].read_text()
    leaked = [line for line in hidden if line in text]
    assert not leaked, f"solution text left in the student edition: {leaked}"
    student = nbformat.read(written[0], as_version=4)
    assert set(student.metadata) <= set(editions.NOTEBOOK_METADATA)
    for cell in student.cells:
        assert set(cell.metadata) <= {"slideshow", "tags", "nbgrader"}
        assert "slideshow" in cell.metadata
        if cell.cell_type == "code":
            assert cell.outputs == [] and cell.execution_count is None
    assert student.cells[3].metadata["tags"] == ["solution"]
    # nbgrader's cell metadata stays (its release and this edition agree); the check cells let Run All go on
    assert student.cells[5].metadata["nbgrader"] == instructor.cells[5].metadata["nbgrader"]
    assert [c.metadata["tags"] for c in check_cells(student)] == [["check", editions.RAISES]] * 2


def test_notes_and_instructor_cells_are_dropped(synthetic_course, tmp_path):
    [path] = editions.write_student_edition(synthetic_course, tmp_path / "student")
    assert LECTURER_NOTE in (synthetic_course / "05_tiny.ipynb").read_text()
    assert LECTURER_NOTE not in path.read_text()
    student = nbformat.read(path, as_version=4)
    assert len(student.cells) == len(synthetic_notebook().cells) - 2
    assert not [c for c in student.cells if c.metadata["slideshow"]["slide_type"] == "notes"]


def test_student_checks_fail_with_the_hint(synthetic_course, tmp_path):
    outdir = tmp_path / "student"
    [path] = editions.write_student_edition(synthetic_course, outdir)
    notebook = execute(nbformat.read(path, as_version=4), outdir, allow_errors=False)
    cells = check_cells(notebook)
    assert len(cells) == 2
    for cell in cells:
        assert_fails_with_hint(cell)
    assert not errors(notebook.cells[3]), "the stubbed solution cell itself must run"
    assert notebook.cells[-1].outputs[0].text == "after the checks\n"


def test_instructor_checks_pass(synthetic_course):
    notebook = execute(nbformat.read(synthetic_course / "05_tiny.ipynb", as_version=4), synthetic_course)
    for cell in check_cells(notebook):
        assert not errors(cell), errors(cell)
        shown = cell.outputs[0]["data"]
        assert "passed" in shown["text/plain"] and "text/html" in shown


def test_cli_writes_the_edition(synthetic_course, tmp_path, capsys):
    assert cli.main(["--notebooks", str(synthetic_course), "student", str(tmp_path / "out")]) == 0
    assert "wrote 1 student notebooks" in capsys.readouterr().out
    assert (tmp_path / "out" / "05_tiny.ipynb").exists()


@pytest.mark.parametrize(
    ("source", "complaint"),
    [
        ("def f():\n    ### BEGIN SOLUTION\n    return 1\n", "has no '### END SOLUTION' after it"),
        ("def f():\n    return 1\n    ### END SOLUTION\n", "has no '### BEGIN SOLUTION' before it"),
        (
            "def f():\n    ### BEGIN SOLUTION\n    ### BEGIN SOLUTION\n    x = 1\n    ### END SOLUTION\n",
            "is still open",
        ),
        ("### BEGIN SOLUTION\nx = 1\n### END SOLUTION\n", "is not inside a function"),
        (
            "def helper():\n    ### BEGIN SOLUTION\n    x = 1\n    ### END SOLUTION\n",
            "helper(), which has no hint",
        ),
    ],
)
def test_bad_markers_are_refused(source, complaint):
    with pytest.raises(editions.EditionError, match=re.escape(complaint)):
        editions.strip_solutions(source, where="nb.ipynb, cell 3", hints={"f": "hint"})


def test_unbalanced_notebook_writes_nothing(tmp_path):
    notebook = synthetic_notebook()
    notebook.cells[3].source = notebook.cells[3].source.replace("    ### END SOLUTION\n", "", 1)
    (tmp_path / "course").mkdir()
    nbformat.write(notebook, tmp_path / "course" / "05_tiny.ipynb")
    with pytest.raises(editions.EditionError, match=r"05_tiny.ipynb, cell 3: .*still open"):
        editions.write_student_edition(tmp_path / "course", tmp_path / "student")
    assert not (tmp_path / "student").exists()


def test_refuses_to_overwrite_the_course(synthetic_course):
    with pytest.raises(ValueError, match="outdir must differ"):
        editions.write_student_edition(synthetic_course, synthetic_course)


# --- the real chapter notebooks -----------------------------------------------------------------------


def chapter_notebooks() -> list[Path]:
    return sorted(NOTEBOOKS.glob("[0-9][0-9]_*.ipynb")) if NOTEBOOKS.is_dir() else []


def with_exercises() -> list[Path]:
    return [p for p in chapter_notebooks() if check_cells(nbformat.read(p, as_version=4))]


@pytest.fixture(scope="module")
def student_edition(tmp_path_factory, course_edition) -> Path:
    outdir = tmp_path_factory.mktemp("student")
    shutil.copytree(course_edition, outdir, dirs_exist_ok=True)  # Run All runs in it
    return outdir


@pytest.mark.skipif(not chapter_notebooks(), reason="no chapter notebooks yet")
def test_real_edition_has_no_solution_text(student_edition):
    for path in chapter_notebooks():
        instructor = nbformat.read(path, as_version=4)
        text = (student_edition / path.name).read_text()
        leaked = [line for line in solution_lines(instructor) if line in text]
        assert not leaked, f"{path.name}: solution text left in the student edition: {leaked}"
        assert "BEGIN SOLUTION" not in text and "END SOLUTION" not in text
        student = nbformat.read(student_edition / path.name, as_version=4)
        notes = [c for c in instructor.cells if c.metadata["slideshow"]["slide_type"] == "notes"]
        assert notes, f"{path.name}: no speaker notes to drop"
        assert len(student.cells) == len(instructor.cells) - len(notes)
        for cell in student.cells:
            assert set(cell.metadata) <= {"slideshow", "tags", "nbgrader"}
            assert cell.metadata["slideshow"]["slide_type"] != "notes"
            if cell.cell_type == "code":
                assert cell.outputs == [] and cell.execution_count is None


@pytest.mark.parametrize("path", chapter_notebooks(), ids=lambda p: p.stem)
def test_real_student_run_all_reaches_every_cell(path, student_edition):
    """Run All, as JupyterLab and nbclient do it: only the cells tagged raises-exception may fail."""
    notebook = execute(
        nbformat.read(student_edition / path.name, as_version=4), student_edition, allow_errors=False
    )
    code = [cell for cell in notebook.cells if cell.cell_type == "code"]
    assert all(cell.execution_count for cell in code), f"{path.name}: Run All stopped early"
    assert check_cells(notebook), f"{path.name} has no exercise"
    for cell in check_cells(notebook):
        assert_fails_with_hint(cell)
    failed = [cell for cell in code if errors(cell)]
    assert all(editions.RAISES in cell.metadata["tags"] for cell in failed)


@pytest.mark.skipif(not with_exercises(), reason="no chapter notebook with exercises yet")
def test_one_instructor_notebook_passes_its_checks():
    path = with_exercises()[0]
    notebook = execute(nbformat.read(path, as_version=4), NOTEBOOKS)
    cells = check_cells(notebook)
    assert cells
    for cell in cells:
        assert not errors(cell), f"{path.name}: {errors(cell)[0].evalue}"
