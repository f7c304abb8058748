"""The end-of-chapter quizzes: a bank of multiple-choice questions per chapter, kept as data.

The questions live in ``lecture12/quizzes/chapter_NN.json`` (format and validation:
:mod:`lecture12._quizbank`). ``load`` and ``grade`` are pure; ``show`` builds the widget a notebook
displays; ``answer_notes`` gives the slide builder the speaker notes (every answer, in displayed order)
and ``static_html`` the slide's picture of the quiz (the questions and lettered choices, no answers).

The widget shows all of a chapter's questions at once, each with its own Check button, under a running
score that counts the first try (clicking through the choices until one is right earns nothing) beside how
many were answered right in the end. Every Check is appended to the notebook folder's
``quiz-records.jsonl`` (:mod:`lecture12.quizrecords`). These are self-checks: the answers are in the package
the kernel imports, so a determined student can read them, and the records count for no grade.

The question and the feedback are ``ipywidgets.HTMLMath``, which in JupyterLab 4 hands its content
to the notebook's MathJax, so ``$...$`` renders there as in markdown cells. For keyboard and screen-reader
users: every choice is a native radio input inside its label (the label text is its accessible name), the
Check buttons are named after their question, every control is reached with Tab and operated with Space
or Enter, focus is drawn with a visible outline, and each verdict and the score are also written into a
polite ARIA live region, so a screen reader announces them.
"""

from __future__ import annotations

import getpass
import html
import json
import os
import re
import urllib.error
import urllib.request
from dataclasses import dataclass
from pathlib import Path

import anywidget
import ipywidgets
import traitlets

from lecture12 import _validate, quizrecords
from lecture12._quizbank import (
    CHAPTERS,
    KINDS,
    LETTERS,
    N_CHOICES,
    QUIZ_DIR,
    ChapterQuiz,
    Question,
    QuizDataError,
    check_chapter,
    load,
    shuffle_order,
)

#: the quiz's front-end files, loaded by anywidget from these paths
WEB = Path(__file__).resolve().parent / "web"

__all__ = [
    "CHAPTERS",
    "Announcer",
    "QuestionView",
    "check_chapter",
    "KINDS",
    "LETTERS",
    "N_CHOICES",
    "NO_SELECTION",
    "QUIZ_DIR",
    "ChapterQuiz",
    "Feedback",
    "Question",
    "Quiz",
    "QuizDataError",
    "QuizServiceError",
    "ask_service",
    "answer_notes",
    "grade",
    "load",
    "show",
    "shuffle_order",
    "static_html",
]

#: What "Check" says when nothing is selected.
NO_SELECTION = "Pick an answer first."
#: Where a bank without its key is checked: the hub's quiz service (:mod:`lecture12.hub.quizservice`)
QUIZ_URL_ENV = "LECTURE12_QUIZ_URL"


class QuizServiceError(RuntimeError):
    """The hub's quiz service could not be reached or refused the request; the message says why."""


def ask_service(action: str, body: dict) -> dict:
    """Post ``body`` to the hub's quiz service (``check`` or ``reveal``) with this server's hub token.

    Raises
    ------
    QuizServiceError
        If this kernel has no service to ask (``LECTURE12_QUIZ_URL`` or ``JUPYTERHUB_API_TOKEN`` unset)
        or the service cannot be reached or refuses.
    """
    url, token = os.environ.get(QUIZ_URL_ENV), os.environ.get("JUPYTERHUB_API_TOKEN")
    if not url or not token:
        raise QuizServiceError(
            f"this quiz bank has no answers: the hub's quiz service checks them, and this kernel has no "
            f"{QUIZ_URL_ENV} and JUPYTERHUB_API_TOKEN to reach it"
        )
    request = urllib.request.Request(
        url.rstrip("/") + "/" + action,
        data=json.dumps(body).encode(),
        headers={"Authorization": f"token {token}", "Content-Type": "application/json"},
        method="POST",
    )
    try:
        with urllib.request.urlopen(request, timeout=20) as response:
            return json.loads(response.read())
    except urllib.error.HTTPError as error:
        said = error.read(2000)
        try:  # the service says why in {"error": ...} (429: too many requests; 409: no wrong try yet)
            said = str(json.loads(said)["error"])[:300]
        except (ValueError, KeyError, TypeError):
            said = repr(said[:300])
        raise QuizServiceError(f"the hub's quiz service refused ({error.code}): {said}") from None
    except (OSError, ValueError) as error:
        raise QuizServiceError(f"the hub's quiz service could not be reached: {error}") from None


@dataclass(frozen=True)
class Feedback:
    """The verdict on one choice: is it right, and why.

    Attributes
    ----------
    choice : int
        The (displayed) index of the choice that was graded.
    correct : bool
        Whether it is the right answer.
    explanation : str
        That choice's own feedback from the data file (may contain LaTeX).
    """

    choice: int
    correct: bool
    explanation: str


def grade(question: Question, choice_index: int) -> Feedback:
    """Grade one choice: right or wrong, with that choice's own explanation.

    Parameters
    ----------
    question : Question
        A question from :func:`load`.
    choice_index : int
        The chosen choice, 0 to 3, in displayed order.

    Returns
    -------
    Feedback

    Examples
    --------
    >>> question = load(5).questions[0]
    >>> grade(question, question.answer).correct
    True
    """
    if not isinstance(question, Question):
        raise TypeError(f"question must be a Question from quiz.load(), got {type(question).__name__}")
    index = _validate.integer(choice_index, "choice_index", minimum=0)
    if index >= len(question.choices):
        raise ValueError(f"choice_index must be between 0 and {len(question.choices) - 1}, got {index}")
    if question.answer is None:  # a bank without its key: the hub's service checks (and records) it
        order = shuffle_order(question.chapter, question.number)
        body = {"chapter": question.chapter, "question": question.number - 1, "choice": order[index]}
        verdict = ask_service("check", body)
        return Feedback(choice=index, correct=bool(verdict["correct"]), explanation=str(verdict["feedback"]))
    return Feedback(choice=index, correct=index == question.answer, explanation=question.feedback[index])


def answer_notes(chapter: int, *, directory: str | Path | None = None) -> str:
    """Write the speaker notes of a chapter's quiz: every right answer and why, in displayed order.

    Parameters
    ----------
    chapter : int
        The chapter, 0 to 9.
    directory : str or Path, optional
        Where the quiz files are; by default the package's ``quizzes`` folder.

    Returns
    -------
    str
        Markdown, one paragraph pair per question.

    Examples
    --------
    >>> print(answer_notes(4).splitlines()[0][:28])
    **Question 1: answer A.** St
    """
    bank = load(chapter, directory=directory)
    parts = []
    for question in bank.questions:
        answer = question.answer
        parts.append(
            f"**Question {question.number}: answer {LETTERS[answer]}.** {question.choices[answer]}\n\n"
            f"Why: {question.feedback[answer]}\n"
        )
    return "\n".join(parts)


def static_html(chapter: int, *, directory: str | Path | None = None) -> str:
    """Render the quiz as a static HTML fragment for a slide: the questions and lettered choices, no answers.

    The letters are those of the notebook's widget and of :func:`answer_notes`. LaTeX between ``$`` signs
    is left for the deck's MathJax.

    Examples
    --------
    >>> page = static_html(2)
    >>> page.startswith("<div class='lecture12-quiz'>"), "<ol type='A'>" in page
    (True, True)
    """
    bank = load(chapter, directory=directory)
    blocks = [f"<p><b>Quiz, chapter {bank.chapter}</b>: {len(bank.questions)} questions</p>"]
    for question in bank.questions:
        items = "".join(f"<li>{_html(choice)}</li>" for choice in question.choices)
        blocks.append(
            f"<div class='lecture12-quiz-question'>"
            f"<p><b>{question.number}.</b> {_html(question.question)}</p>"
            f"<ol type='A'>{items}</ol></div>"
        )
    return f"<div class='lecture12-quiz'>{''.join(blocks)}</div>"


def show(chapter: int, *, directory: str | Path | None = None, records: str | Path | None = None) -> Quiz:
    """Build the quiz widget of a chapter: leave ``quiz.show(N)`` last in a cell to display it.

    Parameters
    ----------
    chapter : int
        The chapter, 0 to 9.
    directory : str or Path, optional
        Where the quiz files are; by default the package's ``quizzes`` folder.
    records : str or Path, optional
        The JSON Lines file each Check is appended to; by default ``quiz-records.jsonl`` in the current
        folder (a notebook's kernel runs in the notebook's folder).

    Returns
    -------
    Quiz
    """
    return Quiz(load(chapter, directory=directory), records=records)


class Announcer(anywidget.AnyWidget):
    """A visually hidden, polite ARIA live region: a screen reader reads out each new ``message``."""

    # the front end from its files, the way anywidget loads them (as the widgets' controls do)
    _esm = WEB / "announcer.js"
    _css = WEB / "announcer.css"
    message = traitlets.Unicode("").tag(sync=True)


class QuestionView(ipywidgets.VBox):
    """One question: the prompt, four radio buttons, Check, Show answer, and a feedback area.

    A wrong pick gets its own explanation and a nudge to try again, without giving the answer away; from
    then on a "Show answer" button is offered. Drive it headless with
    ``view.choices.value = 2; view.check.click(); view.feedback.value``.

    Attributes
    ----------
    question : Question
    prompt, feedback : ipywidgets.HTMLMath
    choices : ipywidgets.RadioButtons
        ``value`` (equal to ``index``) is the chosen displayed index, ``None`` until one is picked.
    check, reveal : ipywidgets.Button
    solved : bool
        Checked right without "Show answer" first.
    first_try : bool or None
        Whether the first Check (with a choice picked) was right; None before it. "Show answer" before
        any Check makes it False.
    """

    def __init__(self, question: Question, on_verdict=None, on_answer=None):
        self.question = question
        self.solved = False
        self.revealed = False
        self.first_try: bool | None = None
        self._on_verdict = on_verdict
        self._on_answer = on_answer
        self.prompt = ipywidgets.HTMLMath(value=f"<b>{question.number}.</b> {_html(question.question)}")
        self.choices = ipywidgets.RadioButtons(
            options=[(question.label(i), i) for i in range(len(question.choices))],
            value=None,
            layout=ipywidgets.Layout(width="auto"),
        )
        self.check = ipywidgets.Button(
            description=f"Check answer {question.number}",
            tooltip=f"Check your answer to question {question.number}",
            button_style="primary",
        )
        self.reveal = ipywidgets.Button(
            description=f"Show answer {question.number}",
            tooltip=f"Show the right answer to question {question.number}",
            layout=ipywidgets.Layout(display="none"),
        )
        self.feedback = ipywidgets.HTMLMath(value="")
        self.check.on_click(self._on_check)
        self.reveal.on_click(self._on_reveal)
        self.choices.observe(self._on_select, names="value")
        buttons = ipywidgets.HBox([self.check, self.reveal])
        super().__init__([self.prompt, self.choices, buttons, self.feedback])
        self.add_class("lecture12-quiz-question")

    def _say(self, kind: str, headline: str, explanation: str, nudge: str = "") -> None:
        self.feedback.value = _verdict(kind, headline, explanation, nudge)
        if self._on_verdict is not None:
            spoken = " ".join(part for part in (headline, _plain(explanation), nudge) if part)
            self._on_verdict(f"Question {self.question.number}: {spoken}")

    def _on_check(self, _button=None) -> None:
        if self.choices.value is None:
            self._say("info", NO_SELECTION, "")
            return
        try:
            result = grade(self.question, self.choices.value)
        except QuizServiceError as error:
            self._say("info", "This answer could not be checked.", str(error))
            return
        first = self.first_try is None
        if first:
            self.first_try = result.correct
        if self._on_answer is not None:
            self._on_answer(self.question, result, first)
        if result.correct:
            self.solved = self.solved or not self.revealed
            self.reveal.layout.display = "none"
            self._say("right", "Right!", result.explanation)
        else:
            self.reveal.layout.display = None
            self._say(
                "wrong",
                "Not quite.",
                result.explanation,
                "Have another look and try a different answer, or press “Show answer”.",
            )

    def _on_reveal(self, _button=None) -> None:
        self.revealed = True
        if self.first_try is None:
            self.first_try = False
        answer, explanation = self.question.answer, None
        if answer is None:  # a bank without its key: ask the hub's service
            try:
                told = ask_service(
                    "reveal", {"chapter": self.question.chapter, "question": self.question.number - 1}
                )
            except QuizServiceError as error:
                self._say("info", "The answer could not be fetched.", str(error))
                return
            answer = shuffle_order(self.question.chapter, self.question.number).index(told["answer"])
            explanation = str(told["feedback"])
        else:
            explanation = self.question.feedback[answer]
        self._say("info", f"The answer is {LETTERS[answer]}.", explanation)

    def _on_select(self, _change) -> None:
        # Feedback always describes the choice currently selected, so a new pick clears the old verdict.
        self.feedback.value = ""


class Quiz(ipywidgets.VBox):
    """A chapter's quiz: every question at once under a running score.

    Attributes
    ----------
    bank : ChapterQuiz
        The data being asked.
    questions : list of QuestionView
        One per question, in order.
    score : ipywidgets.HTML
        "Score: first try k of n; m of n answered", k the questions whose first Check was right, m those
        answered right in the end without "Show answer".
    announcer : Announcer
        The live region that repeats each verdict and the score for screen readers.
    records : Path
        The JSON Lines file every Check is appended to (:mod:`lecture12.quizrecords`).
    """

    def __init__(self, bank: ChapterQuiz, *, records: str | Path | None = None):
        self.bank = bank
        self.records = Path(records) if records is not None else Path.cwd() / quizrecords.RECORDS_FILE
        self.announcer = Announcer()
        self.score = ipywidgets.HTML()
        self.saved = ipywidgets.HTML(layout=ipywidgets.Layout(display="none"))
        self.questions = [
            QuestionView(question, self._on_verdict, self._on_answer) for question in bank.questions
        ]
        header = ipywidgets.HTMLMath(
            value=f"<b>Quiz, chapter {bank.chapter}: {_html(bank.title)}.</b> "
            f"{len(bank.questions)} questions; pick an answer, then press its Check button."
        )
        style = ipywidgets.HTML(value=_STYLE, layout=ipywidgets.Layout(display="none"))
        super().__init__([style, header, self.score, *self.questions, self.saved, self.announcer])
        self.add_class("lecture12-quiz")
        self._update_score()

    @property
    def right(self) -> int:
        """How many questions were answered right in the end, without "Show answer"."""
        return sum(view.solved for view in self.questions)

    @property
    def first_try(self) -> int:
        """How many questions were answered right on the first Check."""
        return sum(bool(view.first_try) for view in self.questions)

    def _update_score(self) -> str:
        total = len(self.questions)
        answered = f"all {total}" if self.right == total else f"{self.right} of {total}"
        text = f"Score: first try {self.first_try} of {total}; {answered} answered"
        self.score.value = f"<b>{text}</b> (right in the end without “Show answer”)"
        return text

    def _on_answer(self, question: Question, result: Feedback, first: bool) -> None:
        order = shuffle_order(self.bank.chapter, question.number)
        record = quizrecords.QuizRecord(
            student=getpass.getuser(),
            chapter=self.bank.chapter,
            question=question.number - 1,
            choice=order[result.choice],
            correct=result.correct,
            first=first,
            time=quizrecords.utc_now(),
        )
        try:
            quizrecords.append_record(self.records, record)
        except OSError as error:  # a read-only folder: the quiz still works, and says what was not kept
            self.saved.value = f"<i>Your answers are not being saved ({_html(str(error))}).</i>"
            self.saved.layout.display = None

    def _on_verdict(self, message: str) -> None:
        self.announcer.message = f"{message} {self._update_score()}."


def _html(text: str) -> str:
    """Escape ``<``, ``>``, ``&`` for innerHTML; MathJax reads the decoded text, so ``$a < b$`` survives."""
    return html.escape(text, quote=False)


def _plain(text: str) -> str:
    """Feedback as a screen reader should hear it: without the ``$`` and backslashes of its LaTeX."""
    text = re.sub(r"\\(?:,|;|!|quad)", " ", text)
    text = re.sub(r"\\([A-Za-z]+)", r"\1", text)
    return re.sub(r"\s+", " ", text.replace("$", "").replace("{", "").replace("}", "")).strip()


# RadioButtons give each label a fixed one-line height, so a long choice that wraps overlaps the next one.
# This lets labels grow, with the radio button to the left of the text, and draws a clear focus ring on
# every control of the quiz (scoped to the quiz).
_STYLE = """<style>
.lecture12-quiz .widget-radio-box label {
  height: auto; line-height: 1.4; margin-bottom: 4px;
  display: flex; flex-direction: row-reverse; justify-content: flex-end; align-items: flex-start;
}
.lecture12-quiz .widget-radio-box input { float: none; flex: none; margin-top: 0.2em; }
/* ipywidgets draws a 1px focus outline on buttons; the quiz's ring is 3px and wins over it */
.lecture12-quiz input:focus-visible, .lecture12-quiz button:focus-visible,
.lecture12-quiz .jupyter-button:focus-visible {
  outline: 3px solid #1a56a8 !important; outline-offset: 2px;
}
.lecture12-quiz .lecture12-quiz-question { margin-top: 0.8em; }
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
