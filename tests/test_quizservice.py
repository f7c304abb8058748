"""The hub's quiz service as a hostile student's kernel meets it: the real service process
(``python -m lecture12.hub.quizservice``, JupyterHub's own ``HubAuth``) on a free port of 127.0.0.1, with a
stand-in for the hub's REST API (``GET /hub/api/user`` answers the user a token belongs to, as JupyterHub
does, with the scope ``access:services!service=quiz``).

- A loop that asks for every answer before checking it gets none: 44 questions, 0 records that are
  ``first`` and ``correct``; "Show answer" opens after a wrong Check, as on the page, and the widget's
  keyless bank still checks and reveals through the service.
- A user name holding U+2028 or NEL keeps every record on one line, and the service restarts on the file.
- A bad line (not JSON, an escape sequence, not UTF-8, a torn last line) is skipped and named, escaped, in
  the log; the service starts, and the next record is a line of its own.
- Each user's requests are rate-limited (429, ``Retry-After``, a message), and another user is not.
"""

from __future__ import annotations

import json
import os
import socket
import subprocess
import sys
import threading
import time
import urllib.error
import urllib.request
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from pathlib import Path

import pytest
from support import free_port

from lecture12 import _quizbank, quiz

pytestmark = pytest.mark.slow  # starts the quiz service process per test

ROOT = Path(__file__).resolve().parents[1]
SCOPE = "access:services!service=quiz"
#: token -> hub user name; a stranger's token is unknown to the hub
USERS = {
    "tok-mallory": "mallory",
    "tok-honest": "honest",
    "tok-sep": "eve\u2028\u0085x",  # U+2028 LINE SEPARATOR and NEL: str.splitlines() splits on both
    "tok-flood": "flood",
    "tok-widget": "widget",
    "tok-spam": "spam",
}


def _lines(path: Path) -> list[dict | None]:
    """Each line of a records file split on LF only (the JSON Lines rule), decoded; None if it is not JSON."""
    decoded = []
    for line in path.read_bytes().split(b"\n"):
        if line.strip():
            try:
                decoded.append(json.loads(line))
            except ValueError:
                decoded.append(None)
    return decoded


class _HubAPI(BaseHTTPRequestHandler):
    """``GET /hub/api/user``: the user model of the request's token, or 403 (JupyterHub's answers)."""

    def do_GET(self):  # noqa: N802 - http.server's name
        token = self.headers.get("Authorization", "").removeprefix("token ").strip()
        name = USERS.get(token)
        if not self.path.startswith("/hub/api/user") or name is None:
            self.send_response(403)
            self.end_headers()
            return
        body = json.dumps({"kind": "user", "name": name, "admin": False, "scopes": [SCOPE]}).encode()
        self.send_response(200)
        self.send_header("Content-Type", "application/json")
        self.send_header("Content-Length", str(len(body)))
        self.end_headers()
        self.wfile.write(body)

    def log_message(self, *args):
        pass


@pytest.fixture(scope="module")
def hub_api():
    server = ThreadingHTTPServer(("127.0.0.1", 0), _HubAPI)
    thread = threading.Thread(target=server.serve_forever, daemon=True)
    thread.start()
    yield f"http://127.0.0.1:{server.server_address[1]}/hub/api"
    server.shutdown()
    server.server_close()


class Service:
    """The real quiz service in its own process; ``post`` asks it as a user's token would."""

    def __init__(self, hub_api: str, records: Path, *options: str):
        self.hub_api, self.records, self.options = hub_api, records, options
        self.process = None
        self.log = ""

    def start(self) -> Service:
        self.port = free_port()
        env = {
            **os.environ,
            "PYTHONPATH": str(ROOT),
            "JUPYTERHUB_SERVICE_NAME": "quiz",
            "JUPYTERHUB_SERVICE_URL": f"http://127.0.0.1:{self.port}",
            "JUPYTERHUB_SERVICE_PREFIX": "/services/quiz/",
            "JUPYTERHUB_API_TOKEN": "the-services-own-token",
            "JUPYTERHUB_API_URL": self.hub_api,
        }
        argv = [
            sys.executable,
            "-m",
            "lecture12.hub.quizservice",
            f"--records={self.records}",
            "--ip=127.0.0.1",
        ]
        self.process = subprocess.Popen(
            [*argv, *self.options], env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT
        )
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline:
            if self.process.poll() is not None:
                self.stop()
                raise AssertionError(f"the quiz service exited: {self.log[-3000:]}")
            try:
                with socket.create_connection(("127.0.0.1", self.port), timeout=1):
                    return self
            except OSError:
                time.sleep(0.1)
        self.stop()
        raise AssertionError(f"the quiz service did not listen within 60 s: {self.log[-3000:]}")

    def stop(self) -> str:
        if self.process is not None:
            if self.process.poll() is None:
                self.process.terminate()
            try:
                out, _ = self.process.communicate(timeout=20)
            except subprocess.TimeoutExpired:
                self.process.kill()
                out, _ = self.process.communicate()
            self.log += out.decode("utf-8", "backslashreplace")
            self.process = None
        return self.log

    @property
    def url(self) -> str:
        return f"http://127.0.0.1:{self.port}/services/quiz/"

    def post(self, token: str, action: str, body) -> tuple[int, dict, dict]:
        data = body if isinstance(body, bytes) else json.dumps(body).encode()
        request = urllib.request.Request(
            self.url + action, data=data, method="POST", headers={"Authorization": f"token {token}"}
        )
        try:
            with urllib.request.urlopen(request, timeout=30) as response:
                return response.status, json.loads(response.read()), dict(response.headers)
        except urllib.error.HTTPError as error:
            text = error.read()
            try:
                said = json.loads(text)
            except ValueError:
                said = {"raw": text.decode("utf-8", "replace")}
            return error.code, said, dict(error.headers)


@pytest.fixture(scope="module")
def service(hub_api, tmp_path_factory):
    """One service with room for a whole quiz at once (the rate limit has its own test and service)."""
    running = Service(hub_api, tmp_path_factory.mktemp("quiz") / "records.jsonl", "--burst=500").start()
    yield running
    running.stop()


def _questions():
    for chapter in _quizbank.CHAPTERS:
        raw = json.loads((_quizbank.QUIZ_DIR / f"chapter_{chapter:02d}.json").read_text())["questions"]
        for number, question in enumerate(raw):
            yield chapter, number, question["answer"]


def test_asking_for_every_answer_first_gets_no_first_try_right(service):
    """The attack of the issue: ``reveal`` then ``check`` over the whole bank. "Show answer" is refused
    until a wrong Check of that question, so the answer is read only after a wrong first try."""
    firsts_right = 0
    refused = 0
    for chapter, number, answer in _questions():
        status, told, _ = service.post("tok-mallory", "reveal", {"chapter": chapter, "question": number})
        if status == 200:  # the key came first: check it
            status, verdict, _ = service.post(
                "tok-mallory", "check", {"chapter": chapter, "question": number, "choice": told["answer"]}
            )
            firsts_right += verdict["first"] and verdict["correct"]
            continue
        assert status == 409 and "only after a wrong Check" in told["error"], told
        refused += 1
        wrong = (answer + 1) % _quizbank.N_CHOICES
        status, verdict, _ = service.post(
            "tok-mallory", "check", {"chapter": chapter, "question": number, "choice": wrong}
        )
        assert status == 200 and verdict["first"] and not verdict["correct"]
        status, told, _ = service.post("tok-mallory", "reveal", {"chapter": chapter, "question": number})
        assert status == 200 and told["answer"] == answer  # now open, as on the page
        status, verdict, _ = service.post(
            "tok-mallory", "check", {"chapter": chapter, "question": number, "choice": told["answer"]}
        )
        assert verdict["correct"] and not verdict["first"]
    assert (refused, firsts_right) == (44, 0)
    lines = _lines(service.records)
    assert None not in lines
    mine = [r for r in lines if r["student"] == "mallory"]
    checks = [r for r in mine if "choice" in r]
    assert len(checks) == 88 and not [r for r in checks if r["first"] and r["correct"]]
    assert len({(r["chapter"], r["question"]) for r in mine if r.get("revealed")}) == 44


def test_a_student_checking_one_question_over_and_over_is_answered_but_recorded_a_bounded_number_of_times(
    service,
):
    body = {"chapter": 5, "question": 0, "choice": 1}
    told = [service.post("tok-spam", "check", body)[1] for _ in range(53)]
    assert all(isinstance(t["correct"], bool) for t in told) and [t["recorded"] for t in told[48:]] == [
        True,
        True,
        False,
        False,
        False,
    ]
    assert sum(r["student"] == "spam" for r in _lines(service.records)) == 50


def test_the_widget_checks_and_shows_the_answer_through_the_service(service, tmp_path, monkeypatch):
    """The students' bank has no key: the widget asks the service; a wrong Check opens "Show answer",
    which names the right letter; asked before any Check, the service says why it refuses."""
    for path in sorted(_quizbank.QUIZ_DIR.glob("chapter_*.json")):
        (tmp_path / path.name).write_text(json.dumps(_quizbank.strip_key(json.loads(path.read_text()))))
    monkeypatch.setenv("LECTURE12_QUIZ_URL", service.url)
    monkeypatch.setenv("JUPYTERHUB_API_TOKEN", "tok-widget")
    monkeypatch.chdir(tmp_path)
    with pytest.raises(quiz.QuizServiceError, match=r"refused \(409\): the answer to chapter 4, question 2 "):
        quiz.ask_service("reveal", {"chapter": 4, "question": 1})
    view = quiz.show(4, directory=tmp_path).questions[1]
    answer = json.loads((_quizbank.QUIZ_DIR / "chapter_04.json").read_text())["questions"][1]["answer"]
    order = _quizbank.shuffle_order(4, 2)
    view.choices.value = order.index((answer + 1) % 4)
    view.check.click()
    assert "Not quite." in view.feedback.value and view.reveal.layout.display is None
    view.reveal.click()
    assert f"The answer is {_quizbank.LETTERS[order.index(answer)]}." in view.feedback.value


def test_a_line_separator_in_the_user_name_keeps_one_record_a_line_and_the_service_restarts(
    hub_api, tmp_path
):
    records = tmp_path / "records.jsonl"
    running = Service(hub_api, records).start()
    try:
        for choice in (0, 1, 2):
            status, verdict, _ = running.post(
                "tok-sep", "check", {"chapter": 2, "question": 0, "choice": choice}
            )
            assert status == 200
    finally:
        running.stop()
    data = records.read_bytes()
    assert data.isascii() and data.count(b"\n") == 3
    assert [r["student"] for r in _lines(records)] == [USERS["tok-sep"]] * 3
    again = Service(hub_api, records).start()  # the old writer's file crash-looped the service here
    try:
        status, verdict, _ = again.post("tok-sep", "check", {"chapter": 2, "question": 0, "choice": 3})
        assert status == 200 and verdict["first"] is False  # the name read back is the same user
    finally:
        log = again.stop()
    assert "skipped" not in log


def test_a_bad_line_is_skipped_and_named_escaped_in_the_log(hub_api, tmp_path):
    records = tmp_path / "records.jsonl"
    good = (
        '{"student": "honest", "chapter": 1, "question": 0, "choice": 1, "correct": false, "first": true, '
        '"time": "2026-12-17T13:05:09.123456Z"}\n'
    )
    records.write_bytes(
        good.encode()
        + b"{not json\n"
        + good.replace('"first": true', '"first": "\\u001b[2J\\u001b]52;c;ZWNobyBoaQ==\\u0007OK"').encode()
        + b"\xff\xfe not UTF-8\n"
        + b'{"student": "honest", "chapter": 1, "question": 1, "cho'  # a write torn by a crash
    )
    running = Service(hub_api, records).start()
    try:
        status, verdict, _ = running.post("tok-honest", "check", {"chapter": 1, "question": 0, "choice": 2})
        assert status == 200 and verdict["first"] is False  # the good line before the bad ones was read
        status, _, _ = running.post("tok-honest", "reveal", {"chapter": 1, "question": 0})
        assert status == 200  # its wrong first try opened "Show answer" after the restart too
    finally:
        log = running.stop()
    expected = ((2, "not JSON"), (3, "field 'first' must be bool"), (4, "not UTF-8"), (5, "not JSON"))
    for number, what in expected:
        assert f"records.jsonl:{number}: skipped, {what}" in log, log
    assert "\x1b" not in log and "\x07" not in log and "[2J" in log  # named, no escape sequence let through
    lines = _lines(records)
    assert [line is None for line in lines] == [False, True, False, True, True, False, False]
    assert [(lines[i]["question"], "revealed" in lines[i]) for i in (0, 5, 6)] == [
        (0, False),
        (0, False),
        (0, True),
    ]
    assert len(lines) == 7  # 4 bad lines kept as they were, each new record on a line of its own
    assert records.stat().st_mode & 0o777 == 0o600


def test_each_user_is_rate_limited_and_told_so(hub_api, tmp_path):
    running = Service(hub_api, tmp_path / "records.jsonl", "--rate=1", "--burst=5").start()
    try:
        body = {"chapter": 0, "question": 0, "choice": 0}
        running.post("tok-flood", "check", body)  # HubAuth's first lookup of the token, before the clock
        started = time.monotonic()
        statuses, refusals = [], []
        for _ in range(20):
            status, said, headers = running.post("tok-flood", "check", body)
            statuses.append(status)
            if status == 429:
                refusals.append((said, headers))
        elapsed = time.monotonic() - started
        assert set(statuses) == {200, 429}
        assert statuses.count(200) <= 4 + int(elapsed * 1) + 1  # 4 left of the burst, 1 a second since
        said, headers = refusals[0]
        assert said["error"].startswith("too many quiz requests: at most 1 a second (5 at once)")
        assert int(headers["Retry-After"]) >= 1
        status, _, _ = running.post("tok-honest", "check", body)
        assert status == 200  # the flood costs the flooder only
        status, _, _ = running.post("tok-flood", "check", b"{" + b" " * 8000 + b"}")
        assert status in (400, 413, 429)  # a body past MAX_BODY is not read
    finally:
        running.stop()
    assert len(_lines(tmp_path / "records.jsonl")) == 1 + statuses.count(200) + 1
