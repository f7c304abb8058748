"""`lecture12 report` over a class whose students chose their names and their own quiz files to hurt it.

Through the real command (``lecture12.cli.main``; a child process for the memory figure): names such as
``javascript:alert(1)``, ``=HYPERLINK(...)``, ``+cmd``, ``@x`` and a leading tab give no live link in the
page (read with ``html.parser``) and no formula in the Canvas and Moodle exports (read back with ``csv``);
a student's 2 MB quiz file of junk is read up to the cap, its bad lines counted, and the page and the
memory stay small; the output folder is the instructor's alone (0700, files 0600), and a folder others can
read is refused unless ``--allow-shared-out``.
"""

from __future__ import annotations

import csv
import json
import os
import subprocess
import sys
from html.parser import HTMLParser
from pathlib import Path
from urllib.parse import unquote, urlsplit

import pytest

from lecture12 import cli
from lecture12.grade import Row, write_reports
from lecture12.untrusted import printable

pytestmark = pytest.mark.slow  # graded classes and a child process per report

ROOT = Path(__file__).resolve().parents[1]
HOSTILE = [
    "javascript:alert(1)",
    '=HYPERLINK("evil.example?"&A1,"grades")',  # a folder name holds no slash
    "+cmd|' -C calc'!A0",
    "@SUM(1+1)",
    "\tx",
    "-2+3",
    "\ufeff=1+1",
]
HONEST = ["ada", "grace"]
JUNK_STUDENT = "grace"
FORMULA_START = ("=", "+", "-", "@", "\t", "\r")


class _Links(HTMLParser):
    """Every attribute that a browser follows or runs: href, src, action, formaction, and on* handlers."""

    def __init__(self):
        super().__init__()
        self.hrefs, self.handlers, self.sources = [], [], []

    def handle_starttag(self, tag, attrs):
        for name, value in attrs:
            if name in ("href", "action", "formaction"):
                self.hrefs.append(value)
            elif name == "src":
                self.sources.append(value)
            elif name.startswith("on"):
                self.handlers.append((tag, name, value))


@pytest.fixture(scope="module")
def hostile_class(tmp_path_factory):
    root = tmp_path_factory.mktemp("hostile-report")
    rows = [
        Row(student, "03_pid.ipynb", "pid_loop", score, 2.0, "passed" if score else "failed", "msg")
        for student, score in zip([*HOSTILE, *HONEST], [2.0, 0.0] * 5, strict=False)
    ]
    graded = root / "graded"
    write_reports(graded, rows)
    graded.chmod(0o700)
    collection = root / "collected"
    students = {}
    for student in [*HOSTILE, *HONEST]:
        (collection / "on-time" / student).mkdir(parents=True)
        students[student] = {"graded_folder": f"on-time/{student}", "late": []}
    (collection / "manifest.json").write_text(json.dumps({"students": students}))
    good = {"student": JUNK_STUDENT, "chapter": 3, "question": 0, "choice": 0, "first": True}
    good["correct"] = (
        json.loads((ROOT / "lecture12/quizzes/chapter_03.json").read_text())["questions"][0]["answer"] == 0
    )
    good["time"] = "2026-12-01T10:00:00Z"
    long_line = json.dumps({"student": "x" * 2000, "chapter": 3}) + "\n"  # a 2,000-character value
    with open(collection / "on-time" / JUNK_STUDENT / "quiz-records.jsonl", "w") as handle:
        handle.write(json.dumps(good) + "\n")
        handle.write(long_line * 20)
        handle.write("[1]\n" * 500_000)  # 2 MB of short bad lines: one message each, unless capped
    return root, graded, collection


def _report(graded, collection, out, *extra):
    code = (
        "import sys\n"
        "from lecture12 import cli\n"
        "rc = cli.main(sys.argv[1:])\n"
        # this process's own peak (VmHWM starts afresh at exec; ru_maxrss keeps the forking parent's)
        "hwm = [line for line in open('/proc/self/status') if line.startswith('VmHWM:')][0].split()[1]\n"
        "print('maxrss_kib', hwm)\n"
        "sys.exit(rc)\n"
    )
    argv = ["report", str(graded), f"--collection={collection}", f"--out={out}", *extra]
    return subprocess.run(
        [sys.executable, "-c", code, *argv],
        env={**os.environ, "PYTHONPATH": str(ROOT)},
        capture_output=True,
        text=True,
        timeout=300,
    )


@pytest.fixture(scope="module")
def made(hostile_class):
    root, graded, collection = hostile_class
    out = root / "report"
    done = _report(graded, collection, out)
    assert done.returncode == 0, done.stderr[-3000:]
    maxrss = int(done.stdout.split("maxrss_kib ")[1].split()[0]) * 1024
    return {"out": out, "graded": graded, "maxrss": maxrss, "stdout": done.stdout}


def test_no_students_name_is_a_live_link_or_handler(made):
    page = (made["out"] / "report.html").read_text(encoding="utf-8")
    links = _Links()
    links.feed(page)
    assert links.handlers == []
    assert all(src.startswith("data:image/png;base64,") for src in links.sources)
    assert len(links.hrefs) >= len(HOSTILE) + len(HONEST) + 2
    for href in links.hrefs:
        if href.startswith("#"):
            continue
        parts = urlsplit(href)
        assert href.startswith("./") and parts.scheme == "" and parts.netloc == "" and not parts.query, href
        assert (made["out"] / unquote(href)).is_file(), href
    assert "./../graded/javascript%3Aalert%281%29/results.json" in links.hrefs  # --out is beside GRADED_OUT


def _gradebook_name(name: str) -> str:
    """A student's name as the gradebook writes it: one line, a control character shown as its escape."""
    return printable(name)


def test_no_export_cell_is_a_formula(made):
    for name, column in (("canvas.csv", 0), ("moodle.csv", 0)):
        with open(made["out"] / name, newline="", encoding="utf-8") as handle:
            rows = list(csv.reader(handle))
        for row in rows:
            for cell in row:
                if cell.lstrip(" ").startswith(FORMULA_START):
                    float(cell)  # only a number may start with a sign
        names = [row[column] for row in rows[2 if name == "canvas.csv" else 1 :]]
        assert sorted(names) == sorted(
            ["'" + s if s.startswith(FORMULA_START) else s for s in map(_gradebook_name, [*HOSTILE, *HONEST])]
        )
        assert "ada" in names and "'javascript:alert(1)" not in names


def test_a_students_junk_quiz_file_is_capped_counted_and_costs_a_small_page(made):
    page = (made["out"] / "report.html").read_text(encoding="utf-8")
    assert len(page) < 1_000_000, len(page)  # the old report made 116 MB from a 2 MB file
    assert made["maxrss"] < 400 << 20, made["maxrss"]  # and used 527 MiB
    parser = _Text()
    parser.feed(page)
    text = " ".join(parser.text)
    assert "more bad lines skipped, not listed" in text
    assert "bytes past the first" in text and "not read" in text
    assert "lines after bad line 100 not read" in text  # 260,000 bad lines were not all parsed
    listed = text.count("quiz-records.jsonl: line ")
    assert 1 <= listed <= 10
    assert "Self-checked answers" in text  # the one good line of that file still counts
    said = [line for line in made["stdout"].splitlines() if line.startswith("skipped: ")]
    assert 10 <= len(said) <= 13 and all(line.isprintable() for line in said)  # the terminal: named, bounded


class _Text(HTMLParser):
    def __init__(self):
        super().__init__()
        self.text = []

    def handle_data(self, data):
        self.text.append(data)


def test_the_report_folder_and_files_are_the_instructors_alone(made):
    assert made["out"].stat().st_mode & 0o777 == 0o700
    for name in ("report.html", "canvas.csv", "moodle.csv"):
        assert (made["out"] / name).stat().st_mode & 0o777 == 0o600, name


def test_a_folder_others_can_read_is_refused_unless_allowed(hostile_class, tmp_path):
    root, graded, collection = hostile_class
    shared = tmp_path / "shared"
    shared.mkdir(mode=0o755)
    shared.chmod(0o755)
    (shared / "report.html").write_text("old")
    (shared / "report.html").chmod(0o644)
    with pytest.raises(SystemExit) as caught:
        cli.main(["report", str(graded), f"--out={shared}"])
    message = str(caught.value)
    assert f"--out: {shared} is mode 0755" in message and "--allow-shared-out" in message
    assert (shared / "report.html").read_text() == "old"
    assert cli.main(["report", str(graded), f"--out={shared}", "--allow-shared-out"]) == 0
    assert (shared / "report.html").stat().st_mode & 0o777 == 0o600  # an old file is made private too
    graded.chmod(0o755)
    try:
        with pytest.raises(SystemExit, match=r"GRADED_OUT \(where the report goes without --out\): .* 0755"):
            cli.main(["report", str(graded)])
    finally:
        graded.chmod(0o700)
