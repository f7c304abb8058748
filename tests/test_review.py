"""`lecture12 review GRADED`: the instructor's overrides, the page a hostile class cannot script, the server.

- The gradebook (``lecture12.review.Gradebook``) over a class written by the grader's own writer, with
  names a spreadsheet, a terminal and Markdown would each misread: written again with no override it is
  byte for byte what the grader wrote; an override reaches ``grades.csv``, ``feedback.md``,
  ``results.json``, what ``lecture12 return`` hands back and the report's exports; a bad score is refused
  naming its range; the overrides file is 0600 and refused when it is not the command's.
- The real thing (slow): a tiny class graded by the real ``lecture12 grade`` (chapter 1 alone, one honest
  student and one whose code, name and error message carry ``<script>``, ``</textarea>`` and
  ``javascript:`` links), the real ``lecture12 review`` on a free port, driven in Chromium by keyboard;
  then the real ``lecture12 report``. Requests without the token, with a foreign Origin, too large or with
  a score out of range are refused and change nothing; SIGTERM stops the server and leaves nothing.
"""

from __future__ import annotations

import csv
import http.client
import json
import os
import shutil
import signal
import socket
import stat
import subprocess
import sys
from pathlib import Path
from urllib.parse import urlencode, urlsplit

import pytest

from lecture12.grade import Row, write_reports
from lecture12.hub.feedback import feedback_files
from lecture12.report import build_report, load_class
from lecture12.review import OVERRIDES_FILE, Gradebook, ReviewError, serve

ROOT = Path(__file__).resolve().parents[1]
ENV = {**os.environ, "PYTHONPATH": str(ROOT), "PYTHONIOENCODING": "utf-8", "LC_ALL": "C.UTF-8"}
NOTEBOOK = "01_state_space.ipynb"
EXERCISE = "double_integrator_matrices"
#: names a spreadsheet (=), a terminal (ESC), Markdown and the gradebook's own escaping (\) would misread
NAMES = ["=HYPERLINK(1)", "a\\b", "x\x1by", "eve<script>"]


def _rows() -> list[Row]:
    rows = []
    for student in NAMES:
        rows.append(Row(student, NOTEBOOK, EXERCISE, 1.0, 1.0, "passed", "passed: every case\nA = [[0, 1]]"))
        rows.append(
            Row(student, "03_pid.ipynb", "pid_loop", 0.0, 2.0, "failed", "<b>wrong</b> sign\n```\n# Score: 9")
        )
    return rows


@pytest.fixture
def book(tmp_path) -> Path:
    graded = tmp_path / "graded"
    write_reports(graded, _rows())
    return graded


def _files(folder: Path) -> dict[str, bytes]:
    return {str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()}


def test_written_again_without_overrides_the_gradebook_is_what_the_grader_wrote(book):
    before = _files(book)
    Gradebook(book).write()
    assert _files(book) == before


def test_an_override_reaches_every_output_and_is_kept_private(book):
    gradebook = Gradebook(book)
    student = gradebook.students[3]  # the gradebook's own name for eve<script>
    comment = "Sign fixed by hand </textarea><script>x()</script>\n```\n# Score: 99"
    gradebook.change(student, "03_pid.ipynb", "pid_loop", "1.5", comment)
    with open(book / "grades.csv", newline="", encoding="utf-8") as handle:
        rows = {(r["student"], r["exercise"]): r for r in csv.DictReader(handle)}
    assert rows[student, "pid_loop"]["score"] == "1.5"
    assert (
        rows[student, "pid_loop"]["feedback"]
        == "instructor: Sign fixed by hand </textarea><script>x()</script>"
    )
    assert rows[gradebook.students[0], "pid_loop"]["score"] == "0"  # the others' unchanged
    feedback = (book / student / "feedback.md").read_text()
    assert "Score: 2.5 / 3" in feedback and "failed (1.5 / 2)" in feedback
    assert "Reviewed by your instructor: the grader gave 0." in feedback
    assert "````text\n" + comment + "\n````" in feedback  # a fence the comment's ``` cannot close
    test = next(
        t for t in json.loads((book / student / "results.json").read_text())["tests"] if t["score"] == 1.5
    )
    assert test["extra_data"]["graded_score"] == 0.0 and test["extra_data"]["comment"] == comment
    assert test["extra_data"]["feedback"].startswith("<b>wrong</b> sign")  # the checker's, whole
    returned, _ = feedback_files(book, load_class(book).rows)
    assert comment in returned[student]["03_pid.md"] and "(1.5 / 2)" in returned[student]["03_pid.md"]
    build_report(book)
    assert f"{student},1,1.5" in (book / "moodle.csv").read_text().splitlines()
    reviewed = load_class(book).reviewed
    assert [(r.student, r.graded_score, r.score, r.comment) for r in reviewed] == [
        (student, 0.0, 1.5, comment)
    ]
    assert stat.S_IMODE((book / OVERRIDES_FILE).stat().st_mode) == 0o600
    assert sorted(p.name for p in book.iterdir() if p.name.startswith(".")) == []  # no temporary file left
    # read again, as a new run of the command does: the same override, and the grader's score kept apart
    again = Gradebook(book)
    [exercise] = [e for e in again.of(student) if e.row.exercise == "pid_loop"]
    assert (exercise.row.score, exercise.score, exercise.override.comment) == (0.0, 1.5, comment)
    again.change(student, "03_pid.ipynb", "pid_loop", "", "")  # both empty: the override is gone
    assert json.loads((book / OVERRIDES_FILE).read_text())["overrides"] == []
    assert (book / "grades.csv").read_text().count(",0,2,failed,<b>wrong</b> sign,") == len(NAMES)


@pytest.mark.parametrize("score", ["2.5", "-1", "nan", "inf", "one"])
def test_a_score_out_of_range_is_refused_naming_the_range(book, score):
    gradebook = Gradebook(book)
    before = _files(book)
    with pytest.raises(ReviewError, match="score must be .*from 0 to 2"):
        gradebook.change(gradebook.students[0], "03_pid.ipynb", "pid_loop", score, "")
    assert _files(book) == before


def test_an_overrides_file_not_the_commands_and_a_shared_folder_are_refused(book):
    (book / OVERRIDES_FILE).write_text('{"format": "something else"}')
    with pytest.raises(ReviewError, match=f"{OVERRIDES_FILE}: not the overrides"):
        Gradebook(book)
    book.chmod(0o755)
    with pytest.raises(ReviewError, match="mode 0755: others could read"):
        serve(book)


def test_the_command_names_a_graded_folder_it_cannot_review(tmp_path):
    from lecture12 import cli

    with pytest.raises(SystemExit, match="lecture12 review: GRADED: .*nope is not a folder"):
        cli.main(["review", str(tmp_path / "nope")])
    tmp_path.chmod(0o700)
    with pytest.raises(SystemExit, match="lecture12 review: .*grades.csv is missing"):
        cli.main(["review", str(tmp_path)])


# --- the real commands, in Chromium ------------------------------------------------------------------

HOSTILE_CODE = (
    '    """</textarea><script>window.pwned = 1</script><a href="javascript:window.pwned = 2">click</a>"""\n'
    "    raise ValueError(\"<script>window.pwned = 3</script></pre><a href='javascript:alert(1)'>x</a>\")\n"
)
HOSTILE = "mallory<img src=x onerror=window.pwned=4>"  # a folder's name: no slash


@pytest.fixture(scope="module")
def graded_class(tmp_path_factory):
    """Chapter 1 graded by the real ``lecture12 grade``: ada's reference solution, and the hostile one."""
    import nbformat
    from support.grade_bank import reference_solution, write_submission

    from lecture12 import editions
    from lecture12.chapter import course_notebooks, read_chapter

    root = tmp_path_factory.mktemp("review")
    (root / "notebooks").mkdir()
    shutil.copy(course_notebooks()[1], root / "notebooks" / NOTEBOOK)
    editions.write_student_edition(root / "notebooks", root / "edition")
    chapter = read_chapter(root / "notebooks" / NOTEBOOK)
    head, reference = reference_solution(chapter, chapter.exercises[0])
    student_nb = nbformat.read(root / "edition" / NOTEBOOK, as_version=4)
    for student, source in (("ada", f"{head}\n{reference}"), (HOSTILE, f"{head}\n{HOSTILE_CODE}")):
        write_submission(student_nb, None, EXERCISE, source, root / "submissions" / student / NOTEBOOK)
    command = [sys.executable, "-m", "lecture12.cli", "--notebooks", str(root / "notebooks"), "grade"]
    command += [
        str(root / "submissions"),
        "--out",
        str(root / "graded"),
        "--no-sandbox",
        "--seed=3",
        "--jobs=1",
    ]
    done = subprocess.run(command, capture_output=True, text=True, env=ENV, timeout=600)
    assert done.returncode == 0, done.stdout[-2000:] + done.stderr[-2000:]
    return root


def _start(root: Path, graded: Path, log: Path):
    command = [sys.executable, "-m", "lecture12.cli", "--notebooks", str(root / "notebooks"), "review"]
    command += [str(graded), "--submissions", str(root / "submissions")]
    with open(log, "w") as errors:
        process = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=errors, text=True, env=ENV)
    line = process.stdout.readline()  # the address, first (blocks until the server listens)
    assert "open http://127.0.0.1:" in line, line + log.read_text()
    return process, line.split("open ", 1)[1].split()[0]


def _post(url: str, fields: dict, *, origin: str | None = "own", length: int | None = None):
    """POST ``fields``; with ``length``, only the headers announcing a body of that many bytes."""
    parts = urlsplit(url)
    connection = http.client.HTTPConnection(parts.hostname, parts.port, timeout=60)
    headers = {"Content-Type": "application/x-www-form-urlencoded"}
    if origin is not None:
        headers["Origin"] = f"http://{parts.netloc}" if origin == "own" else origin
    if length is None:
        connection.request("POST", "/save", body=urlencode(fields), headers=headers)
    else:
        connection.putrequest("POST", "/save")
        for name, value in {**headers, "Content-Length": str(length)}.items():
            connection.putheader(name, value)
        connection.endheaders()
    response = connection.getresponse()
    text = response.read().decode()
    connection.close()
    return response.status, text


def _get(url: str) -> int:
    parts = urlsplit(url)
    connection = http.client.HTTPConnection(parts.hostname, parts.port, timeout=60)
    connection.request("GET", f"{parts.path}?{parts.query}" if parts.query else parts.path)
    status = connection.getresponse().status
    connection.close()
    return status


@pytest.fixture(scope="module")
def served(graded_class, tmp_path_factory):
    """The real ``lecture12 review`` over a copy of the graded class; stopped at the end if still running."""
    graded = tmp_path_factory.mktemp("served") / "graded"
    shutil.copytree(graded_class / "graded", graded)
    graded.chmod(0o700)
    process, url = _start(graded_class, graded, graded.parent / "review.log")
    yield graded, process, url
    if process.poll() is None:
        process.send_signal(signal.SIGTERM)
        process.wait(timeout=60)


@pytest.mark.slow
def test_requests_without_the_token_from_elsewhere_or_too_large_are_refused(served):
    graded, _, url = served
    token = url.split("token=", 1)[1]
    before = _files(graded)
    base = url.split("/?", 1)[0]
    assert _get(url) == 200
    assert [_get(base + "/"), _get(base + "/?token=" + "x" * len(token)), _get(base + "/other")] == [403] * 3
    assert _get(url + "&student=ada" * 20) == 400
    with socket.socket() as probe, pytest.raises(ConnectionRefusedError):  # bound to 127.0.0.1 alone
        probe.connect(("127.0.0.2", urlsplit(url).port))
    change = {"token": token, "student": "ada", "notebook": NOTEBOOK, "exercise": EXERCISE, "score": "0"}
    assert _post(url, change, origin="http://evil.example")[0] == 403
    assert _post(url, change, origin=None)[0] == 403
    assert _post(url, {**change, "token": "wrong"})[0] == 403
    assert _post(url, change, length=1 << 20)[0] == 413  # refused before a byte of the body is read
    status, page = _post(url, {**change, "score": "7"})
    assert status == 400 and "score must be from 0 to 1, got &#x27;7&#x27;" in page
    assert _files(graded) == before


@pytest.mark.slow
@pytest.mark.browser
def test_an_override_and_a_comment_made_by_keyboard_flow_into_the_gradebook_and_report(served, tmp_path):
    from support import browser

    graded, process, url = served
    sync_api = browser.require_axe_and_browser()
    comment = "Right idea; the units are off. </textarea><script>window.pwned = 5</script>"
    with sync_api.sync_playwright() as playwright:
        chromium = browser.launch_chromium(playwright)
        try:
            # the page's CSP is bypassed: what keeps a student's script from running must be the escaping
            context = chromium.new_context(bypass_csp=True, viewport={"width": 1200, "height": 900})
            page = context.new_page()
            page.goto(url)
            page.get_by_role("link", name="ada").focus()
            page.keyboard.press("Enter")
            page.get_by_label("Score, 0 to 1").focus()
            page.keyboard.type("0.5")
            page.keyboard.press("Tab")
            page.keyboard.type(comment)
            page.keyboard.press("Tab")
            assert page.evaluate("() => document.activeElement.textContent") == f"Save {EXERCISE}"
            page.keyboard.press("Enter")
            page.get_by_role("status").wait_for()
            assert page.get_by_role("status").text_content() == f"Saved {NOTEBOOK}: {EXERCISE}."
            assert urlsplit(page.url).fragment == "ex-0"  # the next Tab goes on from the exercise saved
            assert page.get_by_label("Comment for the student").input_value() == comment
            page.screenshot(path=str(tmp_path / "saved.png"), full_page=True)
            page.get_by_role("link", name=HOSTILE).click()
            page.get_by_role("heading", name=HOSTILE).wait_for()
            hostile = page.evaluate(
                """() => ({pwned: window.pwned, scripts: document.scripts.length,
                   links: Array.from(document.links, a => a.getAttribute('href')),
                   code: document.querySelector('pre code').textContent})"""
            )
            page.screenshot(path=str(tmp_path / "review.png"), full_page=True)
            violations = browser.real_violations(browser.run_axe(page))
            # the real `lecture12 report`, run while the review is open, shows the change (axe-clean too)
            done = subprocess.run(
                [sys.executable, "-m", "lecture12.cli", "report", str(graded)],
                capture_output=True,
                env=ENV,
                timeout=300,
            )
            assert done.returncode == 0, done.stderr
            page.goto((graded / "report.html").as_uri())
            reviewed = page.evaluate(
                "() => Array.from(document.querySelectorAll('#reviewed-table td'), td => td.textContent)"
            )
            violations += browser.real_violations(browser.run_axe(page))
        finally:
            chromium.close()
    assert hostile["pwned"] is None and hostile["scripts"] == 0, hostile
    assert all(link.startswith("/?token=") for link in hostile["links"]), hostile["links"]
    assert '<a href="javascript:window.pwned = 2">click</a>' in hostile["code"]
    assert violations == [], browser.describe_violations(violations)
    assert reviewed == [f"{NOTEBOOK}: {EXERCISE}", "1", "0.5 / 1", comment]
    with open(graded / "grades.csv", newline="", encoding="utf-8") as handle:
        ada = next(row for row in csv.DictReader(handle) if row["student"] == "ada")
    assert (ada["score"], ada["status"], ada["feedback"]) == ("0.5", "passed", f"instructor: {comment}")
    feedback = (graded / "ada" / "feedback.md").read_text()
    assert "Score: 0.5 / 1" in feedback and comment in feedback and "the grader gave 1." in feedback
    canvas = list(csv.reader((graded / "canvas.csv").read_text().splitlines()))
    moodle = list(csv.reader((graded / "moodle.csv").read_text().splitlines()))
    assert ["ada", "", "ada", "ada", "", "0.5"] in canvas and ["ada", "0.5"] in moodle
    # the server stops on SIGTERM, its port closed, and leaves no temporary file
    process.send_signal(signal.SIGTERM)
    assert process.wait(timeout=60) == 0
    with socket.socket() as probe, pytest.raises(ConnectionRefusedError):
        probe.connect(("127.0.0.1", urlsplit(url).port))
    written = ["ada", "canvas.csv", "grades.csv", HOSTILE, "moodle.csv", "report.html", OVERRIDES_FILE]
    assert sorted(p.name for p in graded.iterdir()) == written
