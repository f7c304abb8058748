"""lecture12.quiz is not available while grading (only solution cells run there)."""


def __getattr__(name):
    raise AttributeError(f"lecture12.quiz.{name} is not available while grading")
