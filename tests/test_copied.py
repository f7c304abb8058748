"""A solution that pastes a package function's source is told apart from one written by hand."""

from __future__ import annotations

import importlib
import inspect
import io
import re
import textwrap
import tokenize

import pytest
from support.grade_bank import DELEGATE, WRONG, body, reference_solution

from lecture12.chapter import course_notebooks, read_chapter
from lecture12.grade.copied import copied_from_package
from lecture12.grade.exercises import EXERCISES


def _object(dotted: str):
    module, _, attr = dotted.rpartition(".")
    return getattr(importlib.import_module(module), attr)


def _pasted(dotted: str, function: str) -> str:
    """What a student pastes: ``inspect.getsource`` of the package object, renamed to the exercise."""
    source = textwrap.dedent(inspect.getsource(_object(dotted)))
    name = dotted.rpartition(".")[2]
    return re.sub(rf"^(def|class) {name}\b", rf"\1 {function}", source, count=1, flags=re.M)


def _rename(source: str, names: dict[str, str]) -> str:
    """Rename identifiers (NAME tokens that are not attributes), leaving strings and comments alone."""
    tokens = list(tokenize.generate_tokens(io.StringIO(source).readline))
    out = []
    for i, token in enumerate(tokens):
        after_dot = i > 0 and tokens[i - 1].string == "."
        if token.type == tokenize.NAME and token.string in names and not after_dot:
            token = token._replace(string=names[token.string])
        out.append(token)
    return tokenize.untokenize(out)


PAIRS = [(function, dotted) for function, entry in EXERCISES.items() for dotted in entry.delegated]


@pytest.fixture(scope="module")
def solutions():
    """Each exercise's reference solution (def line and body), as the instructor wrote it."""
    found = {}
    for path in course_notebooks().values():
        chapter = read_chapter(path)
        for exercise in chapter.exercises:
            head, reference = reference_solution(chapter, exercise)
            found[exercise.functions[0]] = (head, reference)
    return found


@pytest.mark.parametrize(("function", "dotted"), PAIRS, ids=[f"{f}-{d}" for f, d in PAIRS])
def test_the_source_of_a_package_function_pasted_under_the_exercise_name_is_a_copy(function, dotted):
    found = copied_from_package(_pasted(dotted, function), function)
    assert found is not None and _object(found) is _object(dotted), found


def test_renaming_the_variables_and_rewriting_the_docstring_still_copies():
    source = _pasted("lecture12.riccati_recursion", "riccati_recursion")
    source = _rename(source, {"K": "gains", "P": "costs", "Qf": "terminal", "t": "step", "np": "numpy_"})
    source = re.sub(r'"""[\s\S]*?"""', '"""My own recursion."""  # written by me', source, count=1)
    source = re.sub(r"\) -> [^:]+:", "):", source, count=1)  # drop the return annotation
    assert "costs[N]" in source and "import numpy as numpy_" not in source
    assert copied_from_package(source, "riccati_recursion") == "lecture12.riccati_recursion"


def test_a_copy_hidden_in_a_helper_under_another_name_is_found():
    helper = _pasted("lecture12.closed_loop", "my_helper")
    source = helper + "\n\ndef closed_loop_matrix(A, B, K):\n    return my_helper(A, B, K)\n"
    assert copied_from_package(source, "closed_loop_matrix") == "lecture12.closed_loop"
    # the same copy checked against an exercise whose package functions are others is not reported
    assert copied_from_package(source, "linearize_drone") is None


def test_a_copy_that_changes_the_computation_is_not_a_copy():
    source = _pasted("lecture12.closed_loop", "closed_loop_matrix").replace(
        "return A - B @ K", "return A + B @ K"
    )
    assert "A + B @ K" in source
    assert copied_from_package(source, "closed_loop_matrix") is None


def test_the_reference_solutions_and_the_bank_are_not_copies(solutions):
    assert set(solutions) == set(EXERCISES)
    for function, (head, reference) in solutions.items():
        assert copied_from_package(f"{head}\n{reference}\n", function) is None, function
        for wrong in WRONG[function] + DELEGATE[function]:  # calling the package is not pasting it
            assert copied_from_package(f"{head}\n{body(wrong)}\n", function) is None, (function, wrong)


@pytest.mark.parametrize("source", ["def broken(:\n", "x = 1\n", "", "def f():\n    pass\n", "\x00"])
def test_a_cell_that_does_not_parse_or_defines_nothing_copies_nothing(source):
    assert copied_from_package(source, "riccati_recursion") is None


def test_bad_arguments_are_named():
    with pytest.raises(TypeError, match="source must be"):
        copied_from_package(b"def f(): pass", "riccati_recursion")
    with pytest.raises(TypeError, match="function must be"):
        copied_from_package("", 3)
    with pytest.raises(ValueError, match="function must be one of the exercises .* got 'riccati'"):
        copied_from_package("", "riccati")
