"""A checker's closed loop, run inside the sandbox with the student's function called once per sample.

The trusted grader sends the loop (:class:`lecture12._stepping.HeldLoop`'s arrays) and how each call's
arguments are read off the sample. The loop is the sandbox edition's own copy of the one the grader runs,
so an honest run reaches the very states the grader's will; the grader answers its calls from this run
only where their arguments agree bit for bit, and calls again otherwise.
"""

from __future__ import annotations

from . import plain

__all__ = ["run_ahead"]

_ARRAY_KINDS = {(): 3, (1,): 4, (1, 1): 5}


def _fast_kind(value) -> int | None:
    """Return the code of ``value`` in :data:`FAST_KINDS`, or None when it must travel as plain data."""
    import numpy as np

    kind = type(value)
    if kind is float:
        return 0
    if kind is int:
        return 1 if abs(value) <= 2**53 else None
    if kind is np.float64:
        return 2
    if kind is np.ndarray and value.dtype.str == "<f8":
        return _ARRAY_KINDS.get(value.shape)
    return None


class _FloatingPoint:
    """numpy's floating-point settings (``np.errstate``): the student's around each call, the loop's between.

    In a ``with`` block it swaps them per call in one step (numpy's context variable, where it has one),
    so that the student's function sees its own settings, as in a call from the grader, and changes to
    them carry from one call to the next; leaving the block puts the student's back.
    """

    def __init__(self):
        try:
            from numpy._core.umath import _extobj_contextvar as var
        except ImportError:  # another numpy: the slower public calls
            var = None
        self.var = var
        self.saved = self._get()

    def _get(self):
        import numpy as np

        return self.var.get() if self.var is not None else np.geterr()

    def _set(self, value) -> None:
        import numpy as np

        if self.var is not None:
            self.var.set(value)
        else:
            np.seterr(**value)

    def __enter__(self):
        return self

    def student(self) -> None:
        self.outer = self._get()
        self._set(self.saved)

    def loop(self) -> None:
        self.saved = self._get()
        self._set(self.outer)

    def __exit__(self, *exc) -> None:
        self._set(self.saved)


class _Stop(BaseException):
    """Ends a closed loop run ahead (an answer the loop cannot step on, or a raise)."""


def run_ahead(fn, plan: dict, labels: set[str]) -> dict | None:
    """Run a checker's closed loop here, the student's function called once per sample (see below).

    ``plan`` is the loop (:class:`lecture12._stepping.HeldLoop`'s arrays, from the trusted grader) and
    how each call's arguments are read off the sample. The loop is the sandbox edition's own copy of the
    one the grader runs, so an honest run reaches the very states the grader's will; the grader answers
    its calls from this run only where their arguments agree bit for bit, and calls again otherwise.
    The run stops at the first answer that is not one finite number (it travels as plain data in
    ``last``) or that raised. Returns the states and answers, or None if the loop cannot run here.
    """
    import math

    import numpy as np

    from .child import _raised

    try:
        from lecture12._stepping import HeldLoop

        arrays = [plan[key] for key in ("t", "x0", "Phi", "gamma_u", "drive")]
        loop = HeldLoop(*arrays, float(plan["bound"]))
        columns, types = plan["columns"], plan["column_types"]
        template = plan["arguments"]
    except Exception:  # noqa: BLE001 - student code may have broken the edition: the grader calls instead
        return None
    states, values, kinds = [], [], []
    last = None
    settings = _FloatingPoint()  # the student's floating-point settings, swapped in around each call

    def arguments(k, time, x):
        out = []
        for item in template:
            part = item[0]
            if part == "time":
                out.append(time)
            elif part == "state":
                out.append(x.copy())
            elif part == "entry":
                out.append(x[item[1]])
            elif part == "signal":
                value = columns[k, item[1]]
                out.append(float(value) if types[item[1]] == "float" else value)
            else:
                out.append(item[1])
        return out

    def policy(time, x):
        nonlocal last
        k = len(states)
        args = arguments(k, time, x)
        state = x.copy()
        settings.student()
        try:
            result = fn(*args)
            kind = _fast_kind(result)
            if kind is None:
                last = {"returned": plain.encode(result)}
        except BaseException as failure:  # noqa: BLE001 - what the student's function raised
            last = _raised(failure, labels)
        finally:
            settings.loop()
        states.append(state)
        if last is not None:
            raise _Stop
        value = float(result) if kind < 3 else float(result.reshape(()))
        values.append(value)
        kinds.append(kind)
        if not math.isfinite(value):
            raise _Stop
        return value

    try:
        with settings:
            loop.run(policy)
    except _Stop:
        pass
    except Exception:  # noqa: BLE001 - the loop's own code failed (patched by student code): stop here
        pass
    if not states:
        return None
    n = len(states[0])
    return {
        "states": plain.encode(np.array(states, dtype=float).reshape(len(states), n)),
        "values": plain.encode(np.array(values, dtype=float)),
        "kinds": plain.encode(np.array(kinds, dtype=np.uint8)),
        "last": last,
    }
