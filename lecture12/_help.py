"""The help texts of the ``lecture12`` commands: what each does, what it reads and writes, examples."""

from __future__ import annotations

import argparse

__all__ = ["LAB", "REVIEW", "SLIDES", "STUDENT", "Help", "describe_grade"]


class Help(argparse.HelpFormatter):
    """Wrap a help text's one-line paragraphs; keep a paragraph of several lines (examples) as written."""

    def _fill_text(self, text: str, width: int, indent: str) -> str:
        fill = super()._fill_text
        return "\n\n".join(
            paragraph if "\n" in paragraph else fill(paragraph, width, indent)
            for paragraph in text.split("\n\n")
        )


#: ``lecture12 lab``: the keywords of its ``add_parser``
LAB = dict(
    help="open the course in JupyterLab, in your own copy of it (~/lecture12)",
    description=(
        "Open the course in JupyterLab on chapter 0. An installed course is copied into a folder of "
        "yours (~/lecture12, or --dir) and opened there, so your work survives an upgrade or an "
        "uninstall. After an upgrade, the new edition is merged in as on the class hub: a notebook you "
        "changed keeps your version, the others are updated. The address to open is printed last; "
        "Ctrl-C stops Jupyter and its kernels. In a checkout of the repository, without --dir, the "
        "checkout's notebooks/ open as they are."
    ),
    epilog="examples:\n  lecture12 lab\n  lecture12 lab --dir ~/courses/control --no-browser --port 8890",
    formatter_class=Help,
)


#: ``lecture12 slides``: the keywords of its ``add_parser``
SLIDES = dict(
    help="build a reveal.js deck for each chapter into OUTDIR",
    description=(
        "Run each chapter notebook in a fresh kernel and write its reveal.js deck, OUTDIR/NN_slug.html, "
        "with every figure, each demo as a scrubbable slider and the speaker notes (press S), and "
        "OUTDIR/index.html linking them. The decks need no network. Solutions are hidden unless "
        "--show-solutions; an unchanged chapter is not built again. Needs the instructor notebooks "
        "(a checkout, or --notebooks DIR)."
    ),
    epilog="examples:\n  lecture12 slides decks\n  lecture12 slides decks --chapters 0 3 --show-solutions",
    formatter_class=Help,
)


#: ``lecture12 student``: the keywords of its ``add_parser``
STUDENT = dict(
    help="write the student edition (solutions removed) into OUTDIR",
    description=(
        "Write the student edition of the instructor notebooks into OUTDIR: one NN_slug.ipynb per "
        "chapter, each solution region replaced by a stub that raises with a hint, instructor-only "
        "cells left out, outputs stripped. It is what a wheel ships and what the hub hands out. Needs "
        "the instructor notebooks (a checkout, or --notebooks DIR)."
    ),
    epilog="example:\n  lecture12 student dist/student",
    formatter_class=Help,
)


#: ``lecture12 review``: the keywords of its ``add_parser``
REVIEW = dict(
    help="review a graded class in the browser: override a score, add a comment",
    description=(
        "Serve one page on 127.0.0.1 for reviewing what `lecture12 grade` wrote into GRADED: each "
        "student's exercises with the code they submitted (--submissions), the verdict and the "
        "checker's message, and a form to override the score (0 to the exercise's points; empty keeps "
        "the grader's) and to add a comment for the student. The address holds a random token, as "
        "Jupyter's does; open it in a browser on this machine. Ctrl-C stops the server.\n\n"
        "Each change is kept in GRADED/reviewed.json (mode 0600) and written at once into grades.csv, "
        "the student's feedback.md and results.json; a report.html in GRADED is written again too. "
        "Run `lecture12 report GRADED` for the report and the Canvas and Moodle exports, and `lecture12 "
        "return GRADED` to hand the feedback back. After grading again into GRADED, start the review "
        "again: the overrides go back in."
    ),
    epilog=(
        "examples:\n"
        "  lecture12 review graded --submissions submissions\n"
        "  lecture12 review graded --port 8765\n\n"
        "then:\n"
        "  lecture12 report graded"
    ),
    formatter_class=Help,
)


def describe_grade(grade: argparse.ArgumentParser) -> None:
    """Give ``lecture12 grade --help`` its description and examples."""
    grade.formatter_class = Help
    grade.description = (
        "Grade every student's chapter notebooks against the course's checkers and hidden cases.\n\n"
        "SUBMISSIONS holds one folder per student with their notebooks under the course's names "
        "(alice/03_pid.ipynb, ...), or is an nbgrader submitted/ tree (<student>/<assignment>/), or the "
        "folder `lecture12 collect` wrote. Each exercise runs in a fresh bubblewrap sandbox.\n\n"
        "OUTDIR gets grades.csv (one row per student, notebook and exercise) and, per student, "
        "feedback.md and results.json. The hidden cases' seed is random; it is printed at the end of the "
        "run, and written nowhere students see: pass --seed N to grade again the same way."
    )
    grade.epilog = (
        "examples:\n"
        "  lecture12 grade submissions --out graded\n"
        "  lecture12 grade submissions --out graded --seed 1234 --jobs 2\n\n"
        "then review it (override a score, comment) and make the class report and Canvas/Moodle exports:\n"
        "  lecture12 review graded --submissions submissions\n"
        "  lecture12 report graded"
    )
