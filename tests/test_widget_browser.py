"""Every interactive in real JupyterLab + Chromium, from the keyboard only.

One generated notebook holds every chapter's widget. For each: the figure has a text alternative that
names the values, the status line is a polite live region, every control is reached with Tab (in order)
and shows a visible focus ring, and a key press on it changes the value, the picture and its alt text,
and the status line follows. Skipped when /usr/bin/chromium is missing, except under ``CI=true``.
"""

from __future__ import annotations

from pathlib import Path

import pytest
from support import browser

from lecture12.widgets import FACTORIES

pytestmark = [pytest.mark.browser, pytest.mark.slow]  # JupyterLab and Chromium

ARTIFACTS = Path(__file__).resolve().parents[1] / "test-artifacts"
NAMES = sorted(FACTORIES, key=lambda name: FACTORIES[name][1])

_FOCUS = """root => {
  const e = document.activeElement;
  const style = getComputedStyle(e);
  const ring = style.outlineStyle !== 'none' && parseFloat(style.outlineWidth) >= 1;
  return {cls: e.className || '', tag: e.tagName, ring, inside: root.contains(e)};
}"""


def _notebook(folder: Path) -> None:
    import nbformat

    cells = [nbformat.v4.new_code_cell("from lecture12 import widgets")]
    cells += [nbformat.v4.new_code_cell(f"widgets.{name}()") for name in NAMES]
    notebook = nbformat.v4.new_notebook(cells=cells)
    notebook.metadata["kernelspec"] = {"name": "python3", "display_name": "Python 3", "language": "python"}
    nbformat.write(notebook, folder / "every_widget.ipynb")


@pytest.fixture(scope="module")
def page(tmp_path_factory):
    playwright_api = browser.playwright_or_skip()
    folder = tmp_path_factory.mktemp("widgets")
    _notebook(folder)
    with browser.LabServer(folder) as server, playwright_api.sync_playwright() as p:
        chromium = browser.launch_chromium(p)
        try:
            page = chromium.new_page(viewport={"width": 1280, "height": 1000})
            browser.open_notebook(page, server, "every_widget.ipynb")
            browser.run_all_cells(page)
            errors = browser.errors_on_page(page)
            assert not errors, "\n".join(errors)
            # the page's kernel websocket is lecture12.wire's, Nagle off (as `lecture12 lab` serves it)
            assert "websocket TCP_NODELAY=1" in Path(server.log.name).read_text()
            yield page
        finally:
            chromium.close()


def _figure(page, cell):
    image = cell.locator(".lecture12-image")
    status = cell.locator(".lecture12-status")
    return image, status


def _changed(page, image, alt, status) -> None:
    """Wait until the alt text changed and the status line is its end (a status may stay the same: a
    push of 0.45 settles 0.04 from the target, as 0.40 does)."""
    try:
        page.wait_for_function(
            "([img, alt, st]) => { const now = img.getAttribute('aria-label');"
            " return now !== alt && now.endsWith(': ' + st.textContent); }",
            arg=[image.element_handle(), alt, status.element_handle()],
            timeout=10_000,
        )
    except Exception as error:
        focused = page.evaluate("document.activeElement.outerHTML")
        now = (image.get_attribute("aria-label"), status.inner_text(), focused)
        raise AssertionError(f"nothing changed after the key press: {now}") from error


@pytest.mark.parametrize("index", range(1, len(NAMES) + 1), ids=NAMES)
def test_keyboard_alt_text_and_live_status(page, index):
    name = NAMES[index - 1]
    cell = browser.cell_locator(page, index)
    cell.scroll_into_view_if_needed()
    image, status = _figure(page, cell)
    assert image.count() == 1 and status.count() == 1 and image.get_attribute("role") == "img"
    assert status.get_attribute("role") == "status" and status.get_attribute("aria-live") == "polite"
    alt, text = image.get_attribute("aria-label"), status.inner_text()
    assert alt and text and alt.endswith(text.strip()), (alt, text)

    # Tab walks through the widget's controls in order; each shows a focus ring
    toggles = ".widget-toggle-buttons button, .widget-checkbox input"
    controls = cell.locator(f"{browser.SLIDER_HANDLES}, {toggles}")
    count = controls.count()
    assert count >= 1
    widget = cell.locator(".lecture12-interactive").element_handle()
    controls.first.focus()
    reached = []
    for _ in range(4 * count + 4):
        focus = widget.evaluate(_FOCUS)
        if not focus["inside"]:
            break
        if "noUi-handle" in focus["cls"] or focus["tag"] in ("BUTTON", "INPUT"):
            assert focus["ring"], f"{name}: {focus} has no visible focus"
            reached.append(focus["cls"] or focus["tag"])
        page.keyboard.press("Tab")
    assert len(reached) == count, f"{name}: Tab reached {len(reached)} of {count} controls"

    # operate the first control from the keyboard: the picture, its alt text and the status line follow
    first = controls.first
    first.focus()
    pixels = browser.picture_digest(image)
    if first.evaluate("(e, sliders) => e.matches(sliders)", browser.SLIDER_HANDLES):
        state = browser.slider_state(first)
        page.keyboard.press("ArrowLeft" if state["now"] >= state["max"] else "ArrowRight")
    else:
        if first.evaluate("e => e.tagName") == "BUTTON":
            controls.nth(1).focus()
        page.keyboard.press("Space")
    _changed(page, image, alt, status)
    assert browser.picture_digest(image) != pixels
    assert image.get_attribute("aria-label").endswith(status.inner_text().strip())
    ARTIFACTS.mkdir(exist_ok=True)
    cell.screenshot(path=str(ARTIFACTS / f"widget-keyboard-{name}.png"))
