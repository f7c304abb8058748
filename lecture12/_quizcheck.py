"""Checking one quiz choice, and the client of the hub's quiz service.

A choice is checked against the bank's key, or, when the bank has none (a student's edition on a hub),
by the hub's quiz service, which also records it.
"""

from __future__ import annotations

import json
import os
import urllib.error
import urllib.request
from dataclasses import dataclass

from lecture12 import _validate
from lecture12._quizbank import Question, shuffle_order

__all__ = ["QUIZ_URL_ENV", "Feedback", "QuizServiceError", "ask_service", "grade"]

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
    >>> from lecture12._quizbank import load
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
