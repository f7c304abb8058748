"""Instructor slide decks: one reveal.js deck per chapter, built from the chapter notebooks themselves.

``lecture12 slides OUTDIR`` (or :func:`build`) executes each chapter notebook in a fresh kernel whose
working directory is the notebook folder, so every figure is in the deck, and writes
``OUTDIR/NN_slug.html`` plus ``OUTDIR/index.html`` linking them. The decks work with no network:
reveal.js, MathJax and the fonts are copied from ``lecture12/assets/`` into ``OUTDIR/assets/``, and the
HTML is checked for any reference that a browser would fetch from the internet.

How a notebook becomes a deck:

- Slides come from each cell's ``metadata.slideshow.slide_type`` (``slide``, ``subslide``, ``fragment``,
  ``skip``, ``notes``); ``notes`` cells become speaker notes (press ``S`` in the deck).
- A cell tagged ``demo`` builds a live widget, which a static page cannot run. After it executes, the
  builder asks the kernel for ``Interactive.latest.scrubber_html()``: a range input over frames of the
  widget's main parameter, precomputed by the widget's own ``update``. That replaces the widget.
- A cell tagged ``quiz`` is rendered statically by :func:`lecture12.quiz.static_html` (the questions and
  their lettered choices); the answers and explanations, from :func:`lecture12.quiz.answer_notes`, go
  into the speaker notes. Any other widget output is
  rendered statically from the widget state, so the deck needs no ipywidgets JavaScript.
- Cells tagged ``solution`` show the function's signature with the body between ``### BEGIN SOLUTION``
  and ``### END SOLUTION`` hidden, unless ``show_solutions=True``. The notebook still runs in full, so
  the checker cells after them show their results.

Builds are incremental: ``OUTDIR/.lecture12-slides.json`` records, per chapter, a hash of the notebook,
of every file of the ``lecture12`` package and of the options; a chapter whose hash has not changed is
skipped. Chapters that do need building run in parallel worker processes (one kernel each).
"""

from __future__ import annotations

import hashlib
import html
import json
import multiprocessing
import os
import re
import tempfile
import time
from collections.abc import Iterable
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass
from pathlib import Path

__all__ = [
    "Deck",
    "SlideBuildError",
    "build",
    "chapter_notebooks",
    "external_resources",
    "hide_solution",
    "render_deck",
    "slide_count",
]

PACKAGE = Path(__file__).resolve().parent
ASSETS = PACKAGE / "assets"
MANIFEST = ".lecture12-slides.json"
#: bump when the deck format changes in a way the hashed inputs do not show
FORMAT_VERSION = 1
#: dots per inch of the scrubber frames: the widgets draw at 100 dpi for a laptop screen
SCRUBBER_DPI = 150
SLIDE_WIDTH, SLIDE_HEIGHT = 1280, 760
#: a slide too tall for the screen is zoomed out down to this factor; past it, the slide scrolls
MIN_ZOOM = 0.7
KERNEL_NAME = "python3"
SOLUTION_BEGIN, SOLUTION_END = "### BEGIN SOLUTION", "### END SOLUTION"
HIDDEN_SOLUTION = "solution hidden: build the slides with --show-solutions"

_NOTEBOOK_NAME = re.compile(r"^(\d{1,3})_[\w\-]+\.ipynb$")
_WIDGET_VIEW = "application/vnd.jupyter.widget-view+json"


class SlideBuildError(RuntimeError):
    """A deck could not be built: a cell failed, a demo built no widget, or the page would need a network."""


@dataclass(frozen=True)
class Deck:
    """One chapter's deck in OUTDIR."""

    chapter: int
    title: str
    path: Path
    #: the number of slides reveal.js shows (horizontal slides and their vertical sub-slides)
    slides: int
    #: False when the deck was up to date and was not rebuilt
    built: bool
    #: build time in seconds (0 when skipped)
    seconds: float

    def __str__(self) -> str:
        what = f"built in {self.seconds:.1f} s" if self.built else "unchanged, skipped"
        return f"chapter {self.chapter}: {self.path.name} ({self.slides} slides) {what}"


# --- finding the chapters -------------------------------------------------------------------------


def chapter_notebooks(notebook_dir) -> dict[int, Path]:
    """The chapter notebooks of a folder, ``{chapter number: path}``, from their ``NN_slug.ipynb`` names.

    A ``NN_index.ipynb`` landing page is not a chapter when another notebook has the same number.
    """
    folder = Path(notebook_dir)
    if not folder.is_dir():
        raise ValueError(f"notebook_dir: expected a folder of chapter notebooks, got {str(folder)!r}")
    found: dict[int, list[Path]] = {}
    for path in sorted(folder.glob("*.ipynb")):
        if _NOTEBOOK_NAME.match(path.name):
            found.setdefault(int(path.name.split("_", 1)[0]), []).append(path)
    chapters = {}
    for number, paths in found.items():
        if len(paths) > 1:
            paths = [p for p in paths if not p.stem.endswith("_index")]
        if len(paths) != 1:
            names = ", ".join(p.name for p in found[number])
            raise ValueError(f"notebook_dir: chapter {number} has more than one notebook: {names}")
        chapters[number] = paths[0]
    return dict(sorted(chapters.items()))


def _select(notebooks: dict[int, Path], chapters) -> dict[int, Path]:
    if chapters is None:
        if not notebooks:
            raise ValueError("notebook_dir: no chapter notebooks (NN_slug.ipynb) in it")
        return notebooks
    if isinstance(chapters, str | bytes) or not isinstance(chapters, Iterable):
        raise TypeError(f"chapters: expected None or a list of chapter numbers, got {chapters!r}")
    wanted = list(chapters)
    for number in wanted:
        if not isinstance(number, int) or isinstance(number, bool):
            raise TypeError(f"chapters: expected integer chapter numbers, got {number!r}")
    missing = [n for n in wanted if n not in notebooks]
    if missing:
        raise ValueError(f"chapters: no notebook for chapter(s) {missing}; available: {sorted(notebooks)}")
    return {n: notebooks[n] for n in sorted(set(wanted))}


# --- the build ------------------------------------------------------------------------------------


def build(
    notebook_dir,
    outdir,
    *,
    chapters=None,
    show_solutions: bool = False,
    jobs: int | None = None,
    force: bool = False,
    timeout: int = 600,
) -> list[Deck]:
    """Build a reveal.js deck for each chapter notebook into ``outdir``, plus ``outdir/index.html``.

    Parameters
    ----------
    notebook_dir : path
        The folder of ``NN_slug.ipynb`` chapter notebooks. Their kernels run with it as working directory.
    outdir : path
        Where the decks, their ``assets/`` and ``index.html`` go (created if missing).
    chapters : list of int, optional
        Only these chapter numbers (default: every chapter notebook of ``notebook_dir``).
    show_solutions : bool
        Show the exercise solutions (cells tagged ``solution``); hidden by default.
    jobs : int, optional
        How many chapters to build at once (default: the number of CPUs, at most 2).
    force : bool
        Rebuild even the chapters whose notebook and package code have not changed.
    timeout : int
        Seconds one cell may run.

    Returns
    -------
    list of Deck
        One per selected chapter, in chapter order, saying whether it was rebuilt.

    Raises
    ------
    SlideBuildError
        If a chapter failed to build (after the others were built and the index written).
    """
    if not isinstance(show_solutions, bool):
        raise TypeError(f"show_solutions: expected True or False, got {show_solutions!r}")
    if jobs is not None and (not isinstance(jobs, int) or jobs < 1):
        raise ValueError(f"jobs: expected a positive integer or None, got {jobs!r}")
    if isinstance(timeout, bool) or not isinstance(timeout, int) or timeout < 1:
        raise ValueError(f"timeout: expected a positive number of seconds, got {timeout!r}")
    selected = _select(chapter_notebooks(notebook_dir), chapters)
    outdir = Path(outdir)
    if outdir.exists() and not outdir.is_dir():
        raise ValueError(
            f"outdir: expected a folder (or a path to create one at), got the file {str(outdir)!r}"
        )
    outdir.mkdir(parents=True, exist_ok=True)
    _copy_assets(outdir / "assets")

    manifest = _read_manifest(outdir)
    package = _package_digest()
    decks: dict[int, Deck] = {}
    todo = []
    for number, path in selected.items():
        key = _build_key(path, package, show_solutions)
        entry = manifest.get(str(number))
        target = outdir / f"{path.stem}.html"
        if (
            not force
            and entry
            and entry.get("key") == key
            and entry.get("file") == target.name
            and target.is_file()
        ):
            decks[number] = Deck(number, entry["title"], target, entry["slides"], False, 0.0)
        else:
            todo.append((number, str(path), str(target), key, show_solutions, timeout))

    failures = []
    for result in _run(todo, jobs):
        if "error" in result:
            failures.append(result["error"])
            continue
        number = result["chapter"]
        old = manifest.get(str(number), {}).get("file")
        if old and old != Path(result["target"]).name:
            (outdir / old).unlink(missing_ok=True)
        manifest[str(number)] = {
            "key": result["key"],
            "file": Path(result["target"]).name,
            "title": result["title"],
            "slides": result["slides"],
            "show_solutions": result["show_solutions"],
        }
        _write_manifest(outdir, manifest)
        decks[number] = Deck(
            number, result["title"], Path(result["target"]), result["slides"], True, result["seconds"]
        )
    _write_index(outdir, manifest)
    if failures:
        raise SlideBuildError("\n\n".join(failures))
    return [decks[n] for n in sorted(decks)]


def _run(todo: list[tuple], jobs: int | None):
    """Build the chapters in ``todo``, in worker processes when there are several."""
    workers = min(jobs or min(2, os.cpu_count() or 1), len(todo))
    if workers <= 1:
        for job in todo:
            yield _build_job(job)
        return
    # spawn, not fork: the parent may hold threads (a Jupyter kernel's, pytest's) that fork would copy
    with ProcessPoolExecutor(max_workers=workers, mp_context=multiprocessing.get_context("spawn")) as pool:
        futures = [pool.submit(_build_job, job) for job in todo]
        for future in as_completed(futures):
            yield future.result()


def _build_job(job: tuple) -> dict:
    """Build one chapter (in a worker process); errors come back as text, which always pickles."""
    number, path, target, key, show_solutions, timeout = job
    start = time.perf_counter()
    try:
        page, title, slides = render_deck(
            path, chapter=number, show_solutions=show_solutions, timeout=timeout
        )
    except Exception as error:  # reported with the chapter's name by build()
        return {"error": f"chapter {number} ({Path(path).name}): {type(error).__name__}: {error}"}
    temporary = Path(target).with_suffix(".html.part")
    temporary.write_text(page, encoding="utf-8")
    temporary.replace(target)
    return {
        "chapter": number,
        "target": target,
        "key": key,
        "title": title,
        "slides": slides,
        "show_solutions": show_solutions,
        "seconds": time.perf_counter() - start,
    }


# --- one deck -------------------------------------------------------------------------------------


def render_deck(
    notebook_path, *, chapter: int, show_solutions: bool = False, timeout: int = 600
) -> tuple[str, str, int]:
    """Execute one chapter notebook and return ``(html, title, number of slides)`` of its deck.

    The HTML refers to its assets as ``assets/...``: write it next to a copy of ``lecture12/assets``.
    """
    import nbformat

    path = Path(notebook_path)
    notebook = nbformat.read(path, as_version=4)
    _check_slide_types(notebook, path)
    scrubbers, widget_state, widget_buffers = _execute(notebook, path.parent, timeout)
    _prepare(notebook, chapter, scrubbers, widget_state, widget_buffers, show_solutions)
    title = _title(notebook, path.stem)
    page = _strip_style_comments(_export(notebook, title))
    found = external_resources(page)
    if found:
        raise SlideBuildError(f"the deck would fetch from the network: {', '.join(sorted(set(found))[:5])}")
    return page, title, slide_count(notebook)


def _check_slide_types(notebook, path: Path) -> None:
    allowed = {"slide", "subslide", "fragment", "skip", "notes", "-"}
    for index, cell in enumerate(notebook.cells):
        slide_type = cell.metadata.get("slideshow", {}).get("slide_type", "-")
        if slide_type not in allowed:
            raise ValueError(
                f"{path.name}: cell {index} has slideshow.slide_type {slide_type!r}; "
                f"expected one of {sorted(allowed)}"
            )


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


def _tags(cell) -> set[str]:
    return set(cell.metadata.get("tags", []))


def _kernel_env() -> dict[str, str]:
    """The kernel's environment: the course's (one BLAS thread), this package first, inline figures."""
    from lecture12.cli import kernel_environment

    env = kernel_environment()
    env["PYTHONPATH"] = os.pathsep.join(p for p in (str(PACKAGE.parent), env.get("PYTHONPATH")) if p)
    # pytest and headless shells set MPLBACKEND=Agg, which would keep figures out of the outputs
    env["MPLBACKEND"] = "module://matplotlib_inline.backend_inline"
    env.setdefault("PYDEVD_DISABLE_FILE_VALIDATION", "1")
    return env


_SETUP_CODE = "%config InlineBackend.figure_formats = ['retina']"
_RESET_CODE = (
    "import lecture12.widgets._base as _l12_base\n_l12_base.Interactive.latest = None\ndel _l12_base"
)
_SCRUBBER_CODE = f"import lecture12.slides as _l12_slides\n_l12_slides._kernel_scrubber({SCRUBBER_DPI})"


def _execute(notebook, folder: Path, timeout: int):
    """Run every cell; after each ``demo`` cell, fetch its scrubber. Returns scrubbers and widget state."""
    from nbclient import NotebookClient
    from nbclient.exceptions import CellExecutionError
    from nbformat.v4 import new_code_cell

    client = NotebookClient(
        notebook,
        timeout=timeout,
        kernel_name=KERNEL_NAME,
        resources={"metadata": {"path": str(folder)}},
        allow_errors=False,
        store_widget_state=True,
    )

    def hidden(source: str, index: int):
        # execute_cell stores the cell it ran at nb.cells[index]: put the notebook's own cell back
        own = client.nb.cells[index]
        try:
            return client.execute_cell(new_code_cell(source), index, store_history=False)
        finally:
            client.nb.cells[index] = own

    # the kernel's stderr goes to a file, not the terminal (it greets with a warning on every start); it is
    # shown if the kernel dies
    with tempfile.TemporaryFile() as kernel_stderr:
        try:
            return _run_cells(client, hidden, stderr=kernel_stderr)
        except CellExecutionError:
            raise
        except Exception as error:
            kernel_stderr.seek(0)
            lines = kernel_stderr.read().decode(errors="replace").splitlines()
            log = "\n".join(line for line in lines if "without encryption" not in line).strip()
            if not log:
                raise
            message = f"{type(error).__name__}: {error}\nthe kernel said:\n{log[-3000:]}"
            raise SlideBuildError(message) from error


def _run_cells(client, hidden, *, stderr):
    notebook = client.nb
    scrubbers: dict[int, str] = {}
    with client.setup_kernel(env=_kernel_env(), stderr=stderr):
        reply = client.wait_for_reply(client.kc.kernel_info())
        if reply is not None and "language_info" in reply["content"]:
            notebook.metadata["language_info"] = reply["content"]["language_info"]
        if notebook.cells:
            hidden(_SETUP_CODE, 0)
        for index, cell in enumerate(notebook.cells):
            if cell.cell_type != "code":
                continue
            demo = "demo" in _tags(cell)
            if demo:
                hidden(_RESET_CODE, index)
            client.execute_cell(cell, index, execution_count=client.code_cells_executed + 1)
            if demo:
                result = hidden(_SCRUBBER_CODE, index)
                pages = [o["data"]["text/html"] for o in result.outputs if "text/html" in o.get("data", {})]
                if not pages:
                    raise SlideBuildError(f"cell {index} (tagged demo): the kernel returned no scrubber")
                scrubbers[index] = pages[-1]
    return scrubbers, client.widget_state, client.widget_buffers


def _kernel_scrubber(dpi: int | None = None):
    """Run inside the chapter's kernel: the scrubber of the widget the ``demo`` cell just built.

    The frames are drawn at ``dpi`` (a projector wants more pixels than a laptop screen); the widget is
    put back at its own resolution afterwards.
    """
    from IPython.display import HTML

    from lecture12.widgets._base import Interactive

    widget = Interactive.latest
    if widget is None:
        raise RuntimeError(
            "the cell tagged 'demo' built no lecture12 interactive "
            "(it should be one factory call such as widgets.p_gain())"
        )
    if not widget.main_parameter:
        raise RuntimeError(f"{type(widget).__name__} has no main_parameter for the deck's scrubber to sweep")
    own_dpi = widget.figure.get_dpi()
    try:
        if dpi and dpi != own_dpi:
            widget.figure.set_dpi(dpi)
            widget.invalidate()
        return HTML(widget.scrubber_html(values=_sweep(widget)))
    finally:
        if widget.figure.get_dpi() != own_dpi:
            widget.figure.set_dpi(own_dpi)
            widget.invalidate()


def _sweep(widget) -> list:
    """The values the scrubber shows: the widget's sweep snapped to its slider's step, plus its start value.

    A live slider with ``step=0.1`` can never show ``k = 0.835``, so the deck does not either; and the
    scrubber opens on exactly the frame the live widget opens on.
    """
    import math

    import ipywidgets

    control = widget.controls[widget.main_parameter]
    values = widget.sweep_values()
    step = getattr(control, "step", None)
    if not step or not isinstance(control, ipywidgets.FloatSlider | ipywidgets.FloatLogSlider):
        return values
    logarithmic = isinstance(control, ipywidgets.FloatLogSlider)

    def snap(value: float) -> float:
        position = math.log(value, control.base) if logarithmic else value
        position = control.min + round((position - control.min) / step) * step
        position = min(max(position, control.min), control.max)
        return float(round(control.base**position if logarithmic else position, 12))

    return sorted({snap(value) for value in values} | {float(control.value)})


def _prepare(notebook, chapter: int, scrubbers, widget_state, widget_buffers, show_solutions: bool) -> None:
    """Turn the executed notebook into slide content: scrubbers, static widgets, notes, hidden solutions."""
    from nbformat.v4 import new_markdown_cell, new_output

    cells = []
    for index, cell in enumerate(notebook.cells):
        tags = _tags(cell)
        if index in scrubbers:
            cell.outputs = [new_output("display_data", data={"text/html": scrubbers[index]})]
        elif "quiz" in tags:
            from lecture12 import quiz

            cell.outputs = [new_output("display_data", data={"text/html": quiz.static_html(chapter)})]
        elif cell.cell_type == "code":
            outputs = []
            for output in cell.outputs:
                view = output.get("data", {}).get(_WIDGET_VIEW)
                if view is None:
                    outputs.append(output)
                    continue
                page = _widget_html(view.get("model_id", ""), widget_state, widget_buffers)
                if page:
                    outputs.append(new_output("display_data", data={"text/html": page}))
            cell.outputs = outputs
        if "solution" in tags and not show_solutions:
            _hide_solution(cell)
        cells.append(cell)
        if "quiz" in tags:
            from lecture12 import quiz

            notes = new_markdown_cell(quiz.answer_notes(chapter))
            notes.metadata["slideshow"] = {"slide_type": "notes"}
            cells.append(notes)
    notebook.cells = cells
    notebook.metadata.pop("widgets", None)


def hide_solution(source: str) -> str:
    """The source with the lines between ``### BEGIN SOLUTION`` and ``### END SOLUTION`` replaced by ``...``.

    Examples
    --------
    >>> print(hide_solution("def f(x):\\n    ### BEGIN SOLUTION\\n    return 2 * x\\n    ### END SOLUTION"))
    def f(x):
        ...  # solution hidden: build the slides with --show-solutions
    """
    lines, inside, found = [], False, False
    for number, line in enumerate(source.splitlines(), start=1):
        marker = line.strip()
        if marker == SOLUTION_BEGIN:
            if inside:
                raise ValueError(f"source: line {number} opens a solution inside another one")
            inside = found = True
            lines.append(f"{line[: len(line) - len(line.lstrip())]}...  # {HIDDEN_SOLUTION}")
        elif marker == SOLUTION_END:
            if not inside:
                raise ValueError(f"source: line {number} closes a solution that was not opened")
            inside = False
        elif not inside:
            lines.append(line)
    if inside:
        raise ValueError(f"source: {SOLUTION_BEGIN!r} without {SOLUTION_END!r}")
    return "\n".join(lines) if found else f"# {HIDDEN_SOLUTION}"


def _hide_solution(cell) -> None:
    if cell.cell_type == "code":
        cell.source = hide_solution(cell.source)
        cell.outputs = []
    else:
        cell.source = f"<p class='lecture12-solution-hidden'>({HIDDEN_SOLUTION})</p>"


# --- widgets without JavaScript -------------------------------------------------------------------

_BOXES = {"VBoxModel", "HBoxModel", "BoxModel", "GridBoxModel", "AccordionModel", "TabModel", "StackModel"}
_CHOICES = {
    "RadioButtonsModel",
    "ToggleButtonsModel",
    "DropdownModel",
    "SelectModel",
    "SelectMultipleModel",
    "SelectionSliderModel",
}
_VALUES = {
    "FloatSliderModel",
    "IntSliderModel",
    "FloatLogSliderModel",
    "FloatRangeSliderModel",
    "IntRangeSliderModel",
    "BoundedFloatTextModel",
    "BoundedIntTextModel",
    "FloatTextModel",
    "IntTextModel",
    "TextModel",
    "TextareaModel",
    "ProgressModel",
    "FloatProgressModel",
    "IntProgressModel",
}


def _widget_html(model_id: str, state: dict, buffers: dict, depth: int = 0) -> str:
    """A static HTML rendering of a widget tree, from the widget state the kernel sent while executing.

    Text, HTML, choices (as a lettered list), values, images and output areas are drawn; buttons, which
    do nothing on a static page, and hidden widgets are left out.
    """
    model = state.get(model_id)
    if model is None or depth > 50:
        return ""
    layout = state.get(_model_ref(model.get("layout")), {})
    if layout.get("display") == "none" or layout.get("visibility") == "hidden":
        return ""
    name = model.get("_model_name", "")
    description = html.escape(str(model.get("description") or ""))
    if name in _BOXES:
        children = [_widget_html(_model_ref(c), state, buffers, depth + 1) for c in model.get("children", [])]
        flow = "display:flex;flex-wrap:wrap;gap:0.6em;align-items:center" if name == "HBoxModel" else ""
        return f"<div style='{flow}'>{''.join(children)}</div>"
    if name in {"HTMLModel", "HTMLMathModel"}:
        return f"<div>{description} {model.get('value', '')}</div>" if model.get("value") else ""
    if name == "LabelModel":
        return f"<div>{html.escape(str(model.get('value', '')))}</div>" if model.get("value") else ""
    if name in _CHOICES:
        items = "".join(
            f"<li>{html.escape(_unlettered(i, str(label)))}</li>"
            for i, label in enumerate(model.get("_options_labels", []))
        )
        return f"<div>{description}<ol type='A'>{items}</ol></div>"
    if name in {"CheckboxModel", "ToggleButtonModel"}:
        return f"<div>{'☑' if model.get('value') else '☐'} {description}</div>"
    if name in _VALUES:
        return f"<div>{description} <b>{html.escape(str(model.get('value', '')))}</b></div>"
    if name == "ImageModel":
        data = buffers.get(model_id, {}).get(("value",), {}).get("data")
        image_format = html.escape(str(model.get("format", "png")))
        return f"<img src='data:image/{image_format};base64,{data}'/>" if data else ""
    if name == "OutputModel":
        return "".join(_output_html(output) for output in model.get("outputs", []))
    return ""


def _unlettered(index: int, label: str) -> str:
    """``"B. text"`` -> ``"text"`` for the second choice: the lettered list puts the letter back."""
    prefix = f"{chr(ord('A') + index)}. "
    return label[len(prefix) :] if index < 26 and label.startswith(prefix) else label


def _model_ref(reference) -> str:
    return reference[len("IPY_MODEL_") :] if isinstance(reference, str) else ""


def _output_html(output: dict) -> str:
    if output.get("output_type") == "stream":
        return f"<pre>{html.escape(output.get('text', ''))}</pre>"
    data = output.get("data", {})
    if "text/html" in data:
        value = data["text/html"]
        return "".join(value) if isinstance(value, list) else value
    if "image/png" in data:
        return f"<img src='data:image/png;base64,{data['image/png']}'/>"
    if "text/plain" in data:
        return f"<pre>{html.escape(str(data['text/plain']))}</pre>"
    return ""


# --- HTML -----------------------------------------------------------------------------------------

_TEMPLATE_NAME = "lecture12_reveal.html.j2"
_TEMPLATE = """
{%- extends 'reveal/index.html.j2' -%}

{#- no jQuery, require.js or mermaid: they would come from CDNs, and the deck needs none of them -#}
{%- block html_head_js -%}{%- endblock html_head_js -%}
{%- block jupyter_widgets -%}{%- endblock jupyter_widgets -%}

{%- block html_head_js_mathjax -%}
<script>
window.MathJax = {
  tex: {
    inlineMath: [['$', '$'], ['\\\\(', '\\\\)']],
    displayMath: [['$$', '$$'], ['\\\\[', '\\\\]']],
    processEscapes: true,
    processEnvironments: true,
    tags: 'ams'
  },
  svg: {fontCache: 'local'},
  options: {enableMenu: false},
  startup: {
    pageReady: function () {
      return MathJax.startup.defaultPageReady().then(function () {
        document.documentElement.setAttribute('data-mathjax', 'done');
        if (window.Reveal && Reveal.isReady()) { Reveal.layout(); lecture12Fit(Reveal.getCurrentSlide()); }
      });
    }
  }
};
</script>
<script defer src="assets/mathjax/es5/tex-svg-full.js"></script>
{%- endblock html_head_js_mathjax -%}

{%- block body_header -%}
<body class="jp-Notebook" data-jp-theme-light="true" data-jp-theme-name="JupyterLab Light">
<link rel="stylesheet" href="assets/lecture12-slides.css">
<main>
<div class="reveal">
<div class="slides">
{%- endblock body_header -%}

{%- block footer_js -%}
<script src="assets/reveal.js/dist/reveal.js"></script>
<script src="assets/reveal.js/plugin/notes/notes.js"></script>
<script>
// Each slide's content goes in a box that is zoomed out (down to 70%) when it would not fit the screen.
document.querySelectorAll('.reveal .slides section').forEach(function (slide) {
  if (slide.querySelector('section')) { return; }
  var box = document.createElement('div');
  box.className = 'lecture12-fit';
  while (slide.firstChild) { box.appendChild(slide.firstChild); }
  slide.appendChild(box);
  // a notes cell after a fragment lands inside it, and reveal.js would show it only on that fragment
  box.querySelectorAll('.fragment aside.notes').forEach(function (notes) { box.appendChild(notes); });
});
window.lecture12Fit = function (slide) {
  var box = slide && slide.querySelector(':scope > .lecture12-fit');
  if (!box) { return; }
  var zoom = 1;
  box.style.zoom = '';
  while (slide.scrollHeight > slide.clientHeight + 1 && zoom > {{ resources.lecture12.min_zoom }}) {
    zoom = Math.round((zoom - 0.05) * 100) / 100;
    box.style.zoom = zoom;
  }
};
Reveal.on('ready', function (event) { lecture12Fit(event.currentSlide); });
Reveal.on('slidechanged', function (event) { lecture12Fit(event.currentSlide); });
window.addEventListener('load', function () { lecture12Fit(Reveal.getCurrentSlide()); });
Reveal.initialize({
  controls: true,
  progress: true,
  hash: true,
  center: false,
  transition: '{{ reveal_transition }}',
  slideNumber: '{{ reveal_number }}',
  width: {{ reveal_width }},
  height: {{ reveal_height }},
  margin: 0.04,
  plugins: [RevealNotes]
});
</script>
{%- endblock footer_js -%}
"""


def _export(notebook, title: str) -> str:
    from jinja2 import DictLoader
    from nbconvert import SlidesExporter

    exporter = SlidesExporter(
        template_file=_TEMPLATE_NAME,
        extra_loaders=[DictLoader({_TEMPLATE_NAME: _TEMPLATE})],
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
    """The URLs in an HTML page that a browser would fetch from another host when showing it.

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


def _title(notebook, fallback: str) -> str:
    for cell in notebook.cells:
        if cell.cell_type == "markdown":
            for line in cell.source.splitlines():
                if line.startswith("# "):
                    return line[2:].strip()
    return notebook.metadata.get("title", fallback)


# --- OUTDIR bookkeeping ---------------------------------------------------------------------------


def _copy_assets(target: Path) -> None:
    """Copy the vendored assets, rewriting only the files that differ (a rebuild stays cheap)."""
    for source in sorted(ASSETS.rglob("*")):
        if source.is_dir() or "__pycache__" in source.parts:
            continue
        destination = target / source.relative_to(ASSETS)
        data = source.read_bytes()
        if (
            destination.is_file()
            and destination.stat().st_size == len(data)
            and destination.read_bytes() == data
        ):
            continue
        destination.parent.mkdir(parents=True, exist_ok=True)
        destination.write_bytes(data)


def _package_digest() -> str:
    """A hash of every file of the lecture12 package: widgets, plots, quizzes, this builder, the assets."""
    from importlib.metadata import version

    # the versions, not the modules: importing nbconvert to read its version costs more than the hashing
    digest = hashlib.sha256(f"{FORMAT_VERSION}|{version('nbconvert')}|{version('nbclient')}".encode())
    for path in sorted(PACKAGE.rglob("*")):
        if path.is_file() and "__pycache__" not in path.parts and path.suffix != ".pyc":
            digest.update(str(path.relative_to(PACKAGE)).encode() + b"\0" + path.read_bytes() + b"\0")
    return digest.hexdigest()


def _build_key(notebook: Path, package: str, show_solutions: bool) -> str:
    digest = hashlib.sha256(notebook.read_bytes())
    digest.update(f"|{package}|solutions={show_solutions}".encode())
    return digest.hexdigest()


def _read_manifest(outdir: Path) -> dict:
    try:
        manifest = json.loads((outdir / MANIFEST).read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return {}
    return manifest.get("decks", {}) if isinstance(manifest, dict) else {}


def _write_manifest(outdir: Path, decks: dict) -> None:
    temporary = outdir / (MANIFEST + ".part")
    temporary.write_text(json.dumps({"format": FORMAT_VERSION, "decks": decks}, indent=1), encoding="utf-8")
    temporary.replace(outdir / MANIFEST)


def _write_index(outdir: Path, manifest: dict) -> None:
    rows = []
    for number in sorted(manifest, key=int):
        entry = manifest[number]
        if not (outdir / entry["file"]).is_file():
            continue
        solutions = " (solutions shown)" if entry.get("show_solutions") else ""
        rows.append(
            f"<tr><td>{int(number)}</td><td><a href='{html.escape(entry['file'])}'>"
            f"{html.escape(entry['title'])}</a>{solutions}</td><td>{int(entry['slides'])}</td></tr>"
        )
    page = f"""<!DOCTYPE html>
<html lang="en">
<head>
<meta charset="utf-8">
<title>Model-Based Control Basics: slide decks</title>
<style>
body {{ font-family: 'Source Sans Pro', Helvetica, Arial, sans-serif; max-width: 52em; margin: 2em auto;
       padding: 0 1em; font-size: 20px; color: #222; }}
table {{ border-collapse: collapse; width: 100%; }}
th, td {{ text-align: left; padding: 0.4em 0.6em; border-bottom: 1px solid #ddd; }}
td:first-child, td:last-child, th:first-child, th:last-child {{ text-align: right; width: 5em; }}
a {{ color: #1f5f99; }}
kbd {{ border: 1px solid #aaa; border-radius: 3px; padding: 0 0.3em; background: #f6f6f6; }}
</style>
<link rel="stylesheet" href="assets/reveal.js/dist/theme/fonts/source-sans-pro/source-sans-pro.css">
</head>
<body>
<h1>Model-Based Control Basics</h1>
<p>Instructor slide decks for CMU 16-831, Lecture 12, built from the course notebooks. They work offline.
In a deck: <kbd>→</kbd>/<kbd>Space</kbd> next, <kbd>S</kbd> speaker notes, <kbd>F</kbd> full screen,
<kbd>Esc</kbd> overview. Drag a demo's slider (or focus it and use the arrow keys) to scrub through its
precomputed frames.</p>
<table>
<tr><th>Chapter</th><th>Deck</th><th>Slides</th></tr>
{chr(10).join(rows)}
</table>
</body>
</html>
"""
    (outdir / "index.html").write_text(page, encoding="utf-8")
