"""The class report: ``lecture12 report GRADED_OUT``.

One self-contained HTML page for the instructor (it works offline: pictures are PNG data URIs with alt
text, the numbers are in tables beside them), made from what ``lecture12 grade`` wrote (``grades.csv``),
what ``lecture12 collect`` recorded (its manifest: who was late; each student's ``quiz-records.jsonl``)
and the hub's own quiz records. Beside it, the gradebook exports for Canvas and Moodle
(:mod:`lecture12.report.exports`), and links to the Gradescope ``results.json`` files.
"""

from __future__ import annotations

from pathlib import Path

from lecture12 import untrusted
from lecture12.report._data import (
    QUIZ_FILE,
    ClassData,
    ReportError,
    Reviewed,
    load_class,
    read_grades,
    read_reviewed,
    read_tests,
)
from lecture12.report._out import SharedFolder, href, make_private, open_private, private_folder
from lecture12.report._page import quiz_stats, render
from lecture12.report._quiz import STUDENT_FILE_LIMIT, parse_quiz_records
from lecture12.report.exports import canvas_csv, moodle_csv

__all__ = [
    "QUIZ_FILE",
    "STUDENT_FILE_LIMIT",
    "ClassData",
    "ReportError",
    "Reviewed",
    "SharedFolder",
    "build_report",
    "canvas_csv",
    "load_class",
    "make_private",
    "moodle_csv",
    "parse_quiz_records",
    "private_folder",
    "quiz_stats",
    "read_grades",
    "read_reviewed",
    "read_tests",
    "render",
]


def build_report(
    graded_out,
    *,
    out=None,
    collection=None,
    quiz_records=(),
    title="lecture12: the class",
    allow_shared_out=False,
    log=None,
):
    """Write ``report.html``, ``canvas.csv`` and ``moodle.csv`` for a graded class; return the page's path.

    The folder is made 0700 and the files 0600 (they hold every student's grades); an existing folder
    that others can read, or that another user owns, is refused unless ``allow_shared_out``.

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
    allow_shared_out : bool
        Write into an existing folder that others may read.
    log : callable, optional
        Called with each skipped input's line (escaped with :func:`lecture12.untrusted.printable`, a few
        per file, the rest counted), after the page is written.

    Raises
    ------
    ReportError
        If an input is missing or malformed, or the output folder is shared (the message names it).
    """
    graded_out = Path(graded_out)
    data = load_class(graded_out, collection=collection, quiz_records=quiz_records)
    if not data.rows:
        raise ReportError(f"GRADED_OUT: {graded_out / 'grades.csv'} has no rows")
    option = "--out" if out is not None else "GRADED_OUT (where the report goes without --out)"
    try:
        out = private_folder(
            out if out is not None else graded_out, option=option, allow_shared=allow_shared_out
        )
    except SharedFolder as error:
        raise ReportError(str(error)) from None
    canvas, moodle = canvas_csv(data, out / "canvas.csv"), moodle_csv(data, out / "moodle.csv")
    exports = {
        "Canvas gradebook import (canvas.csv)": href(canvas, out),
        "Moodle CSV import (moodle.csv)": href(moodle, out),
    }
    for student in data.students:
        results = graded_out / student / "results.json"
        if results.is_file():
            exports[f"Gradescope results.json: {student}"] = href(results, out)
    page = out / "report.html"
    with open_private(page, encoding="utf-8") as handle:
        handle.write(render(data, title=title, exports=exports))
    if log is not None:
        for problem in data.problems:
            log(f"skipped: {untrusted.printable(problem)}")
    return page
