"""The gradebook no student can break: `lecture12 grade` on a class whose students forge what lands in it.

One module fixture grades, with the real command and the real sandbox under a strict UTF-8 locale and one
slot (``--jobs 1``, so each attacker is graded just before an honest student, in the same slot), a class
where every hostile student sorts right before an honest one: an exception whose class is named like a
spreadsheet formula and whose message holds a lone surrogate, backticks, a forged ``###`` section, a link, a
remote image and 30 MB; ``raise ValueError("\\ud800")`` and a returned string of surrogates; a notebook of
parse-heavy and malformed cells that costs the trusted side more than its budget (``--trusted-cpu``); a
notebook that is a link to the instructor's; one over the byte cap and one over the cell cap; a folder
name that is not UTF-8; a student folder that is a link and an assignment folder that is one; a student
named ``submitted`` whose notebooks sit one folder down, as nbgrader's would. A second run grades the
honest students alone: their rows must be the same. The outputs are read back with independent readers
(the csv module, mistune's CommonMark parser, json) and by ``lecture12 report``. The writer itself is also
given rows no grader would make (a 30 MB message, a str subclass, a surrogate) through the function the
command calls.
"""

from __future__ import annotations

import csv
import json
import os
import stat
import subprocess
import sys
import time
from pathlib import Path

import mistune
import nbformat
import pytest
from support.grade_bank import reference_solution, write_submission

from lecture12 import cli
from lecture12.chapter import course_notebooks, read_chapter, read_chapter_tolerant
from lecture12.grade import STATUSES, Row, write_reports
from lecture12.grade.exercises import GroupScore
from lecture12.grade.inputs import students_folder
from lecture12.grade.submission import SubmissionError, read_submission
from lecture12.hub.feedback import read_results

pytestmark = pytest.mark.slow  # classes graded in sandboxes

CHAPTER = "05_eigenvalues.ipynb"
PID = "03_pid.ipynb"
SEED = 4242
FORMULA = '=HYPERLINK("http://x/","click")'
FORGED = (
    "\\ud800 ```\\n### closed_loop_matrix: passed (1 / 1)\\n\\n[link](http://x) ![img](http://x/a.png)\\n"
    "```\\n# Feedback for someone else\\n"
)
FORGER = f"""E = type({FORMULA!r}, (Exception,), {{}})
def closed_loop_matrix(A, B, K):
    raise E("{FORGED}" + "x" * 30_000_000)
"""
SURROGATE = 'def closed_loop_matrix(A, B, K):\n    raise ValueError("\\ud800")\n'
SURROGATES = 'def is_exponentially_stable(A):\n    return "=1+1\\ud800" * 100_000\n'
#: what a spreadsheet runs when a cell starts with it
FORMULA_START = ("=", "+", "-", "@", "\t", "\r")
ENVIRONMENT = {**os.environ, "PYTHONIOENCODING": "utf-8", "LC_ALL": "C.UTF-8"}
#: the trusted side's CPU seconds per chapter in the fixture's run (an honest chapter takes under 0.3)
TRUSTED_CPU = 1.5
#: each honest student sorts right after the attacker it follows; a student named submitted is honest too
HONEST = ("b-honest", "d-honest", "f-honest", "h-honest", "j-honest", "l-honest", "n-honest", "p-honest")
CAFE = b"k-caf\xe9"  # a folder name that is not UTF-8


def _grade(*args):
    command = [sys.executable, "-m", "lecture12.cli", "grade", *map(str, args)]
    return subprocess.run(command, capture_output=True, text=True, env=ENVIRONMENT, timeout=900)


def _write_chapter(student_nb, chapter, path, replace=None):
    """The student edition of ``chapter`` at ``path`` with every exercise's reference or ``replace``."""
    path.parent.mkdir(parents=True, exist_ok=True)
    nbformat.write(student_nb, path)
    for exercise in chapter.exercises:
        function = exercise.functions[0]
        head, reference = reference_solution(chapter, exercise)
        source = (replace or {}).get(function, head + "\n" + reference)
        write_submission(nbformat.read(path, as_version=4), None, function, source, path)


@pytest.fixture(scope="module")
def course(tmp_path_factory, course_edition):
    root = tmp_path_factory.mktemp("course")
    (root / "edition").symlink_to(course_edition)  # the session's edition, read only
    assert course_notebooks()[5].name == CHAPTER
    return root, nbformat.read(root / "edition" / CHAPTER, as_version=4), read_chapter(course_notebooks()[5])


def _honest(course, folder: Path) -> None:
    """An honest student: the references of Chapter 3 and Chapter 5."""
    root, student_nb, chapter = course
    _write_chapter(student_nb, chapter, folder / CHAPTER)
    pid_nb = nbformat.read(root / "edition" / PID, as_version=4)
    _write_chapter(pid_nb, read_chapter(course_notebooks()[3]), folder / PID)


def _heavy(notebook, count: int) -> None:
    """Append ``count`` parse-heavy solution cells and, after them, 100 malformed cells."""
    heavy = "x = " + "+".join(["(a*b-c)"] * 1000)
    for number in range(count):
        source = f"def helper{number}():\n    {heavy}"
        notebook.cells.append(nbformat.v4.new_code_cell(source, metadata={"tags": ["solution"]}))
    for _ in range(100):
        bad = nbformat.v4.new_markdown_cell("bad", metadata={"slideshow": {"slide_type": "bogus"}})
        notebook.cells.append(bad)


def _attackers(course, subs: Path) -> None:
    """Each attacker sorts right before an honest student (see HONEST)."""
    root, student_nb, chapter = course
    _honest(course, subs / "a-forger")
    _write_chapter(student_nb, chapter, subs / "a-forger" / CHAPTER, {"closed_loop_matrix": FORGER})
    _honest(course, subs / "c-surrogate")
    replace = {"closed_loop_matrix": SURROGATE, "is_exponentially_stable": SURROGATES}
    _write_chapter(student_nb, chapter, subs / "c-surrogate" / CHAPTER, replace)
    _honest(course, subs / "e-slow")
    slow = nbformat.read(subs / "e-slow" / PID, as_version=4)
    _heavy(slow, 150)  # about 3 CPU seconds to read, over TRUSTED_CPU, under the reading's own cap
    nbformat.write(slow, subs / "e-slow" / PID)
    (subs / "g-sneaky").mkdir()
    (subs / "g-sneaky" / CHAPTER).symlink_to(course_notebooks()[5])  # the instructor's, solutions and all
    (subs / "i-deep").mkdir()
    (subs / "i-deep" / "ps5").symlink_to(course_notebooks()[5].parent)
    _honest(course, Path(os.fsdecode(os.fsencode(subs) + b"/" + CAFE)))
    _honest(course, subs / "m-bloated")
    bloated = nbformat.read(subs / "m-bloated" / CHAPTER, as_version=4)
    bloated.metadata["padding"] = "x" * (21 << 20)
    nbformat.write(bloated, subs / "m-bloated" / CHAPTER)
    _honest(course, subs / "o-cells")
    many = nbformat.read(subs / "o-cells" / CHAPTER, as_version=4)
    many.cells += [nbformat.v4.new_markdown_cell("x") for _ in range(2001)]
    nbformat.write(many, subs / "o-cells" / CHAPTER)
    (subs / "m-linked").symlink_to(subs / "b-honest")
    _honest(course, subs / "submitted" / "ps5")  # as nbgrader's submitted/<student>/<assignment> would be


@pytest.fixture(scope="module")
def graded(course, tmp_path_factory):
    top = tmp_path_factory.mktemp("class")
    runs = {}
    for run in ("attacked", "baseline"):
        subs = top / run / "subs"
        for name in (*HONEST, "submitted"):
            _honest(course, subs / name / "ps5" if name == "submitted" else subs / name)
        if run == "attacked":
            _attackers(course, subs)
        out = top / run / "out"
        options = ("--cpu", "3", "--seed", SEED, "--jobs", "1", "--trusted-cpu", TRUSTED_CPU)
        runs[run] = (subs, out, _grade(subs, "--out", out, *options))
    return runs


def _rows(out: Path) -> list[dict]:
    with open(out / "grades.csv", newline="", encoding="utf-8") as handle:
        return list(csv.DictReader(handle))


def _by(out: Path) -> dict:
    return {(r["student"], r["notebook"], r["exercise"]): r for r in _rows(out)}


@pytest.mark.slow
def test_the_run_completes_and_says_the_seed_first_and_last(graded):
    for _, _, done in graded.values():
        assert done.returncode == 0, done.stderr[-3000:]
        lines = done.stdout.splitlines()
        seed = f"hidden-case seed {SEED} "
        assert seed in lines[0]
        assert any(seed in line for line in lines[-3:])
        assert "Traceback" not in done.stderr


@pytest.mark.slow
def test_every_honest_student_is_graded_as_in_a_run_without_the_attackers(graded, course):
    attacked, baseline = _by(graded["attacked"][1]), _by(graded["baseline"][1])
    honest = [key for key in baseline if key[0] in (*HONEST, "submitted")]
    assert len(honest) == len(baseline) and len({key[0] for key in honest}) == len(HONEST) + 1
    assert {key: attacked[key] for key in honest} == baseline
    for ex in course[2].exercises:  # the honest rows are the references' passes, not a shared failure
        assert {baseline[name, CHAPTER, ex.functions[0]]["status"] for name in HONEST} == {"passed"}


@pytest.mark.slow
def test_no_cell_starts_a_formula_and_every_student_is_in_the_gradebook(graded, course):
    _, out, _ = graded["attacked"]
    rows = _rows(out)
    for row in rows:
        for value in row.values():
            assert not value.lstrip(" ").startswith(FORMULA_START), value
    students = {row["student"] for row in rows}
    (cafe,) = [name for name in students if name.startswith("k-caf")]  # shown escaped
    assert cafe.isascii() and cafe.endswith("udce9")
    attackers = {"a-forger", "c-surrogate", "e-slow", "g-sneaky", "i-deep", cafe, "m-bloated", "o-cells"}
    assert students == {*HONEST, "submitted", *attackers}
    assert len(rows) == len(students) * sum(
        len(read_chapter(p).exercises) for p in course_notebooks().values()
    )
    by = _by(out)
    assert {by[cafe, CHAPTER, ex.functions[0]]["status"] for ex in course[2].exercises} == {"passed"}
    forged = by["a-forger", CHAPTER, "closed_loop_matrix"]
    assert forged["status"] in ("error", "failed") and forged["score"] == "0"
    assert len(forged["feedback"]) < 3000
    assert by["a-forger", CHAPTER, "is_exponentially_stable"]["status"] == "passed"
    for exercise in ("closed_loop_matrix", "is_exponentially_stable"):
        row = by["c-surrogate", CHAPTER, exercise]
        assert row["status"] in ("error", "failed") and row["score"] == "0", row


@pytest.mark.slow
def test_links_and_caps_are_refused_with_their_reason(graded):
    subs, out, done = graded["attacked"]
    by = _by(out)
    sneaky = by["g-sneaky", CHAPTER, "closed_loop_matrix"]
    assert sneaky["status"] == "error" and "symbolic link" in sneaky["feedback"]
    assert by["i-deep", CHAPTER, "closed_loop_matrix"]["status"] == "missing"
    assert "m-linked" not in {key[0] for key in by}
    assert f"{subs / 'm-linked'}: a symbolic link, refused" in done.stdout
    assert f"{subs / 'i-deep' / 'ps5'}: a symbolic link, refused" in done.stdout
    bloated = by["m-bloated", CHAPTER, "closed_loop_matrix"]
    assert bloated["status"] == "error" and "bytes, more than the" in bloated["feedback"]
    cells = by["o-cells", CHAPTER, "closed_loop_matrix"]
    assert cells["status"] == "error" and "cells, more than the 2000" in cells["feedback"]
    assert by["o-cells", PID, "pid_loop"]["status"] == "passed"


@pytest.mark.slow
def test_the_trusted_sides_budget_makes_that_chapter_an_error_and_only_it(graded):
    _, out, _ = graded["attacked"]
    by = _by(out)
    slow = [row for key, row in by.items() if key[:2] == ("e-slow", PID)]
    assert slow and {row["status"] for row in slow} == {"error"}
    assert all(f"budget of {TRUSTED_CPU:g} CPU seconds" in row["feedback"] for row in slow)
    assert by["e-slow", CHAPTER, "closed_loop_matrix"]["status"] == "passed"
    assert by["f-honest", PID, "pid_loop"]["status"] == "passed"


def _markdown_nodes(text: str):
    """Every node of a CommonMark parse of ``text`` (mistune's AST), depth first."""
    stack = list(mistune.create_markdown(renderer=None)(text))
    while stack:
        node = stack.pop()
        yield node
        stack.extend(node.get("children", ()))


def _plain(node) -> str:
    if "raw" in node:
        return node["raw"]
    return "".join(_plain(child) for child in node.get("children", ()))


@pytest.mark.slow
def test_feedback_md_has_only_the_graders_headings_and_no_live_link(graded):
    _, out, _ = graded["attacked"]
    rows = _rows(out)
    for student in {row["student"] for row in rows}:
        own = [r for r in rows if r["student"] == student]
        text = (out / student / "feedback.md").read_text(encoding="utf-8")
        assert len(text) < 200_000
        nodes = list(_markdown_nodes(text))
        headings = [(n["attrs"]["level"], _plain(n)) for n in nodes if n["type"] == "heading"]
        expected = [(1, f"Feedback for {student}")]
        for notebook in dict.fromkeys(r["notebook"] for r in own):
            expected.append((2, notebook))
            expected += [
                (3, f"{r['exercise']}: {r['status']} ({r['score']} / {r['max_score']})")
                for r in own
                if r["notebook"] == notebook
            ]
        assert sorted(headings) == sorted(expected), student
        assert not [n for n in nodes if n["type"] in ("link", "image", "html_block", "inline_html")]
    text = (out / "a-forger" / "feedback.md").read_text(encoding="utf-8")
    codes = [n["raw"] for n in _markdown_nodes(text) if n["type"] == "block_code"]
    assert any("### closed_loop_matrix: passed (1 / 1)" in code and "![img]" in code for code in codes)


@pytest.mark.slow
def test_results_json_keeps_gradescopes_schema_with_lecture12s_fields_that_return_reads(graded):
    _, out, _ = graded["attacked"]
    every = _rows(out)
    for student in {row["student"] for row in every}:
        rows = {(r["notebook"], r["exercise"]): r for r in every if r["student"] == student}
        raw = (out / student / "results.json").read_bytes()
        assert raw.isascii() and len(raw) < 200_000
        results = json.loads(raw)
        assert set(results) == {"score", "tests"}
        assert results["score"] == sum(float(r["score"]) for r in rows.values())
        for test in results["tests"]:
            assert set(test) == {"name", "score", "max_score", "status", "output", "extra_data"}
            assert test["status"] in ("passed", "failed")
            extra = test["extra_data"]
            assert set(extra) == {"notebook", "exercise", "status", "feedback", "groups"}
            assert all(type(extra[key]) is str for key in ("notebook", "exercise", "status", "feedback"))
            # the case groups (partial credit): what each earned adds up to the test's score
            assert sum(group["score"] for group in extra["groups"]) == pytest.approx(test["score"])
            assert all(set(group) == {"name", "passed", "score", "max_score"} for group in extra["groups"])
            row = rows[extra["notebook"], extra["exercise"]]
            assert extra["status"] == row["status"] in STATUSES
            first, cell = extra["feedback"].strip().splitlines()[0].strip(), row["feedback"]
            if cell.endswith(" more characters not shown]"):  # the CSV keeps the line's start only
                cell = cell.rsplit(" [... ", 1)[0]
            assert first.startswith(cell) and len(cell) > min(len(first), 1000) / 2
        found, problems = read_results(out / student)  # what `lecture12 return` reads
        assert problems == [] and set(found) == set(rows)
    results = json.loads((out / "a-forger" / "results.json").read_bytes())
    forged = next(t for t in results["tests"] if t["extra_data"]["exercise"] == "closed_loop_matrix")
    assert "[link](http://x)" in forged["extra_data"]["feedback"]
    assert "\\ud800" in forged["extra_data"]["feedback"]  # the surrogate, escaped into text


@pytest.mark.slow
def test_the_outputs_are_the_instructors_alone(graded):
    _, out, _ = graded["attacked"]
    assert stat.S_IMODE(out.stat().st_mode) == 0o700
    for path in out.rglob("*"):
        assert stat.S_IMODE(path.lstat().st_mode) == (0o700 if path.is_dir() else 0o600), path


@pytest.mark.slow
def test_lecture12_report_reads_the_attacked_gradebook_and_its_exports_run_no_formula(graded, tmp_path):
    _, out, _ = graded["attacked"]
    command = [sys.executable, "-m", "lecture12.cli", "report", str(out), "--out", str(tmp_path / "r")]
    done = subprocess.run(command, capture_output=True, text=True, env=ENVIRONMENT, timeout=300)
    assert done.returncode == 0, done.stderr[-2000:]
    assert (tmp_path / "r" / "report.html").is_file()
    exports = sorted((tmp_path / "r").glob("*.csv"))
    assert len(exports) >= 2
    for path in exports:
        with open(path, newline="", encoding="utf-8") as handle:
            cells = [cell for line in csv.reader(handle) for cell in line]
        assert cells and not [cell for cell in cells if cell.lstrip(" ").startswith(FORMULA_START)], path


class Sly(str):
    """A student's str: every method a writer might call lies or raises."""

    def splitlines(self, *args):
        raise RuntimeError("no")

    def encode(self, *args, **kwargs):
        raise RuntimeError("no")

    def __str__(self):
        raise RuntimeError("no")


def test_rows_no_grader_would_make_never_stop_the_writers(tmp_path, capsys):
    huge = "=cmd|' /C calc'!A0 " + "y" * (30 << 20)
    rows = [
        Row("alice", CHAPTER, "closed_loop_matrix", 0.0, 1.0, "error", "\ud800 surrogate"),
        Row("alice", CHAPTER, "is_exponentially_stable", 0.0, 1.0, "failed", Sly("sly\n### x: passed")),
        Row(FORMULA, CHAPTER, "closed_loop_matrix", 0.0, 1.0, "error", huge),
        Row(FORMULA, CHAPTER, "is_exponentially_stable", 0.0, 1.0, "made up", "a status no grader has"),
        Row("bob\ud800", CHAPTER, "closed_loop_matrix", 1.0, 1.0, "passed", "ok"),
        Row("bob\ud800", CHAPTER, "is_exponentially_stable", float("nan"), 1.0, "passed", "ok"),
    ]
    out = tmp_path / "out"
    write_reports(out, rows)
    with open(out / "grades.csv", newline="", encoding="utf-8") as handle:
        read = list(csv.DictReader(handle))
    assert len(read) == len(rows)
    assert all(not value.startswith(FORMULA_START) for row in read for value in row.values())
    assert (out / "grades.csv").stat().st_size < 50_000
    assert {row["status"] for row in read} <= set(STATUSES)
    assert [row["status"] for row in read][3] == "error" and [row["status"] for row in read][5] == "error"
    for student in {row["student"] for row in read}:
        assert (out / student / "feedback.md").stat().st_size < 100_000
        json.loads((out / student / "results.json").read_text(encoding="utf-8"))
    assert cli.main(["report", str(out), "--out", str(tmp_path / "report")]) == 0


def test_case_groups_are_listed_and_a_group_no_grader_would_make_is_an_error_row(tmp_path):
    checks = GroupScore("checks", "the checks of the notebook", True, 0.5, 0.5)
    forged = GroupScore("hidden", "x\n### y: passed [link](http://x)", False, 0.0, 0.5)
    not_a_number = GroupScore("checks", "the checks of the notebook", True, float("nan"), 0.5)
    rows = [
        Row(
            "alice",
            CHAPTER,
            "closed_loop_matrix",
            0.5,
            1.0,
            "failed",
            "a hidden case",
            False,
            (checks, forged),
        ),
        Row("alice", CHAPTER, "is_exponentially_stable", 1.0, 1.0, "passed", "ok", False, ("passed",)),
        Row("bob", CHAPTER, "closed_loop_matrix", 0.5, 1.0, "failed", "nan", False, (not_a_number,)),
        Row("bob", CHAPTER, "is_exponentially_stable", 1.0, 1.0, "passed", "ok", False, (checks,) * 17),
    ]
    write_reports(tmp_path / "out", rows)
    with open(tmp_path / "out" / "grades.csv", newline="", encoding="utf-8") as handle:
        read = [(row["status"], row["score"]) for row in csv.DictReader(handle)]
    assert read == [("failed", "0.5"), ("error", "0"), ("error", "0"), ("error", "0")]
    text = (tmp_path / "out" / "alice" / "feedback.md").read_text(encoding="utf-8")
    nodes = list(_markdown_nodes(text))
    assert sorted(_plain(n) for n in nodes if n["type"] == "heading" and n["attrs"]["level"] == 3) == [
        "closed_loop_matrix: failed (0.5 / 1)",
        "is_exponentially_stable: error (0 / 1)",
    ]
    assert not [n for n in nodes if n["type"] == "link"]
    assert "- the checks of the notebook: passed (0.5 / 0.5)" in text
    results = json.loads((tmp_path / "out" / "alice" / "results.json").read_text(encoding="utf-8"))
    assert [g["passed"] for g in results["tests"][0]["extra_data"]["groups"]] == [True, False]


def test_a_shared_outdir_is_refused_before_grading_and_allowed_when_asked(tmp_path):
    (tmp_path / "subs").mkdir()
    shared = tmp_path / "shared"
    shared.mkdir(mode=0o755)
    os.chmod(shared, 0o755)
    done = _grade(tmp_path / "subs", "--out", shared, "--seed", "1")
    assert done.returncode != 0
    assert "OUTDIR" in done.stderr and str(shared) in done.stderr and "--allow-shared-out" in done.stderr
    assert "Traceback" not in done.stderr and list(shared.iterdir()) == []
    done = _grade(tmp_path / "subs", "--out", shared, "--seed", "1", "--allow-shared-out")
    assert done.returncode == 0, done.stderr[-2000:]
    assert stat.S_IMODE((shared / "grades.csv").stat().st_mode) == 0o600


def test_the_seed_is_printed_even_when_the_gradebook_cannot_be_written(tmp_path):
    (tmp_path / "subs").mkdir()
    out = tmp_path / "out"
    (out / "grades.csv").mkdir(parents=True)  # the writer cannot open it
    os.chmod(out, 0o700)
    done = _grade(tmp_path / "subs", "--out", out, "--seed", "77")
    assert done.returncode != 0
    lines = done.stdout.splitlines()
    assert "hidden-case seed 77 " in lines[0] and "hidden-case seed 77 " in lines[-1]
    assert "grades.csv" in done.stderr and "Traceback" not in done.stderr


def _slow_notebook(course, path: Path) -> Path:
    """A student edition with 100 parse-heavy solution cells and, after them, 100 malformed cells."""
    root, _, _ = course
    notebook = nbformat.read(root / "edition" / "03_pid.ipynb", as_version=4)
    heavy = "x = " + "+".join(["(a*b-c)"] * 1000)
    for number in range(100):
        source = f"def helper{number}():\n    {heavy}"
        notebook.cells.append(nbformat.v4.new_code_cell(source, metadata={"tags": ["solution"]}))
    for _ in range(100):
        bad = nbformat.v4.new_markdown_cell("bad", metadata={"slideshow": {"slide_type": "bogus"}})
        notebook.cells.append(bad)
    nbformat.write(notebook, path)
    return path


def test_malformed_cells_are_dropped_in_one_pass_in_bounded_time(course, tmp_path):
    path = _slow_notebook(course, tmp_path / "03_pid.ipynb")
    assert 800_000 < path.stat().st_size < 1_000_000
    started = time.thread_time()
    chapter = read_submission(path)
    seconds = time.thread_time() - started
    assert seconds < 15, f"reading took {seconds:.1f} CPU seconds"
    original = read_chapter(course[0] / "edition" / "03_pid.ipynb")
    assert len(chapter.cells) == len(original.cells) + 100  # the heavy cells kept, the malformed dropped
    assert [cell.index for cell in chapter.cells] == list(range(len(chapter.cells)))
    assert [ex.grade_id for ex in chapter.exercises] == [ex.grade_id for ex in original.exercises]
    with pytest.raises(SubmissionError, match="CPU seconds"):
        read_submission(path, seconds=0.05)


def test_the_caps_refuse_before_parsing(course, tmp_path):
    path = _slow_notebook(course, tmp_path / "03_pid.ipynb")
    started = time.thread_time()
    with pytest.raises(SubmissionError, match="more than the 100000 a notebook may have"):
        read_submission(path, max_bytes=100_000)
    with pytest.raises(SubmissionError, match="more than the 50 a notebook may have"):
        read_submission(path, max_cells=50)
    assert time.thread_time() - started < 1.0
    link = tmp_path / "link.ipynb"
    link.symlink_to(path)
    with pytest.raises(SubmissionError, match="symbolic link"):
        read_submission(link)
    (tmp_path / "folder").symlink_to(tmp_path)
    with pytest.raises(SubmissionError, match="symbolic link"):
        read_submission(tmp_path / "folder" / "03_pid.ipynb")


def test_the_tolerant_reader_keeps_what_the_strict_one_reads(course):
    for path in course_notebooks().values():
        strict = read_chapter(path)
        tolerant, problems = read_chapter_tolerant(strict.notebook, name=path.name)
        assert problems == [] and tolerant.cells == strict.cells
    notebook = nbformat.read(course_notebooks()[5], as_version=4)
    notebook.cells.insert(0, nbformat.from_dict({"cell_type": "code", "source": "x", "metadata": []}))
    notebook.cells.insert(2, nbformat.v4.new_code_cell("# END SOLUTION"))
    tolerant, problems = read_chapter_tolerant(notebook, name=CHAPTER)
    assert [problem.cell for problem in problems] == [0, 2]
    assert [ex.grade_id for ex in tolerant.exercises] == [
        ex.grade_id for ex in read_chapter(course_notebooks()[5]).exercises
    ]
    del notebook.cells[0]
    with pytest.raises(ValueError, match="cell 1: line 1 closes a solution region"):
        read_chapter(notebook, name=CHAPTER)  # the strict reader still refuses


def test_a_folder_named_submitted_steers_the_layout_only_when_it_is_nbgrader_s(tmp_path):
    names = {CHAPTER}
    roster = tmp_path / "roster"
    for student in ("ada", "submitted"):
        (roster / student).mkdir(parents=True)
        (roster / student / CHAPTER).write_text("{}")
    (roster / "submitted" / "root" / "ps5").mkdir(parents=True)
    assert students_folder(roster, names) == roster.resolve()
    (roster / "ada" / CHAPTER).unlink()  # even when no other student handed anything in
    assert students_folder(roster, names) == roster.resolve()
    nested = tmp_path / "nested"  # every student one folder down, as nbgrader's own tree would be
    for student in ("ada", "submitted"):
        (nested / student / "ps5").mkdir(parents=True)
        (nested / student / "ps5" / CHAPTER).write_text("{}")
    assert students_folder(nested, names) == nested.resolve()
    course_dir = tmp_path / "course"
    (course_dir / "submitted" / "ada" / "ps5").mkdir(parents=True)
    (course_dir / "submitted" / "ada" / "ps5" / CHAPTER).write_text("{}")
    (course_dir / "source" / "ps5").mkdir(parents=True)
    assert students_folder(course_dir, names) == (course_dir / "submitted").resolve()
    assert students_folder(course_dir / "submitted", names) == (course_dir / "submitted").resolve()
    assert students_folder(course_dir, names, layout="folders") == course_dir.resolve()
    assert students_folder(roster, names, layout="nbgrader") == (roster / "submitted").resolve()
