"""One exercise's conversation with its child in a sandbox: the first answer, then one result per call.

Every message read back is capped in size, carries the exercise's id and is checked against its schema
(:mod:`l12sandbox.protocol`, :mod:`l12sandbox.plain`); anything else raises :class:`Broken`, which ends
that exercise only, and the slot starts a fresh sandbox before the next one. What the student's code was
refused is read from its own denial pipe, which the student cannot take back.
"""

from __future__ import annotations

import json
import os
import select
import signal
import socket
import time

import numpy as np

from l12sandbox import plain
from l12sandbox.protocol import (
    FAST_KINDS,
    RESULT_LIMIT,
    Job,
    ProtocolError,
    Report,
    read_message,
    write_message,
)

__all__ = ["Broken", "Session", "read_line"]

#: bytes of names of refused package functions (what the edition's stand-in writes on the denial pipe)
_DENIAL_LIMIT = 64 << 10


class Broken(Exception):
    """What a sandbox sent back is not a valid answer (too large, malformed, or it ended)."""


def read_line(sock: socket.socket, deadline: float, limit: int = 4096) -> dict | None:
    """One JSON line from the worker's control socket (None when it is late, too long or not JSON)."""
    data = b""
    while not data.endswith(b"\n"):
        left = deadline - time.monotonic()
        if left <= 0:
            return None
        ready, _, _ = select.select([sock], [], [], left)
        if not ready:
            return None
        try:
            chunk = sock.recv(limit)
        except OSError:
            return None
        if not chunk or len(data) + len(chunk) > limit:
            return None
        data += chunk
    try:
        message = json.loads(data)
    except ValueError:
        return None
    return message if type(message) is dict else None


class Session:
    """One exercise's conversation with its child: the first answer, then one result per call."""

    def __init__(self, slot, job: Job, *, job_w: int, result_r: int, denial_r: int):
        self.slot, self.job, self.job_w, self.result_r, self.denial_r = slot, job, job_w, result_r, denial_r
        self.busy = 0.0  # seconds the child took to answer: the wall-clock cap counts only these
        self.walled = False
        self.ended = False
        self.broken = False  # a reply was not a valid answer: the slot restarts before the next exercise
        self.denied: list[str] = []
        self.printed = 0
        self.ended_report: dict | None = None
        try:
            _send(job_w, job.to_message())
            self.answer = self._read(("error", "callable"))
        except Broken:
            self.answer = None
            self.ended = True

    def _read(self, fields) -> dict:
        try:
            return self._checked(fields)
        except Broken:
            self.broken = True
            raise

    def _checked(self, fields) -> dict:
        start = time.monotonic()
        self.deadline = start + max(0.0, self.slot.limits.wall - self.busy)
        ready, _, _ = select.select([self.result_r], [], [], self.deadline - start)
        try:
            if not ready:
                raise Broken("no answer within the wall-clock cap")
            message = _with_deadline(lambda: read_message(self.result_r, RESULT_LIMIT), self)
        except Broken:
            self.walled = True
            raise
        except (ProtocolError, ValueError, UnicodeDecodeError, OSError, RecursionError) as error:
            raise Broken(f"the sandbox sent a malformed result ({str(error)[:200]})") from None
        finally:
            self.busy += time.monotonic() - start
        if message is None:
            raise Broken("the sandbox ended before it answered")
        if type(message) is not dict or not any(key in message for key in fields):
            raise Broken("the sandbox sent a result that is not an answer")
        if message.get("id") != self.job.id or type(message.get("id")) is not int:
            raise Broken("the sandbox sent a result for another exercise")
        printed = message.get("printed", 0)
        self.printed = printed if type(printed) is int else 0
        return message

    def call(self, args: tuple, kwargs: dict) -> dict:
        """Send one call and return its checked reply: ``{"returned": value}`` or ``{"raised": ...}``."""
        if self.ended:
            raise Broken("the exercise already ended")
        try:
            _send(self.job_w, {"id": self.job.id, "call": plain.encode(args), "kwargs": plain.encode(kwargs)})
        except OSError:
            self.ended = True
            raise Broken("the sandbox ended before it answered") from None
        try:
            reply = self._read(("returned", "raised"))
        except Broken:
            self.ended = True
            raise
        if "returned" in reply:
            try:
                return {"returned": plain.decode(reply["returned"])}
            except ProtocolError as error:
                self.ended = self.broken = True
                raise Broken(f"the sandbox sent a malformed result ({str(error)[:200]})") from None
        raised, message = reply.get("raised"), reply.get("message", "")
        if type(raised) is not str or type(message) is not str:
            self.ended = self.broken = True
            raise Broken("the sandbox sent a malformed result (raised)")
        if reply.get("fatal") is True:
            self.ended = True
        return {"raised": raised[:80], "message": message[:4000], "fatal": reply.get("fatal") is True}

    def ahead(self, plan: dict, states: int, size: int) -> dict | None:
        """Have the child run a closed loop in one go (see :func:`l12sandbox.ahead.run_ahead`).

        ``plan`` holds the loop's arrays and how each call's arguments are read off the sample; the loop
        has ``size`` samples of ``states`` states. Returns the checked run: ``states`` (S, n) float64,
        ``answers`` (what each of the first S calls returned, or raised), or None when the child could
        not run it. A reply of the wrong shape, type or size raises :class:`Broken`.
        """
        if self.ended:
            raise Broken("the exercise already ended")
        try:
            _send(self.job_w, {"id": self.job.id, "ahead": plain.encode(plan)})
        except OSError:
            self.ended = True
            raise Broken("the sandbox ended before it answered") from None
        try:
            reply = self._read(("ahead",))
            run = _checked_run(reply["ahead"], states, size)
        except Broken:
            self.ended = self.broken = True
            raise
        if run is not None and run["answers"] and run["answers"][-1].get("fatal"):
            self.ended = True
        return run

    def finish(self) -> dict:
        """End the exercise; return how the child ended (``status``, ``cpu``, ``wall``), or ``lost``.

        Always safe to call, once or more; the first call reads the refusals and the worker's report.
        """
        if self.ended_report is not None:
            return self.ended_report
        for fd in (self.job_w, self.result_r):
            try:
                os.close(fd)
            except OSError:
                pass
        slot = self.slot
        report = None
        try:
            if self.walled:
                slot.control.sendall(f"kill {self.job.id}\n".encode())  # the worker kills the child now
            line = read_line(slot.control, time.monotonic() + slot.limits.wall + 30)
            report = Report.from_message(line, self.job.id)
        except (OSError, ProtocolError, AttributeError):
            report = None
        self.denied = self._refusals()
        if report is None:
            slot.stop()  # the worker died (a child killed it), hung or sent another's report: a fresh one
            self.ended_report = {"lost": True}
        else:
            self.ended_report = {
                "status": report.status,
                "cpu": report.cpu,
                "wall": self.walled or report.wall,
                "clean": not self.broken and not self.walled and not report.wall,
            }
        return self.ended_report

    def _refusals(self) -> list[str]:
        """Return the package functions the child was refused, read from its denial pipe once it ended."""
        os.set_blocking(self.denial_r, False)
        data = b""
        try:
            while len(data) < _DENIAL_LIMIT:
                chunk = os.read(self.denial_r, _DENIAL_LIMIT)
                if not chunk:
                    break
                data += chunk
        except OSError:
            pass
        finally:
            os.close(self.denial_r)
        names = []
        for line in data.decode("ascii", "replace").splitlines():
            if line.startswith("lecture12.") and line.replace(".", "").replace("_", "").isalnum():
                if line not in names and len(names) < 20:
                    names.append(line[:200])
        return names


def _checked_raise(raised, message, fatal) -> dict:
    if type(raised) is not str or type(message) is not str or type(fatal) is not bool:
        raise Broken("the sandbox sent a malformed result (raised)")
    return {"raised": raised[:80], "message": message[:4000], "fatal": fatal}


def _checked_run(run, states: int, size: int) -> dict | None:
    """Check a closed loop's run as the sandbox sent it (exact types and shapes); rebuild each answer."""
    if run is None:
        return None
    if type(run) is not dict or set(run) != {"states", "values", "kinds", "last"}:
        raise Broken("the sandbox sent a malformed closed-loop run")
    try:
        x, values, kinds = (plain.decode(run[key]) for key in ("states", "values", "kinds"))
    except ProtocolError as error:
        raise Broken(f"the sandbox sent a malformed closed-loop run ({str(error)[:200]})") from None
    last = run["last"]
    if not (
        type(x) is np.ndarray
        and x.dtype == np.float64
        and x.ndim == 2
        and 1 <= x.shape[0] <= size
        and x.shape[1] == states
        and type(values) is np.ndarray
        and values.dtype == np.float64
        and values.shape in ((x.shape[0],), (x.shape[0] - 1,))
        and type(kinds) is np.ndarray
        and kinds.dtype == np.uint8
        and kinds.shape == values.shape
        and (last is None) == (values.size == x.shape[0])
        and bool(np.all(kinds < len(FAST_KINDS)))
    ):
        raise Broken("the sandbox sent a closed-loop run of the wrong shape or type")
    answers = []
    for value, kind in zip(values.tolist(), kinds.tolist(), strict=True):
        name = FAST_KINDS[kind]
        if name == "int" and not (value == int(value) and abs(value) <= 2**53):
            raise Broken("the sandbox sent a closed-loop run with a malformed int")
        answers.append({"returned": _FAST[name](value)})
    if last is not None:
        if type(last) is not dict:
            raise Broken("the sandbox sent a malformed closed-loop run (last)")
        if "returned" in last:
            try:
                answers.append({"returned": plain.decode(last["returned"])})
            except ProtocolError as error:
                raise Broken(f"the sandbox sent a malformed result ({str(error)[:200]})") from None
        else:
            answers.append(_checked_raise(last.get("raised"), last.get("message", ""), last.get("fatal")))
    return {"states": x, "answers": answers}


#: how each fast kind of answer is rebuilt from its float
_FAST = {
    "float": float,
    "int": lambda value: int(value),
    "float64": np.float64,
    "array0": lambda value: np.array(value),
    "array1": lambda value: np.array([value]),
    "array11": lambda value: np.array([[value]]),
}


def _send(fd: int, message) -> None:
    write_message(fd, message)


def _with_deadline(read, session: Session):
    """Run ``read`` with the session's deadline as an alarm (a child that sends half a message)."""

    def expire(signum, frame):
        raise Broken("the sandbox stopped in the middle of a result")

    left = session.deadline - time.monotonic()
    if left <= 0:
        raise Broken("no answer before the wall-clock limit")
    previous = signal.signal(signal.SIGALRM, expire)
    signal.setitimer(signal.ITIMER_REAL, left)
    try:
        return read()
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, previous)
