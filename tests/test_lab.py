"""The student's own copy of ``lecture12 lab``: made once, then merged as on the hub (git, nbgitpuller)."""

from __future__ import annotations

import nbformat
import pytest

from lecture12 import lab

FIRST, SECOND = "00_you_know_the_physics.ipynb", "01_state_space.ipynb"


@pytest.fixture(scope="module")
def edition(course_edition):
    return course_edition  # read only: the tests copy it


def _first_cell(path):
    return nbformat.read(path, as_version=4).cells[0].source


def _change_first_cell(path, text):
    notebook = nbformat.read(path, as_version=4)
    notebook.cells[0].source = text
    nbformat.write(notebook, path)


@pytest.mark.slow
def test_the_copy_is_made_then_merged_keeping_what_the_student_changed(tmp_path, edition):
    installed, folder = tmp_path / "installed", tmp_path / "home" / "lecture12"
    installed.mkdir()
    for notebook in edition.glob("*.ipynb"):
        (installed / notebook.name).write_bytes(notebook.read_bytes())
    assert lab.sync(lab.copy_notebooks(installed), folder).startswith("copied the course into")
    assert sorted(p.name for p in folder.glob("*.ipynb")) == sorted(p.name for p in edition.glob("*.ipynb"))
    assert lab.sync(lab.copy_notebooks(installed), folder).startswith("your copy of the course")

    _change_first_cell(folder / FIRST, "my own notes")
    (folder / SECOND).unlink()  # deleted by the student: it comes back, as on the hub
    for name in (FIRST, SECOND):  # a newer edition changes both
        _change_first_cell(installed / name, "EDITION TWO " + _first_cell(installed / name))
    said = lab.sync(lab.copy_notebooks(installed), folder)
    assert said.startswith("updated") and "keep your version" in said
    assert _first_cell(folder / FIRST) == "my own notes"
    assert _first_cell(folder / SECOND).startswith("EDITION TWO")


def test_a_folder_that_lab_did_not_make_is_refused_naming_dir(tmp_path, edition):
    (tmp_path / "mine").mkdir()
    (tmp_path / "mine" / "thesis.tex").write_text("do not touch")
    with pytest.raises(lab.LabError, match=r"^--dir: .*mine' exists and is not a copy of the course"):
        lab.sync(lab.copy_notebooks(edition), tmp_path / "mine")
    assert [p.name for p in (tmp_path / "mine").iterdir()] == ["thesis.tex"]
    (tmp_path / "empty").mkdir()  # an empty folder is fine
    assert lab.sync(lab.copy_notebooks(edition), tmp_path / "empty").startswith("copied")
