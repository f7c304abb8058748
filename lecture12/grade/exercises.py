"""The course's exercises as data: per exercise, what would delegate it and how its points are split.

One entry per exercise of the chapter notebooks, keyed by the function the student writes (the first one
its solution cell defines; ``tests/test_exercises.py`` holds the table and the notebooks to each other).
Each entry names

- ``delegated``: the package functions and classes, public and internal, that already compute the answer.
  The sandbox edition (:mod:`lecture12.grade.edition`) makes every one of them refuse, and the trusted side
  (:mod:`lecture12.grade.copied`) refuses a pasted copy of their source;
- ``groups``: the case groups the exercise's points are split over, by weight. :data:`CHECKS` is the
  notebook's own checker (what the student ran), :data:`HIDDEN` the hidden cases
  (:mod:`lecture12.grade.hidden` draws them for every exercise that has this group, and only for those).

The points themselves are the chapter's: nbgrader's ``points`` on the exercise's check cell (1 when it
has none). A group earns its share when it passes; an exercise that is ``delegated``, ``timeout`` or
``error`` earns nothing (:func:`score`).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from types import MappingProxyType

__all__ = ["CHECKS", "EXERCISES", "HIDDEN", "Entry", "Group", "GroupScore", "entry", "score", "table"]


@dataclass(frozen=True)
class Group:
    """One case group of an exercise: its name in the gradebook, its weight, what it runs."""

    name: str
    weight: int
    what: str


#: the notebook's own checker, ``checks.check_<function>``: the cases the student could run
CHECKS = Group("checks", 1, "the checks of the notebook")
#: inputs the notebook never shows, drawn from the run's seed, against the instructor's solution
HIDDEN = Group("hidden", 1, "hidden cases, new every grading run")


@dataclass(frozen=True)
class Entry:
    """One exercise: the function the student writes, what would delegate it, its case groups."""

    function: str
    delegated: tuple[str, ...]
    groups: tuple[Group, ...]

    def shares(self, points: float) -> dict[str, float]:
        """Split the exercise's ``points`` over its groups by weight: ``{group name: points}``."""
        total = sum(group.weight for group in self.groups)
        return {group.name: points * group.weight / total for group in self.groups}


@dataclass(frozen=True)
class GroupScore:
    """What one case group of one student's exercise earned (a gradebook row carries one per group)."""

    name: str
    what: str
    passed: bool
    score: float
    max_score: float


_BOTH = (CHECKS, HIDDEN)


def table(*entries: Entry) -> Mapping[str, Entry]:
    """Key the entries by function, refusing a function twice and a group list without positive weights."""
    found: dict[str, Entry] = {}
    for item in entries:
        if item.function in found:
            raise ValueError(f"exercise {item.function!r} has two entries")
        names = [group.name for group in item.groups]
        if not names or len(set(names)) < len(names) or any(group.weight <= 0 for group in item.groups):
            raise ValueError(f"exercise {item.function!r}: groups must be distinct, with positive weights")
        found[item.function] = item
    return MappingProxyType(found)


#: function the student writes -> its entry, in the order of the chapters
EXERCISES: Mapping[str, Entry] = table(
    # Chapter 0: a feedback policy (any that holds the cart passes: no hidden cases)
    Entry(
        "hold_target",
        ("lecture12.PID", "lecture12.StateFeedback", "lecture12.tracking_law", "lecture12.pid_step"),
        (CHECKS,),
    ),
    # Chapter 1: one fixed pair of matrices
    Entry(
        "double_integrator_matrices",
        ("lecture12.double_integrator", "lecture12.linearize"),
        (CHECKS,),
    ),
    # Chapter 2
    Entry("p_closed_loop", ("lecture12.simulate",), _BOTH),
    # Chapter 3 (lab); the loops simulate closes: a controller's matrices, or a policy, on any plant
    Entry(
        "pid_loop",
        (
            "lecture12.simulate",
            "lecture12.PID",
            "lecture12.pid_step",
            "lecture12._stepping.run_linear_law",
            "lecture12._stepping.run_policy",
            "lecture12._stepping._linear_loop",
            "lecture12._stepping._sampled",
            "lecture12._stepping._runge_kutta",
        ),
        _BOTH,
    ),
    # Chapter 4
    Entry(
        "lyapunov_rate",
        (
            "lecture12.lyapunov_rate",
            "lecture12.lyapunov_decay_rate",
            "lecture12.lyapunov_certificate",
        ),
        _BOTH,
    ),
    # Chapter 5 (lab)
    Entry("closed_loop_matrix", ("lecture12.closed_loop",), _BOTH),
    Entry("is_exponentially_stable", ("lecture12.classify", "lecture12.lyapunov_certificate"), _BOTH),
    # Chapter 6
    Entry("tracking_control", ("lecture12.tracking_law", "lecture12.PID"), _BOTH),
    # Chapter 7: a design (many weights are right: no hidden cases)
    Entry("effort_limited_lqr", (), (CHECKS,)),
    # Chapter 8 (lab)
    Entry(
        "riccati_recursion",
        ("lecture12.riccati_recursion", "lecture12.dlqr", "lecture12.TimeVaryingFeedback"),
        _BOTH,
    ),
    # Chapter 9
    Entry("linearize_drone", ("lecture12.linearize",), _BOTH),
)


def entry(function: str) -> Entry:
    """Return the entry of exercise ``function``; a function with none is a ``KeyError`` naming the rest."""
    try:
        return EXERCISES[function]
    except KeyError:
        raise KeyError(
            f"function must be one of the exercises {sorted(EXERCISES)}, got {function!r}"
        ) from None


def score(function: str, points: float, passed: Mapping[str, bool]) -> tuple[GroupScore, ...]:
    """Return what each case group of ``function`` earned out of ``points``, given which groups ``passed``.

    A group missing from ``passed`` did not run and earns nothing.
    """
    shares = entry(function).shares(points)
    return tuple(
        GroupScore(
            group.name,
            group.what,
            passed.get(group.name) is True,
            shares[group.name] if passed.get(group.name) is True else 0.0,
            shares[group.name],
        )
        for group in entry(function).groups
    )
