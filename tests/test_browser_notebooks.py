"""Every chapter notebook in real Chromium + JupyterLab, the course's one whole-course walk: after Run All it
shows no error, its outputs pass axe-core (WCAG 2.1 AA) with a description on every figure, and its demo
answers the keyboard.

One JupyterLab server and one browser for the module (``tests/browser.py``); each notebook gets a fresh page
and its kernel is shut down afterwards. Screenshots go to ``test-artifacts/``. Skipped when Chromium or
axe-core is missing, except under ``CI=true``, where that is a failure.
"""

from __future__ import annotations

import os
from pathlib import Path

import browser
import pytest

from lecture12.chapter import Role, read_chapter

pytestmark = pytest.mark.browser

ROOT = Path(__file__).resolve().parents[1]
# LECTURE12_NOTEBOOK_DIR points the test at another folder of chapter notebooks (while developing)
NOTEBOOK_DIR = Path(os.environ.get("LECTURE12_NOTEBOOK_DIR", ROOT / "notebooks"))
NOTEBOOKS = sorted(NOTEBOOK_DIR.glob("[0-9][0-9]_*.ipynb"))
ERROR_STATUS = ".widget-html span[style*='b00020']"  # how Interactive.refresh shows an exception
ARTIFACTS = ROOT / "test-artifacts"


def demo_cells(path: Path) -> list[int]:
    """Indices of the chapter's demo cells, as the chapter model reads them."""
    return [cell.index for cell in read_chapter(path).cells_with(Role.DEMO)]


@pytest.fixture(scope="module")
def lab():
    playwright_api = browser.require_axe_and_browser()
    with browser.LabServer(NOTEBOOK_DIR) as server, playwright_api.sync_playwright() as p:
        chromium = browser.launch_chromium(p)
        try:
            yield server, chromium
        finally:
            chromium.close()


@pytest.mark.parametrize("path", NOTEBOOKS, ids=[p.stem for p in NOTEBOOKS])
def test_notebook_runs_and_its_demo_answers_the_keyboard(lab, path):
    server, chromium = lab
    ARTIFACTS.mkdir(exist_ok=True)
    page = chromium.new_page(viewport={"width": 1280, "height": 1000})
    try:
        check_notebook(page, server, path)
    finally:
        page.screenshot(path=str(ARTIFACTS / f"{path.stem}-page.png"), full_page=True)
        page.close()
        server.shutdown_kernels()


def check_outputs_pass_axe(page, path: Path) -> None:
    """axe-core over the notebook's outputs as Run All left them, and a real description on every figure."""
    panel = f'[id="{page.evaluate("() => window.jupyterapp.shell.currentWidget.id")}"]'
    outputs = f"{panel} .jp-OutputArea"
    page.wait_for_function(f"() => document.querySelectorAll('{outputs} img').length > 0")
    found = browser.real_violations(browser.run_axe(page, {"include": [[outputs]]}))
    assert not found, (
        f"{path.name}: {len(found)} WCAG violations in the outputs\n{browser.describe_violations(found)}"
    )
    alts = page.evaluate(
        f"Array.from(document.querySelectorAll('{outputs} img'), i => i.getAttribute('alt'))"
    )
    for alt in alts:
        assert alt and alt != browser.PLACEHOLDER_ALT and len(alt.split()) >= 4, (
            f"{path.name}: image alt {alt!r}"
        )


def check_notebook(page, server, path: Path) -> None:
    browser.open_notebook(page, server, path.name)
    browser.run_all_cells(page)
    errors = browser.errors_on_page(page)
    assert not errors, f"{path.name} shows errors:\n" + "\n---\n".join(errors)
    check_outputs_pass_axe(page, path)
    demos = demo_cells(path)
    assert demos, f"{path.name} has no cell tagged 'demo'"
    for index in demos:
        cell = browser.cell_locator(page, index)
        images = cell.locator("img.widget-image")
        inline = cell.locator(".jp-RenderedImage img")
        assert images.count() == 1, f"{path.name} cell {index}: {images.count()} widget figures, expected one"
        assert inline.count() == 0, f"{path.name} cell {index}: the figure is also shown as a static image"
        failed = cell.locator(ERROR_STATUS)
        assert failed.count() == 0, f"{path.name} cell {index}: {failed.first.inner_text()}"

    # the first demo with a slider (else toggle buttons, else a checkbox): operate it with the keyboard
    for index in demos:
        cell = browser.cell_locator(page, index)
        kind, act = browser.keyboard_actuator(page, cell)
        if kind == "slider":
            break
    else:
        for index in demos:
            cell = browser.cell_locator(page, index)
            kind, act = browser.keyboard_actuator(page, cell)
            if kind:
                break
        else:
            pytest.fail(f"{path.name}: no demo has a slider, toggle buttons or a checkbox")
    cell.scroll_into_view_if_needed()
    image = cell.locator("img.widget-image").first
    before_src = image.get_attribute("src")
    before_png = image.screenshot(path=str(ARTIFACTS / f"{path.stem}-demo-before.png"))
    handle = cell.locator(browser.SLIDER_HANDLES).first if kind == "slider" else None
    state = browser.slider_state(handle) if handle else None
    for _ in range(3 if kind == "slider" else 1):
        act()
    page.wait_for_function(
        "([img, src]) => img.getAttribute('src') !== src", arg=[image.element_handle(), before_src]
    )
    browser.wait_idle(page, settle=0.5)
    after_png = image.screenshot(path=str(ARTIFACTS / f"{path.stem}-demo-after.png"))
    if handle:
        assert browser.slider_state(handle)["now"] != state["now"], "the slider did not move"
    assert after_png != before_png, f"{path.name}: the figure's pixels did not change"
    assert not browser.errors_on_page(page)
    assert cell.locator("img.widget-image").count() == 1
    assert cell.locator(ERROR_STATUS).count() == 0
