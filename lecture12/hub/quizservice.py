"""The hub's quiz service: checks a student's answer where the student cannot read the key.

On the hub, the students' venv carries the quiz bank without its key (no answers, no per-choice feedback:
``setup.py`` with ``LECTURE12_QUIZ_KEY=service``). The hub runs this JupyterHub-managed service (as root,
like the hub) with the full bank copied into its state folder (mode 0700). A student's kernel posts the
chapter, the question and the choice (author order, :mod:`lecture12.quizrecords`) with the server's
``JUPYTERHUB_API_TOKEN``, which carries the scope ``access:services!service=quiz``;
:class:`jupyterhub.services.auth.HubAuthenticated` checks it with the hub. The service answers right or
wrong with that choice's feedback, and appends a record with the hub's authenticated user name (not one
from the request) to ``records.jsonl``: trusted records, which may count for a grade.

``POST {prefix}check`` ``{"chapter", "question", "choice"}`` -> ``{"correct", "feedback", "first",
"recorded"}``;
``POST {prefix}reveal`` ``{"chapter", "question"}`` -> ``{"answer", "feedback"}``.

What a student's own code can do with its token is what the page does, and no more:

- ``reveal`` answers only after that user's first wrong ``check`` of the question (409 before it, as the
  page offers "Show answer" only then), and is recorded (:class:`lecture12.quizrecords.RevealRecord`): no
  later ``check`` of it is ``first``, across restarts too. So reading the key costs a wrong first try.
- Each user has a token bucket (:class:`RateLimit`, ``--rate`` requests a second, ``--burst`` at once):
  past it, 429 with a ``Retry-After`` and a message saying so. A body is at most :data:`MAX_BODY` bytes.
  At most :data:`RECORDS_PER_QUESTION` checks of one question are recorded per user (later ones are
  answered with ``"recorded": false``), so no student can fill the hub's disk.
- The records are ASCII lines whatever the user's name. At start, a bad line (a torn write, an older
  version's line) is skipped and named in the log, escaped (:func:`lecture12.untrusted.printable`).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import time
from collections import Counter
from pathlib import Path
from urllib.parse import urlparse

from jupyterhub.services.auth import HubAuthenticated
from tornado import ioloop, web
from tornado.log import app_log, enable_pretty_logging

from lecture12 import _quizbank, quizrecords, untrusted

__all__ = ["MAX_BODY", "NAME", "QuizBank", "RateLimit", "RevealRefused", "main"]

#: the service's name in ``c.JupyterHub.services`` (and in the scope that lets a server call it)
NAME = "quiz"
#: the largest request body read, in bytes (a request is three small integers)
MAX_BODY = 4096
#: bad lines of the records file named one by one in the log at start; the rest are counted
LOGGED_PROBLEMS = 20
#: checks of one question recorded per user (more are answered, not recorded): the file stays bounded
RECORDS_PER_QUESTION = 50


class RateLimit:
    """A token bucket per user: ``burst`` requests at once, refilled at ``rate`` a second.

    Parameters
    ----------
    rate : float
        Requests a second each user may make in the long run (> 0).
    burst : int
        Requests a user may make at once (>= 1).
    clock : callable
        Seconds, monotonic (``time.monotonic``).
    """

    def __init__(self, rate: float, burst: int, *, clock=time.monotonic):
        if not (isinstance(rate, int | float) and rate > 0 and math.isfinite(rate)):
            raise ValueError(f"rate must be a positive number of requests a second, got {rate!r}")
        if not (isinstance(burst, int) and burst >= 1):
            raise ValueError(f"burst must be a whole number of requests >= 1, got {burst!r}")
        self.rate, self.burst, self.clock = float(rate), burst, clock
        self._buckets: dict[str, tuple[float, float]] = {}

    def wait(self, user: str) -> float:
        """Take one request from ``user``'s bucket: 0 if it may go now, else the seconds until it may."""
        now = self.clock()
        tokens, then = self._buckets.get(user, (float(self.burst), now))
        tokens = min(float(self.burst), tokens + (now - then) * self.rate)
        if tokens < 1:
            self._buckets[user] = (tokens, now)
            return (1 - tokens) / self.rate
        self._buckets[user] = (tokens - 1, now)
        return 0.0


class QuizBank:
    """The full quiz bank (with its key) and the records file of the service.

    Raises
    ------
    lecture12._quizbank.QuizDataError
        If a chapter file is missing or malformed, or carries no key.
    """

    def __init__(self, bank: Path, records: Path, *, log=app_log.warning):
        self.records = Path(records)
        self.raw = {}
        for chapter in _quizbank.CHAPTERS:
            if _quizbank.load(chapter, directory=bank).questions[0].answer is None:
                raise _quizbank.QuizDataError(f"{bank}: chapter {chapter}'s file has no key (answers)")
            self.raw[chapter] = json.loads((Path(bank) / f"chapter_{chapter:02d}.json").read_text())
        #: (user, chapter, question) with a check or a reveal: a later check is not first
        self.answered: set[tuple[str, int, int]] = set()
        #: (user, chapter, question) with a wrong check: "Show answer" is open
        self.wrong: set[tuple[str, int, int]] = set()
        #: (user, chapter, question) whose answer was shown
        self.revealed: set[tuple[str, int, int]] = set()
        #: (user, chapter, question) -> checks recorded
        self.counts: Counter = Counter()
        #: how many lines of the records file were skipped at start
        self.skipped = 0
        if self.records.exists():
            self._load(log)

    def _load(self, log) -> None:
        checks, reveals, problems = quizrecords.read_log(self.records)
        for record in checks:
            key = (record.student, record.chapter, record.question)
            self.answered.add(key)
            self.counts[key] += 1
            if not record.correct:
                self.wrong.add(key)
        for record in reveals:
            key = (record.student, record.chapter, record.question)
            self.answered.add(key)
            self.revealed.add(key)
        where = untrusted.printable(self.records)
        for number, message in problems[:LOGGED_PROBLEMS]:
            log(f"quiz service: {where}:{number}: skipped, {untrusted.printable(message)}")
        if len(problems) > LOGGED_PROBLEMS:
            log(f"quiz service: {where}: {len(problems) - LOGGED_PROBLEMS} more bad lines skipped")
        self.skipped = len(problems)
        os.chmod(self.records, 0o600)
        with open(self.records, "rb+") as handle:  # a torn last line must not swallow the next record
            size = handle.seek(0, os.SEEK_END)
            if size:
                handle.seek(size - 1)
                if handle.read(1) != b"\n":
                    handle.write(b"\n")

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
        recorded = self.counts[key] < RECORDS_PER_QUESTION
        if recorded:
            record = quizrecords.QuizRecord(
                student, chapter, question, choice, correct, first, quizrecords.utc_now()
            )
            quizrecords.append_record(self.records, record)
            self.counts[key] += 1
        self.answered.add(key)
        if not correct:
            self.wrong.add(key)
        feedback = data["choices"][choice]["feedback"]
        return {"correct": correct, "feedback": feedback, "first": first, "recorded": recorded}

    def reveal(self, student: str, body: dict) -> dict:
        """Give the right choice and its feedback (``student`` pressed "Show answer"), and record it.

        Raises
        ------
        RevealRefused
            If ``student`` has not yet checked a wrong answer to that question.
        """
        chapter, question, _, data = self.question(body, choice=False)
        key = (student, chapter, question)
        if key not in self.wrong:
            raise RevealRefused(
                f"the answer to chapter {chapter}, question {question + 1} is shown only after a wrong Check "
                "of it (as on the page): check an answer first"
            )
        if key not in self.revealed:
            quizrecords.append_record(
                self.records, quizrecords.RevealRecord(student, chapter, question, quizrecords.utc_now())
            )
            self.revealed.add(key)
            self.answered.add(key)
        return {"answer": data["answer"], "feedback": data["choices"][data["answer"]]["feedback"]}


class RevealRefused(ValueError):
    """``reveal`` before the user's first wrong ``check`` of that question (HTTP 409)."""


def _index(value) -> bool:
    return isinstance(value, int) and not isinstance(value, bool) and value >= 0


class QuizHandler(HubAuthenticated, web.RequestHandler):
    """``POST check`` / ``POST reveal`` for the hub's authenticated user."""

    def initialize(self, bank: QuizBank, limit: RateLimit):  # noqa: D102 - tornado's hook
        self.bank, self.limit = bank, limit

    @web.authenticated
    def post(self, action: str):  # noqa: D102 - see the module's docstring
        user = self.get_current_user()
        if user.get("kind", "user") != "user":
            raise web.HTTPError(403, "the quiz service answers users' servers only")
        name = user["name"]
        wait = self.limit.wait(name)
        if wait:
            self.set_status(429)
            self.set_header("Retry-After", str(math.ceil(wait)))
            self.finish(
                {
                    "error": f"too many quiz requests: at most {self.limit.rate:g} a second "
                    f"({self.limit.burst} at once); try again in {math.ceil(wait)} s"
                }
            )
            return
        try:
            body = json.loads(self.request.body or b"{}")
            if not isinstance(body, dict):
                raise ValueError("the body must be a JSON object")
            answer = self.bank.check(name, body) if action == "check" else self.bank.reveal(name, body)
        except RevealRefused as error:
            self.set_status(409)
            self.finish({"error": str(error)})
            return
        except (ValueError, RecursionError) as error:
            self.set_status(400)
            self.finish({"error": untrusted.cap(error, 300)})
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
    parser.add_argument(
        "--rate", type=float, default=2.0, help="requests a second per user, in the long run (%(default)s)"
    )
    parser.add_argument("--burst", type=int, default=20, help="requests per user at once (%(default)s)")
    args = parser.parse_args(argv)
    try:
        limit = RateLimit(args.rate, args.burst)
    except ValueError as error:
        parser.error(f"--rate/--burst: {error}")
    enable_pretty_logging()
    records = Path(args.records)
    records.parent.mkdir(mode=0o700, parents=True, exist_ok=True)
    try:
        bank = QuizBank(Path(args.bank), records)
    except _quizbank.QuizDataError as error:
        parser.error(f"--bank: {error}")
    url = urlparse(os.environ["JUPYTERHUB_SERVICE_URL"])
    prefix = os.environ.get("JUPYTERHUB_SERVICE_PREFIX", f"/services/{NAME}/")
    app = web.Application([(rf"{prefix}(check|reveal)", QuizHandler, {"bank": bank, "limit": limit})])
    app.listen(url.port, args.ip if args.ip is not None else url.hostname, max_body_size=MAX_BODY)
    ioloop.IOLoop.current().start()


if __name__ == "__main__":
    main()
