"""The grade: the course's checker replayed in the trusted grader on what the student's function returned.

The sandbox's own verdict is never the grade: its process ran the student's code, which could have
patched anything there, including the report. Here, in a process that never ran student code, the
checker from the installed package runs again with a stand-in for the student's function that answers
each call with the recorded answer, after checking that the checker asked exactly what it asked in the
sandbox. A transcript that does not fit the clean checker (calls in another order, other arguments,
missing calls) can only come from code that interfered with the checker: ``tampered``. :func:`decide`
turns the sandbox outcome, the guards' findings and the replay into one status.
"""

from __future__ import annotations

from dataclasses import dataclass

from lecture12.grade.plain import Opaque, decode, digest
from lecture12.grade.sandbox import OUTPUT_LIMIT, Outcome, _rebuild

__all__ = ["STATUSES", "Decision", "Mismatch", "decide", "replay"]

STATUSES = ("passed", "failed", "not attempted", "error", "timeout", "tampered", "delegated", "missing")


class Mismatch(BaseException):
    """The checker asked what the transcript does not answer (a BaseException: checkers don't catch it)."""


class _Replayed:
    """Answers the checker's calls from the transcript, in order."""

    def __init__(self, calls: list):
        self.calls = calls
        self.position = 0
        self.opaque = False

    def __call__(self, *args, **kwargs):
        if self.position >= len(self.calls):
            raise Mismatch("the checker made more calls than the sandbox recorded")
        record = self.calls[self.position]
        self.position += 1
        if not isinstance(record, dict) or record.get("key") != digest(args, kwargs):
            raise Mismatch(f"call {self.position} of the checker does not match the recorded call")
        if "raised" in record:
            raise _rebuild({"raised": str(record["raised"]), "message": str(record.get("message", ""))})
        value = decode(record.get("returned"))
        self.opaque = self.opaque or _has_opaque(value)
        return value


def _has_opaque(value) -> bool:
    if isinstance(value, Opaque):
        return True
    if isinstance(value, list | tuple):
        return any(_has_opaque(item) for item in value)
    if isinstance(value, dict):
        return any(_has_opaque(item) for item in value.values())
    return False


@dataclass(frozen=True)
class Decision:
    """One exercise's status and the feedback that explains it (the first line goes into the CSV)."""

    status: str
    feedback: str


def replay(checker, report: dict) -> tuple[bool, str, bool]:
    """Run ``checker`` on the transcript in ``report``: ``(passed, feedback, had_opaque_values)``.

    Raises
    ------
    Mismatch
        If the transcript does not answer the clean checker's calls exactly.
    """
    from lecture12.checks import CheckFailed

    if not report.get("callable", True):
        subject, replayed = decode(report.get("value")), None
    else:
        calls = report.get("calls")
        if not isinstance(calls, list):
            raise Mismatch("the report holds no call transcript")
        subject = replayed = _Replayed(calls)
    try:
        result = checker(subject)
        passed, feedback = True, repr(result)
    except CheckFailed as failure:
        passed, feedback = False, str(failure)
    except (ValueError, TypeError) as error:  # undecodable values
        raise Mismatch(f"the transcript holds values that are not plain data ({error})") from None
    if replayed is not None and replayed.position != len(replayed.calls):
        raise Mismatch("the sandbox recorded calls the checker never made")
    return passed, feedback, bool(replayed and replayed.opaque)


def decide(outcome: Outcome, checker, static_delegation: list[str], *, timeout: float) -> Decision:
    """Decide the status of one exercise from all that is known about it (see the module docstring)."""
    from lecture12.checks._core import NOT_IMPLEMENTED

    if outcome.timed_out:
        return Decision(
            "timeout", f"your code ran longer than the time limit of {timeout:g} s and was stopped"
        )
    report = outcome.report
    if report is None:
        if outcome.problem:
            return Decision("error", f"the grader could not read your exercise's result: {outcome.problem}")
        return Decision("error", _ended(outcome.exit_status))
    violations = [v for v in report.get("violations", []) if isinstance(v, list) and len(v) == 2]
    changes = [str(c) for c in report.get("changes", [])]
    tampered = [str(what) for status, what in violations if status == "tampered"]
    if changes or tampered:
        lines = [f"your solution changed the course's code or the grader: {', '.join(changes + tampered)}"]
        lines.append("A solution may only define its function; the exercise scores 0.")
        return Decision("tampered", "\n".join(lines))
    delegated = list(dict.fromkeys(static_delegation + [str(d) for d in report.get("delegated", [])]))
    if delegated:
        return Decision(
            "delegated",
            f"your solution calls {', '.join(delegated)}, which already computes the answer: the exercise "
            "asks you to write it yourself (from the lecture's equations), so it scores 0.",
        )
    blocked = [str(what) for status, what in violations if status == "error"]
    if blocked:
        return Decision("error", f"your code tried something the grader does not allow: {'; '.join(blocked)}")
    if report.get("error"):
        return Decision("error", str(report["error"]))
    if int(report.get("printed", 0)) > OUTPUT_LIMIT:
        return Decision("error", f"your code printed more than {OUTPUT_LIMIT // 1024} KiB")
    try:
        passed, feedback, opaque = replay(checker, report)
    except Mismatch as mismatch:
        return Decision(
            "tampered", f"what your code reported does not match a clean run of the checker: {mismatch}"
        )
    verdict = report.get("verdict")
    sandbox_passed = isinstance(verdict, dict) and verdict.get("passed") is True
    if not opaque and sandbox_passed != passed:
        return Decision(
            "tampered",
            "the checker's verdict in your notebook's process differs from a clean run on the same answers: "
            "your code changed how the checker behaves",
        )
    if passed:
        return Decision("passed", feedback)
    if feedback.startswith(NOT_IMPLEMENTED):
        return Decision("not attempted", feedback)
    return Decision("failed", feedback)


def _ended(status: int) -> str:
    import os
    import signal

    if os.WIFSIGNALED(status):
        number = os.WTERMSIG(status)
        name = signal.Signals(number).name if number in signal.Signals._value2member_map_ else str(number)
        cause = {
            "SIGSEGV": " (often a recursion so deep it overflowed the C stack)",
            "SIGXCPU": " (it used more CPU time than the time limit)",
            "SIGKILL": " (killed, for example out of memory)",
        }.get(name, "")
        return f"your code crashed the grader's process with {name}{cause}"
    code = os.WEXITSTATUS(status) if os.WIFEXITED(status) else status
    return f"your code ended the process (exit status {code}, e.g. os._exit) before the check finished"
