"""Instructor slide decks: one reveal.js deck per chapter, built from the chapter notebooks themselves.

``lecture12 slides OUTDIR`` (or :func:`build`) executes each chapter notebook in a fresh kernel whose
working directory is the notebook folder, so every figure is in the deck, and writes
``OUTDIR/NN_slug.html`` plus ``OUTDIR/index.html`` linking them. The decks work with no network:
reveal.js, MathJax and the fonts are copied from ``lecture12/assets/`` into ``OUTDIR/assets/``, and the
HTML is checked for any reference that a browser would fetch from the internet.

How a notebook becomes a deck:

- Slides come from each cell's ``metadata.slideshow.slide_type`` (``slide``, ``subslide``, ``fragment``,
  ``skip``, ``notes``); ``notes`` cells become speaker notes (press ``S`` in the deck).
- A demo cell builds a live widget, which a static page cannot run. After it executes, the builder asks
  the kernel for the scrubber of the cell's own value (``value.scrubber_html(dpi=150)``): the live
  widget's own slider and figure, fed with frames of its main parameter precomputed by the widget's own
  ``update``. That replaces the widget.
- A cell tagged ``quiz`` is rendered statically by :func:`lecture12.quiz.static_html` (the questions and
  their lettered choices); the answers and explanations, from :func:`lecture12.quiz.answer_notes`, go
  into the speaker notes. Any other widget output is
  rendered statically from the widget state, so the deck needs no ipywidgets JavaScript.
- Solution cells show the function's signature with each solution region hidden, unless
  ``show_solutions=True``. The notebook still runs in full, so the checker cells after them show their
  results. Instructor-only cells become speaker notes.
- The cells' roles come from :mod:`lecture12.chapter`, the one reading of a chapter notebook.

Builds are incremental: ``OUTDIR/.lecture12-slides.json`` records, per chapter, a hash of the notebook,
of every file of the ``lecture12`` package and of the options; a chapter whose hash has not changed is
skipped. Chapters that do need building run in parallel worker processes (one kernel each).

The package: ``_plan`` (which chapters, what is up to date, OUTDIR's manifest and index), ``_kernel``
(running a chapter and its demos' scrubbers), ``_static`` (widgets as static HTML), ``_deck`` (one deck,
with ``templates/``), ``_build`` (the build).
"""

from lecture12.chapter import BEGIN as SOLUTION_BEGIN
from lecture12.chapter import END as SOLUTION_END
from lecture12.chapter import course_notebooks as chapter_notebooks
from lecture12.slides._build import build
from lecture12.slides._deck import (
    HIDDEN_SOLUTION,
    MIN_ZOOM,
    external_resources,
    hide_solution,
    render_deck,
    slide_count,
)
from lecture12.slides._kernel import SCRUBBER_DPI, demo_scrubber
from lecture12.slides._plan import ASSETS, MANIFEST, Deck, SlideBuildError

__all__ = [
    "ASSETS",
    "HIDDEN_SOLUTION",
    "MANIFEST",
    "MIN_ZOOM",
    "SCRUBBER_DPI",
    "SOLUTION_BEGIN",
    "SOLUTION_END",
    "Deck",
    "SlideBuildError",
    "build",
    "chapter_notebooks",
    "demo_scrubber",
    "external_resources",
    "hide_solution",
    "render_deck",
    "slide_count",
]
