"""Returning the feedback: ``lecture12 return GRADED_OUT``.

Each student's feedback goes into their own course folder, ``~/lecture12/feedback/03_pid.md`` and so on, one
file per graded chapter.

The files are written by a child process that has become the student (``setgroups([])``, ``setgid``,
``setuid``): the kernel checks every access as it would for the student's own kernel, so a link the student
planted can at worst point the write at a place the student could write anyway. On top of that, the child
opens the home, the course folder and ``feedback/`` each relative to its parent with ``O_NOFOLLOW`` and each
file with ``O_NOFOLLOW``: a student's symlink at ``feedback/`` or at a feedback file is refused, not
followed. The files end up owned by the student, mode 0600: another student's process gets
``PermissionError`` reading them (the home is 0700 too).

What a file says is what the grader saw, per exercise: the status and what it means, the score, the
checker's message in control terms (from ``feedback.md``; the first line from ``grades.csv`` if that is
missing), and the verdict on the grader's cases, never their values.
"""

from __future__ import annotations

import json
import os
import re
from collections import defaultdict
from pathlib import Path

from lecture12.hub.collect import CollectError, Student
from lecture12.hub.course import COURSE_FOLDER

__all__ = ["FEEDBACK_FOLDER", "MEANING", "feedback_files", "return_feedback", "write_as_student"]

#: the folder in the course folder that receives the feedback
FEEDBACK_FOLDER = "feedback"
#: what each grading status tells the student
MEANING = {
    "passed": "your function gave the right answer on every case the grader ran.",
    "failed": "your function ran, but its answers are wrong on at least one of the grader's cases.",
    "not attempted": "the function is still the stub of the student edition.",
    "error": "your code raised an error before the checker could judge it.",
    "timeout": "your code ran past the time limit.",
    "delegated": "your code called the library function the exercise asks you to write; it scores 0.",
    "missing": "the grader found no notebook of yours for this chapter.",
}
_SECTION = re.compile(
    r"^## (?P<notebook>.+?)$|^### (?P<exercise>.+?): (?P<status>[a-z ]+) \((?P<score>[^)]*)\)$", re.M
)


def _full_messages(feedback_md: Path) -> dict[tuple[str, str], str]:
    """``feedback.md`` of one student parsed back: (notebook, exercise) -> the checker's whole message."""
    if not feedback_md.is_file():
        return {}
    text = feedback_md.read_text(encoding="utf-8")
    found, notebook = {}, None
    matches = list(_SECTION.finditer(text))
    for match, following in zip(matches, [*matches[1:], None], strict=True):
        if match["notebook"]:
            notebook = match["notebook"]
            continue
        body = text[match.end() : following.start() if following else len(text)].strip()
        if body.startswith("```") and body.endswith("```"):
            body = body[3:-3].strip("\n")
        found[notebook, match["exercise"]] = body
    return found


def feedback_files(graded_out, *, late=None) -> dict[str, dict[str, str]]:
    """Return the feedback files for every student: ``files[student]["03_pid.md"] = markdown``.

    Parameters
    ----------
    graded_out : path
        What ``lecture12 grade`` wrote (``grades.csv``, per student ``feedback.md``).
    late : dict, optional
        ``late[student]``: the notebooks graded from a late snapshot (said in the file).
    """
    from lecture12.report import load_class

    data = load_class(graded_out)
    late = late or {}
    by_student: dict[str, dict[str, list]] = defaultdict(lambda: defaultdict(list))
    for row in data.rows:
        by_student[row.student][row.notebook].append(row)
    files: dict[str, dict[str, str]] = {}
    for student, notebooks in sorted(by_student.items()):
        messages = _full_messages(Path(graded_out) / student / "feedback.md")
        own = files[student] = {}
        for notebook, rows in sorted(notebooks.items()):
            score, total = sum(r.score for r in rows), sum(r.max_score for r in rows)
            when = "late (after the deadline)" if notebook in late.get(student, ()) else "at the deadline"
            lines = [
                f"# Feedback: {notebook}",
                "",
                f"Your notebook as collected {when}. Score: {score:g} / {total:g}.",
                "",
            ]
            for row in rows:
                message = messages.get((row.notebook, row.exercise), row.feedback).strip()
                verdict = (
                    "all passed"
                    if row.status == "passed"
                    else "not run"
                    if row.status in ("not attempted", "missing")
                    else "not all passed"
                )
                lines += [
                    f"## {row.exercise}: {row.status} ({row.score:g} / {row.max_score:g})",
                    "",
                    f"What the grader saw: {MEANING.get(row.status, row.status)}",
                    "",
                    "The checker says:",
                    "",
                    *(f"    {line}" for line in message.splitlines() or [""]),
                    "",
                    f"The grader's cases: {verdict} (their values are not shown here).",
                    "",
                ]
            own[Path(notebook).stem + ".md"] = "\n".join(lines)
    return files


def write_as_student(student: Student, files: dict[str, str]) -> list[str]:
    """Write ``files`` (name -> text) into the student's ``~/lecture12/feedback/`` as the student.

    Returns
    -------
    list of str
        What could not be written, each with the reason (a link refused, no course folder).
    """
    import pwd

    entry = pwd.getpwuid(student.uid)
    payload = json.dumps(files).encode()
    read_end, write_end = os.pipe()
    pid = os.fork()
    if pid == 0:  # the child: become the student, write, report on the pipe, exit without cleanup
        problems = []
        try:
            os.close(read_end)
            os.setgroups([])
            os.setgid(entry.pw_gid)
            os.setuid(student.uid)
            problems = _write_here(student, json.loads(payload))
        except BaseException as error:  # noqa: BLE001 - anything goes back to the parent as a problem
            problems.append(f"{type(error).__name__}: {error}")
        finally:
            os.write(write_end, json.dumps(problems).encode())
            os._exit(0)
    os.close(write_end)
    chunks = []
    while chunk := os.read(read_end, 1 << 16):
        chunks.append(chunk)
    os.close(read_end)
    _, status = os.waitpid(pid, 0)
    if not chunks:
        return [f"the writer exited with status {status} and said nothing"]
    return json.loads(b"".join(chunks))


def _write_here(student: Student, files: dict[str, str]) -> list[str]:
    """In the student's own process: write under ``~/lecture12/feedback`` following no link."""
    directory = os.O_RDONLY | os.O_DIRECTORY | os.O_NOFOLLOW
    problems = []
    home = os.open(student.home, directory)
    try:
        try:
            course = os.open(COURSE_FOLDER, directory, dir_fd=home)
        except OSError as error:
            return [f"~/{COURSE_FOLDER}: not a folder of its own ({error.strerror}); nothing written"]
        try:
            try:
                os.mkdir(FEEDBACK_FOLDER, 0o700, dir_fd=course)
            except FileExistsError:
                pass
            try:
                folder = os.open(FEEDBACK_FOLDER, directory, dir_fd=course)
            except OSError as error:
                return [
                    f"~/{COURSE_FOLDER}/{FEEDBACK_FOLDER}: refused ({error.strerror}: a link is not followed)"
                ]
            try:
                for name, text in files.items():
                    flags = os.O_WRONLY | os.O_CREAT | os.O_TRUNC | os.O_NOFOLLOW
                    try:
                        fd = os.open(name, flags, 0o600, dir_fd=folder)
                    except OSError as error:
                        problems.append(f"{FEEDBACK_FOLDER}/{name}: refused ({error.strerror})")
                        continue
                    try:
                        os.fchmod(fd, 0o600)
                        os.write(fd, text.encode("utf-8"))
                    finally:
                        os.close(fd)
            finally:
                os.close(folder)
        finally:
            os.close(course)
    finally:
        os.close(home)
    return problems


def return_feedback(graded_out, *, collection=None, log=print) -> dict[str, list[str]]:
    """Write every graded student's feedback into their course folder; return the problems per student.

    Parameters
    ----------
    graded_out : path
        What ``lecture12 grade`` wrote; its student folders are the Unix user names.
    collection : path, optional
        What ``lecture12 collect`` wrote: the feedback then says which notebooks were taken late.
    log : callable
        Receives one line per student.
    """
    late = {}
    if collection is not None:
        manifest = json.loads((Path(collection) / "manifest.json").read_text(encoding="utf-8"))
        late = {
            name: {Path(path).name for path in entry.get("late", ())}
            for name, entry in manifest.get("students", {}).items()
        }
    problems: dict[str, list[str]] = {}
    for student, files in feedback_files(graded_out, late=late).items():
        try:
            who = Student.of(student)
        except CollectError as error:
            problems[student] = [str(error)]
        else:
            problems[student] = write_as_student(who, files)
        said = "; ".join(problems[student]) or f"{len(files)} files in ~/{COURSE_FOLDER}/{FEEDBACK_FOLDER}/"
        log(f"lecture12 return: {student}: {said}")
    return problems
