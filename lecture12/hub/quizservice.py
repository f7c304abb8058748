"""The hub's quiz service: checks a student's answer where the student cannot read the key.

On the hub, the students' venv carries the quiz bank without its key (no answers, no per-choice feedback:
``setup.py`` with ``LECTURE12_QUIZ_KEY=service``). The hub runs this JupyterHub-managed service (as root,
like the hub) with the full bank copied into its state folder (mode 0700). A student's kernel posts the
chapter, the question and the choice (author order, :mod:`lecture12.quizrecords`) with the server's
``JUPYTERHUB_API_TOKEN``, which carries the scope ``access:services!service=quiz``;
:class:`jupyterhub.services.auth.HubAuthenticated` checks it with the hub. The service answers right or
wrong with that choice's feedback, and appends a record with the hub's authenticated user name (not one
from the request) to ``records.jsonl``: trusted records, which may count for a grade.

``POST {prefix}check`` ``{"chapter", "question", "choice"}`` -> ``{"correct", "feedback", "first"}``;
``POST {prefix}reveal`` ``{"chapter", "question"}`` -> ``{"answer", "feedback"}``.
"""

from __future__ import annotations

import argparse
import json
import os
from pathlib import Path
from urllib.parse import urlparse

from jupyterhub.services.auth import HubAuthenticated
from tornado import ioloop, web

from lecture12 import _quizbank, quizrecords

__all__ = ["NAME", "QuizBank", "main"]

#: the service's name in ``c.JupyterHub.services`` (and in the scope that lets a server call it)
NAME = "quiz"


class QuizBank:
    """The full quiz bank (with its key) and the records file of the service.

    Raises
    ------
    lecture12._quizbank.QuizDataError
        If a chapter file is missing or malformed, or carries no key.
    """

    def __init__(self, bank: Path, records: Path):
        self.records = Path(records)
        self.raw = {}
        for chapter in _quizbank.CHAPTERS:
            if _quizbank.load(chapter, directory=bank).questions[0].answer is None:
                raise _quizbank.QuizDataError(f"{bank}: chapter {chapter}'s file has no key (answers)")
            self.raw[chapter] = json.loads((Path(bank) / f"chapter_{chapter:02d}.json").read_text())
        self.answered = set()
        if self.records.exists():
            self.answered = {(r.student, r.chapter, r.question) for r in quizrecords.read_records(records)}

    def question(self, body: dict, *, choice: bool) -> tuple[int, int, int | None, dict]:
        """Check a request's fields; return chapter, question, choice and the question's data."""
        chapter, question = body.get("chapter"), body.get("question")
        if not _index(chapter) or chapter not in self.raw:
            raise ValueError(f"chapter must be one of 0..{len(self.raw) - 1}, got {chapter!r}")
        questions = self.raw[chapter]["questions"]
        if not _index(question) or question >= len(questions):
            raise ValueError(
                f"question must be 0..{len(questions) - 1} for chapter {chapter}, got {question!r}"
            )
        picked = body.get("choice")
        if choice and (not _index(picked) or picked >= len(questions[question]["choices"])):
            raise ValueError(f"choice must be 0..{len(questions[question]['choices']) - 1}, got {picked!r}")
        return chapter, question, picked, questions[question]

    def check(self, student: str, body: dict) -> dict:
        """Grade one answer of ``student`` and record it."""
        chapter, question, choice, data = self.question(body, choice=True)
        correct = choice == data["answer"]
        key = (student, chapter, question)
        first = key not in self.answered
        self.answered.add(key)
        record = quizrecords.QuizRecord(
            student, chapter, question, choice, correct, first, quizrecords.utc_now()
        )
        quizrecords.append_record(self.records, record)
        return {"correct": correct, "feedback": data["choices"][choice]["feedback"], "first": first}

    def reveal(self, body: dict) -> dict:
        """Give the right choice and its feedback (the student pressed "Show answer")."""
        _, _, _, data = self.question(body, choice=False)
        return {"answer": data["answer"], "feedback": data["choices"][data["answer"]]["feedback"]}


def _index(value) -> bool:
    return isinstance(value, int) and not isinstance(value, bool) and value >= 0


class QuizHandler(HubAuthenticated, web.RequestHandler):
    """``POST check`` / ``POST reveal`` for the hub's authenticated user."""

    def initialize(self, bank: QuizBank):  # noqa: D102 - tornado's hook
        self.bank = bank

    @web.authenticated
    def post(self, action: str):  # noqa: D102 - see the module's docstring
        user = self.get_current_user()
        try:
            body = json.loads(self.request.body or b"{}")
            if not isinstance(body, dict):
                raise ValueError("the body must be a JSON object")
            answer = self.bank.check(user["name"], body) if action == "check" else self.bank.reveal(body)
        except ValueError as error:
            self.set_status(400)
            self.finish({"error": str(error)})
            return
        self.finish(answer)


def main(argv=None) -> None:
    """Run the service where the hub says (``JUPYTERHUB_SERVICE_URL``, ``JUPYTERHUB_SERVICE_PREFIX``).

    ``--bank`` defaults to the installed package's own bank, which must then carry its key (on Zero to
    JupyterHub: the hub image of ``deploy/Dockerfile``); ``--ip`` binds another address than the URL's host
    (in a pod, the URL names the hub's Kubernetes Service, which the pod cannot bind). The records' folder
    is made (mode 0700) when missing.
    """
    parser = argparse.ArgumentParser(prog="python -m lecture12.hub.quizservice", description=__doc__)
    parser.add_argument(
        "--bank",
        default=str(_quizbank.QUIZ_DIR),
        help="the folder of the full quiz files (default: the installed package's, %(default)s)",
    )
    parser.add_argument("--records", required=True, help="the JSON Lines file of the records")
    parser.add_argument("--ip", help="the address to listen on (default: the host of JUPYTERHUB_SERVICE_URL)")
    args = parser.parse_args(argv)
    records = Path(args.records)
    records.parent.mkdir(mode=0o700, parents=True, exist_ok=True)
    try:
        bank = QuizBank(Path(args.bank), records)
    except _quizbank.QuizDataError as error:
        parser.error(f"--bank: {error}")
    url = urlparse(os.environ["JUPYTERHUB_SERVICE_URL"])
    prefix = os.environ.get("JUPYTERHUB_SERVICE_PREFIX", f"/services/{NAME}/")
    app = web.Application([(rf"{prefix}(check|reveal)", QuizHandler, {"bank": bank})])
    app.listen(url.port, args.ip if args.ip is not None else url.hostname)
    ioloop.IOLoop.current().start()


if __name__ == "__main__":
    main()
