"""The chapter notebooks: one per chapter, thin, committed clean, and built the way DEVELOPERS.md says."""

import re
import subprocess
from pathlib import Path

import pytest

from lecture12.chapter import Role, course_notebooks, read_chapter
from lecture12.widgets import FACTORIES

ROOT = Path(__file__).resolve().parent.parent
CHAPTERS = course_notebooks()
NOTEBOOKS = list(CHAPTERS.values())
FACTORY_OF_CHAPTER = {chapter: name for name, (_, chapter) in FACTORIES.items()}
IMPORT_CELL = "import numpy as np\n\nimport lecture12 as l12\nfrom lecture12 import checks, quiz, widgets"
SLIDE_TYPES = {"slide", "subslide", "fragment", "skip", "notes", "-"}


def test_ten_chapters_in_order():
    assert list(CHAPTERS) == list(range(10))
    assert [path.name[:3] for path in NOTEBOOKS] == [f"{n:02d}_" for n in range(10)]


def test_readme_links_every_chapter():
    readme = (ROOT / "README.md").read_text()
    for path in NOTEBOOKS:
        assert f"notebooks/{path.name}" in readme, path.name


def test_no_checkpoints_or_copies_are_tracked():
    tracked = subprocess.run(
        ["git", "ls-files"], cwd=ROOT, capture_output=True, text=True
    ).stdout.splitlines()
    assert tracked, "not a git checkout"
    assert not [f for f in tracked if ".ipynb_checkpoints" in f or re.search(r"-Copy\d*\.ipynb$", f)]


@pytest.fixture(params=NOTEBOOKS, ids=lambda path: path.name)
def chapter(request):
    return read_chapter(request.param)


@pytest.fixture
def notebook(chapter):
    return chapter.number, chapter.notebook


def code_cells(nb):
    return [cell for cell in nb.cells if cell.cell_type == "code"]


def test_committed_without_outputs(notebook):
    _, nb = notebook
    for cell in code_cells(nb):
        assert cell.outputs == [] and cell.execution_count is None, cell.source[:60]
    assert "widgets" not in nb.metadata


def test_title_goals_and_things_to_try(notebook):
    _, nb = notebook
    first = nb.cells[0]
    assert first.cell_type == "markdown" and first.source.startswith("# ")
    # learning goals: "After this chapter you can" and a list of them, in the title cell
    assert "this chapter you can" in first.source
    assert len(re.findall(r"^- ", first.source, re.M)) >= 3
    text = "\n".join(cell.source for cell in nb.cells if cell.cell_type == "markdown").lower()
    assert "things to try" in text


def test_one_import_cell_first_then_short_calls(chapter):
    code = [cell for cell in chapter.cells if cell.kind == "code"]
    assert chapter.setup is code[0] and code[0].source.strip() == IMPORT_CELL
    for cell in code[1:]:
        assert not re.search(r"^\s*(import|from \S+ import)\b", cell.source, re.M), cell.source
        assert "plt." not in cell.source and "matplotlib" not in cell.source, (
            "plotting belongs in the package"
        )
        if cell.role is not Role.SOLUTION:
            assert len(cell.source.strip().splitlines()) <= 4, cell.source


def test_every_cell_has_a_slide_type(notebook):
    _, nb = notebook
    for cell in nb.cells:
        assert cell.metadata.get("slideshow", {}).get("slide_type") in SLIDE_TYPES, cell.source[:60]


def test_demo_quiz_and_exercise_cells(chapter):
    number = chapter.number
    (demo,) = chapter.cells_with(Role.DEMO)
    assert demo.source.strip() == f"widgets.{FACTORY_OF_CHAPTER[number]}()"
    (quiz,) = chapter.cells_with(Role.QUIZ)
    assert quiz.source.strip() == f"quiz.show({number})"
    assert [cell for cell in chapter.cells if "exercise" in cell.tags]
    solutions, checks = chapter.cells_with(Role.SOLUTION), chapter.cells_with(Role.CHECK)
    assert solutions and checks
    for cell in solutions:
        assert len(cell.regions) >= 1
        assert re.match(r"def \w+\(", cell.source) and cell.functions
    for cell in checks:
        assert re.fullmatch(r"checks\.check_\w+\(\w+\)", cell.source.strip()), cell.source
        assert len(cell.checker_args) == 1
    assert {f for e in chapter.exercises for f in e.functions} == {f for c in solutions for f in c.functions}


def test_no_function_defined_outside_the_exercises(chapter):
    for cell in chapter.cells:
        if cell.kind == "code" and cell.role is not Role.SOLUTION:
            assert not re.search(r"^\s*(def|class) ", cell.source, re.M), cell.source
