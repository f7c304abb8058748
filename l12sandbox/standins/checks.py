"""lecture12.checks is not available while grading (only solution cells run there)."""


class CheckFailed(AssertionError):
    """An exercise check failed (checks do not run in the sandbox; the grader runs them)."""


def __getattr__(name):
    raise AttributeError(f"lecture12.checks.{name} is not available while grading")
