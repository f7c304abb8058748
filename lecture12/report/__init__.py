"""The class report: ``lecture12 report GRADED_OUT``.

One self-contained HTML page for the instructor (it works offline: pictures are PNG data URIs with alt
text, the numbers are in tables beside them), made from what ``lecture12 grade`` wrote (``grades.csv``),
what ``lecture12 collect`` recorded (its manifest: who was late; each student's ``quiz-records.jsonl``)
and the hub's own quiz records. Beside it, the gradebook exports for Canvas and Moodle
(:mod:`lecture12.report.exports`), and links to the Gradescope ``results.json`` files.
"""

from __future__ import annotations

import os
from pathlib import Path

from lecture12.report._data import QUIZ_FILE, ClassData, ReportError, load_class, parse_quiz_records
from lecture12.report._page import quiz_stats, render
from lecture12.report.exports import canvas_csv, moodle_csv

__all__ = [
    "QUIZ_FILE",
    "ClassData",
    "ReportError",
    "build_report",
    "canvas_csv",
    "load_class",
    "moodle_csv",
    "parse_quiz_records",
    "quiz_stats",
    "render",
]


def build_report(graded_out, *, out=None, collection=None, quiz_records=(), title="lecture12: the class"):
    """Write ``report.html``, ``canvas.csv`` and ``moodle.csv`` for a graded class; return the page's path.

    Parameters
    ----------
    graded_out : path
        The folder ``lecture12 grade`` wrote.
    out : path, optional
        Where the page and the exports go (default: ``graded_out``).
    collection : path, optional
        The folder ``lecture12 collect`` wrote (late work, the students' quiz records).
    quiz_records : iterable of path
        The hub's quiz-record files (JSON Lines).
    title : str
        The page's heading.

    Raises
    ------
    ReportError
        If an input is missing or malformed (the message names it).
    """
    graded_out = Path(graded_out)
    data = load_class(graded_out, collection=collection, quiz_records=quiz_records)
    if not data.rows:
        raise ReportError(f"GRADED_OUT: {graded_out / 'grades.csv'} has no rows")
    out = Path(out) if out is not None else graded_out
    out.mkdir(parents=True, exist_ok=True)
    canvas, moodle = canvas_csv(data, out / "canvas.csv"), moodle_csv(data, out / "moodle.csv")

    def link(path: Path) -> str:
        return Path(os.path.relpath(path, out)).as_posix()

    exports = {
        "Canvas gradebook import (canvas.csv)": link(canvas),
        "Moodle CSV import (moodle.csv)": link(moodle),
    }
    for student in data.students:
        results = graded_out / student / "results.json"
        if results.is_file():
            exports[f"Gradescope results.json: {student}"] = link(results)
    page = out / "report.html"
    page.write_text(render(data, title=title, exports=exports), encoding="utf-8")
    return page
