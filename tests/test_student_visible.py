"""Nothing a student sees gives a quiz answer away or talks to the lecturer.

Student-visible cells: every cell of the student edition (``lecture12.editions``), and every cell of the
instructor notebooks in ``notebooks/`` except speaker notes (``slideshow.slide_type: notes``), since a
self-learner opens those notebooks from a clone. A quiz answer is a right choice or its explanation from the
bank, or a long sentence of that explanation; a lecturer directive is text addressed to the instructor.
"""

import re
from pathlib import Path

import nbformat
import pytest

from lecture12 import editions, quiz

NOTEBOOKS = sorted((Path(__file__).resolve().parent.parent / "notebooks").glob("[0-9][0-9]_*.ipynb"))

#: phrases addressed to the lecturer, not to the student
DIRECTIVES = [
    r"\bpoint out\b",
    r"\bstress (?:that|the|how|why)\b",
    r"\bemphasi[sz]e\b",
    r"\bstudents (?:often|usually|tend|may|will|should|see|ask|forget)\b",
    r"\b(?:ask|tell|show|remind) (?:the|your) (?:class|room|students|audience)\b",
    r"\bfor the room\b",
    r"\b(?:instructor|lecturer)\b",
    r"\*\*answer:?\*\*",
    r"\bquiz answer\b",
]


def _flat(text: str) -> str:
    return re.sub(r"\s+", " ", text).strip().lower()


def _answers() -> list[tuple[str, str]]:
    """(where, text) for every right choice, right explanation and long sentence of an explanation."""
    found = []
    for chapter in quiz.CHAPTERS:
        for question in quiz.load(chapter).questions:
            where = f"chapter {chapter} question {question.number}"
            explanation = question.feedback[question.answer]
            found.append((where, question.choices[question.answer]))
            found.append((where, explanation))
            found += [(where, s) for s in re.split(r"(?<=[.:;])\s+", explanation) if len(s) >= 60]
    return [(where, _flat(text)) for where, text in found]


ANSWERS = _answers()


def leaks(source: str) -> list[str]:
    """What in this cell's text gives an answer away or talks to the lecturer."""
    text = _flat(source)
    found = [f"the answer of {where}: {answer[:50]}..." for where, answer in ANSWERS if answer in text]
    found += [f"a lecturer directive ({pattern})" for pattern in DIRECTIVES if re.search(pattern, text)]
    return found


def _visible_instructor_cells(notebook):
    return [c for c in notebook.cells if c.metadata.get("slideshow", {}).get("slide_type") != "notes"]


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda path: path.name)
def test_instructor_notebook_shows_no_answer_and_no_directive(path):
    notebook = nbformat.read(path, as_version=4)
    problems = {
        i: leaks(c.source) for i, c in enumerate(notebook.cells) if c in _visible_instructor_cells(notebook)
    }
    assert not {i: p for i, p in problems.items() if p}, problems


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda path: path.name)
def test_no_answer_anywhere_in_the_instructor_notebook_not_even_in_its_notes(path):
    # the answer comes from the quiz widget after a Check (and goes to the decks' notes via answer_notes)
    notebook = nbformat.read(path, as_version=4)
    for cell in notebook.cells:
        assert not [p for p in leaks(cell.source) if p.startswith("the answer")], cell.source[:80]


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda path: path.name)
def test_student_edition_shows_no_answer_and_no_directive(path):
    student = editions.student_notebook(nbformat.read(path, as_version=4), name=path.name)
    problems = {i: leaks(c.source) for i, c in enumerate(student.cells)}
    assert not {i: p for i, p in problems.items() if p}, problems


def test_the_leak_detector_can_fail():
    question = quiz.load(3).questions[0]
    assert leaks(f"**Answer:** {question.choices[question.answer]}")
    assert leaks("Some text.\n\n" + question.feedback[question.answer].replace(" ", "\n", 3))
    assert leaks("Students often ask why the gains run backward.")
    assert leaks("Point out that the pole is repeated.")
    assert not leaks("The integral term keeps growing while any error remains.")
