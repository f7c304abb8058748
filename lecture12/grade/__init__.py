"""Grade a class: ``lecture12 grade SUBMISSIONS --out OUTDIR``.

Only each submission's solution cells run, after the course's own import cell, each exercise in a
sandboxed child process with a time and memory limit; the course's checkers, from the installed package,
then decide the grade in a process that never ran student code (:mod:`lecture12.grade.replay`). A
solution that patches the course, delegates the exercise to a library function, or reaches outside its
sandbox scores 0 with a status that says why.

Statuses: ``passed``, ``failed``, ``not attempted``, ``error``, ``timeout``, ``tampered``, ``delegated``,
``missing``.
"""

from lecture12.grade.engine import Course, Row, grade_class
from lecture12.grade.inputs import GradeError
from lecture12.grade.replay import STATUSES
from lecture12.grade.report import COLUMNS, summary, write_reports

__all__ = [
    "COLUMNS",
    "STATUSES",
    "Course",
    "GradeError",
    "Row",
    "grade",
    "grade_class",
    "summary",
    "write_reports",
]


def grade(submissions, outdir, *, notebooks=None, timeout=10.0, memory=1 << 30, jobs=None, log=print):
    """Grade ``submissions`` into ``outdir`` (grades.csv, feedback.md, results.json); return the rows.

    Parameters
    ----------
    submissions : path
        One folder per student, or an nbgrader ``submitted`` tree.
    outdir : path
        Where the gradebook goes; it may not lie inside ``submissions``.
    notebooks : path, optional
        The instructor notebooks (default: the bundled course).
    timeout : float
        Wall-clock seconds per exercise.
    memory : int
        Bytes each exercise may allocate.
    jobs : int, optional
        Students graded at once (default: the number of CPUs).
    log : callable
        Receives each problem with the input and the closing summary.
    """
    import time
    from pathlib import Path

    start = time.perf_counter()
    root, out = Path(submissions).resolve(), Path(outdir).resolve()
    if out == root or root in out.parents:
        raise GradeError(f"OUTDIR {str(outdir)!r} must lie outside SUBMISSIONS {str(submissions)!r}")
    course = Course(notebooks)
    rows, problems = grade_class(
        submissions, course=course, timeout=timeout, memory=memory, jobs=jobs, outdir=out
    )
    for problem in problems:
        log(f"lecture12 grade: {problem}")
    write_reports(out, rows)
    log(summary(rows, time.perf_counter() - start))
    return rows
