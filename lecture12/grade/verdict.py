"""One exercise's status, decided in the trusted grader: the course's checker runs here, on a proxy.

The checker (from the installed package) calls a stand-in for the student's function; each call's
arguments go to the sandbox as plain data and its plain-data result comes back
(:class:`lecture12.grade.sandbox.Session`). After the notebook's own checker passes, the student's
function is also run on hidden cases (:mod:`lecture12.grade.hidden`) drawn from the run's seed and
compared with the instructor's reference solution, which never leaves this process. :func:`decide`
turns all of that, and how the sandbox's child ended, into one :class:`Decision`.
"""

from __future__ import annotations

import enum
import os
import signal
import struct
from dataclasses import dataclass

import numpy as np

from lecture12.grade.exercises import CHECKS, HIDDEN
from lecture12.grade.sandbox import Limits
from lecture12.grade.session import Broken, Session

__all__ = ["STATUSES", "Decision", "Status", "decide"]


class Status(str, enum.Enum):
    """What became of one exercise: the gradebook's ``status`` column, one of these values exactly."""

    PASSED = "passed"
    FAILED = "failed"
    NOT_ATTEMPTED = "not attempted"
    ERROR = "error"
    TIMEOUT = "timeout"
    DELEGATED = "delegated"
    MISSING = "missing"

    def __str__(self) -> str:
        """Return the value itself (``passed``), as the gradebook writes it."""
        return self.value


#: every status, in the gradebook's order
STATUSES = tuple(status.value for status in Status)
#: the hidden group's message when every hidden case agreed
HIDDEN_PASSED = "every hidden case (not shown in the notebook)"
HIDDEN_RIGHT = "hidden cases: your function gives the right answer on every one (not shown in the notebook)"
#: the exit status of a child whose refusal of a package function could not be recorded
DENIAL_UNRECORDED = 75


@dataclass(frozen=True)
class Decision:
    """One exercise's status and the feedback that explains it (the first line goes into the CSV).

    ``passed`` says, for an exercise that ran to a verdict (``passed`` or ``failed``), which of its case
    groups passed: ``((group name, True or False), ...)``; it is empty for every other status.
    """

    status: Status
    feedback: str
    grader_error: bool = False
    passed: tuple[tuple[str, bool], ...] = ()

    def __post_init__(self):
        """Make ``status`` a :class:`Status`: a misspelt one fails here, loudly."""
        object.__setattr__(self, "status", Status(self.status))


class Ended(BaseException):
    """The exercise ended in the sandbox (a BaseException: checkers do not catch it)."""


def _rebuild(name: str, message: str) -> Exception:
    if name == "NotImplementedError":
        return NotImplementedError(message)
    return type(name, (Exception,), {"__module__": "builtins"})(message)


class Proxy:
    """Stands in for the student's function: every call runs in the sandbox.

    A checker's closed loop (declared with ``ahead`` in :mod:`lecture12.checks`) may first hand it the
    whole loop (:meth:`run_loop_ahead`): the sandbox then runs the loop with the student's function in
    one go, and the loop's calls here are answered from that run while their arguments agree bit for bit
    with the ones the sandbox used (the first call that does not, and every call after it, goes to the
    sandbox).
    """

    #: it runs in another process: a checker's ``call`` need not copy its arguments or silence it here
    remote = True

    def __init__(self, session: Session):
        self.session = session
        self.run: _Run | None = None

    def __call__(self, *args, **kwargs):
        run = self.run
        if run is not None:
            reply = run.answer(args, kwargs)
            if reply is None:
                self.run = None
            else:
                return _unpack(reply)
        try:
            reply = self.session.call(args, kwargs)
        except Broken as broken:
            raise Ended(str(broken)) from None
        return _unpack(reply)

    def run_loop_ahead(self, loop, arguments: tuple) -> None:
        """Run the closed ``loop`` in the sandbox, calling the function with ``arguments`` per sample."""
        self.run = None
        plan = _plan(loop, arguments)
        if plan is None:
            return
        try:
            run = self.session.ahead(plan[0], loop.x0.size, loop.t.size)
        except Broken as broken:
            raise Ended(str(broken)) from None
        if run is not None:
            self.run = _Run(loop.t, plan[1], run["states"], run["answers"])


def _unpack(reply: dict):
    if "returned" in reply:
        return reply["returned"]
    if reply["fatal"]:
        raise Ended(reply["message"])
    raise _rebuild(reply["raised"], reply["message"])


#: constants that may stand in a closed loop's call as they are (immutable plain values)
_CONSTANTS = (float, int, bool, str, type(None), np.float64)


def _plan(loop, arguments: tuple):
    """Return the loop as plain data for the sandbox and how this side rebuilds each argument (or None)."""
    from lecture12.checks import Sampled

    template, columns, types, rebuild = [], [], [], []
    for item in arguments:
        if type(item) is Sampled and item.part in ("time", "state", "entry"):
            template.append([item.part, item.index])
            rebuild.append((item.part, item.index))
        elif type(item) is Sampled and item.part == "signal":
            values = [item.of_time(time) for time in loop.t]
            kinds = {type(value) for value in values}
            if kinds not in ({float}, {np.float64}):
                return None
            template.append(["signal", len(columns)])
            rebuild.append(("signal", values))
            types.append("float" if kinds == {float} else "float64")
            columns.append(np.array(values, dtype=float))
        elif type(item) in _CONSTANTS:
            template.append(["value", item])
            rebuild.append(("value", item))
        else:
            return None
    plan = {
        "t": loop.t,
        "x0": loop.x0,
        "Phi": loop.Phi,
        "gamma_u": loop.gamma_u,
        "drive": loop.drive,
        "bound": loop.bound,
        "arguments": template,
        "columns": np.column_stack(columns) if columns else np.zeros((loop.t.size, 0)),
        "column_types": types,
    }
    return plan, rebuild


class _Run:
    """A closed loop's run in the sandbox, answering the loop's calls here in order."""

    def __init__(self, t, rebuild, states, answers):
        self.t, self.rebuild, self.states, self.answers = t, rebuild, states, answers
        self.next = 0

    def answer(self, args: tuple, kwargs: dict) -> dict | None:
        """Return the sandbox's answer to this call if it made the very same one next, else None."""
        k = self.next
        if kwargs or k >= len(self.answers) or len(args) != len(self.rebuild):
            return None
        x = self.states[k]
        for given, (part, detail) in zip(args, self.rebuild, strict=True):
            if part == "time":
                expected = self.t[k]
            elif part == "state":
                expected = x
            elif part == "entry":
                expected = x[detail]
            elif part == "signal":
                expected = detail[k]
            else:
                expected = detail
            if not _identical(given, expected):
                return None
        self.next = k + 1
        return self.answers[k]


def _identical(given, expected) -> bool:
    """Whether two call arguments are the same value of the same type, bit for bit."""
    kind = type(expected)
    if type(given) is not kind:
        return False
    if kind is np.ndarray:
        return (
            given.dtype == expected.dtype
            and given.shape == expected.shape
            and (given.tobytes() == expected.tobytes())
        )
    if kind is float or kind is np.float64:
        return struct.pack("<d", given) == struct.pack("<d", expected)
    return given == expected


def _run_checker(checker, session: Session, function: str, hidden, reference):
    """Run the checker and the hidden cases: ``(status, feedback, grader_error, passed)``.

    Each case group runs whatever the other gave (``passed`` maps a group's name to whether it passed),
    but a stub (``not attempted``) runs nothing more, and an exercise whose sandbox ended is ``error``.
    """
    from lecture12.checks import CheckFailed
    from lecture12.checks._core import NOT_IMPLEMENTED

    answer = session.answer
    if answer is None:
        return "error", "the grader could not read your exercise's first answer", False, ()
    error = answer.get("error")
    if error is not None:
        if type(error) is not str:
            return "error", "the sandbox sent a malformed first answer", False, ()
        return "error", error[:4000], False, ()
    if answer.get("callable") is True:
        subject = Proxy(session)
    else:
        from l12sandbox.plain import ProtocolError, decode

        try:
            subject = decode(answer.get("value"))
        except ProtocolError as error:
            return "error", f"the sandbox sent a malformed result ({str(error)[:200]})", False, ()
    outcomes = []  # (group, passed, message)
    try:
        outcomes.append((CHECKS.name, True, repr(checker(subject))))
    except CheckFailed as failure:
        text = str(failure)
        if text.startswith(NOT_IMPLEMENTED):
            return "not attempted", text, False, ()
        outcomes.append((CHECKS.name, False, text))
    except Ended as ended:
        return "error", str(ended), False, ()
    except Exception as error:  # noqa: BLE001 - a bug in the checker, not the student's doing
        return "error", f"grader error: the checker raised {type(error).__name__}: {error}", True, ()
    if hidden is not None:
        if reference is None:
            return "error", "grader error: the instructor's solution does not run: no hidden cases", True, ()
        try:
            problem = hidden(subject, reference) if callable(subject) else "your answer is not a function"
        except Ended as ended:
            return "error", str(ended), False, ()
        except CheckFailed as failure:
            problem = str(failure)
        except Exception as error:  # noqa: BLE001 - a bug in the hidden cases
            return "error", f"grader error: the hidden cases raised {type(error).__name__}: {error}", True, ()
        outcomes.append((HIDDEN.name, not problem, problem or HIDDEN_PASSED))
    passed = tuple((group, ok) for group, ok, _ in outcomes)
    if all(ok for _, ok in passed):
        return "passed", "\n  - and ".join(message for _, _, message in outcomes), False, passed
    failed_first = sorted(outcomes, key=lambda outcome: outcome[1])  # stable: the table's order otherwise
    messages = [HIDDEN_RIGHT if group == HIDDEN.name and ok else text for group, ok, text in failed_first]
    return "failed", "\n\n".join(messages), False, passed


def decide(slot, job: dict, checker, limits: Limits, *, hidden=None, reference=None) -> Decision:
    """Run one exercise in ``slot`` and decide its status (see the module docstring).

    Whatever the sandbox sends, the exercise ends here: every failure to read it is that exercise's
    ``error``, the child is always finished, and a sandbox whose exercise did not end cleanly is replaced
    before the next one.
    """
    session = slot.exercise(job)
    try:
        status, feedback, grader_error, passed = _run_checker(
            checker, session, job["function"], hidden, reference
        )
    except Exception as error:  # noqa: BLE001 - the boundary: nothing the sandbox sent may escape it
        status, feedback, grader_error = "error", f"grader error: {type(error).__name__}: {error}", True
        passed = ()
    finally:
        ended = session.finish()
    if ended.get("lost") or not ended.get("clean"):
        slot.stop()  # the next exercise gets a fresh sandbox
    if ended.get("lost"):
        return Decision("error", "your code ended the grader's sandbox (the sandbox was restarted)")
    raw = ended["status"]
    if os.WIFEXITED(raw) and os.WEXITSTATUS(raw) == DENIAL_UNRECORDED and not session.denied:
        return Decision(
            "delegated",
            "your solution called a package function that already computes the answer, after closing the "
            "grader's record of such calls: it scores 0.",
        )
    if session.denied:
        return Decision(
            "delegated",
            f"your solution calls {', '.join(session.denied)}, which already computes the answer: "
            "the exercise "
            "asks you to write it yourself (from the lecture's equations), so it scores 0.",
        )
    cpu = ended.get("cpu")
    signalled = os.WIFSIGNALED(raw) and os.WTERMSIG(raw) in (signal.SIGXCPU, signal.SIGKILL)
    if isinstance(cpu, float) and (cpu >= limits.cpu or (signalled and cpu >= limits.cpu - 1)):
        return Decision(
            "timeout", f"your code used more than the limit of {limits.cpu} CPU seconds and was stopped"
        )
    if ended.get("wall") is True:
        return Decision(
            "timeout", f"your code ran longer than the wall-clock cap of {limits.wall:g} s and was stopped"
        )
    if status == "error" and session.ended and not grader_error and os.WIFSIGNALED(raw):
        name = signal.Signals(os.WTERMSIG(raw)).name
        return Decision("error", f"your code crashed its process with {name} ({feedback})")
    return Decision(status, feedback, grader_error, passed)
