"""One deck: a chapter executed, its cells turned into slide content, exported with the deck template.

The cells' roles come from :mod:`lecture12.chapter`: demos get their scrubber, quizzes a static rendering
with the answer in the speaker notes, solutions their region hidden, instructor-only cells go to the
speaker notes. The page is checked for anything a browser would fetch from the network.
"""

from __future__ import annotations

import copy
import re
from pathlib import Path

from lecture12.chapter import Chapter, Role, read_chapter, replace_regions, solution_regions
from lecture12.slides._kernel import Executed, execute
from lecture12.slides._plan import TEMPLATES, SlideBuildError
from lecture12.slides._static import widget_html

SLIDE_WIDTH, SLIDE_HEIGHT = 1280, 760
#: a slide too tall for the screen is zoomed out down to this factor; past it, the slide scrolls
MIN_ZOOM = 0.7
HIDDEN_SOLUTION = "solution hidden: build the slides with --show-solutions"
TEMPLATE = "lecture12_reveal.html.j2"
_WIDGET_VIEW = "application/vnd.jupyter.widget-view+json"


def render_deck(
    notebook_path, *, chapter: int, show_solutions: bool = False, timeout: int = 600
) -> tuple[str, str, int]:
    """Execute one chapter notebook and return ``(html, title, number of slides)`` of its deck.

    The HTML refers to its assets as ``assets/...``: write it next to a copy of ``lecture12/assets``.

    Raises
    ------
    lecture12.chapter.ChapterError
        If a cell of the notebook is malformed (an unknown slide type, broken solution markers, ...).
    SlideBuildError
        If the kernel dies or the deck would fetch from the network.
    """
    path = Path(notebook_path)
    model = read_chapter(path)
    notebook = copy.deepcopy(model.notebook)
    executed = execute(model, notebook, path.parent, timeout)
    prepare(notebook, model, executed, show_solutions=show_solutions, quiz_chapter=chapter)
    page = _strip_style_comments(_export(notebook, model.title))
    found = external_resources(page)
    if found:
        raise SlideBuildError(f"the deck would fetch from the network: {', '.join(sorted(set(found))[:5])}")
    return page, model.title, slide_count(notebook)


def slide_count(notebook) -> int:
    """How many slides reveal.js shows for a notebook: one per ``slide`` or ``subslide`` start.

    The first cell that is neither ``skip`` nor ``notes`` always starts a slide, as in nbconvert.
    """
    count = 0
    for cell in notebook.cells:
        slide_type = cell.metadata.get("slideshow", {}).get("slide_type", "-")
        if slide_type in {"skip", "notes"}:
            continue
        if count == 0 or slide_type in {"slide", "subslide"}:
            count += 1
    return count


def prepare(
    notebook, chapter: Chapter, executed: Executed, *, show_solutions: bool, quiz_chapter: int | None = None
) -> None:
    """Turn the executed ``notebook`` (a copy of ``chapter.notebook``) into slide content, in place."""
    from nbformat.v4 import new_markdown_cell, new_output

    cells = []
    for cell, model in zip(notebook.cells, chapter.cells, strict=True):
        quiz_number = quiz_chapter if quiz_chapter is not None else chapter.number
        if model.index in executed.scrubbers:
            cell.outputs = [new_output("display_data", data={"text/html": executed.scrubbers[model.index]})]
        elif model.role is Role.QUIZ:
            from lecture12 import quiz

            cell.outputs = [new_output("display_data", data={"text/html": quiz.static_html(quiz_number)})]
        elif cell.cell_type == "code":
            cell.outputs = _static_outputs(cell.outputs, executed, quiz=False)
        if model.role is Role.SOLUTION and not show_solutions:
            _hide_solution(cell, model)
        if model.role is Role.INSTRUCTOR:
            cell.metadata["slideshow"] = {"slide_type": "notes"}
        cells.append(cell)
        if model.role is Role.QUIZ:
            from lecture12 import quiz

            notes = new_markdown_cell(quiz.answer_notes(quiz_number))
            notes.metadata["slideshow"] = {"slide_type": "notes"}
            cells.append(notes)
    notebook.cells = cells
    notebook.metadata.pop("widgets", None)


def _static_outputs(outputs, executed: Executed, *, quiz: bool) -> list:
    from nbformat.v4 import new_output

    kept = []
    for output in outputs:
        view = output.get("data", {}).get(_WIDGET_VIEW)
        if view is None:
            kept.append(output)
            continue
        page = widget_html(view.get("model_id", ""), executed.widget_state, executed.widget_buffers)
        if quiz:
            page = f"<div class='lecture12-quiz'>{page}</div>"
        if page:
            kept.append(new_output("display_data", data={"text/html": page}))
    return kept


def hide_solution(source: str) -> str:
    r"""Return the source with each solution region (markers included) replaced by ``...``.

    Raises
    ------
    lecture12.chapter.ChapterError
        If the markers are unbalanced (a ``ValueError``).

    Examples
    --------
    >>> print(hide_solution("def f(x):\n    ### BEGIN SOLUTION\n    return 2 * x\n    ### END SOLUTION"))
    def f(x):
        ...  # solution hidden: build the slides with --show-solutions
    """
    return _hidden_source(source, solution_regions(source, where="source"))


def _hidden_source(source: str, regions) -> str:
    if not regions:
        return f"# {HIDDEN_SOLUTION}"
    hidden = replace_regions(source, regions, lambda region, indent: f"{indent}...  # {HIDDEN_SOLUTION}\n")
    return hidden.rstrip("\n")


def _hide_solution(cell, model) -> None:
    if cell.cell_type == "code":
        cell.source = _hidden_source(model.source, model.regions)
        cell.outputs = []
    else:
        cell.source = f"<p class='lecture12-solution-hidden'>({HIDDEN_SOLUTION})</p>"


def _export(notebook, title: str) -> str:
    from jinja2 import FileSystemLoader
    from nbconvert import SlidesExporter

    exporter = SlidesExporter(
        template_file=TEMPLATE,
        extra_loaders=[FileSystemLoader(TEMPLATES)],
        reveal_url_prefix="assets/reveal.js",
        reveal_theme="white",
        reveal_transition="slide",
        reveal_number="c/t",
        reveal_width=str(SLIDE_WIDTH),
        reveal_height=str(SLIDE_HEIGHT),
        embed_images=True,
    )
    notebook.metadata["title"] = title
    resources = {"metadata": {"name": title}, "lecture12": {"min_zoom": MIN_ZOOM}}
    page, _ = exporter.from_notebook_node(notebook, resources=resources)
    return page


_FETCHED = re.compile(
    r"""<(?:script|img|iframe|source|video|audio|embed|track|input)\b[^>]*?\s(?:src|data-src|poster)\s*=\s*["']?\s*((?:https?:)?//[^"'\s>]+)"""
    r"""|<link\b[^>]*?\shref\s*=\s*["']?\s*((?:https?:)?//[^"'\s>]+)"""
    r"""|\bsrcset\s*=\s*["'][^"']*?((?:https?:)?//[^"'\s,]+)"""
    r"""|url\(\s*["']?\s*((?:https?:)?//[^"')\s]+)"""
    r"""|@import\s+["']((?:https?:)?//[^"']+)"""
    r"""|\bimport\s*(?:[^;'"]*?\bfrom\s*)?["']((?:https?:)?//[^"']+)""",
    re.IGNORECASE,
)


def external_resources(page: str) -> list[str]:
    """List the URLs in an HTML page that a browser would fetch from another host when showing it.

    Links a person may click (``<a href>``) are not fetched and are not listed.

    Examples
    --------
    >>> external_resources('<script src="https://cdn.example/x.js"></script><a href="https://a.example">a</a>')
    ['https://cdn.example/x.js']
    """
    return [next(group for group in match.groups() if group) for match in _FETCHED.finditer(page)]


_STYLE = re.compile(r"(<style\b[^>]*>)(.*?)(</style>)", re.IGNORECASE | re.DOTALL)
_CSS_COMMENT = re.compile(r"/\*.*?\*/", re.DOTALL)


def _strip_style_comments(page: str) -> str:
    """Drop the comments of inline style sheets: JupyterLab's carry credits with URLs, and weigh ~30 kB."""
    return _STYLE.sub(lambda m: m.group(1) + _CSS_COMMENT.sub("", m.group(2)) + m.group(3), page)
