"""The code that runs inside the grader's sandbox, and the protocol both sides speak.

Only :mod:`l12sandbox.protocol` and :mod:`l12sandbox.plain` are imported by the trusted grader
(:mod:`lecture12.grade`); the rest (:mod:`~l12sandbox.worker`, :mod:`~l12sandbox.child`,
:mod:`~l12sandbox.ahead`, the stand-ins under ``standins/``) runs only inside a sandbox. It imports the
standard library, numpy and the sandbox edition of lecture12, and holds no checker, reference solution,
hidden case or quiz answer.
"""
