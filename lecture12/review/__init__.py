"""The instructor's review of a graded class: ``lecture12 review GRADED``.

As nbgrader's formgrader and Gradescope let an instructor do, one page served on 127.0.0.1 shows each
student's exercises (the code they submitted, the verdict and the checker's message) with a form to
override the score and add a comment. Changes are kept in ``GRADED/reviewed.json``
(:mod:`lecture12.review._book`) and written into ``grades.csv``, each ``feedback.md`` and ``results.json``
at once; ``lecture12 report`` (the page, the Canvas and Moodle exports) and ``lecture12 return`` read
them from there. The server (:mod:`lecture12.review._server`) is the standard library's, behind a
random token, and treats every student string as hostile (:mod:`lecture12.review._page`).
"""

from __future__ import annotations

import signal
import stat
from pathlib import Path

from lecture12.review._book import COMMENT_LIMIT, OVERRIDES_FILE, Gradebook, Override, ReviewError
from lecture12.review._code import submitted_code
from lecture12.review._server import BODY_LIMIT, ReviewServer

__all__ = [
    "BODY_LIMIT",
    "COMMENT_LIMIT",
    "OVERRIDES_FILE",
    "Gradebook",
    "Override",
    "ReviewError",
    "ReviewServer",
    "serve",
    "submitted_code",
]


def serve(graded, *, submissions=None, notebooks=None, layout="auto", port=0, log=print) -> None:
    """Serve the review of ``graded`` until SIGINT or SIGTERM; the address is logged first.

    Parameters
    ----------
    graded : path
        The folder ``lecture12 grade --out`` wrote (it must be the instructor's alone, as the grader
        left it).
    submissions : path, optional
        What was graded, to show each exercise's code (needs ``notebooks``).
    notebooks : path, optional
        The instructor notebooks (which cells answer which exercise).
    layout : {'auto', 'folders', 'nbgrader'}
        How ``submissions`` is laid out, as for ``lecture12 grade``.
    port : int
        The port on 127.0.0.1 (0: a free one).
    log : callable
        Receives the address, each skipped input, and the closing line.

    Raises
    ------
    ReviewError
        If ``graded`` cannot be reviewed (named in the message).
    """
    from lecture12.grade.inputs import GradeError
    from lecture12.untrusted import printable

    if isinstance(port, bool) or not isinstance(port, int) or not 0 <= port <= 65535:
        raise ReviewError(f"port must be from 0 to 65535, got {port!r}")
    folder = Path(graded)
    if not folder.is_dir():
        raise ReviewError(
            f"GRADED: {printable(folder)} is not a folder (the one `lecture12 grade --out` wrote)"
        )
    mode = stat.S_IMODE(folder.stat().st_mode)
    if mode & 0o077:
        raise ReviewError(
            f"GRADED: {printable(folder)} is mode {mode:04o}: others could read the class's grades; "
            f"chmod 700 it first"
        )
    book = Gradebook(graded)
    code = None
    if submissions is not None:
        try:
            code, problems = submitted_code(submissions, notebooks, layout=layout)
        except (GradeError, OSError, ValueError) as error:
            raise ReviewError(f"--submissions: {error}") from None
        book.problems += problems
    for problem in book.problems:
        log(f"lecture12 review: skipped: {printable(problem)}")
    if book.overrides:  # a gradebook graded again since: the instructor's word goes back in
        book.write()
    server = ReviewServer(book, code, port=port)

    def stop(signum, frame):
        raise KeyboardInterrupt

    previous = signal.signal(signal.SIGTERM, stop)
    try:
        log(f"lecture12 review: open {server.url}  (Ctrl-C stops)")
        server.serve_forever()
    except KeyboardInterrupt:
        pass
    finally:
        signal.signal(signal.SIGTERM, previous)
        server.server_close()
    log(f"lecture12 review: stopped; the overrides are in {printable(book.folder / OVERRIDES_FILE)}")
