"""Each student's code per exercise, read from the submissions as the grader read them.

The same reader (:func:`lecture12.grade.submission.read_submission`: caps, no links), the same finding
of the students (:func:`lecture12.grade.inputs.find_submissions`), the same gradebook names
(:func:`lecture12.grade.report.gradebook_names`) and the same rule for an exercise's cells
(:func:`lecture12.grade.engine.solution_sources`), so the page shows the cells that were graded. The
instructor notebooks are only read (never run): they say which cells answer which exercise.
"""

from __future__ import annotations

from lecture12.untrusted import cap

__all__ = ["CODE_LIMIT", "submitted_code"]

#: characters of one exercise's code shown at most
CODE_LIMIT = 40_000


def submitted_code(submissions, notebooks, *, layout: str = "auto") -> tuple[dict, list[str]]:
    """Return ``{(student, notebook, exercise): code}`` (gradebook names) and the problems met.

    Parameters
    ----------
    submissions : path
        What ``lecture12 grade`` graded (one folder per student, or an nbgrader tree).
    notebooks : path
        The instructor notebooks.
    layout : {'auto', 'folders', 'nbgrader'}
        As for ``lecture12 grade --layout``.
    """
    from lecture12.chapter import ChapterError, course_notebooks, read_chapter
    from lecture12.grade.engine import graded_function, solution_sources
    from lecture12.grade.inputs import find_submissions
    from lecture12.grade.report import gradebook_names
    from lecture12.grade.submission import read_submission

    chapters = {path.name: read_chapter(path) for path in course_notebooks(notebooks).values()}
    found = find_submissions(submissions, chapters, layout=layout)
    names = gradebook_names(sorted(found.students))
    code, problems = {}, list(found.problems)
    for student, paths in found.students.items():
        for name, path in paths.items():
            try:
                submission = read_submission(path)
            except (ChapterError, OSError, ValueError) as error:
                problems.append(f"{path}: not shown ({error})")
                continue
            for exercise in chapters[name].exercises:
                cells = solution_sources(exercise, submission)
                text = "\n\n".join(f"# {where}\n{source}" for where, source in cells)
                if len(text) > CODE_LIMIT:
                    text = cap(text, CODE_LIMIT) + f"\n# ... (cut at {CODE_LIMIT} characters)"
                code[names[student], name, graded_function(exercise)] = text
    return code, problems
