"""Raised in the grader's sandbox by the package functions that already compute an exercise.

Each refusal is written at once to the denial pipe (fd 3), which only the trusted grader reads: student
code cannot take back a refusal by changing anything in this process.
"""

import os

_DENIAL_FD = 3


class NotAvailableWhileGrading(RuntimeError):
    """A package function that does an exercise's job was called while grading."""


def denied(name):
    """Record and refuse a call of ``name``."""
    try:
        os.write(_DENIAL_FD, f"{name}\n".encode())
    except OSError:
        os._exit(75)  # the record cannot be written: the exercise ends, and the grader says why
    raise NotAvailableWhileGrading(
        f"{name} computes the answer of an exercise, so it is not available while grading: "
        "write it yourself from the lecture's equations"
    )
