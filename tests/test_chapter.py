"""The chapter model: every real chapter reads into roles, and each kind of malformed cell is refused."""

from __future__ import annotations

import copy
import re
from pathlib import Path

import nbformat
import pytest
from nbformat.v4 import new_notebook
from support import cell as _cell

from lecture12 import checks
from lecture12.chapter import (
    MARKER,
    ChapterError,
    Region,
    Role,
    course_notebooks,
    notebook_dir,
    read_chapter,
    solution_regions,
)

ROOT = Path(__file__).resolve().parent.parent
CHAPTERS = course_notebooks()


SOLUTION = "def f(x):\n    '''Double it.'''\n    ### BEGIN SOLUTION\n    return 2 * x\n    ### END SOLUTION\n"


def tiny(*cells) -> nbformat.NotebookNode:
    return new_notebook(cells=[_cell("md", "# Tiny", "slide"), _cell("code", "import numpy as np"), *cells])


# --- finding the chapters -------------------------------------------------------------------------


def test_the_course_has_ten_chapters_in_its_notebook_folder():
    assert list(CHAPTERS) == list(range(10))
    assert notebook_dir() == ROOT / "notebooks"
    assert all(path.parent == notebook_dir() for path in CHAPTERS.values())


def test_chapters_come_from_the_file_names(tmp_path):
    for name in ("00_index.ipynb", "00_physics.ipynb", "03_pid.ipynb", "notes.ipynb", "3x_pid.ipynb"):
        (tmp_path / name).write_text("{}")
    assert course_notebooks(tmp_path) == {0: tmp_path / "00_physics.ipynb", 3: tmp_path / "03_pid.ipynb"}
    (tmp_path / "03_pid_again.ipynb").write_text("{}")
    with pytest.raises(ValueError, match="chapter 3 has more than one notebook"):
        course_notebooks(tmp_path)


def test_a_missing_or_empty_folder_is_named(tmp_path):
    with pytest.raises(ValueError, match=re.escape(repr(str(tmp_path / "nope")))):
        course_notebooks(tmp_path / "nope")
    with pytest.raises(
        ValueError, match=rf"no chapter notebooks \(NN_slug.ipynb\) in {re.escape(repr(str(tmp_path)))}"
    ):
        course_notebooks(tmp_path)


# --- the real chapters ----------------------------------------------------------------------------


@pytest.fixture(params=sorted(CHAPTERS.items()), ids=lambda item: item[1].stem, scope="module")
def real(request):
    number, path = request.param
    return number, path, read_chapter(path)


def test_a_real_chapter_reads_into_roles(real):
    number, path, chapter = real
    assert (chapter.number, chapter.path, chapter.name) == (number, path, path.name)
    assert chapter.slug == path.stem.split("_", 1)[1]
    assert chapter.title.startswith(f"Chapter {number} ")
    assert [cell.index for cell in chapter.cells] == list(range(len(chapter.notebook.cells)))
    first_code = next(cell for cell in chapter.cells if cell.kind == "code")
    assert chapter.setup is first_code and chapter.setup.source.startswith("import numpy as np")
    (demo,) = chapter.cells_with(Role.DEMO)
    assert re.fullmatch(r"widgets\.\w+\(\)", demo.source.strip())
    (quiz,) = chapter.cells_with(Role.QUIZ)
    assert quiz.source.strip() == f"quiz.show({number})"
    for cell in chapter.cells:
        assert cell.role is (Role.NOTES if cell.slide_type == "notes" else cell.role)
        assert cell.instructor_only is (cell.role in {Role.NOTES, Role.INSTRUCTOR})
        assert bool(cell.regions) is (cell.role is Role.SOLUTION)


def test_a_real_chapters_exercises_pair_solutions_with_checkers(real):
    _, _, chapter = real
    assert chapter.exercises
    for exercise in chapter.exercises:
        assert exercise.check_cell.role is Role.CHECK and exercise.check_cell.tags == {"check"}
        assert callable(getattr(checks, exercise.checker))
        assert exercise.checker == "check_" + exercise.functions[0]
        assert exercise.functions == exercise.check_cell.checker_args
        assert exercise.grade_id == exercise.checker and exercise.points == 1  # tools/nbgrader_metadata.py
        (solution,) = exercise.solution_cells
        assert solution.index < exercise.check_cell.index
        assert solution.functions == exercise.functions and solution.grade_id == exercise.functions[0]
        lines = solution.lines
        for region in solution.regions:
            assert MARKER.match(lines[region.start])["which"] == "BEGIN"
            assert MARKER.match(lines[region.end])["which"] == "END"
            assert solution.enclosing_function(region) in exercise.functions
    solutions = {cell.index for exercise in chapter.exercises for cell in exercise.solution_cells}
    assert solutions == {cell.index for cell in chapter.cells_with(Role.SOLUTION)}


def test_a_notebook_node_reads_like_its_file(real):
    _, path, chapter = real
    node = nbformat.read(path, as_version=4)
    again = read_chapter(node, name=path.name)
    assert again.notebook is node
    assert (again.number, again.slug, again.title, again.cells) == (
        chapter.number,
        chapter.slug,
        chapter.title,
        chapter.cells,
    )


def _with_nbgrader(notebook, *, drop_tags: bool, points: float = 2.0):
    """The notebook with nbgrader metadata on every exercise cell, as the grader's script writes it."""
    chapter = read_chapter(notebook, name="09_x.ipynb")
    marked = copy.deepcopy(notebook)
    for cell in chapter.cells_with(Role.SOLUTION, Role.CHECK):
        solution = cell.role is Role.SOLUTION
        meta = {"grade": not solution, "grade_id": f"id-{cell.index}", "locked": not solution}
        meta |= {"schema_version": 3, "solution": solution} | ({} if solution else {"points": points})
        marked.cells[cell.index].metadata["nbgrader"] = meta
        if drop_tags:
            marked.cells[cell.index].metadata.pop("tags")
    return chapter, read_chapter(marked, name="09_x.ipynb")


@pytest.mark.parametrize("drop_tags", [False, True], ids=["tags and nbgrader", "nbgrader only"])
def test_nbgrader_metadata_and_tags_agree(real, drop_tags):
    _, path, _ = real
    plain, marked = _with_nbgrader(nbformat.read(path, as_version=4), drop_tags=drop_tags)
    assert [cell.role for cell in marked.cells] == [cell.role for cell in plain.cells]
    assert [cell.regions for cell in marked.cells] == [cell.regions for cell in plain.cells]
    for before, after in zip(plain.exercises, marked.exercises, strict=True):
        assert (after.checker, after.functions) == (before.checker, before.functions)
        assert [c.index for c in after.solution_cells] == [c.index for c in before.solution_cells]
        assert after.grade_id == f"id-{after.check_cell.index}" and after.points == 2.0
        assert after.check_cell.locked and not after.solution_cells[0].locked


# --- rules on small notebooks ---------------------------------------------------------------------


def test_markers_with_any_number_of_hashes_are_one_rule():
    source = (
        "def f():\n  # BEGIN SOLUTION\n  x = 1\n  #### END SOLUTION\n  ## BEGIN SOLUTION\n  ##END SOLUTION"
    )
    assert solution_regions(source) == (Region(1, 3), Region(4, 5))


def test_roles_from_tags_slide_types_and_the_import_cell():
    chapter = read_chapter(
        tiny(
            _cell("md", "Write f.", tags=["exercise"]),
            _cell("code", SOLUTION, tags=["solution"]),
            _cell("code", "checks.check_f(f)", tags=["check"]),
            _cell("code", "import math"),  # only the first import cell is the setup
            _cell("md", "Say this.", "notes"),
            _cell("md", "For the instructor.", tags=["instructor"]),
            _cell("code", "widgets.p_gain()", tags=["demo"]),
            _cell("code", "quiz.show(2)", tags=["quiz"]),
        ),
        name="02_tiny.ipynb",
    )
    roles = [cell.role for cell in chapter.cells]
    assert roles == [
        Role.LESSON,
        Role.SETUP,
        Role.LESSON,
        Role.SOLUTION,
        Role.CHECK,
        Role.LESSON,
        Role.NOTES,
        Role.INSTRUCTOR,
        Role.DEMO,
        Role.QUIZ,
    ]
    assert (chapter.number, chapter.slug, chapter.title) == (2, "tiny", "Tiny")
    assert [cell.index for cell in chapter.cells if cell.instructor_only] == [6, 7]
    (exercise,) = chapter.exercises
    assert (exercise.grade_id, exercise.checker, exercise.functions) == ("check_f", "check_f", ("f",))
    hidden = chapter.cells[3].replace_regions(lambda region, indent: f"{indent}...\n")
    assert hidden == "def f(x):\n    '''Double it.'''\n    ...\n"


def test_the_checker_call_may_be_spelled_through_the_package():
    chapter = read_chapter(
        tiny(
            _cell("code", SOLUTION, tags=["solution"]),
            _cell("code", "l12.checks.check_f(f, x)", tags=["check"]),
        )
    )
    check = chapter.cells[3]
    assert (check.checker, check.checker_args) == ("check_f", ("f", "x"))


def test_a_student_cell_that_does_not_parse_still_has_its_functions():
    chapter = read_chapter(tiny(_cell("code", "def f(x):\n    return (\n", tags=["solution"])))
    assert chapter.cells[2].functions == ("f",)


MALFORMED = {
    "unclosed region": (
        [_cell("code", "def f():\n    ### BEGIN SOLUTION\n    return 1\n", tags=["solution"])],
        r"cell 2: line 2 opens a solution region without closing it",
    ),
    "nested region": (
        [_cell("code", "def f():\n    # BEGIN SOLUTION\n    ## BEGIN SOLUTION\n", tags=["solution"])],
        r"cell 2: line 3 opens a solution region while the one opened on line 2 is still open",
    ),
    "end without begin": (
        [_cell("code", "def f():\n    return 1\n    ### END SOLUTION\n", tags=["solution"])],
        r"cell 2: line 3 closes a solution region that was not opened",
    ),
    "marker outside a solution cell": (
        [_cell("code", "def f():\n    ### BEGIN SOLUTION\n    return 1\n    ### END SOLUTION\n")],
        r"cell 2: a solution marker on line 2 is outside a solution cell",
    ),
    "marker in a markdown lesson": (
        [_cell("md", "Hidden:\n## BEGIN SOLUTION\nthe answer\n## END SOLUTION")],
        r"cell 2: a solution marker on line 2 is outside a solution cell",
    ),
    "a line nbgrader would take for a marker": (
        [_cell("md", "Put your code between `### BEGIN SOLUTION` and the end.")],
        r"cell 2: line 1 mentions a solution marker but is not one",
    ),
    "check cell without a checker": (
        [_cell("code", "print(f(2))", tags=["check"])],
        r"cell 2: a check cell must call checks.check_<name>\(<function>\)",
    ),
    "check cell with two checkers": (
        [_cell("code", "checks.check_f(f)\nchecks.check_g(g)", tags=["check"])],
        r"cell 2: a check cell calls one checker",
    ),
    "unknown slide type": (
        [_cell("md", "x", "sldie")],
        r"cell 2: slideshow.slide_type 'sldie' is unknown",
    ),
    "two role tags": (
        [_cell("code", "widgets.p_gain()", tags=["demo", "quiz"])],
        r"cell 2: tags \['demo', 'quiz'\] give it more than one role",
    ),
    "a markdown demo": (
        [_cell("md", "widgets.p_gain()", tags=["demo"])],
        r"cell 2: a demo cell must be a code cell",
    ),
    "nbgrader and tag disagree": (
        [_cell("code", "checks.check_f(f)", tags=["check"], nbgrader={"solution": True, "grade_id": "a"})],
        r"cell 2: nbgrader metadata makes it a solution cell but its tag makes it a check cell",
    ),
    "old nbgrader schema": (
        [_cell("code", SOLUTION, tags=["solution"], nbgrader={"solution": True, "schema_version": 1})],
        r"cell 2: metadata.nbgrader.schema_version is 1",
    ),
    "negative points": (
        [_cell("code", "checks.check_f(f)", nbgrader={"grade": True, "points": -1})],
        r"cell 2: metadata.nbgrader.points must be a number >= 0",
    ),
    "bad grade_id": (
        [_cell("code", SOLUTION, nbgrader={"solution": True, "grade_id": "two words"})],
        r"cell 2: metadata.nbgrader.grade_id must be letters",
    ),
    "duplicate grade_id": (
        [
            _cell("code", SOLUTION, tags=["solution"]),
            _cell("code", "checks.check_f(f)", tags=["check"]),
            _cell("code", "checks.check_f(f)", tags=["check"]),
        ],
        r"cell 4: grade_id 'check_f' is also the grade_id of cell 3",
    ),
}


@pytest.mark.parametrize("cells, complaint", MALFORMED.values(), ids=MALFORMED.keys())
def test_a_malformed_cell_is_refused_by_notebook_and_cell(cells, complaint):
    with pytest.raises(ChapterError, match=r"^04_bad\.ipynb, " + complaint) as failure:
        read_chapter(tiny(*cells), name="04_bad.ipynb")
    assert failure.value.notebook == "04_bad.ipynb" and isinstance(failure.value.cell, int)


def test_a_file_that_is_not_a_notebook_is_named(tmp_path):
    (tmp_path / "03_pid.ipynb").write_text("not json")
    with pytest.raises(ChapterError, match=re.escape(str(tmp_path / "03_pid.ipynb")) + ": cannot read"):
        read_chapter(tmp_path / "03_pid.ipynb")
    with pytest.raises(TypeError, match="source"):
        read_chapter(42)
