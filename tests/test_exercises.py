"""The per-exercise table (lecture12/grade/exercises.py) against the notebooks, checkers and hidden cases."""

from __future__ import annotations

from collections import Counter

import pytest

from lecture12 import checks
from lecture12.chapter import course_notebooks, read_chapter
from lecture12.grade import Course, GradeError, exercises, graded_function, hidden


def _notebook_exercises() -> Counter:
    return Counter(
        graded_function(exercise)
        for path in course_notebooks().values()
        for exercise in read_chapter(path).exercises
    )


def test_every_notebook_exercise_has_exactly_one_entry_and_every_entry_one_exercise():
    found = _notebook_exercises()
    assert [function for function, count in found.items() if count != 1] == []
    assert list(found) == list(exercises.EXERCISES)  # the same exercises, in the order of the chapters
    assert set(checks.CHECKERS) == set(exercises.EXERCISES)


def test_a_second_entry_for_one_exercise_is_refused():
    entry = exercises.EXERCISES["pid_loop"]
    with pytest.raises(ValueError, match="'pid_loop' has two entries"):
        exercises.table(entry, entry)
    with pytest.raises(ValueError, match="positive weights"):
        exercises.table(exercises.Entry("pid_loop", (), (exercises.Group("checks", 0, "none"),)))


def test_hidden_cases_are_drawn_for_exactly_the_entries_with_a_hidden_group():
    with_hidden = [f for f, entry in exercises.EXERCISES.items() if exercises.HIDDEN in entry.groups]
    cases = hidden.draw(7)
    assert list(cases) == with_hidden
    assert all(cases[function] for function in with_hidden)
    assert repr(hidden.draw(7)) == repr(cases)  # the seed decides
    assert repr(hidden.draw(8)) != repr(cases)


@pytest.mark.parametrize("points", [1.0, 3.0, 0.25])
def test_the_groups_share_the_points_and_only_passed_groups_earn(points):
    for function, entry in exercises.EXERCISES.items():
        everything = exercises.score(function, points, {group.name: True for group in entry.groups})
        assert sum(group.score for group in everything) == pytest.approx(points)
        assert [group.name for group in everything] == [group.name for group in entry.groups]
        nothing = exercises.score(function, points, {})
        assert [group.score for group in nothing] == [0.0] * len(entry.groups)
    split = exercises.score("pid_loop", points, {"checks": True, "hidden": False})
    assert [(g.name, g.passed, g.score, g.max_score) for g in split] == [
        ("checks", True, points / 2, points / 2),
        ("hidden", False, 0.0, points / 2),
    ]
    with pytest.raises(KeyError, match="function must be one of the exercises"):
        exercises.score("no_such_exercise", points, {})


def test_the_grader_refuses_a_course_with_an_exercise_the_table_lacks(tmp_path):
    source = course_notebooks()[5]
    text = source.read_text(encoding="utf-8")
    text = text.replace("def closed_loop_matrix(", "def closed_loop_matrix_v2(")
    text = text.replace(
        "check_closed_loop_matrix(closed_loop_matrix)", "check_closed_loop_matrix(closed_loop_matrix_v2)"
    )
    (tmp_path / source.name).write_text(text, encoding="utf-8")
    with pytest.raises(
        GradeError, match=r"closed_loop_matrix_v2\(\) has no entry in lecture12/grade/exercises.py"
    ):
        Course(tmp_path)
