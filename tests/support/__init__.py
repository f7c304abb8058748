"""Helpers shared by the tests and the benchmarks; nothing here is a test.

The tests import it as ``support`` (pytest puts ``tests/`` on the path), the benchmarks as ``tests.support``
(run from the repository root), so its modules import each other relatively. The fixtures built on these
helpers (``as_root``, ``chromium``, ``course_decks``) are in ``tests/conftest.py``.

- :mod:`.browser`: JupyterLab and Chromium for the browser tests and the slider benchmark
- :mod:`.hub_helpers`: ``lecture12 hub --demo`` on a free port, and its students' browsers and kernels
- :mod:`.class_users`: real Unix students made for one test, and a graded class for the hand-back tests
- :mod:`.grade_bank`, :mod:`.grade_redteam`, :mod:`.grade_redteam_cross`, :mod:`.grade_redteam_probes`: the
  grader's submissions, honest and hostile
- :mod:`.page_model`: the class benchmark's model of what a page sends and holds
- :mod:`.solution_lines`, :mod:`.student_reach`: what a student must not reach, and the search for it
- :mod:`.widget_helpers`, :mod:`.colour_vision`, :mod:`.loop_trees`: widget drives, colours, file trees
"""

from __future__ import annotations

import socket

import nbformat


def free_port() -> int:
    """A TCP port on 127.0.0.1 that was free a moment ago (the server that takes it binds it itself)."""
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return sock.getsockname()[1]


def cell(kind: str, source: str, slide_type: str = "-", tags=(), nbgrader=None, **metadata):
    """A notebook cell: ``kind`` ``"md"`` (or ``"markdown"``) or ``"code"``, its slide type, tags, nbgrader
    metadata and any other metadata."""
    if kind not in ("md", "markdown", "code"):
        raise ValueError(f"kind: expected 'md', 'markdown' or 'code', got {kind!r}")
    make = nbformat.v4.new_code_cell if kind == "code" else nbformat.v4.new_markdown_cell
    made = make(source)
    made.metadata["slideshow"] = {"slide_type": slide_type}
    if tags:
        made.metadata["tags"] = list(tags)
    if nbgrader is not None:
        made.metadata["nbgrader"] = nbgrader
    made.metadata.update(metadata)
    return made
