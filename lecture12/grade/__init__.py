"""Grade a class: ``lecture12 grade SUBMISSIONS --out OUTDIR``.

Only each submission's solution cells run, after the course's own import cell, each exercise in a fresh
process inside a bubblewrap sandbox (:mod:`lecture12.grade.sandbox`) that holds no checker and no
reference solution, under limits on CPU seconds, memory, processes and file size. The course's checkers
run in the trusted grader on a stand-in whose calls cross to the sandbox as plain data, and then on
hidden cases drawn from the run's seed (:mod:`lecture12.grade.hidden`).

An exercise's points (the check cell's nbgrader ``points``) are split over its case groups, the
notebook's checks and the hidden cases (:mod:`lecture12.grade.exercises`); each group passes or fails on
its own and the row scores the points of those that passed (partial credit), listed in ``feedback.md``
and ``results.json``. Statuses (:class:`Status`): ``passed`` (every group), ``failed`` (some group failed;
the score may be above 0), ``not attempted``, ``error``, ``timeout``, ``delegated``, ``missing`` (these
score 0). A row's ``grader_error`` (``grades.csv``'s last column, 0 or 1) says the grader failed, not the
student (a checker's bug, a result that could not be written).
"""

from lecture12.grade.engine import TRUSTED_SECONDS, Course, Row, grade_class, graded_function
from lecture12.grade.inputs import GradeError
from lecture12.grade.report import COLUMNS, Review, check_outdir, summary, write_reports
from lecture12.grade.sandbox import Limits
from lecture12.grade.verdict import STATUSES, Status

__all__ = [
    "COLUMNS",
    "STATUSES",
    "Course",
    "GradeError",
    "Limits",
    "Review",
    "Row",
    "Status",
    "grade",
    "grade_class",
    "graded_function",
    "summary",
    "write_reports",
]

NO_SANDBOX_WARNING = (
    "WARNING: --no-sandbox: student code ran WITHOUT isolation, as this user, with access to everything "
    "this user can read or change; grade only code you trust this way"
)


def grade(
    submissions,
    outdir,
    *,
    notebooks=None,
    cpu=10,
    wall=60.0,
    memory=1 << 30,
    processes=64,
    jobs=None,
    seed=None,
    sandbox=True,
    layout="auto",
    allow_shared_out=False,
    trusted_cpu=TRUSTED_SECONDS,
    log=print,
):
    """Grade ``submissions`` into ``outdir`` (grades.csv, feedback.md, results.json); return the rows.

    The seed is logged first, before anything is graded (a run that crashes still leaves it), and again
    at the end. The reports are written before any problem is logged, and everything a student named
    (a folder, a file) is logged escaped (:func:`lecture12.untrusted.printable`).

    Parameters
    ----------
    submissions : path
        One folder per student, or an nbgrader ``submitted`` tree.
    outdir : path
        Where the gradebook goes (made 0700, its files 0600); it may not lie inside ``submissions``.
    notebooks : path, optional
        The instructor notebooks (default: the bundled course).
    cpu : int
        CPU seconds per exercise (counted by the kernel, so a busy machine does not change a status).
    wall : float
        Wall-clock seconds per exercise, a generous cap against code that sleeps.
    memory : int
        Bytes each exercise may allocate.
    processes : int
        Processes and threads each exercise may run.
    jobs : int, optional
        Sandboxes run at once (default: the number of CPUs).
    seed : int, optional
        Seed of the hidden cases (default: a random one, logged for the instructor only).
    sandbox : bool
        False runs student code without isolation (``--no-sandbox``), with a warning.
    layout : {'auto', 'folders', 'nbgrader'}
        How ``submissions`` is laid out (:func:`lecture12.grade.inputs.students_folder`).
    allow_shared_out : bool
        Write into an existing ``outdir`` that others can read (refused otherwise).
    trusted_cpu : float
        CPU seconds the grader itself may spend on one student's chapter (reading the notebook, checking
        its exercises); past them that chapter is ``error`` with the reason.
    log : callable
        Receives the seed, each problem with the input and the closing summary.

    Raises
    ------
    GradeError
        If an argument is unusable (named in the message) or isolation is not available.
    """
    import secrets
    import time
    from pathlib import Path

    from lecture12.grade.inputs import LAYOUTS
    from lecture12.untrusted import printable

    positive = (("cpu", cpu), ("wall", wall), ("memory", memory), ("processes", processes))
    for name, value in (*positive, ("trusted_cpu", trusted_cpu)):
        if isinstance(value, bool) or not isinstance(value, int | float) or not value > 0:
            raise GradeError(f"{name} must be a positive number, got {value!r}")
    if cpu != int(cpu):
        raise GradeError(f"cpu must be a whole number of seconds, got {cpu!r}")
    if layout not in LAYOUTS:
        raise GradeError(f"layout must be one of {', '.join(LAYOUTS)}, got {layout!r}")
    start = time.perf_counter()
    root, out = Path(submissions).resolve(), Path(outdir).resolve()
    if out == root or root in out.parents:
        raise GradeError(f"OUTDIR {str(outdir)!r} must lie outside SUBMISSIONS {str(submissions)!r}")
    check_outdir(outdir, allow_shared=allow_shared_out)
    seed = secrets.randbelow(2**32) if seed is None else int(seed)
    seed_line = f"hidden-case seed {seed} (pass --seed {seed} to reproduce; not shown to students)"
    log(f"lecture12 grade: {seed_line}")
    finished = False
    try:
        if not sandbox:
            log(f"lecture12 grade: {NO_SANDBOX_WARNING}")
        limits = Limits(cpu=int(cpu), wall=float(wall), memory=int(memory), processes=int(processes))
        rows, problems = grade_class(
            submissions,
            notebooks=notebooks,
            limits=limits,
            jobs=jobs,
            seed=seed,
            sandbox=sandbox,
            layout=layout,
            trusted_cpu=trusted_cpu,
        )
        unwritten: list[str] = []
        write_reports(out, rows, allow_shared=allow_shared_out, problems=unwritten)
        for problem in [*problems, *unwritten]:
            log(f"lecture12 grade: {printable(problem)}")
        text = summary(rows, time.perf_counter() - start)
        if not sandbox:
            text += f"\n{NO_SANDBOX_WARNING}"
        log(f"{text}\n{seed_line}")
        finished = True
    finally:
        if not finished:
            log(f"lecture12 grade: the run stopped; {seed_line}")
    return rows
