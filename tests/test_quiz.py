"""The chapter quizzes: the bank's data, the pure grader, the shuffle, and the widget driven headless."""

import functools
import html
import json
import re
import shutil

import ipywidgets
import pytest

from lecture12 import quiz
from lecture12._quizbank import LECTURE_ASKS

CHAPTERS = list(quiz.CHAPTERS)
BANK = {chapter: quiz.load(chapter) for chapter in CHAPTERS}
QUESTIONS = [question for bank in BANK.values() for question in bank.questions]
IDS = [f"ch{q.chapter}q{q.number}" for q in QUESTIONS]


@pytest.fixture(autouse=True)
def _records_in_tmp(tmp_path, monkeypatch):
    """A quiz appends its records to the current folder: keep every test's in its own temp folder."""
    monkeypatch.chdir(tmp_path)


def feedback_shows(view, text: str) -> bool:
    """Whether the feedback area shows ``text`` (it is HTML-escaped there)."""
    return html.escape(text, quote=False) in view.feedback.value


def pick(view, index: int) -> str:
    view.choices.value = index
    view.check.click()
    return view.feedback.value


# --- the bank -------------------------------------------------------------------------------------------


def test_every_chapter_has_a_quiz_file_and_nothing_else():
    names = sorted(path.name for path in quiz.QUIZ_DIR.glob("*.json"))
    assert names == [f"chapter_{n:02d}.json" for n in CHAPTERS]


@pytest.mark.parametrize("chapter", CHAPTERS)
def test_each_chapter_has_the_lecture_question_and_three_more_with_a_number_and_a_prediction(chapter):
    kinds = [question.kind for question in BANK[chapter].questions]
    assert len(kinds) >= 4
    if chapter in LECTURE_ASKS:
        assert kinds[0] == "lecture" and kinds.count("lecture") == 1
    else:  # the lecture text asks no question of its own in this chapter
        assert "lecture" not in kinds
    assert "number" in kinds, "at least one question asks for a number the student works out"
    assert "predict" in kinds, "at least one question asks what a plot or a widget setting will do"
    assert [q.number for q in BANK[chapter].questions] == list(range(1, len(kinds) + 1))


@pytest.mark.parametrize("question", QUESTIONS, ids=IDS)
def test_four_distinct_choices_each_with_its_own_feedback_and_one_answer(question):
    assert len(question.choices) == len(question.feedback) == 4
    assert len(set(question.choices)) == 4
    assert len(set(question.feedback)) == 4, "every choice needs its own explanation"
    assert [quiz.grade(question, i).correct for i in range(4)].count(True) == 1
    for text in question.choices:
        assert "$" not in text and "\\" not in text, "RadioButtons labels do not render LaTeX"


@pytest.mark.parametrize("question", QUESTIONS, ids=IDS)
def test_wrong_feedback_does_not_give_the_answer_away(question):
    right = question.choices[question.answer]
    for i, explanation in enumerate(question.feedback):
        if i != question.answer:
            assert right not in explanation
            assert f"answer is {quiz.LETTERS[question.answer]}" not in explanation


@pytest.mark.parametrize("question", QUESTIONS, ids=IDS)
def test_distractors_are_about_as_long_as_the_answer(question):
    right = len(question.choices[question.answer])
    for i, text in enumerate(question.choices):
        if i != question.answer:
            assert 0.5 * right <= len(text) <= 2.0 * right, (text, question.choices[question.answer])


def _strategy_scores(questions=QUESTIONS) -> dict[str, float]:
    """What a student scores over the bank (the whole bank by default) by a rule that ignores the content."""

    def score(pick_index) -> float:
        return sum(pick_index(q) == q.answer for q in questions) / len(questions)

    scores = {
        "always the longest": score(lambda q: max(range(4), key=lambda i: len(q.choices[i]))),
        "always the shortest": score(lambda q: min(range(4), key=lambda i: len(q.choices[i]))),
    }
    for index, letter in enumerate(quiz.LETTERS):
        scores[f"always {letter}"] = score(lambda q, index=index: index)
    scores["the lone term or formula"] = _cue_score(questions)
    return scores


#: a formula a choice carries: a token with a letter or digit and one of these symbols (d/Kp, t²/2, √q)
_FORMULA = re.compile(r"\S*[/√²×≤≥]\S*")


@functools.cache
def _chapter_terms(chapter: int) -> frozenset[str]:
    """The chapter's terms: what its markdown cells set in bold (**Hurwitz**, **detectable**)."""
    from lecture12.chapter import course_notebooks, read_chapter

    text = " ".join(cell.source for cell in read_chapter(course_notebooks()[chapter]).cells)
    return frozenset(t.strip().lower() for t in re.findall(r"\*\*([^*$]+)\*\*", text) if len(t.strip()) > 3)


def _cue_marks(choice: str, terms: frozenset[str]) -> set[str]:
    tokens = (token.strip(".,;:()") for token in _FORMULA.findall(choice))
    formulas = {token for token in tokens if re.search(r"[A-Za-z0-9]", token)}
    return formulas | {term for term in terms if term in choice.lower()}


def _cue_score(questions) -> float:
    """Pick the choice that alone carries most of the chapter's terms and formulas (ties split evenly).

    A student who knows only which words the chapter made bold, and that answers quote formulas, scores
    this much; it stays low when a distractor carries the same term, misapplied.
    """
    terms = {chapter: _chapter_terms(chapter) for chapter in {q.chapter for q in questions}}
    total = 0.0
    for q in questions:
        marks = [_cue_marks(choice, terms[q.chapter]) for choice in q.choices]
        lone = [len(marks[i] - set().union(*(marks[j] for j in range(4) if j != i))) for i in range(4)]
        tied = [i for i in range(4) if lone[i] == max(lone)]
        total += (q.answer in tied) / len(tied)
    return total / len(questions)


def test_no_strategy_that_ignores_the_content_scores_above_35_percent():
    scores = _strategy_scores()
    print(f"\nquiz bank: {len(QUESTIONS)} questions; scores of content-blind strategies:")
    for name, value in scores.items():
        print(f"  {name:<26} {value:6.1%}")
    assert max(scores.values()) <= 0.35, scores


def test_the_strategy_test_can_fail():
    # The bank as it was before the rewrite (the right choice always the longest) must be caught.
    longest = [max(range(4), key=lambda i: len(q.choices[i])) for q in QUESTIONS]
    rigged = [
        quiz.Question(q.chapter, q.number, q.kind, q.question, q.choices, q.feedback, best)
        for q, best in zip(QUESTIONS, longest, strict=True)
    ]
    scores = _strategy_scores(rigged)
    assert scores["always the longest"] == 1.0 and max(scores.values()) > 0.35
    # and a bank whose right choice alone names a chapter term is caught by the cue strategy
    cued = [
        quiz.Question(
            q.chapter, q.number, q.kind, q.question,
            tuple(c + (" (Hurwitz, √q)" if i == q.answer else "") for i, c in enumerate(q.choices)),
            q.feedback, q.answer,
        )
        for q in QUESTIONS
    ]  # fmt: skip
    scores = _strategy_scores(cued)
    assert scores["the lone term or formula"] > 0.8 and max(scores.values()) > 0.35


def test_loaded_questions_are_immutable():
    with pytest.raises(AttributeError):
        BANK[0].questions[0].answer = 0


#: A phrase of the choice that the lecture says is right, per chapter: catches a wrong "answer" index.
ANSWER_KEY = {
    0: "uses the known dynamics to design a feedback policy",
    1: "A (n×n) says how the state evolves on its own",
    2: "With k > 0 the push always points back",
    3: "Add an integral term",
    4: "Stable, but neither asymptotically",
    5: "strictly negative real part",
    6: "acceleration the reference itself needs",
    7: "gentler",
    8: "dynamic programming",
    9: "Linearize at an equilibrium",
}


@pytest.mark.parametrize("chapter", CHAPTERS)
def test_the_marked_answer_of_the_lecture_question_is_the_one_the_lecture_gives(chapter):
    question = BANK[chapter].questions[0]
    assert [ANSWER_KEY[chapter] in text for text in question.choices] == [
        i == question.answer for i in range(4)
    ]


def test_lecture_facts_are_carried_over():
    def right(chapter, number):
        question = BANK[chapter].questions[number - 1]
        return question.feedback[question.answer]

    assert r"$\dot x = 0$" in next(f for f in BANK[3].questions[0].feedback if "damping" in f)
    assert r"\pm i" in " ".join(BANK[5].questions[0].feedback)
    assert "LaSalle" in right(4, 3) and "(K + K^\\top)/2" in right(4, 2)
    assert "detectable" in right(7, 3) and "stabilizable" in right(7, 3)


# --- the shuffle ----------------------------------------------------------------------------------------


def test_the_shuffle_is_fixed_and_is_a_permutation_of_the_file():
    assert quiz.shuffle_order(3, 2) == quiz.shuffle_order(3, 2)
    for q in QUESTIONS:
        data = json.loads((quiz.QUIZ_DIR / f"chapter_{q.chapter:02d}.json").read_text(encoding="utf-8"))
        entry = data["questions"][q.number - 1]
        order = quiz.shuffle_order(q.chapter, q.number)
        assert list(q.choices) == [entry["choices"][k]["text"] for k in order]
        assert q.choices[q.answer] == entry["choices"][entry["answer"]]["text"]
    orders = {tuple(quiz.shuffle_order(q.chapter, q.number)) for q in QUESTIONS}
    assert len(orders) > 5, "each question gets its own order"


# --- grading --------------------------------------------------------------------------------------------


def test_grade_returns_the_chosen_choices_own_explanation():
    question = BANK[2].questions[1]
    for i in range(4):
        assert quiz.grade(question, i) == quiz.Feedback(
            choice=i, correct=i == question.answer, explanation=question.feedback[i]
        )


@pytest.mark.parametrize("bad", [-1, 4, 10])
def test_grade_rejects_an_out_of_range_choice(bad):
    with pytest.raises(ValueError, match="choice_index"):
        quiz.grade(BANK[0].questions[0], bad)


@pytest.mark.parametrize("bad", [None, 1.0, "1", True])
def test_grade_rejects_a_non_integer_choice(bad):
    with pytest.raises(TypeError, match="choice_index"):
        quiz.grade(BANK[0].questions[0], bad)


def test_grade_rejects_something_that_is_not_a_question():
    with pytest.raises(TypeError, match="question"):
        quiz.grade({"answer": 0}, 0)


@pytest.mark.parametrize("bad", [-1, 10, 12])
def test_bad_chapter_number_is_a_value_error_naming_chapter(bad):
    for function in (quiz.load, quiz.show, quiz.answer_notes, quiz.static_html):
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


Q = "questions"
MALFORMED = {
    "missing questions": (_delete(Q), "'questions'"),
    "no questions": (_set([], Q), "'questions'"),
    "misspelt field": (lambda data: data.update(qestions=1), "'qestions'"),
    "missing answer": (_delete(Q, 1, "answer"), "'questions[1].answer'"),
    "missing question": (_delete(Q, 2, "question"), "'questions[2].question'"),
    "misspelt question field": (lambda data: data[Q][0].update(anwser=1), "'questions[0].anwser'"),
    "answer out of range": (_set(4, Q, 0, "answer"), "'questions[0].answer'"),
    "answer not an int": (_set("D", Q, 0, "answer"), "'questions[0].answer'"),
    "answer is a bool": (_set(True, Q, 0, "answer"), "'questions[0].answer'"),
    "unknown kind": (_set("essay", Q, 1, "kind"), "'questions[1].kind'"),
    "lecture question not first": (_set("objective", Q, 0, "kind"), "'questions'"),
    "two lecture questions": (_set("lecture", Q, 2, "kind"), "'questions'"),
    "wrong chapter": (_set(4, "chapter"), "'chapter'"),
    "empty question": (_set("  ", Q, 1, "question"), "'questions[1].question'"),
    "repeated question": (
        lambda data: [question.update(question="Same?") for question in data[Q][1:3]],
        "'questions[2].question'",
    ),
    "three choices": (lambda data: data[Q][1]["choices"].pop(), "'questions[1].choices'"),
    "choices not a list": (_set("A, B, C, D", Q, 0, "choices"), "'questions[0].choices'"),
    "choice not an object": (_set("just text", Q, 0, "choices", 1), "'questions[0].choices[1]'"),
    "missing feedback": (_delete(Q, 0, "choices", 2, "feedback"), "'questions[0].choices[2].feedback'"),
    "feedback not text": (_set(42, Q, 0, "choices", 0, "feedback"), "'questions[0].choices[0].feedback'"),
    "extra choice field": (_set(True, Q, 0, "choices", 1, "correct"), "'questions[0].choices[1].correct'"),
    "latex in a choice": (_set(r"$\dot x$", Q, 0, "choices", 1, "text"), "'questions[0].choices[1].text'"),
    "repeated feedback": (
        lambda data: data[Q][0]["choices"][3].update(feedback=data[Q][0]["choices"][1]["feedback"]),
        "'questions[0].choices[3].feedback'",
    ),
    "repeated text": (
        lambda data: [choice.update(text="Same.") for choice in data[Q][0]["choices"][:2]],
        "'questions[0].choices[1].text'",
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


def test_the_lecture_kind_follows_the_lecture_text(tmp_path):
    """Chapters 0 to 8 of the lecture end with a question; Chapter 9 asks none, so its quiz claims none."""
    assert LECTURE_ASKS == frozenset(range(9))
    for chapter in LECTURE_ASKS:
        assert BANK[chapter].questions[0].kind == "lecture"
    data = json.loads((quiz.QUIZ_DIR / "chapter_09.json").read_text(encoding="utf-8"))
    data["questions"][0]["kind"] = "lecture"
    (tmp_path / "chapter_09.json").write_text(json.dumps(data), encoding="utf-8")
    with pytest.raises(quiz.QuizDataError, match="the lecture asks none in chapter 9"):
        quiz.load(9, directory=tmp_path)


def test_invalid_json_and_missing_file_are_clear(tmp_path):
    (tmp_path / "chapter_03.json").write_text('{"chapter": 3,', encoding="utf-8")
    with pytest.raises(quiz.QuizDataError, match="chapter_03.json is not valid JSON"):
        quiz.load(3, directory=tmp_path)
    with pytest.raises(quiz.QuizDataError, match="no quiz for chapter 4"):
        quiz.load(4, directory=tmp_path)
    (tmp_path / "chapter_05.json").write_text("[1, 2]", encoding="utf-8")
    with pytest.raises(quiz.QuizDataError, match="JSON object"):
        quiz.load(5, directory=tmp_path)


# --- speaker notes and the static slide view ------------------------------------------------------------


@pytest.mark.parametrize("chapter", CHAPTERS)
def test_answer_notes_give_every_right_answer_and_why_in_displayed_order(chapter):
    notes = quiz.answer_notes(chapter)
    position = 0
    for question in BANK[chapter].questions:
        letter = quiz.LETTERS[question.answer]
        head = f"**Question {question.number}: answer {letter}.** {question.choices[question.answer]}"
        found = notes.find(head, position)
        assert found >= position, head
        position = found
        assert question.feedback[question.answer] in notes
        for i in set(range(4)) - {question.answer}:
            assert question.feedback[i] not in notes


@pytest.mark.parametrize("chapter", CHAPTERS)
def test_static_html_shows_every_question_with_the_displayed_letters_and_no_answer(chapter):
    page = quiz.static_html(chapter)
    assert page.startswith("<div class='lecture12-quiz'>")
    for question in BANK[chapter].questions:
        assert html.escape(question.question, quote=False) in page
        items = "".join(f"<li>{html.escape(choice, quote=False)}</li>" for choice in question.choices)
        assert f"<ol type='A'>{items}</ol>" in page
        for explanation in question.feedback:
            assert html.escape(explanation, quote=False) not in page
    assert "Check" not in page and "Show answer" not in page


# --- the widget, driven headless ------------------------------------------------------------------------


def test_widget_shows_every_question_with_nothing_selected_and_a_score():
    widget = quiz.show(5)
    assert isinstance(widget, ipywidgets.VBox)
    assert len(widget.questions) == len(BANK[5].questions)
    assert f"Score: first try 0 of {len(widget.questions)}; 0 of" in widget.score.value
    for view in widget.questions:
        assert isinstance(view.prompt, ipywidgets.HTMLMath)
        assert isinstance(view.feedback, ipywidgets.HTMLMath)
        assert isinstance(view.choices, ipywidgets.RadioButtons)
        assert view.choices.value is None and view.choices.index is None
        assert view.feedback.value == ""
        assert view.reveal.layout.display == "none"
    assert r"$A_{cl}$" in widget.questions[0].prompt.value
    assert widget.questions[0].choices.options[1][0].startswith("B. ")
    assert ".lecture12-quiz .widget-radio-box label" in widget.children[0].value
    assert ":focus-visible" in widget.children[0].value, "a visible focus ring for keyboard users"
    assert "lecture12-quiz" in widget._dom_classes


def test_the_displayed_order_is_the_shuffled_order_in_notebook_notes_and_slides():
    widget = quiz.show(6)
    for view, question in zip(widget.questions, BANK[6].questions, strict=True):
        assert [label for label, _ in view.choices.options] == [question.label(i) for i in range(4)]
    assert quiz.show(6).questions[2].choices.options == widget.questions[2].choices.options


def test_controls_have_accessible_names():
    widget = quiz.show(3)
    names = set()
    for view in widget.questions:
        # each radio is a native input inside a label holding its text: the label is its accessible name
        assert all(label.strip() for label, _ in view.choices.options)
        assert view.check.description == f"Check answer {view.question.number}"
        assert view.question.number == int(view.check.tooltip.split()[-1])
        names.add(view.check.description)
    assert len(names) == len(widget.questions), "each Check button says which question it checks"


def test_verdicts_and_score_go_to_a_polite_live_region():
    widget = quiz.show(3)
    view = widget.questions[1]
    wrong = (view.question.answer + 1) % 4
    pick(view, wrong)
    assert widget.announcer.message.startswith("Question 2: Not quite.")
    assert "$" not in widget.announcer.message and "\\" not in widget.announcer.message
    pick(view, view.question.answer)
    assert widget.announcer.message.startswith("Question 2: Right!")
    total = len(widget.questions)
    assert widget.announcer.message.endswith(f"Score: first try 0 of {total}; 1 of {total} answered.")


@pytest.mark.parametrize("chapter", CHAPTERS)
def test_right_answers_are_accepted_and_the_score_runs(chapter):
    widget = quiz.show(chapter)
    for done, view in enumerate(widget.questions, start=1):
        shown = pick(view, view.question.answer)
        assert "Right!" in shown and "Not quite" not in shown
        assert feedback_shows(view, view.question.feedback[view.question.answer])
        total = len(widget.questions)
        answered = f"all {total}" if done == total else f"{done} of {total}"
        assert f"Score: first try {done} of {total}; {answered} answered" in widget.score.value


@pytest.mark.parametrize("chapter", CHAPTERS)
def test_each_wrong_answer_gets_its_own_feedback(chapter):
    widget = quiz.show(chapter)
    for view in widget.questions:
        question = view.question
        shown = {}
        for i in set(range(4)) - {question.answer}:
            shown[i] = pick(view, i)
            assert "Not quite." in shown[i] and "Right!" not in shown[i]
            assert feedback_shows(view, question.feedback[i])
            for j in set(range(4)) - {i}:
                assert not feedback_shows(view, question.feedback[j]), "only the chosen choice's feedback"
            assert view.reveal.layout.display is None, "Show answer is offered after a wrong try"
        assert len(set(shown.values())) == 3
    assert "Score: first try 0 of" in widget.score.value


def test_check_without_a_selection_asks_for_one():
    view = quiz.show(0).questions[0]
    view.check.click()
    assert quiz.NO_SELECTION in view.feedback.value
    assert "Right!" not in view.feedback.value and "Not quite" not in view.feedback.value


def test_show_answer_reveals_it_does_not_score_and_a_new_pick_clears_the_old_verdict():
    widget = quiz.show(7)
    view = widget.questions[0]
    question = view.question
    pick(view, (question.answer + 1) % 4)
    assert f"answer is {quiz.LETTERS[question.answer]}" not in view.feedback.value
    view.reveal.click()
    assert f"The answer is {quiz.LETTERS[question.answer]}." in view.feedback.value
    assert feedback_shows(view, question.feedback[question.answer])
    view.choices.value = question.answer
    assert view.feedback.value == ""
    view.check.click()
    assert "Right!" in view.feedback.value
    assert view.reveal.layout.display == "none"
    assert f"Score: first try 0 of {len(widget.questions)}; 0 of" in widget.score.value, "a revealed answer"


def test_html_special_characters_are_escaped_for_the_feedback_area(quiz_dir):
    folder, write = quiz_dir
    write(_set(r"Here $a < b$ & $c > d$.", Q, 0, "choices", 0, "feedback"))
    view = quiz.show(3, directory=folder).questions[0]
    shown = quiz.shuffle_order(3, 1).index(0)
    pick(view, shown)
    assert r"$a &lt; b$ &amp; $c &gt; d$" in view.feedback.value


# --- first try, and the records ------------------------------------------------------------------------


def test_clicking_through_the_choices_scores_the_first_try_only_and_every_choice_keeps_its_feedback():
    """A wrong pick, then the right one: that question's first try stays 0."""
    widget = quiz.show(3)
    total = len(widget.questions)
    for view in widget.questions:
        question = view.question
        for i in [*(set(range(4)) - {question.answer}), question.answer]:  # every choice, the right one last
            pick(view, i)
            assert feedback_shows(view, question.feedback[i])
        assert view.first_try is False and view.solved
    assert widget.first_try == 0 and widget.right == total
    assert f"Score: first try 0 of {total}; all {total} answered" in widget.score.value
    fresh = quiz.show(3)
    pick(fresh.questions[0], fresh.questions[0].question.answer)
    pick(fresh.questions[1], (fresh.questions[1].question.answer + 1) % 4)
    pick(fresh.questions[1], fresh.questions[1].question.answer)
    assert f"Score: first try 1 of {total}; 2 of {total} answered" in fresh.score.value


def test_every_check_is_recorded_in_author_order_with_the_first_answer_marked(tmp_path):
    import getpass
    from datetime import datetime, timezone

    from lecture12.quizrecords import RECORDS_FILE, read_records

    start = datetime.now(timezone.utc)
    widget = quiz.show(6)
    view = widget.questions[2]
    wrong = (view.question.answer + 1) % 4
    pick(view, wrong)
    pick(view, view.question.answer)
    view.check.click()  # the same right answer again: recorded, not first
    records = read_records(tmp_path / RECORDS_FILE)
    order = quiz.shuffle_order(6, 3)  # displayed index k shows the file's choice order[k]
    raw = json.loads((quiz.QUIZ_DIR / "chapter_06.json").read_text())["questions"][2]
    assert [(r.question, r.choice, r.correct, r.first) for r in records] == [
        (2, order[wrong], False, True),
        (2, order[view.question.answer], True, False),
        (2, order[view.question.answer], True, False),
    ]
    assert raw["answer"] == order[view.question.answer]  # the author's index, not the shuffled one
    assert {(r.student, r.chapter) for r in records} == {(getpass.getuser(), 6)}
    times = [datetime.strptime(r.time, "%Y-%m-%dT%H:%M:%S.%fZ").replace(tzinfo=timezone.utc) for r in records]
    assert start <= times[0] <= times[1] <= times[2] <= datetime.now(timezone.utc)


def test_a_folder_that_cannot_keep_records_leaves_the_quiz_working(tmp_path):
    widget = quiz.show(2, records=tmp_path / "missing" / "records.jsonl")
    view = widget.questions[0]
    assert "Right!" in pick(view, view.question.answer)
    assert "not being saved" in widget.saved.value and widget.saved.layout.display is None


def test_a_bad_records_line_is_named(tmp_path):
    from lecture12.quizrecords import QuizRecordError, read_records

    good = '{"student": "ada", "chapter": 3, "question": 0, "choice": 1, "correct": true, "first": true, '
    good += '"time": "2026-12-17T13:05:09.123456Z"}'
    path = tmp_path / "records.jsonl"
    for bad, message in [
        ("{nope", "not JSON"),
        (good.replace('"first": true', '"first": 1'), "field 'first' must be bool"),
        (good.replace('"chapter": 3', '"chapter": true'), "field 'chapter' must be int"),
        (good.replace("13:05:09.123456Z", "13:05:09"), "field 'time' must be UTC"),
        (good.replace('"choice": 1, ', ""), "missing field 'choice'"),
    ]:
        path.write_text(f"{good}\n\n{bad}\n")
        with pytest.raises(QuizRecordError, match=rf"records.jsonl:3: .*{re.escape(message)}"):
            read_records(path)
    path.write_text(good + "\n")
    assert read_records(path)[0].student == "ada"


def test_a_bank_without_its_key_asks_the_hubs_service_and_says_so_when_there_is_none(tmp_path, monkeypatch):
    from lecture12._quizbank import strip_key

    for chapter in range(10):
        data = json.loads((quiz.QUIZ_DIR / f"chapter_{chapter:02d}.json").read_text())
        (tmp_path / f"chapter_{chapter:02d}.json").write_text(json.dumps(strip_key(data)))
    text = (tmp_path / "chapter_03.json").read_text()
    assert '"answer"' not in text and '"feedback"' not in text
    monkeypatch.delenv("LECTURE12_QUIZ_URL", raising=False)
    widget = quiz.show(3, directory=tmp_path)
    view = widget.questions[0]
    assert view.question.answer is None and view.question.feedback is None
    shown = pick(view, 0)
    assert "could not be checked" in shown and "LECTURE12_QUIZ_URL" in shown
    assert view.first_try is None and "first try 0 of" in widget.score.value  # nothing counted
    view.reveal.click()
    assert "could not be fetched" in view.feedback.value
