"""The end-of-chapter quizzes: one multiple-choice question per chapter, kept as data.

Each chapter N has a file ``lecture12/quizzes/chapter_NN.json``::

    {
      "chapter": 3,
      "title": "PID: proportional, derivative, integral",
      "question": "A PD controller settles ... (may contain LaTeX: $\\dot x = -kx$)",
      "choices": [{"text": "plain Unicode, e.g. ẋ = −kx", "feedback": "why it is right or wrong"}, ...],
      "answer": 3
    }

with exactly four choices, each with its own feedback, and ``answer`` the 0-based index of the right one.
Choice texts are plain Unicode because ``RadioButtons`` labels do not render LaTeX; the question and the
feedback are shown with ``ipywidgets.HTMLMath``, which in JupyterLab 4 hands its content to the notebook's
own MathJax 3 typesetter, so ``$...$`` renders there as it does in markdown cells.

``load`` and ``grade`` are pure; ``show`` builds the widget; ``answer_notes`` gives the slide builder the
speaker notes for a chapter's quiz.
"""

from __future__ import annotations

import html
import json
from dataclasses import dataclass
from pathlib import Path

import ipywidgets

from lecture12 import _validate

__all__ = [
    "CHAPTERS",
    "NO_SELECTION",
    "Feedback",
    "Question",
    "Quiz",
    "QuizDataError",
    "answer_notes",
    "grade",
    "load",
    "show",
]

#: The chapters that have a quiz.
CHAPTERS = range(10)
#: Every question has this many choices.
N_CHOICES = 4
LETTERS = "ABCD"
#: Where the packaged quiz files live.
QUIZ_DIR = Path(__file__).with_name("quizzes")
#: What "Check" says when nothing is selected.
NO_SELECTION = "Pick an answer first."

_FIELDS = ("chapter", "title", "question", "choices", "answer")
_CHOICE_FIELDS = ("text", "feedback")


class QuizDataError(ValueError):
    """A quiz file is missing, is not valid JSON, or has a field with the wrong content."""


@dataclass(frozen=True)
class Question:
    """One chapter's multiple-choice question, as loaded from its data file.

    Attributes
    ----------
    chapter : int
        The lecture chapter, 0 to 9.
    title : str
        The chapter's short title.
    question : str
        The question; may contain inline LaTeX between ``$`` signs.
    choices : tuple of str
        The four choices, plain Unicode text.
    feedback : tuple of str
        ``feedback[i]`` explains why ``choices[i]`` is right or wrong; may contain LaTeX.
    answer : int
        The index of the right choice.
    """

    chapter: int
    title: str
    question: str
    choices: tuple[str, ...]
    feedback: tuple[str, ...]
    answer: int

    def label(self, index: int) -> str:
        """The choice as shown to the student: ``"B. <text>"``."""
        return f"{LETTERS[index]}. {self.choices[index]}"


@dataclass(frozen=True)
class Feedback:
    """The verdict on one choice: is it right, and why.

    Attributes
    ----------
    choice : int
        The index of the choice that was graded.
    correct : bool
        Whether it is the right answer.
    explanation : str
        That choice's own feedback from the data file (may contain LaTeX).
    """

    choice: int
    correct: bool
    explanation: str


def load(chapter: int, *, directory: str | Path | None = None) -> Question:
    """Load and validate the quiz of one chapter.

    Parameters
    ----------
    chapter : int
        The chapter, 0 to 9.
    directory : str or Path, optional
        The folder holding ``chapter_NN.json``; by default the package's ``quizzes`` folder.

    Returns
    -------
    Question

    Raises
    ------
    ValueError
        If ``chapter`` is not one of 0..9.
    TypeError
        If ``chapter`` is not an integer.
    QuizDataError
        (a ``ValueError``) if the file is missing, is not JSON, or a field is malformed; the message names
        the file and the field, for example ``choices[2].feedback``.

    Examples
    --------
    >>> question = load(3)
    >>> question.chapter, len(question.choices)
    (3, 4)
    >>> question.label(question.answer)[:25]
    'D. Add an integral term −'
    """
    chapter = _chapter(chapter)
    folder = QUIZ_DIR if directory is None else Path(directory)
    path = folder / f"chapter_{chapter:02d}.json"
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise QuizDataError(f"no quiz for chapter {chapter}: {path} does not exist") from None
    try:
        data = json.loads(text)
    except json.JSONDecodeError as error:
        raise QuizDataError(f"{path.name} is not valid JSON: {error}") from None
    return _parse(data, chapter, path.name)


def grade(question: Question, choice_index: int) -> Feedback:
    """Grade one choice: right or wrong, with that choice's own explanation.

    Parameters
    ----------
    question : Question
        A question from :func:`load`.
    choice_index : int
        The chosen choice, 0 to 3.

    Returns
    -------
    Feedback

    Examples
    --------
    >>> question = load(5)
    >>> grade(question, question.answer).correct
    True
    >>> wrong = grade(question, 0)
    >>> wrong.correct, wrong.explanation.startswith("That is the discrete-time test")
    (False, True)
    """
    if not isinstance(question, Question):
        raise TypeError(f"question must be a Question from quiz.load(), got {type(question).__name__}")
    index = _validate.integer(choice_index, "choice_index", minimum=0)
    if index >= len(question.choices):
        raise ValueError(f"choice_index must be between 0 and {len(question.choices) - 1}, got {index}")
    return Feedback(choice=index, correct=index == question.answer, explanation=question.feedback[index])


def answer_notes(chapter: int, *, directory: str | Path | None = None) -> str:
    """Speaker notes for a chapter's quiz: the right answer and why, as markdown.

    Examples
    --------
    >>> print(answer_notes(4).splitlines()[0])
    **Quiz answer: A.** Stable, but not asymptotically stable.
    """
    question = load(chapter, directory=directory)
    answer = question.answer
    return (
        f"**Quiz answer: {LETTERS[answer]}.** {question.choices[answer]}\n\n"
        f"Why: {question.feedback[answer]}\n"
    )


def show(chapter: int, *, directory: str | Path | None = None) -> Quiz:
    """The quiz widget of a chapter: leave ``quiz.show(N)`` last in a cell to display it."""
    return Quiz(load(chapter, directory=directory))


class Quiz(ipywidgets.VBox):
    """A multiple-choice quiz: the question, four radio buttons, "Check", and a feedback area.

    A wrong pick gets its own explanation and a nudge to try again, without giving the answer away; from
    then on a "Show answer" button is offered. The parts are attributes so the quiz can be driven headless:
    ``quiz.choices.value = 2; quiz.check.click(); quiz.feedback.value``.

    Attributes
    ----------
    question : Question
        The data being asked.
    prompt : ipywidgets.HTMLMath
        The question text (LaTeX renders).
    choices : ipywidgets.RadioButtons
        The choices; ``value`` (equal to ``index``) is the chosen index, ``None`` until one is picked.
    check : ipywidgets.Button
        Grades the current choice.
    reveal : ipywidgets.Button
        "Show answer"; hidden until the first wrong check.
    feedback : ipywidgets.HTMLMath
        The verdict and explanation.
    """

    def __init__(self, question: Question):
        self.question = question
        self.prompt = ipywidgets.HTMLMath(
            value=f"<b>Quiz, chapter {question.chapter}.</b> {_html(question.question)}"
        )
        self.choices = ipywidgets.RadioButtons(
            options=[(question.label(i), i) for i in range(len(question.choices))],
            value=None,
            layout=ipywidgets.Layout(width="auto"),
        )
        self.check = ipywidgets.Button(description="Check", button_style="primary")
        self.reveal = ipywidgets.Button(description="Show answer", layout=ipywidgets.Layout(display="none"))
        self.feedback = ipywidgets.HTMLMath(value="")
        self.check.on_click(self._on_check)
        self.reveal.on_click(self._on_reveal)
        self.choices.observe(self._on_select, names="value")
        buttons = ipywidgets.HBox([self.check, self.reveal])
        style = ipywidgets.HTML(value=_STYLE, layout=ipywidgets.Layout(display="none"))
        super().__init__([style, self.prompt, self.choices, buttons, self.feedback])
        self.add_class("lecture12-quiz")

    def _on_check(self, _button=None) -> None:
        if self.choices.value is None:
            self.feedback.value = _verdict("info", NO_SELECTION, "")
            return
        result = grade(self.question, self.choices.value)
        if result.correct:
            self.reveal.layout.display = "none"
            self.feedback.value = _verdict("right", "Right!", result.explanation)
        else:
            self.reveal.layout.display = None
            self.feedback.value = _verdict(
                "wrong",
                "Not quite.",
                result.explanation,
                "Have another look and try a different answer, or press “Show answer”.",
            )

    def _on_reveal(self, _button=None) -> None:
        answer = self.question.answer
        self.feedback.value = _verdict(
            "info", f"The answer is {LETTERS[answer]}.", self.question.feedback[answer]
        )

    def _on_select(self, _change) -> None:
        # Feedback always describes the choice currently selected, so a new pick clears the old verdict.
        self.feedback.value = ""


def _chapter(chapter) -> int:
    chapter = _validate.integer(chapter, "chapter")
    if chapter not in CHAPTERS:
        raise ValueError(f"chapter must be one of {CHAPTERS.start}..{CHAPTERS.stop - 1}, got {chapter}")
    return chapter


def _parse(data, chapter: int, source: str) -> Question:
    """Check the decoded JSON of one quiz file field by field and build the Question."""
    if not isinstance(data, dict):
        raise QuizDataError(f"{source}: the quiz must be a JSON object, got {type(data).__name__}")
    missing = [name for name in _FIELDS if name not in data]
    if missing:
        raise QuizDataError(f"{source}: missing field '{missing[0]}' (a quiz has {', '.join(_FIELDS)})")
    unknown = sorted(set(data) - set(_FIELDS))
    if unknown:
        raise QuizDataError(f"{source}: unknown field '{unknown[0]}' (a quiz has {', '.join(_FIELDS)})")
    if not _is_int(data["chapter"]) or data["chapter"] != chapter:
        raise QuizDataError(f"{source}: field 'chapter' must be {chapter}, got {data['chapter']!r}")
    title = _text(data["title"], source, "title")
    question = _text(data["question"], source, "question")

    choices = data["choices"]
    if not isinstance(choices, list) or len(choices) != N_CHOICES:
        got = f"{len(choices)} entries" if isinstance(choices, list) else type(choices).__name__
        raise QuizDataError(f"{source}: field 'choices' must be a list of {N_CHOICES} choices, got {got}")
    texts, feedback = [], []
    for i, choice in enumerate(choices):
        where = f"choices[{i}]"
        if not isinstance(choice, dict):
            raise QuizDataError(f"{source}: field '{where}' must be an object with text and feedback")
        for name in _CHOICE_FIELDS:
            if name not in choice:
                raise QuizDataError(f"{source}: missing field '{where}.{name}'")
        extra = sorted(set(choice) - set(_CHOICE_FIELDS))
        if extra:
            raise QuizDataError(f"{source}: unknown field '{where}.{extra[0]}' (a choice has text, feedback)")
        texts.append(_text(choice["text"], source, f"{where}.text"))
        feedback.append(_text(choice["feedback"], source, f"{where}.feedback"))
    for name, values in (("text", texts), ("feedback", feedback)):
        for i, value in enumerate(values):
            if value in values[:i]:
                first = values.index(value)
                raise QuizDataError(
                    f"{source}: field 'choices[{i}].{name}' repeats 'choices[{first}].{name}'; "
                    f"each choice needs its own {name}"
                )

    answer = data["answer"]
    if not _is_int(answer) or not 0 <= answer < N_CHOICES:
        raise QuizDataError(
            f"{source}: field 'answer' must be the index of the right choice, 0..{N_CHOICES - 1}, "
            f"got {answer!r}"
        )
    return Question(chapter, title, question, tuple(texts), tuple(feedback), answer)


def _is_int(value) -> bool:
    return isinstance(value, int) and not isinstance(value, bool)


def _text(value, source: str, field: str) -> str:
    if not isinstance(value, str) or not value.strip():
        raise QuizDataError(f"{source}: field '{field}' must be a non-empty string, got {value!r}")
    return value.strip()


def _html(text: str) -> str:
    """Escape ``<``, ``>``, ``&`` for innerHTML; MathJax reads the decoded text, so ``$a < b$`` survives."""
    return html.escape(text, quote=False)


# RadioButtons give each label a fixed one-line height, so a long choice that wraps overlaps the next one.
# This lets labels grow, with the radio button to the left of the text (scoped to the quiz).
_STYLE = """<style>
.lecture12-quiz .widget-radio-box label {
  height: auto; line-height: 1.4; margin-bottom: 4px;
  display: flex; flex-direction: row-reverse; justify-content: flex-end; align-items: flex-start;
}
.lecture12-quiz .widget-radio-box input { float: none; flex: none; margin-top: 0.2em; }
</style>"""

_COLORS = {
    "right": "var(--jp-success-color1, #2e7d32)",
    "wrong": "var(--jp-error-color1, #c62828)",
    "info": "var(--jp-ui-font-color1, inherit)",
}
_MARKS = {"right": "✔ ", "wrong": "✘ ", "info": ""}


def _verdict(kind: str, headline: str, explanation: str, nudge: str = "") -> str:
    parts = [f'<b style="color: {_COLORS[kind]}">{_MARKS[kind]}{_html(headline)}</b>']
    if explanation:
        parts.append(_html(explanation))
    if nudge:
        parts.append(f"<i>{_html(nudge)}</i>")
    return f'<div class="lecture12-quiz-feedback lecture12-quiz-{kind}">{" ".join(parts)}</div>'
