"""The review page: the students, and one student's exercises with their code, verdict, feedback and form.

Every string on it but the page's own words came from a student or from what their code made the grader
say (a folder name, a cell's source, an exception's text), so each is escaped with :func:`html.escape`
(quotes too) wherever it lands: text, an attribute, a ``<textarea>``. A student's name reaches an address
only URL-quoted inside the query after ``/?token=...&student=``, so it can never be a scheme or a host.
The page has no script; its one style sheet carries the response's nonce (the CSP allows nothing else).
"""

from __future__ import annotations

import html
from urllib.parse import urlencode

from lecture12.review._book import COMMENT_LIMIT, Exercise

__all__ = ["error_page", "review_page"]

_STYLE = """
body { font: 16px/1.45 system-ui, sans-serif; color: #1b1b1b; background: #fff; margin: 0; }
.layout { display: flex; gap: 2rem; padding: 1rem 1.5rem; }
header { padding: 0.5rem 1.5rem 0; }
nav { min-width: 12rem; max-width: 22rem; overflow-wrap: anywhere; }
nav ul { list-style: none; padding: 0; margin: 0; }
nav li { margin: 0.2rem 0; }
a { color: #0b4fa8; }
a[aria-current="page"] { font-weight: bold; color: #1b1b1b; }
main { flex: 1; min-width: 0; }
section.exercise { border: 1px solid #8a8a8a; border-radius: 6px; padding: 0.5rem 1rem 1rem; margin: 1rem 0; }
pre { background: #f3f3f3; color: #1b1b1b; padding: 0.6rem; overflow: auto; max-height: 24rem;
      white-space: pre-wrap; word-break: break-word; }
dl { display: grid; grid-template-columns: max-content 1fr; gap: 0.2rem 1rem; }
dt { font-weight: bold; }
label { display: block; font-weight: bold; margin-top: 0.6rem; }
input, textarea, button { font: inherit; }
textarea { width: 100%; max-width: 48rem; }
button { margin-top: 0.6rem; padding: 0.3rem 1rem; }
:focus-visible { outline: 3px solid #0b4fa8; outline-offset: 2px; }
.status { background: #e7f3e7; border: 1px solid #2b6b2b; padding: 0.5rem; }
.problem { background: #fdeaea; border: 1px solid #9b1c1c; padding: 0.5rem; }
"""


def _e(text) -> str:
    return html.escape(str(text), quote=True)


def _head(title: str, nonce: str) -> str:
    return (
        f'<!doctype html>\n<html lang="en"><head><meta charset="utf-8">'
        f'<meta name="viewport" content="width=device-width, initial-scale=1">'
        f'<meta name="referrer" content="same-origin">'
        f'<title>{_e(title)}</title><style nonce="{_e(nonce)}">{_STYLE}</style></head>'
    )


def _address(token: str, **query) -> str:
    return "/?" + urlencode({"token": token, **query})


def _form(exercise: Exercise, number: int, token: str) -> str:
    row, override = exercise.row, exercise.override
    given = "" if override is None or override.score is None else f"{override.score:g}"
    comment = "" if override is None else override.comment
    hidden = "".join(
        f'<input type="hidden" name="{name}" value="{_e(value)}">'
        for name, value in (
            ("token", token),
            ("student", row.student),
            ("notebook", row.notebook),
            ("exercise", row.exercise),
        )
    )
    return (
        f'<form method="post" action="/save">{hidden}'
        f'<label for="score-{number}">Score, 0 to {row.max_score:g} '
        f"(empty: the grader's {row.score:g})</label>"
        f'<input id="score-{number}" name="score" type="text" inputmode="decimal" size="8" '
        f'value="{_e(given)}">'
        f'<label for="comment-{number}">Comment for the student</label>'
        f'<textarea id="comment-{number}" name="comment" rows="3" maxlength="{COMMENT_LIMIT}">'
        f"{_e(comment)}</textarea>"
        f'<button type="submit">Save {_e(row.exercise)}</button></form>'
    )


def _exercise(exercise: Exercise, number: int, token: str, code: str | None, saved: str) -> str:
    row = exercise.row
    where = f"{row.notebook}: {row.exercise}"
    status = f'<p class="status" role="status">Saved {_e(where)}.</p>' if saved == where else ""
    heading = f"ex-{number}-title"
    shown = (
        f'<pre tabindex="0" aria-label="code of {_e(row.exercise)}"><code>{_e(code)}</code></pre>'
        if code
        else "<p>No code shown (start the review with --submissions to see it).</p>"
        if code is None
        else "<p>No solution cell for this exercise in the submission.</p>"
    )
    reviewed = "" if exercise.override is None else " (reviewed)"
    return (
        f'<section class="exercise" id="ex-{number}" aria-labelledby="{heading}">'
        f'<h3 id="{heading}">{_e(row.notebook)}: {_e(row.exercise)}</h3>'
        f"<dl><dt>Verdict</dt><dd>{_e(row.status)}</dd>"
        f"<dt>Grader's score</dt><dd>{row.score:g} / {row.max_score:g}</dd>"
        f"<dt>Score that counts</dt><dd>{exercise.score:g} / {row.max_score:g}{reviewed}</dd></dl>"
        f"<h4>Code</h4>{shown}"
        f'<h4>Feedback</h4><pre tabindex="0" aria-label="feedback on {_e(row.exercise)}">'
        f"{_e(row.feedback)}</pre>"
        f"{status}{_form(exercise, number, token)}</section>"
    )


def review_page(book, code: dict | None, *, student: str, token: str, nonce: str, saved: str = "") -> str:
    """Return the page for ``student`` of ``book`` (a :class:`lecture12.review._book.Gradebook`).

    ``code[student, notebook, exercise]`` is the submitted code (None: no submissions given).
    """
    links = []
    for name in book.students:
        own = book.of(name)
        total = sum(exercise.score for exercise in own)
        possible = sum(exercise.row.max_score for exercise in own)
        current = ' aria-current="page"' if name == student else ""
        links.append(
            f'<li><a href="{_e(_address(token, student=name))}"{current}>{_e(name)}</a> '
            f"{total:g} / {possible:g}</li>"
        )
    exercises = book.of(student)
    sections = [
        _exercise(exercise, number, token, None if code is None else code.get(key, ""), saved)
        for number, exercise in enumerate(exercises)
        for key in [(student, exercise.row.notebook, exercise.row.exercise)]
    ]
    notes = "".join(f"<li>{_e(problem)}</li>" for problem in book.problems[:20])
    return (
        _head(f"Review: {student}", nonce)
        + "<body><header><h1>Review of a graded class</h1>"
        + f"<p>{_e(book.folder)}: scores and comments are kept in reviewed.json there and written into "
        "grades.csv, each feedback.md and results.json (run <code>lecture12 report</code> for the "
        "Canvas and Moodle exports).</p></header>"
        + '<div class="layout"><nav aria-label="Students"><h2>Students</h2><ul>'
        + "".join(links)
        + "</ul></nav><main>"
        + f"<h2>{_e(student)}</h2>"
        + (f'<div class="problem"><p>Skipped inputs:</p><ul>{notes}</ul></div>' if notes else "")
        + "".join(sections)
        + "</main></div></body></html>\n"
    )


def error_page(title: str, message: str, *, nonce: str, back: str | None = None) -> str:
    """Return a small page that says what was refused and why (both escaped)."""
    link = f'<p><a href="{_e(back)}">Back to the review</a></p>' if back else ""
    return (
        _head(title, nonce)
        + f'<body><main><h1>{_e(title)}</h1><p class="problem">{_e(message)}</p>{link}</main></body></html>\n'
    )
