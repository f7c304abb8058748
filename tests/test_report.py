"""`lecture12 report GRADED_OUT`: the class report's numbers against grades.csv, the quiz statistics against
the records and the quiz files, the Canvas and Moodle exports against their documented columns, bad input,
and one page load in Chromium (offline, axe-clean, every picture drawn and described).

The graded class is written by the grader's own writer (``lecture12.grade.write_reports``) from rows that
cover every status; the expected numbers are recomputed here from grades.csv with the csv module.
"""

from __future__ import annotations

import csv
import json
import random
import re
from collections import Counter, defaultdict
from pathlib import Path
from urllib.parse import unquote

import pytest
from bs4 import BeautifulSoup

from lecture12 import cli
from lecture12.grade import STATUSES, Row, write_reports
from lecture12.report import build_report
from lecture12.report.exports import CANVAS_FIXED

QUIZ_DIR = Path(__file__).resolve().parents[1] / "lecture12" / "quizzes"
EXERCISES = [
    ("03_pid.ipynb", "pid_loop", 2.0),
    ("05_eigenvalues.ipynb", "closed_loop_matrix", 1.0),
    ("05_eigenvalues.ipynb", "is_exponentially_stable", 1.0),
    ("08_riccati_recursion.ipynb", "riccati_recursion", 3.0),
]
MESSAGES = [
    "K applied as A − KB (shapes hide it when n = m)",
    "the integral is updated before u is computed: the loop lags one step",
    "positions has steps entries; it needs steps + 1 (the initial position too)",
]
STUDENTS = [f"student{i:02d}" for i in range(23)]


def quiz_file(chapter: int) -> dict:
    return json.loads((QUIZ_DIR / f"chapter_{chapter:02d}.json").read_text())


def make_records(rng) -> list[dict]:
    records = []
    for student in STUDENTS[:-3]:  # three students never opened a quiz
        for chapter in (3, 5):
            for question, data in enumerate(quiz_file(chapter)["questions"][:3]):
                for attempt in range(rng.randint(1, 3)):
                    choice = rng.choice([data["answer"], 0, 1, 2, 3])
                    records.append(
                        dict(
                            student=student,
                            chapter=chapter,
                            question=question,
                            choice=choice,
                            correct=choice == data["answer"],
                            first=attempt == 0,
                            time=f"2026-12-01T10:{question:02d}:{attempt:02d}Z",
                        )
                    )
    return records


@pytest.fixture(scope="module")
def graded(tmp_path_factory):
    """A graded class of 23 students (every status occurs), quiz records, a collection with late work."""
    rng = random.Random(12)
    root = tmp_path_factory.mktemp("report")
    rows = []
    statuses = list(STATUSES)
    for index, student in enumerate(STUDENTS):
        for number, (notebook, exercise, points) in enumerate(EXERCISES):
            if index == len(STUDENTS) - 1:
                status = "missing"  # one student handed nothing in
            elif index < len(statuses) and number == 0:
                status = statuses[index]  # every status at least once
            else:
                status = rng.choice(["passed", "passed", "failed", "failed", "not attempted", "error"])
            score = points if status == "passed" else 0.0
            feedback = "passed: every case" if status == "passed" else rng.choice(MESSAGES)
            rows.append(Row(student, notebook, exercise, score, points, status, feedback + "\nmore detail"))
    graded = root / "graded"
    write_reports(graded, rows)
    graded.chmod(0o700)  # as `lecture12 grade --out` leaves it: the report refuses a folder others can read
    records = make_records(rng)
    trusted = root / "hub-quiz.jsonl"
    trusted.write_text("".join(json.dumps(r) + "\n" for r in records if r["student"] != STUDENTS[0]))
    # STUDENTS[0]'s records come from their own (collected) folder, with one bad line and one forged line
    collection = root / "collected"
    own = collection / "on-time" / STUDENTS[0]
    own.mkdir(parents=True)
    theirs = [json.dumps(r) for r in records if r["student"] == STUDENTS[0]]
    forged = dict(records[-1], student=STUDENTS[1])
    own.joinpath("quiz-records.jsonl").write_text(
        "\n".join([*theirs, "{not json", json.dumps(forged)]) + "\n"
    )
    late = {STUDENTS[2]: ["03_pid.ipynb"], STUDENTS[5]: ["03_pid.ipynb", "05_eigenvalues.ipynb"]}
    manifest = {
        "students": {
            student: {"graded_folder": f"on-time/{student}", "late": late.get(student, [])}
            for student in STUDENTS
        }
    }
    (collection / "manifest.json").write_text(json.dumps(manifest))
    page = build_report(graded, collection=collection, quiz_records=[trusted])
    soup = BeautifulSoup(page.read_text(encoding="utf-8"), "html.parser")
    return {"dir": graded, "page": page, "soup": soup, "records": records, "late": late, "root": root}


def gradebook(graded) -> list[dict]:
    with open(graded["dir"] / "grades.csv", newline="", encoding="utf-8") as handle:
        return list(csv.DictReader(handle))


def table(soup, name: str) -> list[list[str]]:
    return [
        [cell.get_text(" ", strip=True) for cell in tr.find_all(["th", "td"])]
        for tr in soup.find(id=name).find_all("tr")
    ]


def test_every_score_and_status_number_matches_grades_csv(graded):
    check_score_and_status_numbers(graded)


def check_score_and_status_numbers(graded) -> None:
    """Every score and status count on the page against ``grades.csv`` (and ``graded["late"]``).

    ``graded`` holds ``dir`` (the graded folder), ``soup`` (the page) and ``late`` (student -> notebooks
    handed in late). Shared with tests/test_class_loop.py, which checks the page a real class loop made.
    """
    lines = gradebook(graded)
    soup = graded["soup"]
    students = {line["student"] for line in lines}
    exercises = list(dict.fromkeys((line["notebook"], line["exercise"]) for line in lines))
    chapters = {line["notebook"] for line in lines}
    summary = soup.find(id="summary").get_text()
    assert summary.startswith(
        f"{len(students)} students, {len(chapters)} chapters, {len(exercises)} exercises"
    )

    per_chapter: dict[str, dict[str, list[float]]] = defaultdict(lambda: defaultdict(lambda: [0.0, 0.0]))
    for line in lines:
        per_chapter[line["notebook"]][line["student"]][0] += float(line["score"])
        per_chapter[line["notebook"]][line["student"]][1] += float(line["max_score"])
    score_rows = table(soup, "score-table")[1:]
    assert [row[0] for row in score_rows] == sorted(per_chapter)
    for row in score_rows:
        own = per_chapter[row[0]]
        counts = Counter(score for score, _ in own.values())
        assert int(row[1]) == len(own)
        assert float(row[2]) == max(top for _, top in own.values())
        assert float(row[3]) == pytest.approx(sum(s for s, _ in own.values()) / len(own), abs=0.005)
        spread = dict((float(s), int(n)) for n, s in re.findall(r"(\d+) scored ([\d.]+)", row[4]))
        assert spread == counts

    status_rows = table(soup, "status-table")
    header = status_rows[0][1:]
    counts = Counter((line["notebook"], line["exercise"], line["status"]) for line in lines)
    assert header == [*STATUSES, "late"]
    late_rows = {(s, nb) for s, notebooks in graded["late"].items() for nb in notebooks}
    for (notebook, exercise), row in zip(exercises, status_rows[1:], strict=True):
        assert row[0] == f"{notebook}: {exercise}"
        for status, cell in zip(header, row[1:], strict=True):
            if status == "late":
                expected = sum(
                    (line["student"], notebook) in late_rows
                    for line in lines
                    if (line["notebook"], line["exercise"]) == (notebook, exercise)
                )
            else:
                expected = counts[notebook, exercise, status]
            assert int(cell) == expected, (notebook, exercise, status)
    # the picture says the same numbers in its description
    alt = soup.find("section", attrs={"aria-labelledby": "statuses"}).img["alt"]
    notebook, exercise = exercises[0]
    for status in STATUSES:
        if counts[notebook, exercise, status]:
            assert f"{counts[notebook, exercise, status]} {status}" in alt


def test_the_checker_messages_and_absent_students_match_grades_csv(graded):
    listed = check_messages_and_absent_students(graded)
    assert STUDENTS[-1] in listed["03_pid.ipynb"]


def check_messages_and_absent_students(graded) -> dict[str, list[str]]:
    """The checker messages with their counts, and the absent students, against ``grades.csv``.

    Returns the absent students as listed on the page (notebook -> names).
    """
    lines = gradebook(graded)
    soup = graded["soup"]
    section = soup.find("section", attrs={"aria-labelledby": "messages"})
    shown = {}
    for heading in section.find_all("h3"):
        items = heading.find_next_sibling("ul").find_all("li")
        shown[heading.get_text()] = [
            (int(li.find(class_="count").get_text().split()[0]), li.find(class_="message").get_text())
            for li in items
        ]
    expected = defaultdict(Counter)
    for line in lines:
        if line["status"] != "passed":
            expected[f"{line['notebook']}: {line['exercise']}"][line["feedback"]] += 1
    assert set(shown) == set(expected)
    for key, items in shown.items():
        top = sorted(expected[key].items(), key=lambda item: (-item[1], item[0]))[:3]
        assert items == [(count, message) for message, count in top]
        assert all("\n" not in message and message != "more detail" for _, message in items)

    statuses = defaultdict(set)
    for line in lines:
        statuses[line["notebook"], line["student"]].add(line["status"])
    absent = defaultdict(list)
    for (notebook, student), seen in sorted(statuses.items()):
        if seen <= {"not attempted", "missing"}:
            absent[notebook].append(student)
    listed = {}
    for li in soup.find(id="absent").find_all("li"):
        notebook, rest = li.get_text().split(": ", 1)
        count, names = re.match(r"(\d+) \((.*)\)", rest).groups()
        listed[notebook] = names.split(", ")
        assert int(count) == len(listed[notebook])
    assert listed == dict(absent)
    return listed


def test_quiz_rates_and_the_most_picked_wrong_choice_with_its_feedback(graded):
    """The hub's records and the students' own files are counted apart, each in its own table."""
    own_file = STUDENTS[0]
    for table_id, kept in (
        ("quiz-table", lambda s: s != own_file),
        ("self-quiz-table", lambda s: s == own_file),
    ):
        records = [r for r in graded["records"] if kept(r["student"])]
        firsts = {}
        for r in records:
            if r["first"]:
                firsts.setdefault((r["chapter"], r["question"], r["student"]), r)
        rows = table(graded["soup"], table_id)[1:]
        by_question = defaultdict(list)
        for (chapter, question, _), record in firsts.items():
            by_question[chapter, question].append(record)
        assert len(rows) == len(by_question)
        for row, ((chapter, question), own) in zip(rows, sorted(by_question.items()), strict=True):
            data = quiz_file(chapter)["questions"][question]
            assert row[0] == f"ch {chapter} Q{question + 1}"
            assert row[1] == data["question"]
            right = sum(r["choice"] == data["answer"] for r in own)
            assert (int(row[2]), int(row[3])) == (len(own), right)
            assert row[4] == f"{100 * right / len(own):.0f}%"
            wrong = Counter(r["choice"] for r in own if r["choice"] != data["answer"])
            if not wrong:
                assert row[5:8] == ["none", "0", ""]
                continue
            choice, count = min(wrong.items(), key=lambda item: (-item[1], item[0]))
            assert row[5].split(". ", 1)[1] == data["choices"][choice]["text"]
            assert int(row[6]) == count
            assert row[7] == data["choices"][choice]["feedback"]
            assert row[8] == "0"  # nobody's answer was shown by the hub in this class
        if table_id == "quiz-table":
            assert len(by_question[3, 0]) == len(STUDENTS) - 4  # 3 never opened a quiz, 1 is self-checked
        else:
            assert {r["student"] for r in records} == {own_file}
    # the student's own file: the good lines count, the bad line and the forged one are named, not used
    problems = graded["soup"].find("section", attrs={"aria-labelledby": "problems"}).get_text()
    assert "line" in problems and "not JSON" in problems
    assert f"names student '{STUDENTS[1]}'" in problems
    skipped = graded["soup"].find(id="quiz-skipped").get_text(" ", strip=True)
    assert "0 in the hub's records, 2 in the students' own files" in skipped


def test_a_bad_hub_quiz_record_is_skipped_named_and_counted(graded, tmp_path):
    good = json.dumps(graded["records"][0])
    cases = {
        '{"student": "a"}': "missing field 'chapter'",
        good.replace('"chapter": 3', '"chapter": 12'): "field 'chapter' must be 0..9",
        good.replace('"question": 0', '"question": 40'): "field 'question' must be 0..",
        good.replace('"time": "2026-12-01T10:00:00Z"', '"time": "yesterday"'): "field 'time'",
        good.replace('"first": true', '"first": 1'): "field 'first' must be bool",
        good[:-1] + ', "extra": 1}': "unknown field 'extra'",
    }
    flipped = dict(graded["records"][0], correct=not graded["records"][0]["correct"])
    cases[json.dumps(flipped)] = "field 'correct'"
    path = tmp_path / "records.jsonl"
    path.write_text(f"{good}\n\n" + "".join(f"{line}\n" for line in cases))
    page = build_report(graded["dir"], out=tmp_path / "out", quiz_records=[path])
    soup = BeautifulSoup(page.read_text(encoding="utf-8"), "html.parser")
    problems = [
        li.get_text() for li in soup.find("section", attrs={"aria-labelledby": "problems"}).find_all("li")
    ]
    for number, (line, message) in enumerate(cases.items(), start=3):
        assert any(p.startswith(f"{path}: line {number}: ") and message in p for p in problems), line
    assert f"{len(cases)} in the hub's records" in soup.find(id="quiz-skipped").get_text(" ", strip=True)
    assert table(soup, "quiz-table")[1][2] == "1"  # the good line still counts


def test_canvas_export_has_the_documented_columns_and_the_chapter_sums(graded):
    lines = gradebook(graded)
    with open(graded["dir"] / "canvas.csv", newline="", encoding="utf-8") as handle:
        rows = list(csv.reader(handle))
    header, possible, students = rows[0], rows[1], rows[2:]
    assert tuple(header[:5]) == CANVAS_FIXED == ("Student", "ID", "SIS User ID", "SIS Login ID", "Section")
    notebooks = sorted({line["notebook"] for line in lines})
    assert header[5:] == [f"lecture12 {nb.removesuffix('.ipynb')}" for nb in notebooks]
    assert possible[:5] == ["Points Possible", "", "", "", ""]
    for notebook, value in zip(notebooks, possible[5:], strict=True):
        per_student = defaultdict(float)
        for line in lines:
            if line["notebook"] == notebook:
                per_student[line["student"]] += float(line["max_score"])
        assert float(value) == max(per_student.values())
    assert [row[0] for row in students] == sorted(STUDENTS)
    for row in students:
        assert row[2] == row[3] == row[0]  # matched by SIS User ID / SIS Login ID: the hub's login
        for notebook, value in zip(notebooks, row[5:], strict=True):
            own = [line for line in lines if line["student"] == row[0] and line["notebook"] == notebook]
            assert float(value) == sum(float(line["score"]) for line in own)


def test_moodle_export_has_an_identifier_column_and_one_column_per_grade_item(graded):
    lines = gradebook(graded)
    with open(graded["dir"] / "moodle.csv", newline="", encoding="utf-8") as handle:
        rows = list(csv.DictReader(handle))
    notebooks = sorted({line["notebook"] for line in lines})
    items = [f"lecture12 {nb.removesuffix('.ipynb')}" for nb in notebooks]
    assert list(rows[0]) == ["username", *items]  # "Identify user by: username"; each item mapped
    assert [row["username"] for row in rows] == sorted(STUDENTS)
    for row in rows:
        for notebook, item in zip(notebooks, items, strict=True):
            own = [
                line for line in lines if line["student"] == row["username"] and line["notebook"] == notebook
            ]
            assert float(row[item]) == sum(float(line["score"]) for line in own)


def test_the_page_links_every_export(graded):
    links = {a["href"] for a in graded["soup"].find_all("a") if not a["href"].startswith("#")}
    assert {"./canvas.csv", "./moodle.csv"} <= links
    assert {f"./{student}/results.json" for student in STUDENTS} <= links
    for href in links:
        assert (graded["dir"] / unquote(href)).is_file()


def test_cli_report_names_bad_input(tmp_path, capsys):
    with pytest.raises(SystemExit) as caught:
        cli.main(["report", str(tmp_path)])
    assert "GRADED_OUT" in str(caught.value) and "grades.csv is missing" in str(caught.value)
    (tmp_path / "grades.csv").write_text("student,score\nx,1\n")
    with pytest.raises(SystemExit) as caught:
        cli.main(["report", str(tmp_path)])
    assert "line 1 must be the header" in str(caught.value)


@pytest.mark.browser
@pytest.mark.slow
def test_the_page_works_offline_is_axe_clean_and_every_picture_is_drawn_and_described(graded):
    from support import browser

    if not browser.axe_available():
        pytest.skip(f"{browser.AXE} is missing (make install runs npm ci)")
    sync_api = browser.playwright_or_skip()
    with sync_api.sync_playwright() as playwright:
        chromium = browser.launch_chromium(playwright)
        try:
            page = chromium.new_page(viewport={"width": 1100, "height": 900})
            fetched = []

            def route(request_route):
                if request_route.request.url.startswith(("file:", "data:")):
                    request_route.continue_()
                else:
                    fetched.append(request_route.request.url)
                    request_route.abort()

            page.route("**/*", route)
            page.goto(graded["page"].as_uri())
            images = page.evaluate(
                "() => Array.from(document.images).map(i => [i.complete && i.naturalWidth > 0, i.alt])"
            )
            violations = browser.run_axe(page)
        finally:
            chromium.close()
    assert fetched == []
    assert len(images) == 4  # scores, statuses, and the quiz rates of the hub's and the self-checked records
    assert all(drawn and len(alt) > 40 for drawn, alt in images), images
    assert violations == [], violations
