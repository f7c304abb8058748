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

from pathlib import Path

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
from lecture12._quizcheck import Feedback, QuizServiceError, ask_service, grade
from lecture12._quizwidget import NO_SELECTION, Announcer, QuestionView, Quiz, html_text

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
        items = "".join(f"<li>{html_text(choice)}</li>" for choice in question.choices)
        blocks.append(
            f"<div class='lecture12-quiz-question'>"
            f"<p><b>{question.number}.</b> {html_text(question.question)}</p>"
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
