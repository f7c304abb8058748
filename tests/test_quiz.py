"""The chapter quizzes: the data files, the pure grader, and the widget driven headless."""

import html
import json
import shutil

import ipywidgets
import pytest

from lecture12 import quiz

CHAPTERS = list(quiz.CHAPTERS)


def feedback_shows(widget: quiz.Quiz, text: str) -> bool:
    """Whether the feedback area shows ``text`` (it is HTML-escaped there)."""
    return html.escape(text, quote=False) in widget.feedback.value


def pick(widget: quiz.Quiz, index: int) -> str:
    widget.choices.value = index
    widget.check.click()
    return widget.feedback.value


# --- the data -------------------------------------------------------------------------------------------


def test_every_chapter_has_a_quiz_file_and_nothing_else():
    names = sorted(path.name for path in quiz.QUIZ_DIR.glob("*.json"))
    assert names == [f"chapter_{n:02d}.json" for n in CHAPTERS]


@pytest.mark.parametrize("chapter", CHAPTERS)
def test_chapter_loads_with_four_distinct_choices_and_one_answer(chapter):
    question = quiz.load(chapter)
    assert question.chapter == chapter
    assert len(question.choices) == len(question.feedback) == 4
    assert len(set(question.choices)) == 4
    assert len(set(question.feedback)) == 4, "every choice needs its own explanation"
    assert [quiz.grade(question, i).correct for i in range(4)].count(True) == 1
    assert quiz.grade(question, question.answer).correct


@pytest.mark.parametrize("chapter", CHAPTERS)
def test_choices_are_plain_text_and_wrong_feedback_does_not_give_the_answer_away(chapter):
    question = quiz.load(chapter)
    for text in question.choices:
        assert "$" not in text and "\\" not in text, "RadioButtons labels do not render LaTeX"
    right = question.choices[question.answer]
    for i, explanation in enumerate(question.feedback):
        if i != question.answer:
            assert right not in explanation
            assert f"answer is {quiz.LETTERS[question.answer]}" not in explanation


def test_loaded_question_is_immutable():
    question = quiz.load(0)
    with pytest.raises(AttributeError):
        question.answer = 0


#: A phrase of the choice that the lecture says is right, per chapter: catches a wrong "answer" index.
ANSWER_KEY = {
    0: "uses the known dynamics to design a feedback policy",
    1: "A (n×n) says how the state evolves on its own",
    2: "With k > 0 the push always points back",
    3: "Add an integral term",
    4: "Stable, but not asymptotically stable",
    5: "strictly negative real part",
    6: "acceleration the desired trajectory itself demands",
    7: "gentler",
    8: "dynamic programming",
    9: "Linearize at an equilibrium",
}


@pytest.mark.parametrize("chapter", CHAPTERS)
def test_the_marked_answer_is_the_one_the_lecture_gives(chapter):
    question = quiz.load(chapter)
    assert [ANSWER_KEY[chapter] in text for text in question.choices] == [
        i == question.answer for i in range(4)
    ]


def test_lecture_facts_are_carried_over():
    # Spot checks against the lecture's own worked numbers and wording.
    assert "$K_d = 0$" in quiz.load(5).feedback[2] and r"\pm i" in quiz.load(5).feedback[2]
    assert r"1 \to 1.5 \to 1.6" in quiz.load(8).feedback[2] and r"0.5 \to 0.6" in quiz.load(8).feedback[2]
    assert r"$\dot x = 0$" in quiz.load(3).feedback[0]  # at rest the D term is zero


# --- grading --------------------------------------------------------------------------------------------


def test_grade_returns_the_chosen_choices_own_explanation():
    question = quiz.load(2)
    for i in range(4):
        result = quiz.grade(question, i)
        assert result == quiz.Feedback(
            choice=i, correct=i == question.answer, explanation=question.feedback[i]
        )


@pytest.mark.parametrize("bad", [-1, 4, 10])
def test_grade_rejects_an_out_of_range_choice(bad):
    with pytest.raises(ValueError, match="choice_index"):
        quiz.grade(quiz.load(0), bad)


@pytest.mark.parametrize("bad", [None, 1.0, "1", True])
def test_grade_rejects_a_non_integer_choice(bad):
    with pytest.raises(TypeError, match="choice_index"):
        quiz.grade(quiz.load(0), bad)


def test_grade_rejects_something_that_is_not_a_question():
    with pytest.raises(TypeError, match="question"):
        quiz.grade({"answer": 0}, 0)


@pytest.mark.parametrize("bad", [-1, 10, 12])
def test_bad_chapter_number_is_a_value_error_naming_chapter(bad):
    for function in (quiz.load, quiz.show, quiz.answer_notes):
        with pytest.raises(ValueError, match=r"chapter must be one of 0\.\.9, got"):
            function(bad)


@pytest.mark.parametrize("bad", ["3", 3.0, None, True])
def test_non_integer_chapter_is_a_type_error_naming_chapter(bad):
    with pytest.raises(TypeError, match="chapter"):
        quiz.load(bad)


# --- malformed data files -------------------------------------------------------------------------------


@pytest.fixture
def quiz_dir(tmp_path):
    """A copy of chapter 3's file in a scratch folder, plus a helper to rewrite it."""
    source = quiz.QUIZ_DIR / "chapter_03.json"
    target = tmp_path / "chapter_03.json"
    shutil.copy(source, target)

    def write(edit):
        data = json.loads(source.read_text(encoding="utf-8"))
        edit(data)
        target.write_text(json.dumps(data), encoding="utf-8")

    return tmp_path, write


def test_a_copied_file_loads_from_another_directory(quiz_dir):
    folder, _ = quiz_dir
    assert quiz.load(3, directory=folder) == quiz.load(3)
    assert quiz.load(3, directory=str(folder)) == quiz.load(3)


def _delete(*keys):
    def edit(data):
        target = data
        for key in keys[:-1]:
            target = target[key]
        del target[keys[-1]]

    return edit


def _set(value, *keys):
    def edit(data):
        target = data
        for key in keys[:-1]:
            target = target[key]
        target[keys[-1]] = value

    return edit


MALFORMED = {
    "missing answer": (_delete("answer"), "'answer'"),
    "missing question": (_delete("question"), "'question'"),
    "misspelt field": (lambda data: data.update(anwser=1), "'anwser'"),
    "answer out of range": (_set(4, "answer"), "'answer'"),
    "answer not an int": (_set("D", "answer"), "'answer'"),
    "answer is a bool": (_set(True, "answer"), "'answer'"),
    "wrong chapter": (_set(4, "chapter"), "'chapter'"),
    "empty question": (_set("  ", "question"), "'question'"),
    "three choices": (lambda data: data["choices"].pop(), "'choices'"),
    "choices not a list": (_set("A, B, C, D", "choices"), "'choices'"),
    "choice not an object": (_set("just text", "choices", 1), "'choices[1]'"),
    "missing feedback": (_delete("choices", 2, "feedback"), "'choices[2].feedback'"),
    "feedback not text": (_set(42, "choices", 0, "feedback"), "'choices[0].feedback'"),
    "extra choice field": (_set(True, "choices", 1, "correct"), "'choices[1].correct'"),
    "repeated feedback": (
        lambda data: data["choices"][3].update(feedback=data["choices"][1]["feedback"]),
        "'choices[3].feedback'",
    ),
    "repeated text": (
        lambda data: [choice.update(text="Same.") for choice in data["choices"][:2]],
        "'choices[1].text'",
    ),
}


@pytest.mark.parametrize("case", MALFORMED, ids=list(MALFORMED))
def test_malformed_file_names_the_field(quiz_dir, case):
    folder, write = quiz_dir
    edit, field = MALFORMED[case]
    write(edit)
    with pytest.raises(quiz.QuizDataError, match="chapter_03.json") as error:
        quiz.load(3, directory=folder)
    assert field in str(error.value)
    assert isinstance(error.value, ValueError)


def test_invalid_json_and_missing_file_are_clear(tmp_path):
    (tmp_path / "chapter_03.json").write_text('{"chapter": 3,', encoding="utf-8")
    with pytest.raises(quiz.QuizDataError, match="chapter_03.json is not valid JSON"):
        quiz.load(3, directory=tmp_path)
    with pytest.raises(quiz.QuizDataError, match="no quiz for chapter 4"):
        quiz.load(4, directory=tmp_path)
    (tmp_path / "chapter_05.json").write_text("[1, 2]", encoding="utf-8")
    with pytest.raises(quiz.QuizDataError, match="JSON object"):
        quiz.load(5, directory=tmp_path)


# --- speaker notes --------------------------------------------------------------------------------------


@pytest.mark.parametrize("chapter", CHAPTERS)
def test_answer_notes_give_the_right_answer_and_why(chapter):
    question = quiz.load(chapter)
    notes = quiz.answer_notes(chapter)
    letter = quiz.LETTERS[question.answer]
    assert notes.startswith(f"**Quiz answer: {letter}.** {question.choices[question.answer]}")
    assert question.feedback[question.answer] in notes
    for i in set(range(4)) - {question.answer}:
        assert question.feedback[i] not in notes


# --- the widget, driven headless ------------------------------------------------------------------------


def test_widget_starts_with_nothing_selected_and_math_capable_text():
    widget = quiz.show(5)
    assert isinstance(widget, ipywidgets.VBox)
    assert isinstance(widget.prompt, ipywidgets.HTMLMath)
    assert isinstance(widget.feedback, ipywidgets.HTMLMath)
    assert isinstance(widget.choices, ipywidgets.RadioButtons)
    assert widget.choices.value is None and widget.choices.index is None
    assert r"$A_{cl}$" in widget.prompt.value
    assert widget.choices.options[1][0].startswith("B. ")
    assert widget.feedback.value == ""
    assert widget.reveal.layout.display == "none"
    # Long choices wrap: the quiz carries a scoped style that lets radio labels grow.
    assert ".lecture12-quiz .widget-radio-box label" in widget.children[0].value
    assert "lecture12-quiz" in widget._dom_classes


@pytest.mark.parametrize("chapter", CHAPTERS)
def test_right_answer_is_accepted(chapter):
    widget = quiz.show(chapter)
    shown = pick(widget, widget.question.answer)
    assert "Right!" in shown and "Not quite" not in shown
    assert feedback_shows(widget, widget.question.feedback[widget.question.answer])


@pytest.mark.parametrize("chapter", CHAPTERS)
def test_each_wrong_answer_gets_its_own_feedback(chapter):
    widget = quiz.show(chapter)
    question = widget.question
    shown = {}
    for i in set(range(4)) - {question.answer}:
        shown[i] = pick(widget, i)
        assert "Not quite." in shown[i] and "Right!" not in shown[i]
        assert feedback_shows(widget, question.feedback[i])
        for j in set(range(4)) - {i}:
            assert not feedback_shows(widget, question.feedback[j]), "only the chosen choice's feedback"
        assert widget.reveal.layout.display is None, "Show answer is offered after a wrong try"
    assert len(set(shown.values())) == 3


def test_index_and_value_drive_the_same_choice():
    widget = quiz.show(3)
    widget.choices.index = widget.question.answer
    assert widget.choices.value == widget.question.answer
    widget.check.click()
    assert "Right!" in widget.feedback.value


def test_check_without_a_selection_asks_for_one():
    widget = quiz.show(0)
    widget.check.click()
    assert quiz.NO_SELECTION in widget.feedback.value
    assert "Right!" not in widget.feedback.value and "Not quite" not in widget.feedback.value


def test_show_answer_reveals_it_and_a_new_pick_clears_the_old_verdict():
    widget = quiz.show(7)
    question = widget.question
    wrong = (question.answer + 1) % 4
    pick(widget, wrong)
    assert f"answer is {quiz.LETTERS[question.answer]}" not in widget.feedback.value
    widget.reveal.click()
    assert f"The answer is {quiz.LETTERS[question.answer]}." in widget.feedback.value
    assert feedback_shows(widget, question.feedback[question.answer])
    widget.choices.value = question.answer
    assert widget.feedback.value == ""
    widget.check.click()
    assert "Right!" in widget.feedback.value
    assert widget.reveal.layout.display == "none"


def test_html_special_characters_are_escaped_for_the_feedback_area(quiz_dir):
    folder, write = quiz_dir
    write(_set(r"Here $a < b$ & $c > d$.", "choices", 0, "feedback"))
    widget = quiz.show(3, directory=folder)
    pick(widget, 0)
    assert r"$a &lt; b$ &amp; $c &gt; d$" in widget.feedback.value
