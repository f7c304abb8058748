"""What each returned feedback file says, from what the grader recorded as data.

``lecture12 grade`` writes, per student, a Gradescope ``results.json`` whose every test carries
``"extra_data": {"notebook", "exercise", "status", "feedback"}``: lecture12's status and the checker's whole
message. The gradebook ``grades.csv`` holds the scores and each message's first line. A feedback file is
made from those two, never from ``feedback.md`` read back: the scores and statuses come from
``grades.csv``, the message from ``results.json`` when its entry is there, well formed and of the same
status, else the first line from ``grades.csv`` (and that is recorded for the student). An exercise the
instructor reviewed (``lecture12 review``) has its score in ``grades.csv`` and the instructor's comment
in ``extra_data["comment"]``, shown after the checker's message in a fence of its own.

The Markdown is made here. A message is one fenced block (:func:`lecture12.untrusted.markdown_block`:
the fence is longer than any run of backticks in it), and a notebook or exercise name is escaped inline
(:func:`lecture12.untrusted.markdown_inline`), so nothing a student's code prints or raises can end the
block and forge a heading, a score or a link.
"""

from __future__ import annotations

from collections import defaultdict
from pathlib import Path

from lecture12.report._data import RESULTS_FILE, RESULTS_LIMIT, read_tests
from lecture12.untrusted import markdown_block, markdown_inline

__all__ = ["MEANING", "RESULTS_FILE", "RESULTS_LIMIT", "feedback_files", "read_results", "read_tests"]

#: what each grading status tells the student
MEANING = {
    "passed": "your function gave the right answer on every case the grader ran.",
    "failed": "your function ran, but its answers are wrong on at least one of the grader's cases.",
    "not attempted": "the function is still the stub of the student edition.",
    "error": "your code raised an error before the checker could judge it.",
    "timeout": "your code ran past the time limit.",
    "delegated": "your code called the library function the exercise asks you to write; it scores 0.",
    "missing": "the grader found no notebook of yours for this chapter.",
}
_FIELDS = ("notebook", "exercise", "status", "feedback")


def read_results(folder: Path) -> tuple[dict[tuple[str, str], tuple[str, str, str]], list[str]]:
    """Read one student's ``results.json``: ``{(notebook, exercise): (status, feedback, comment)}``, problems.

    ``comment`` is the instructor's (``lecture12 review``), empty when there is none.

    Each test's ``extra_data`` must be an object of four strings; an entry that is not is left out and
    counted, and a missing, oversized or unparsable file gives no entries; each is said in the problems.
    """
    tests, problems = read_tests(folder)
    found, bad = {}, 0
    for test in tests:
        extra = test.get("extra_data") if isinstance(test, dict) else None
        if not isinstance(extra, dict) or not all(isinstance(extra.get(key), str) for key in _FIELDS):
            bad += 1
            continue
        comment = extra.get("comment") if isinstance(extra.get("comment"), str) else ""
        found[extra["notebook"], extra["exercise"]] = (extra["status"], extra["feedback"], comment)
    if bad:
        problems.append(f"{RESULTS_FILE}: {bad} of {len(tests)} tests without a well-formed extra_data")
    return found, problems


def _verdict(status: str) -> str:
    if status == "passed":
        return "all passed"
    if status in ("not attempted", "missing"):
        return "not run"
    return "not all passed"


def _render(notebook: str, rows, messages: dict, comments: dict, when: str) -> str:
    score, total = sum(r.score for r in rows), sum(r.max_score for r in rows)
    lines = [
        f"# Feedback: {markdown_inline(notebook)}",
        "",
        f"Your notebook as collected {when}. Score: {score:g} / {total:g}.",
        "",
    ]
    for row in rows:
        lines += [
            f"## {markdown_inline(row.exercise)}: {markdown_inline(row.status)} "
            f"({row.score:g} / {row.max_score:g})",
            "",
            f"What the grader saw: {MEANING.get(row.status, markdown_inline(row.status))}",
            "",
            "The checker says:",
            "",
            markdown_block(messages[row.notebook, row.exercise]),
            "",
            f"The grader's cases: {_verdict(row.status)} (their values are not shown here).",
            "",
        ]
        comment = comments.get((row.notebook, row.exercise))
        if comment:
            lines += ["Your instructor's comment:", "", markdown_block(comment), ""]
    return "\n".join(lines)


def feedback_files(graded_out, rows, *, late=None) -> tuple[dict[str, dict[str, str]], dict[str, list[str]]]:
    """Return the feedback files (``files[student]["03_pid.md"]``) and what fell back, per student.

    Parameters
    ----------
    graded_out : path
        What ``lecture12 grade`` wrote: each student's ``results.json`` is read from it.
    rows : iterable of lecture12.grade.Row
        The gradebook (``grades.csv``) rows of the students to write for.
    late : dict, optional
        ``late[student]``: the notebook names graded from a late snapshot (said in the file).

    Returns
    -------
    (dict, dict)
        The files, and per student the notes on ``results.json`` (missing, malformed, an entry not
        found): for those exercises the file shows the first line of the message from ``grades.csv``.
    """
    late = late or {}
    by_student: dict[str, dict[str, list]] = defaultdict(lambda: defaultdict(list))
    for row in rows:
        by_student[row.student][row.notebook].append(row)
    files: dict[str, dict[str, str]] = {}
    notes: dict[str, list[str]] = {}
    for student, notebooks in sorted(by_student.items()):
        found, notes[student] = read_results(Path(graded_out) / student)
        messages, comments, missing = {}, {}, 0
        for row in (row for own in notebooks.values() for row in own):
            entry = found.get((row.notebook, row.exercise))
            if entry is not None and entry[0] == row.status:
                messages[row.notebook, row.exercise], comments[row.notebook, row.exercise] = entry[1:]
            else:
                messages[row.notebook, row.exercise] = row.feedback
                missing += 1
        if missing and found:
            notes[student].append(
                f"{RESULTS_FILE}: {missing} exercises not found with grades.csv's status "
                "(their first line shown)"
            )
        elif missing:
            notes[student].append(f"the first line of each message from grades.csv is shown ({missing})")
        own = files[student] = {}
        for notebook, own_rows in sorted(notebooks.items()):
            when = "late (after the deadline)" if notebook in late.get(student, ()) else "at the deadline"
            own[Path(notebook).stem + ".md"] = _render(notebook, own_rows, messages, comments, when)
    return files, notes
