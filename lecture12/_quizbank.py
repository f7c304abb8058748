r"""The quiz bank as data: load and validate ``lecture12/quizzes/chapter_NN.json``, shuffle the choices.

Each chapter N has a file ``lecture12/quizzes/chapter_NN.json``::

    {
      "chapter": 3,
      "title": "PID: proportional, derivative, integral",
      "questions": [
        {
          "kind": "lecture",
          "question": "A PD controller settles ... (may contain LaTeX: $\\dot x = -kx$)",
          "choices": [{"text": "plain Unicode, e.g. ẋ = −kx", "feedback": "why it is right or wrong"}, ...],
          "answer": 3
        },
        ...
      ]
    }

Every question has exactly four choices, each with its own feedback, and ``answer`` is the 0-based index of
the right one *in the file*. ``kind`` says what the question does: ``lecture`` (the lecture's own
question: first, and exactly one in each chapter of :data:`LECTURE_ASKS`, none elsewhere), ``objective``
(one of the chapter's learning goals), ``number`` (the student works a number out) or ``predict`` (what a
plot or a widget setting will do). Choice texts are
plain Unicode, because radio-button labels do not render LaTeX.

The choices are shown in an order shuffled per question with a fixed seed (the chapter and the question's
position), so a re-run, the slides and the speaker notes all show the same letters. :func:`load` returns
the questions in that displayed order.
"""

from __future__ import annotations

import json
import random
from dataclasses import dataclass
from pathlib import Path

from lecture12 import _validate

#: The chapters that have a quiz.
CHAPTERS = range(10)
#: Every question has this many choices.
N_CHOICES = 4
LETTERS = "ABCD"
#: What a question can be.
KINDS = ("lecture", "objective", "number", "predict")
#: The chapters whose lecture text ends with a question of its own (Chapter 9 asks none).
LECTURE_ASKS = frozenset(range(9))
#: Where the packaged quiz files live.
QUIZ_DIR = Path(__file__).with_name("quizzes")

_FIELDS = ("chapter", "title", "questions")
_QUESTION_FIELDS = ("kind", "question", "choices", "answer")
_CHOICE_FIELDS = ("text", "feedback")
#: a bank without its key (what a hub's students get): no answer, no per-choice feedback
_KEYLESS_QUESTION_FIELDS = ("kind", "question", "choices")
_KEYLESS_CHOICE_FIELDS = ("text",)


class QuizDataError(ValueError):
    """A quiz file is missing, is not valid JSON, or has a field with the wrong content."""


@dataclass(frozen=True)
class Question:
    """One multiple-choice question, with its choices in the displayed (shuffled) order.

    Attributes
    ----------
    chapter : int
        The lecture chapter, 0 to 9.
    number : int
        The question's position in its chapter, from 1.
    kind : str
        One of :data:`KINDS`.
    question : str
        The question; may contain inline LaTeX between ``$`` signs.
    choices : tuple of str
        The four choices, plain Unicode text, in displayed order.
    feedback : tuple of str or None
        ``feedback[i]`` explains why ``choices[i]`` is right or wrong; may contain LaTeX. None in a bank
        without its key (:func:`strip_key`): a service checks the answer.
    answer : int or None
        The displayed index of the right choice; None in a bank without its key.
    """

    chapter: int
    number: int
    kind: str
    question: str
    choices: tuple[str, ...]
    feedback: tuple[str, ...] | None
    answer: int | None

    def label(self, index: int) -> str:
        """Return the choice as shown to the student: ``"B. <text>"``."""
        return f"{LETTERS[index]}. {self.choices[index]}"


@dataclass(frozen=True)
class ChapterQuiz:
    """The questions of one chapter.

    Attributes
    ----------
    chapter : int
        The lecture chapter, 0 to 9.
    title : str
        The chapter's short title.
    questions : tuple of Question
        In the order the file gives them; the lecture's own question first.
    """

    chapter: int
    title: str
    questions: tuple[Question, ...]


def shuffle_order(chapter: int, number: int) -> list[int]:
    """Return the displayed order of a question's choices: ``order[k]`` is the file index shown at k.

    A fixed seed per question (a string seed is hashed with SHA-512, so it does not depend on
    ``PYTHONHASHSEED``), so every run, deck and note agrees.

    Examples
    --------
    >>> shuffle_order(3, 1) == shuffle_order(3, 1)
    True
    >>> sorted(shuffle_order(3, 1))
    [0, 1, 2, 3]
    """
    order = list(range(N_CHOICES))
    random.Random(f"lecture12 quiz {chapter}.{number}").shuffle(order)
    return order


def load(chapter: int, *, directory: str | Path | None = None) -> ChapterQuiz:
    """Load and validate the quiz of one chapter, choices in displayed order.

    Parameters
    ----------
    chapter : int
        The chapter, 0 to 9.
    directory : str or Path, optional
        The folder holding ``chapter_NN.json``; by default the package's ``quizzes`` folder.

    Returns
    -------
    ChapterQuiz

    Raises
    ------
    ValueError
        If ``chapter`` is not one of 0..9.
    TypeError
        If ``chapter`` is not an integer.
    QuizDataError
        (a ``ValueError``) if the file is missing, is not JSON, or a field is malformed; the message names
        the file and the field, for example ``questions[1].choices[2].feedback``.

    Examples
    --------
    >>> bank = load(3)
    >>> bank.chapter, len(bank.questions) >= 4, bank.questions[0].kind
    (3, True, 'lecture')
    """
    chapter = check_chapter(chapter)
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


def check_chapter(chapter) -> int:
    """``chapter`` as an int in :data:`CHAPTERS`, or a ``TypeError``/``ValueError`` naming it."""
    chapter = _validate.integer(chapter, "chapter")
    if chapter not in CHAPTERS:
        raise ValueError(f"chapter must be one of {CHAPTERS.start}..{CHAPTERS.stop - 1}, got {chapter}")
    return chapter


def _fields(data, names, source: str, where: str) -> None:
    if not isinstance(data, dict):
        raise QuizDataError(f"{source}: '{where}' must be a JSON object, got {type(data).__name__}")
    prefix = f"{where}." if where != "the quiz" else ""
    missing = [name for name in names if name not in data]
    if missing:
        raise QuizDataError(f"{source}: missing field '{prefix}{missing[0]}' (it has {', '.join(names)})")
    unknown = sorted(set(data) - set(names))
    if unknown:
        raise QuizDataError(f"{source}: unknown field '{prefix}{unknown[0]}' (it has {', '.join(names)})")


def _parse(data, chapter: int, source: str) -> ChapterQuiz:
    """Check the decoded JSON of one quiz file field by field and build the ChapterQuiz."""
    _fields(data, _FIELDS, source, "the quiz")
    if not _is_int(data["chapter"]) or data["chapter"] != chapter:
        raise QuizDataError(f"{source}: field 'chapter' must be {chapter}, got {data['chapter']!r}")
    title = _text(data["title"], source, "title")
    questions = data["questions"]
    if not isinstance(questions, list) or not questions:
        raise QuizDataError(f"{source}: field 'questions' must be a non-empty list of questions")
    parsed = tuple(_question(entry, chapter, i, source) for i, entry in enumerate(questions))
    kinds = [question.kind for question in parsed]
    if chapter in LECTURE_ASKS and (kinds[0] != "lecture" or kinds.count("lecture") != 1):
        raise QuizDataError(
            f"{source}: field 'questions' must start with the lecture's own question (kind 'lecture') "
            f"and have exactly one, got kinds {kinds}"
        )
    if chapter not in LECTURE_ASKS and "lecture" in kinds:
        raise QuizDataError(
            f"{source}: field 'questions' must have no question of kind 'lecture': the lecture asks none in "
            f"chapter {chapter}, got kinds {kinds}"
        )
    texts = [question.question for question in parsed]
    for i, text in enumerate(texts):
        if text in texts[:i]:
            raise QuizDataError(f"{source}: field 'questions[{i}].question' repeats an earlier question")
    return ChapterQuiz(chapter, title, parsed)


def _question(data, chapter: int, index: int, source: str) -> Question:
    where = f"questions[{index}]"
    # a bank without its key (strip_key) has neither an answer nor any feedback; anything else is complete
    keyless = (
        isinstance(data, dict)
        and "answer" not in data
        and isinstance(data.get("choices"), list)
        and not any(isinstance(c, dict) and "feedback" in c for c in data["choices"])
    )
    _fields(data, _KEYLESS_QUESTION_FIELDS if keyless else _QUESTION_FIELDS, source, where)
    kind = data["kind"]
    if kind not in KINDS:
        raise QuizDataError(f"{source}: field '{where}.kind' must be one of {', '.join(KINDS)}, got {kind!r}")
    question = _text(data["question"], source, f"{where}.question")
    choices = data["choices"]
    if not isinstance(choices, list) or len(choices) != N_CHOICES:
        got = f"{len(choices)} entries" if isinstance(choices, list) else type(choices).__name__
        raise QuizDataError(
            f"{source}: field '{where}.choices' must be a list of {N_CHOICES} choices, got {got}"
        )
    texts, feedback = [], []
    for i, choice in enumerate(choices):
        at = f"{where}.choices[{i}]"
        if not isinstance(choice, dict):
            raise QuizDataError(f"{source}: field '{at}' must be an object with text and feedback")
        _fields(choice, _KEYLESS_CHOICE_FIELDS if keyless else _CHOICE_FIELDS, source, at)
        texts.append(_text(choice["text"], source, f"{at}.text"))
        if not keyless:
            feedback.append(_text(choice["feedback"], source, f"{at}.feedback"))
        if "$" in texts[-1] or "\\" in texts[-1]:
            raise QuizDataError(
                f"{source}: field '{at}.text' must be plain Unicode (radio labels do not render LaTeX)"
            )
    for name, values in (("text", texts), ("feedback", feedback)):
        for i, value in enumerate(values):
            if value in values[:i]:
                first = values.index(value)
                raise QuizDataError(
                    f"{source}: field '{where}.choices[{i}].{name}' repeats "
                    f"'{where}.choices[{first}].{name}'; "
                    f"each choice needs its own {name}"
                )
    number = index + 1
    order = shuffle_order(chapter, number)
    if keyless:
        return Question(chapter, number, kind, question, tuple(texts[k] for k in order), None, None)
    answer = data["answer"]
    if not _is_int(answer) or not 0 <= answer < N_CHOICES:
        raise QuizDataError(
            f"{source}: field '{where}.answer' must be the index of the right choice, 0..{N_CHOICES - 1}, "
            f"got {answer!r}"
        )
    return Question(
        chapter=chapter,
        number=number,
        kind=kind,
        question=question,
        choices=tuple(texts[k] for k in order),
        feedback=tuple(feedback[k] for k in order),
        answer=order.index(answer),
    )


def strip_key(data: dict) -> dict:
    """Return a quiz file's decoded JSON without its key: no ``answer``, no per-choice ``feedback``.

    What a hub's students get (``setup.py`` with ``LECTURE12_QUIZ_KEY=service``): the questions and the
    choices, in the file's order; the hub's quiz service holds the full file and checks each answer.

    Examples
    --------
    >>> full = json.loads((QUIZ_DIR / "chapter_03.json").read_text())
    >>> sorted(strip_key(full)["questions"][0]), sorted(strip_key(full)["questions"][0]["choices"][0])
    (['choices', 'kind', 'question'], ['text'])
    """
    return {
        "chapter": data["chapter"],
        "title": data["title"],
        "questions": [
            {
                "kind": q["kind"],
                "question": q["question"],
                "choices": [{"text": c["text"]} for c in q["choices"]],
            }
            for q in data["questions"]
        ],
    }


def _is_int(value) -> bool:
    return isinstance(value, int) and not isinstance(value, bool)


def _text(value, source: str, field: str) -> str:
    if not isinstance(value, str) or not value.strip():
        raise QuizDataError(f"{source}: field '{field}' must be a non-empty string, got {value!r}")
    return value.strip()
