"""lecture12.widgets is not available while grading (only solution cells run there)."""


def __getattr__(name):
    raise AttributeError(f"lecture12.widgets.{name} is not available while grading")
