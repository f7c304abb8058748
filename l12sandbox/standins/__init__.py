"""Modules the sandbox edition of lecture12 holds in place of the real ones (copied in by the grader)."""
