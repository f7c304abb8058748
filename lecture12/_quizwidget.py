"""The quiz widget a notebook shows (the narrative is :mod:`lecture12.quiz`'s).

Every question of a chapter with its Check and Show answer, a running score, the records of each Check,
and a live region for screen readers.
"""

from __future__ import annotations

import getpass
import html
import re
from pathlib import Path

import anywidget
import ipywidgets
import traitlets

from lecture12 import quizrecords
from lecture12._quizbank import LETTERS, ChapterQuiz, Question, shuffle_order
from lecture12._quizcheck import Feedback, QuizServiceError, ask_service, grade

#: the quiz's front-end files, loaded by anywidget from these paths
WEB = Path(__file__).resolve().parent / "web"

__all__ = ["NO_SELECTION", "Announcer", "QuestionView", "Quiz", "html_text"]

#: What "Check" says when nothing is selected.
NO_SELECTION = "Pick an answer first."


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
        self.prompt = ipywidgets.HTMLMath(value=f"<b>{question.number}.</b> {html_text(question.question)}")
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
            value=f"<b>Quiz, chapter {bank.chapter}: {html_text(bank.title)}.</b> "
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
            self.saved.value = f"<i>Your answers are not being saved ({html_text(str(error))}).</i>"
            self.saved.layout.display = None

    def _on_verdict(self, message: str) -> None:
        self.announcer.message = f"{message} {self._update_score()}."


def html_text(text: str) -> str:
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
    parts = [f'<b style="color: {_COLORS[kind]}">{_MARKS[kind]}{html_text(headline)}</b>']
    if explanation:
        parts.append(html_text(explanation))
    if nudge:
        parts.append(f"<i>{html_text(nudge)}</i>")
    return f'<div class="lecture12-quiz-feedback lecture12-quiz-{kind}">{" ".join(parts)}</div>'
