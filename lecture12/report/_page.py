"""The class report as one self-contained HTML page.

Pictures are PNG data URIs with alt text, the numbers are in tables beside them; no script, no external file.
"""

from __future__ import annotations

import base64
import html
from collections import Counter
from dataclasses import dataclass

from lecture12 import _quizbank, plots, untrusted
from lecture12.grade import STATUSES
from lecture12.report._data import LATE, ClassData
from lecture12.report._quiz import file_question

__all__ = ["QuizStat", "quiz_stats", "render"]

_STYLE = """
body { font-family: system-ui, sans-serif; max-width: 62rem; margin: 1.5rem auto; padding: 0 1rem;
       color: #1a1a1a; background: #fff; line-height: 1.45; }
h1, h2, h3 { line-height: 1.2; }
table { border-collapse: collapse; margin: .5rem 0 1rem; }
th, td { border: 1px solid #767676; padding: .25rem .5rem; text-align: left; vertical-align: top; }
td.n, th.n { text-align: right; font-variant-numeric: tabular-nums; }
img { max-width: 100%; height: auto; }
caption { text-align: left; font-weight: 600; padding: .25rem 0; }
a { color: #0b57a4; }
a:focus, summary:focus { outline: 3px solid #0b57a4; outline-offset: 2px; }
.message { font-family: ui-monospace, monospace; white-space: pre-wrap; }
"""


@dataclass(frozen=True)
class QuizStat:
    """One quiz question as the class answered it on their first try.

    Attributes
    ----------
    chapter, question : int
        The chapter and the 0-based question index in its file.
    answered : int
        Students with a first answer.
    right : int
        Of those, the ones who were right.
    wrong_choice : int or None
        The file index of the wrong choice most picked first (None if nobody was wrong).
    wrong_count : int
        How many picked it.
    """

    chapter: int
    question: int
    answered: int
    right: int
    wrong_choice: int | None
    wrong_count: int

    @property
    def rate(self) -> float:
        """The first-try correct rate."""
        return self.right / self.answered if self.answered else 0.0


def quiz_stats(records) -> list[QuizStat]:
    """Per question answered, the first-try correct rate and the most-picked wrong first choice.

    ``records`` are the checks of one kind (the hub's, or the self-checks; a :class:`ClassData` gives the
    hub's). A student's first try is their record marked ``first`` (the earliest, if several are).
    """
    if isinstance(records, ClassData):
        records = records.quiz
    first: dict[tuple[int, int, str], object] = {}
    for record in sorted(records, key=lambda r: r.time):
        key = (record.chapter, record.question, record.student)
        if record.first and key not in first:
            first[key] = record
    by_question: dict[tuple[int, int], list] = {}
    for (chapter, question, _), record in sorted(first.items()):
        by_question.setdefault((chapter, question), []).append(record)
    stats = []
    for (chapter, question), records in sorted(by_question.items()):
        wrong = Counter(r.choice for r in records if not r.correct)
        top = min(wrong.items(), key=lambda item: (-item[1], item[0])) if wrong else (None, 0)
        right = sum(r.correct for r in records)
        stats.append(QuizStat(chapter, question, len(records), right, top[0], top[1]))
    return stats


def _e(text) -> str:
    return html.escape(untrusted.valid_utf8(text), quote=True)


def _num(value: float) -> str:
    return f"{value:g}"


def _image(figure, alt: str) -> str:
    figure.canvas.draw()
    data = base64.b64encode(plots.png_bytes(figure)).decode("ascii")
    return f'<img src="data:image/png;base64,{data}" alt="{_e(alt)}">'


def _scores_section(data: ClassData) -> str:
    scores = data.chapter_scores()
    panels, maxima, rows, alts = {}, {}, [], []
    for notebook, own in scores.items():
        counts = Counter(score for score, _ in own.values())
        maximum = max(top for _, top in own.values())
        panels[notebook], maxima[notebook] = dict(counts), maximum
        mean = sum(score for score, _ in own.values()) / len(own)
        spread = ", ".join(f"{counts[s]} scored {_num(s)}" for s in sorted(counts, reverse=True))
        alts.append(f"{notebook} (out of {_num(maximum)}): {spread}")
        rows.append(
            f"<tr><th scope=row>{_e(notebook)}</th><td class=n>{len(own)}</td>"
            f"<td class=n>{_num(maximum)}</td>"
            f"<td class=n>{mean:.2f}</td><td>{_e(spread)}</td></tr>"
        )
    figure = plots.score_distribution(panels, maxima)
    alt = "Score distribution per chapter, students per score. " + "; ".join(alts) + "."
    return (
        '<section aria-labelledby="scores"><h2 id="scores">Scores per chapter</h2>'
        + _image(figure, alt)
        + '<table id="score-table"><caption>Chapter scores</caption><tr><th scope=col>chapter</th>'
        "<th scope=col class=n>students</th><th scope=col class=n>points possible</th>"
        "<th scope=col class=n>mean score</th><th scope=col>students per score</th></tr>"
        + "".join(rows)
        + "</table></section>"
    )


def _status_section(data: ClassData) -> str:
    counts = data.status_counts()
    statuses = [*STATUSES, LATE]  # every column, a zero is news too ("nobody tampered")
    drawn = data.statuses()
    labels = [f"{notebook[:2]} {exercise}" for notebook, exercise in counts]
    figure = plots.status_counts(labels, [dict(c) for c in counts.values()], drawn)
    alt_parts = [
        f"{label}: " + ", ".join(f"{c[s]} {s}" for s in statuses if c[s])
        for label, c in zip(labels, counts.values(), strict=True)
    ]
    alt = "Students per status for each exercise. " + "; ".join(alt_parts) + "."
    head = "".join(f"<th scope=col class=n>{_e(s)}</th>" for s in statuses)
    body = "".join(
        f"<tr><th scope=row>{_e(notebook)}: {_e(exercise)}</th>"
        + "".join(f"<td class=n>{c[s]}</td>" for s in statuses)
        + "</tr>"
        for (notebook, exercise), c in counts.items()
    )
    note = (
        "<p><i>late</i> counts the students whose graded notebook was taken after the deadline (they are "
        "also counted under their grade's status).</p>"
    )
    return (
        '<section aria-labelledby="statuses"><h2 id="statuses">Status per exercise</h2>'
        + _image(figure, alt)
        + note
        + '<table id="status-table"><caption>Students per status</caption>'
        + f"<tr><th scope=col>exercise</th>{head}"
        + f"</tr>{body}</table></section>"
    )


def _messages_section(data: ClassData) -> str:
    parts = []
    for (notebook, exercise), messages in data.messages().items():
        if not messages:
            continue
        items = "".join(
            f"<li><span class=count>{count} student{'s' * (count != 1)}</span>: "
            f'<span class="message">{_e(message)}</span></li>'
            for message, count in messages
        )
        parts.append(f"<h3>{_e(notebook)}: {_e(exercise)}</h3><ul class=messages>{items}</ul>")
    body = "".join(parts) or "<p>Every student passed every exercise.</p>"
    return (
        '<section aria-labelledby="messages"><h2 id="messages">What the checkers told the class</h2>'
        "<p>Per exercise, the checker messages most students who did not pass got.</p>" + body + "</section>"
    )


def _reviewed_section(data: ClassData) -> str:
    if not data.reviewed:
        return ""
    rows = "".join(
        f"<tr><th scope=row>{_e(r.student)}</th><td>{_e(r.notebook)}: {_e(r.exercise)}</td>"
        f"<td class=n>{_num(r.graded_score)}</td><td class=n>{_num(r.score)} / {_num(r.max_score)}</td>"
        f'<td class="message">{_e(r.comment)}</td></tr>'
        for r in data.reviewed
    )
    return (
        '<section aria-labelledby="reviewed"><h2 id="reviewed">Reviewed by the instructor</h2>'
        '<table id="reviewed-table"><caption>Scores overridden and comments (lecture12 review)</caption>'
        "<tr><th scope=col>student</th><th scope=col>exercise</th><th scope=col class=n>grader's score</th>"
        "<th scope=col class=n>score</th><th scope=col>comment</th></tr>" + rows + "</table></section>"
    )


def _quiz_table(records, reveals, *, table_id: str, caption: str) -> str:
    stats = quiz_stats(records)
    if not stats:
        return f"<p>No {caption.lower()}.</p>"
    shown = Counter(
        (r.chapter, r.question) for r in {(r.student, r.chapter, r.question): r for r in reveals}.values()
    )
    labels = [f"ch {s.chapter} Q{s.question + 1}" for s in stats]
    alt = f"First-try correct rate per quiz question, {caption.lower()}. " + "; ".join(
        f"{label}: {s.right} of {s.answered}" for label, s in zip(labels, stats, strict=True)
    )
    rows = []
    for label, stat in zip(labels, stats, strict=True):
        question = file_question(stat.chapter, stat.question)
        if stat.wrong_choice is None:
            wrong = "<td>none</td><td class=n>0</td><td></td>"
        else:
            order = _quizbank.shuffle_order(stat.chapter, stat.question + 1)
            letter = _quizbank.LETTERS[order.index(stat.wrong_choice)]
            choice = question["choices"][stat.wrong_choice]
            wrong = (
                f"<td>{letter}. {_e(choice['text'])}</td><td class=n>{stat.wrong_count}</td>"
                f"<td>{_e(choice['feedback'])}</td>"
            )
        rows.append(
            f"<tr><th scope=row>{_e(label)}</th><td>{_e(question['question'])}</td>"
            f"<td class=n>{stat.answered}</td><td class=n>{stat.right}</td>"
            f"<td class=n>{100 * stat.rate:.0f}%</td>{wrong}"
            f"<td class=n>{shown[stat.chapter, stat.question]}</td></tr>"
        )
    return (
        _image(plots.rate_bars(labels, [s.rate for s in stats]), alt)
        + f'<table id="{table_id}"><caption>{_e(caption)}: first tries per question</caption>'
        "<tr><th scope=col>question</th>"
        "<th scope=col>text</th><th scope=col class=n>answered</th><th scope=col class=n>right first</th>"
        "<th scope=col class=n>rate</th><th scope=col>wrong choice picked most</th>"
        "<th scope=col class=n>picked by</th><th scope=col>its feedback</th>"
        "<th scope=col class=n>answer shown to</th></tr>" + "".join(rows) + "</table>"
    )


def _quiz_section(data: ClassData) -> str:
    if not data.quiz and not data.self_checks and not data.skipped:
        return (
            '<section aria-labelledby="quiz"><h2 id="quiz">Quizzes</h2><p>No quiz records were given.</p>'
            "</section>"
        )
    skipped = (
        f"<p id=quiz-skipped>Bad quiz-record lines skipped: {data.skipped['hub']} in the hub's records, "
        f"{data.skipped['self-check']} in the students' own files; of those files, "
        f"{data.skipped['unread']} bytes past the cap and {data.skipped['unread lines']} lines past too many "
        'bad ones not read (listed under <a href="#problems">Inputs skipped</a>).</p>'
        if data.skipped.total()
        else ""
    )
    return (
        '<section aria-labelledby="quiz"><h2 id="quiz">Quizzes</h2>'
        + skipped
        + '<h3 id="quiz-hub">Checked by the hub\'s quiz service (trusted records)</h3>'
        "<p>The hub checked and recorded these under each student's hub login; a student cannot edit them. "
        "<i>answer shown to</i> counts the students who pressed \u201cShow answer\u201d (after a wrong "
        "first try).</p>"
        + _quiz_table(data.quiz, data.reveals, table_id="quiz-table", caption="Hub-checked answers")
        + '<h3 id="quiz-self">Self-checks from the students\' own files (not marks)</h3>'
        "<p>Read from each student's collected <code>quiz-records.jsonl</code>, which the student can edit: "
        "for teaching, not for marks.</p>"
        + _quiz_table(data.self_checks, (), table_id="self-quiz-table", caption="Self-checked answers")
        + "</section>"
    )


def _absent_section(data: ClassData) -> str:
    items = "".join(
        f"<li>{_e(notebook)}: {len(students)} ({_e(', '.join(students))})</li>"
        for notebook, students in data.not_attempted().items()
        if students
    )
    body = f"<ul id=absent>{items}</ul>" if items else "<p>Every student attempted every chapter.</p>"
    return (
        '<section aria-labelledby="absent-head">'
        + '<h2 id="absent-head">Students who did not attempt a chapter</h2>'
        + body
        + "</section>"
    )


def _exports_section(exports: dict[str, str]) -> str:
    def items(links) -> str:
        return "".join(f'<li><a href="{_e(href)}">{_e(label)}</a></li>' for label, href in links)

    for href in exports.values():  # a student's name must never become a scheme (javascript:) or a host
        if not href.startswith("./"):
            raise ValueError(f"an export's address must start with ./, got {href!r}")

    gradebooks = [(label, href) for label, href in exports.items() if not label.startswith("Gradescope")]
    gradescope = [(label, href) for label, href in exports.items() if label.startswith("Gradescope")]
    more = (
        f"<details><summary>Gradescope results.json, one per student ({len(gradescope)})</summary>"
        f"<ul>{items(gradescope)}</ul></details>"
        if gradescope
        else ""
    )
    return (
        f'<section aria-labelledby="exports"><h2 id="exports">Exports</h2><ul>{items(gradebooks)}</ul>'
        f"{more}</section>"
    )


def _problems_section(problems: list[str]) -> str:
    if not problems:
        return ""
    items = "".join(f"<li>{_e(p)}</li>" for p in problems)
    return (
        f'<section aria-labelledby="problems"><h2 id="problems">Inputs skipped</h2><ul>{items}</ul></section>'
    )


def render(data: ClassData, *, title: str, exports: dict[str, str]) -> str:
    """Return the report's HTML.

    Parameters
    ----------
    data : ClassData
        The graded class.
    title : str
        The page's title.
    exports : dict
        Link text -> relative address of each export file.
    """
    students, exercises = len(data.students), len(data.exercises())
    return (
        f'<!doctype html><html lang="en"><head><meta charset="utf-8"><title>{_e(title)}</title>'
        '<meta name="viewport" content="width=device-width, initial-scale=1">'
        f"<style>{_STYLE}</style></head><body><main><h1>{_e(title)}</h1>"
        f"<p id=summary>{students} students, {len(data.notebooks)} chapters, {exercises} exercises.</p>"
        + _scores_section(data)
        + _status_section(data)
        + _messages_section(data)
        + _reviewed_section(data)
        + _quiz_section(data)
        + _absent_section(data)
        + _exports_section(exports)
        + _problems_section(data.problems)
        + "</main></body></html>\n"
    )
