"""What a grading run writes: ``grades.csv``, per student ``feedback.md`` and Gradescope ``results.json``."""

from __future__ import annotations

import csv
import json
import re
from collections import Counter
from pathlib import Path

from lecture12.grade.verdict import STATUSES

__all__ = ["COLUMNS", "summary", "write_reports"]

COLUMNS = ("student", "notebook", "exercise", "score", "max_score", "status", "feedback")
#: memory addresses in a repr differ between runs; the gradebook must not
_ADDRESS = re.compile(r"0x[0-9a-fA-F]{6,}")


def _clean(text: str) -> str:
    return _ADDRESS.sub("0x...", text)


def _first_line(text: str) -> str:
    return next((line.strip() for line in text.splitlines() if line.strip()), "")


def write_reports(outdir, rows) -> list[Path]:
    """Write the gradebook and the per-student files for ``rows`` into ``outdir``; return the paths."""
    outdir = Path(outdir)
    outdir.mkdir(parents=True, exist_ok=True)
    written = [outdir / "grades.csv"]
    with open(written[0], "w", newline="", encoding="utf-8") as handle:
        writer = csv.writer(handle, lineterminator="\n")
        writer.writerow(COLUMNS)
        for row in rows:
            writer.writerow(
                [row.student, row.notebook, row.exercise, f"{row.score:g}", f"{row.max_score:g}", row.status]
                + [_clean(_first_line(row.feedback))]
            )
    by_student: dict[str, list] = {}
    for row in rows:
        by_student.setdefault(row.student, []).append(row)
    for student, own in by_student.items():
        folder = outdir / student
        folder.mkdir(exist_ok=True)
        score, total = sum(r.score for r in own), sum(r.max_score for r in own)
        lines = [f"# Feedback for {student}", "", f"Score: {score:g} / {total:g}", ""]
        notebook = None
        for row in own:
            if row.notebook != notebook:
                notebook = row.notebook
                lines += [f"## {notebook}", ""]
            lines += [f"### {row.exercise}: {row.status} ({row.score:g} / {row.max_score:g})", "", "```"]
            lines += [_clean(row.feedback), "```", ""]
        (folder / "feedback.md").write_text("\n".join(lines), encoding="utf-8")
        tests = [
            {
                "name": f"{row.notebook}: {row.exercise}",
                "score": row.score,
                "max_score": row.max_score,
                "status": "passed" if row.status == "passed" else "failed",
                "output": f"{row.status}\n{_clean(row.feedback)}",
            }
            for row in own
        ]
        results = {"score": score, "tests": tests}
        (folder / "results.json").write_text(json.dumps(results, indent=1) + "\n", encoding="utf-8")
        written += [folder / "feedback.md", folder / "results.json"]
    return written


def summary(rows, seconds: float) -> str:
    """Return the closing summary: students, exercises, time taken and a count per status."""
    counts = Counter(row.status for row in rows)
    students = len({row.student for row in rows})
    parts = ", ".join(f"{status} {counts[status]}" for status in STATUSES if counts[status])
    text = f"graded {students} students, {len(rows)} exercises in {seconds:.1f} s: {parts or 'nothing'}"
    broken = sum(1 for row in rows if row.feedback.startswith("grader error"))
    if broken:
        text += f"\n{broken} of the errors are GRADER ERRORS (a bug in a checker, not the students' doing)"
    return text
