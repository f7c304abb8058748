"""WCAG 2.1 AA in a real browser: axe-core over every slide of every deck, the decks' reduced
motion and image descriptions, the labelled slider, and a keyboard-only pass through chapter 3. (axe over
every chapter's outputs after Run All is part of the one whole-course walk over the student edition,
``test_browser_notebooks.py``.)

axe-core 4.14 comes from ./node_modules (``make install`` runs ``npm ci``) and is injected into the page:
nothing is fetched at run time. The rules are WCAG 2.0 and 2.1, levels A and AA (``browser.WCAG_TAGS``).
One Chromium for the module; one page per deck; one JupyterLab for the notebooks here.
Skipped when Chromium or axe-core is missing, except under ``CI=true``, where that is a failure.
"""

from __future__ import annotations

import json
import re
import shutil
from pathlib import Path

import pytest
from support import browser

pytestmark = [pytest.mark.browser, pytest.mark.slow]  # Chromium over every built deck and a JupyterLab

ROOT = Path(__file__).resolve().parents[1]
NOTEBOOK_DIR = ROOT / "notebooks"
NOTEBOOKS = sorted(NOTEBOOK_DIR.glob("[0-9][0-9]_*.ipynb"))
ARTIFACTS = ROOT / "test-artifacts"


@pytest.fixture(scope="module")
def chromium(chromium):
    """The module's Chromium (tests/conftest.py), once axe-core is there too."""
    browser.require_axe_and_browser()
    return chromium


# --- decks -------------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def decks(course_decks, chromium):
    built = course_decks.decks
    assert len(built) == len(NOTEBOOKS)
    return {Path(deck.path).stem: Path(deck.path) for deck in built}


def open_deck(chromium, path: Path, *, reduced_motion: str = "reduce"):
    page = chromium.new_page(viewport={"width": 1280, "height": 800}, reduced_motion=reduced_motion)
    page.route(
        "**/*",
        lambda route: (
            route.continue_() if route.request.url.startswith(("file:", "data:")) else route.abort()
        ),
    )
    page.goto(path.resolve().as_uri())
    page.wait_for_function("window.Reveal && Reveal.isReady()", timeout=20_000)
    page.wait_for_function("document.documentElement.getAttribute('data-mathjax') === 'done'", timeout=30_000)
    return page


_GO_TO_SLIDE = """(i) => {
  const slide = Reveal.getSlides()[i];
  const at = Reveal.getIndices(slide);
  Reveal.slide(at.h, at.v);
  while (Reveal.nextFragment()) {}
  return Reveal.getCurrentSlide() === slide;
}"""


@pytest.mark.parametrize("name", [path.stem for path in NOTEBOOKS])
def test_every_slide_of_the_deck_passes_axe_and_describes_its_images(chromium, decks, name):
    # reduced motion: no transition to wait for (test_decks_honour_reduced_motion checks that it is so)
    page = open_deck(chromium, decks[name])
    try:
        found = []
        count = page.evaluate("Reveal.getSlides().length")
        assert count >= 5
        for index in range(count):
            assert page.evaluate(_GO_TO_SLIDE, index)
            page.wait_for_timeout(30)
            for violation in browser.real_violations(browser.run_axe(page)):
                found.append({**violation, "where": f"slide {index + 1}/{count}:"})
        alts = page.evaluate(
            f"s => Array.from(document.querySelectorAll(s), {browser.TEXT_ALTERNATIVE})",
            ".slides img, .slides canvas[role=img]",
        )
    finally:
        page.close()
    assert not found, (
        f"{name}: {len(found)} WCAG violations over {count} slides\n{browser.describe_violations(found)}"
    )
    # axe accepts any alt; a figure needs one that says what it shows (nbconvert's placeholder does not)
    assert alts, f"{name}: no figure in the deck"
    for alt in alts:
        assert alt.strip() and alt != browser.PLACEHOLDER_ALT, (
            f"{name}: an image without a description: {alt!r}"
        )
        assert len(alt.split()) >= 4, f"{name}: {alt!r} does not say what the figure shows"


def test_the_scrubber_image_says_what_each_frame_shows(chromium, decks):
    page = open_deck(chromium, decks["03_pid"])
    try:
        index = page.evaluate(
            "Array.from(Reveal.getSlides()).indexOf(document.querySelector('.lecture12-scrubber').closest('section'))"
        )
        assert page.evaluate(_GO_TO_SLIDE, index)  # with its fragments shown: the scrubber may be one
        scrubber = page.locator(".lecture12-scrubber").first
        image, slider = scrubber.locator(".lecture12-image"), scrubber.locator("input[type=range]")
        assert image.get_attribute("role") == "img"
        caption = scrubber.locator(".lecture12-status")
        seen = []
        slider.focus()
        assert page.evaluate("document.activeElement.type") == "range"
        for _ in range(3):
            seen.append((image.get_attribute("aria-label"), caption.inner_text(), slider.input_value()))
            page.keyboard.press("ArrowRight")
        seen.append((image.get_attribute("aria-label"), caption.inner_text(), slider.input_value()))
    finally:
        page.close()
    alts = [alt for alt, _, _ in seen]
    assert len(set(alts)) == len(alts), f"the alt text does not follow the frame: {alts}"
    for alt, text, _ in seen:
        value = re.search(r"=\s*([-+]?\d+(?:\.\d+)?)", text).group(1)  # "Kd (damping) = 0.6 — ..."
        assert value in alt, f"the alt text {alt!r} does not name the value shown ({value})"


_MOVERS = ".reveal .slides section, .reveal .fragment, .reveal .progress span, .reveal .controls button"
_TRANSITIONS = f"""() => Array.from(document.querySelectorAll('{_MOVERS}'))
  .map(e => getComputedStyle(e))
  .map(s => Math.max(...s.transitionDuration.split(',').map(parseFloat),
                     ...s.animationDuration.split(',').map(parseFloat)))"""


def test_decks_honour_reduced_motion(chromium, decks):
    moving = open_deck(chromium, decks["03_pid"], reduced_motion="no-preference")
    still = open_deck(chromium, decks["03_pid"], reduced_motion="reduce")
    try:
        assert max(moving.evaluate(_TRANSITIONS)) > 0, "reveal.js should animate without the preference"
        durations = still.evaluate(_TRANSITIONS)
        assert durations and max(durations) == 0, f"something still moves: {sorted(set(durations))}"
        # and a change of slide is finished at once
        still.keyboard.press("ArrowRight")
        assert still.evaluate("Reveal.getIndices().h") == 1
        moved = still.evaluate(
            "(() => { const s = Reveal.getCurrentSlide(); return getComputedStyle(s).transform; })()"
        )
        assert moved in ("none", "matrix(1, 0, 0, 1, 0, 0)")
    finally:
        moving.close()
        still.close()


# --- notebooks in JupyterLab ---------------------------------------------------------------------------

CONTROLS_CELL = """\
import ipywidgets as W
from lecture12.widgets.controls import IntSlider, LogSlider, Slider
gain = Slider(value=0.5, min=0.0, max=4.0, step=0.1, description="Kd (damping)", units="N s/m")
ratio = LogSlider(value=2.0, base=10, min=-2, max=3, step=0.05, description="Q/R ratio")
horizon = IntSlider(value=10, min=1, max=60, description="horizon N")
seen = W.HTML("none")
for control in (gain, ratio, horizon):
    control.observe(lambda change: setattr(seen, "value", repr(change["new"])), names="value")
W.VBox([gain, ratio, horizon, seen])"""


@pytest.fixture(scope="module")
def lab(tmp_path_factory, chromium):
    import nbformat

    folder = tmp_path_factory.mktemp("lab-notebooks")
    for path in NOTEBOOKS:
        shutil.copy(path, folder / path.name)
    notebook = nbformat.v4.new_notebook(cells=[nbformat.v4.new_code_cell(CONTROLS_CELL)])
    notebook.metadata["kernelspec"] = {"name": "python3", "display_name": "Python 3", "language": "python"}
    nbformat.write(notebook, folder / "controls.ipynb")
    with browser.LabServer(folder) as server:
        yield server


def run_notebook(chromium, server, name: str):
    page = chromium.new_page(viewport={"width": 1280, "height": 1000})
    browser.open_notebook(page, server, name)
    browser.run_all_cells(page)
    errors = browser.errors_on_page(page)
    assert not errors, f"{name} shows errors:\n" + "\n---\n".join(errors)
    return page


def panel_selector(page) -> str:
    return f'[id="{page.evaluate("() => window.jupyterapp.shell.currentWidget.id")}"]'


def test_the_labelled_slider_is_named_and_answers_the_keyboard(chromium, lab):
    page = run_notebook(chromium, lab, "controls.ipynb")
    try:
        sliders = page.locator(".lecture12-slider input[type=range]")
        page.wait_for_function("() => document.querySelectorAll('.lecture12-slider input').length === 3")
        assert (
            browser.real_violations(
                browser.run_axe(page, {"include": [[f"{panel_selector(page)} .jp-OutputArea"]]})
            )
            == []
        )
        # the accessible name is the visible label; the value is read with its units
        gain = page.get_by_role("slider", name="Kd (damping)")
        assert gain.get_attribute("aria-valuetext") == "0.50 N s/m"
        seen = page.locator(".widget-html").last

        def press(control, key, expected_python, expected_text):
            control.focus()
            page.keyboard.press(key)
            page.wait_for_function(
                "([el, want]) => el.innerText.trim() === want", arg=[seen.element_handle(), expected_python]
            )
            assert control.get_attribute("aria-valuetext") == expected_text

        press(gain, "ArrowRight", "0.6", "0.60 N s/m")
        press(gain, "PageUp", "1.0", "1.00 N s/m")  # a tenth of the range
        press(gain, "End", "4.0", "4.00 N s/m")
        press(gain, "Home", "0.0", "0.00 N s/m")
        ratio = page.get_by_role("slider", name="Q/R ratio")
        press(ratio, "ArrowRight", "2.23872113857", "2.24")  # the value, not its exponent
        horizon = page.get_by_role("slider", name="horizon N")
        press(horizon, "ArrowLeft", "9", "9")
        # the keys moved the slider, not JupyterLab's cell selection
        assert page.evaluate("window.jupyterapp.shell.currentWidget.content.activeCellIndex") == 0
        # a visible focus ring when it is reached with the keyboard
        page.keyboard.press("Shift+Tab")
        page.keyboard.press("Tab")
        assert page.evaluate("document.activeElement.getAttribute('aria-valuetext')") == "9"
        outline = page.evaluate(
            "(() => { const s = getComputedStyle(document.activeElement);"
            " return [s.outlineStyle, parseFloat(s.outlineWidth)]; })()"
        )
        assert outline[0] != "none" and outline[1] >= 2, outline
        assert sliders.count() == 3
        page.locator(".jp-OutputArea").first.screenshot(path=str(ARTIFACTS / "a11y-labelled-sliders.png"))
    finally:
        page.close()
        lab.shutdown_kernels()


def cell_index(path: Path, tag: str) -> int:
    cells = json.loads(path.read_text())["cells"]
    return next(i for i, cell in enumerate(cells) if tag in cell.get("metadata", {}).get("tags", []))


_FOCUS = """() => { const e = document.activeElement;
  const cells = Array.from(document.querySelectorAll('.jp-Notebook .jp-Cell'));
  return {cell: cells.indexOf(e.closest('.jp-Cell')), output: !!e.closest('.jp-OutputArea'), tag: e.tagName,
          type: e.type || '', role: e.getAttribute('role') || '', name: e.getAttribute('aria-label')
          || (e.labels && e.labels[0] ? e.labels[0].innerText : '') || e.innerText || ''}; }"""


def tab_until(page, wanted, *, limit: int = 60) -> dict:
    """Press Tab until ``wanted(focus)`` holds for the focused element; returns its description."""
    path = []
    for _ in range(limit):
        page.keyboard.press("Tab")
        focus = page.evaluate(_FOCUS)
        path.append(f"{focus['tag']}[{focus['role'] or focus['type']}] cell {focus['cell']}")
        if wanted(focus):
            return focus
    raise AssertionError("never reached by Tab; the focus went: " + " -> ".join(path))


def test_chapter_3_by_keyboard_only(chromium, lab):
    path = NOTEBOOK_DIR / "03_pid.ipynb"
    demo, quiz = cell_index(path, "demo"), cell_index(path, "quiz")
    page = run_notebook(chromium, lab, path.name)
    try:
        # where a keyboard user is after Run All: the notebook has the focus, in command mode
        page.keyboard.press("Escape")
        page.evaluate("() => window.jupyterapp.shell.currentWidget.content.node.focus()")
        focus = tab_until(page, lambda f: f["cell"] == demo and f["output"])
        assert focus["role"] == "slider" or focus["type"] == "range", f"the first stop in the demo: {focus}"
        assert focus["name"].strip(), "the demo's first control has no accessible name"
        demo_cell = browser.cell_locator(page, demo)
        image = demo_cell.locator(".jp-OutputArea .lecture12-image").first
        status = demo_cell.locator(".jp-OutputArea [aria-live]").first  # (CodeMirror has one of its own)
        before = {
            "pixels": browser.picture_digest(image),
            "alt": image.get_attribute("aria-label"),
            "status": status.inner_text(),
        }
        value = page.evaluate(
            "document.activeElement.getAttribute('aria-valuetext') || document.activeElement.value"
        )
        for _ in range(3):
            page.keyboard.press("ArrowRight")
        page.wait_for_function(
            f"([el, before]) => ({browser.DIGEST})(el) !== before",
            arg=[image.element_handle(), before["pixels"]],
        )
        browser.wait_idle(page, settle=0.5)
        after_value = page.evaluate(
            "document.activeElement.getAttribute('aria-valuetext') || document.activeElement.value"
        )
        assert after_value != value, "the arrow keys did not move the control"
        assert status.inner_text() != before["status"], "the live status did not change"
        assert image.get_attribute("aria-label") != before["alt"], "the figure's description did not change"
        assert status.get_attribute("aria-live") == "polite"

        # on to the quiz: its first choice, then Check, all by keyboard
        focus = tab_until(page, lambda f: f["cell"] == quiz and f["type"] == "radio")
        assert focus["name"].strip(), "a quiz choice has no accessible name"
        page.keyboard.press("Space")
        focus = tab_until(page, lambda f: f["cell"] == quiz and f["tag"] == "BUTTON")
        assert focus["name"].strip().lower().startswith("check"), (
            f"the first button after the choices: {focus}"
        )
        page.keyboard.press("Enter")
        quiz_cell = browser.cell_locator(page, quiz)
        feedback = quiz_cell.locator(".lecture12-quiz-feedback").first
        feedback.wait_for(timeout=10_000)
        verdict = feedback.inner_text()
        assert len(verdict.split()) >= 3, f"no feedback after Check: {verdict!r}"
        quiz_cell.screenshot(path=str(ARTIFACTS / "a11y-keyboard-quiz.png"))
    finally:
        page.close()
        lab.shutdown_kernels()
