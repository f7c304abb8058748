"""Every chapter in real Chromium + JupyterLab, as a student gets it: the course's one whole-course walk.

Each chapter of the student edition (written by ``lecture12.editions``) is opened and run with Run All, and
then:

- Run All reaches every cell: each unsolved exercise's check cell shows its hint, and every cell after it
  still runs; no cell shows a raw error or traceback;
- the outputs pass axe-core (WCAG 2.1 AA), and every figure has a description;
- each demo shows one live figure (not also a static image), and its first slider (else toggle buttons,
  else a checkbox) answers the keyboard with new pixels.

The instructor notebooks run headless under nbval. One JupyterLab server and one browser for the module
(``tests/support/browser.py``); each chapter gets a fresh page and its kernel is shut down afterwards.
Screenshots go to ``test-artifacts/``. Skipped when Chromium or axe-core is missing, except under ``CI=true``,
where that is a failure.
"""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest
from support import browser

from lecture12 import checks
from lecture12.chapter import Role, course_notebooks, read_chapter

pytestmark = [pytest.mark.browser, pytest.mark.slow]  # every chapter in JupyterLab and Chromium

ROOT = Path(__file__).resolve().parents[1]
ARTIFACTS = ROOT / "test-artifacts"
CHAPTERS = course_notebooks()
ERROR_STATUS = ".widget-html span[style*='b00020']"  # how Interactive.refresh shows an exception

_CELLS = """() => window.jupyterapp.shell.currentWidget.content.widgets.map(cell => ({
  type: cell.model.type,
  count: cell.model.type === 'code' ? cell.model.executionCount : null,
  output: cell.model.type === 'code' ? (cell.node.querySelector('.jp-OutputArea') || {}).innerText || '' : '',
}))"""


@pytest.fixture(scope="module")
def lab(tmp_path_factory, course_edition):
    playwright_api = browser.require_axe_and_browser()
    edition = tmp_path_factory.mktemp("student")
    shutil.copytree(course_edition, edition, dirs_exist_ok=True)  # Lab saves into what it serves
    with browser.LabServer(edition) as server, playwright_api.sync_playwright() as p:
        chromium = browser.launch_chromium(p)
        try:
            yield edition, server, chromium
        finally:
            chromium.close()


@pytest.mark.parametrize("number", sorted(CHAPTERS), ids=[CHAPTERS[n].stem for n in sorted(CHAPTERS)])
def test_the_student_runs_the_chapter_reads_it_and_drives_its_demo(lab, number):
    edition, server, chromium = lab
    name = CHAPTERS[number].name
    chapter = read_chapter(edition / name)
    ARTIFACTS.mkdir(exist_ok=True)
    page = chromium.new_page(viewport={"width": 1280, "height": 1000})
    try:
        browser.open_notebook(page, server, name)
        browser.run_all_cells(page)
        check_run_all_reaches_every_cell(page, name, chapter)
        check_outputs_pass_axe(page, name)
        check_demos(page, name, chapter)
    finally:
        page.screenshot(path=str(ARTIFACTS / f"student-{CHAPTERS[number].stem}.png"), full_page=True)
        page.close()
        server.shutdown_kernels()


def check_run_all_reaches_every_cell(page, name: str, chapter) -> None:
    # Run All stopping at a check cell would leave the cells after it without a count for good
    browser.wait_all_executed(page, timeout=180)
    cells = page.evaluate(_CELLS)
    assert len(cells) == len(chapter.cells)
    code = [i for i, cell in enumerate(cells) if cell["type"] == "code"]
    not_run = [i for i in code if not cells[i]["count"]]
    assert not not_run, f"{name}: Run All left cells {not_run} of {len(code)} code cells unexecuted"

    checked = chapter.cells_with(Role.CHECK)
    assert checked, f"{name} has no exercise"
    for cell in checked:
        hint = checks.HINTS[cell.checker.removeprefix("check_")]
        shown = cells[cell.index]["output"]
        assert f"not implemented yet: {hint}" in shown, f"{name} cell {cell.index}: {shown[:300]!r}"
    errors = browser.errors_on_page(page)
    assert not errors, f"{name} shows a raw error or traceback:\n" + "\n---\n".join(errors)
    checks_at = {cell.index for cell in checked}
    for i in code:
        if i not in checks_at:
            assert "CheckFailed" not in cells[i]["output"], f"{name} cell {i}: {cells[i]['output'][:300]!r}"
            assert "NotImplementedError" not in cells[i]["output"], f"{name} cell {i} needed an exercise"


def check_outputs_pass_axe(page, name: str) -> None:
    """axe-core over the chapter's outputs as Run All left them, and a real description on every figure."""
    panel = f'[id="{page.evaluate("() => window.jupyterapp.shell.currentWidget.id")}"]'
    outputs = f"{panel} .jp-OutputArea"
    pictures = f"{outputs} img, {outputs} canvas[role=img]"
    page.wait_for_function("s => document.querySelectorAll(s).length > 0", arg=pictures)
    found = browser.real_violations(browser.run_axe(page, {"include": [[outputs]]}))
    assert not found, (
        f"{name}: {len(found)} WCAG violations in the outputs\n{browser.describe_violations(found)}"
    )
    alts = page.evaluate(
        f"s => Array.from(document.querySelectorAll(s), {browser.TEXT_ALTERNATIVE})", pictures
    )
    assert alts, f"{name}: no figure in the outputs"
    for alt in alts:
        assert alt and alt != browser.PLACEHOLDER_ALT and len(alt.split()) >= 4, f"{name}: image alt {alt!r}"


def check_demos(page, name: str, chapter) -> None:
    demos = [cell.index for cell in chapter.cells_with(Role.DEMO)]
    assert demos, f"{name} has no cell tagged 'demo'"
    for index in demos:
        cell = browser.cell_locator(page, index)
        images = cell.locator(".lecture12-image")
        inline = cell.locator(".jp-RenderedImage img")
        assert images.count() == 1, f"{name} cell {index}: {images.count()} widget figures, expected one"
        assert inline.count() == 0, f"{name} cell {index}: the figure is also shown as a static image"
        failed = cell.locator(ERROR_STATUS)
        assert failed.count() == 0, f"{name} cell {index}: {failed.first.inner_text()}"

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
            pytest.fail(f"{name}: no demo has a slider, toggle buttons or a checkbox")
    stem = Path(name).stem
    cell.scroll_into_view_if_needed()
    image = cell.locator(".lecture12-image").first
    before = browser.picture_digest(image)
    before_png = image.screenshot(path=str(ARTIFACTS / f"{stem}-demo-before.png"))
    handle = cell.locator(browser.SLIDER_HANDLES).first if kind == "slider" else None
    state = browser.slider_state(handle) if handle else None
    for _ in range(3 if kind == "slider" else 1):
        act()
    page.wait_for_function(
        f"([el, before]) => ({browser.DIGEST})(el) !== before", arg=[image.element_handle(), before]
    )
    browser.wait_idle(page, settle=0.5)
    after_png = image.screenshot(path=str(ARTIFACTS / f"{stem}-demo-after.png"))
    if handle:
        assert browser.slider_state(handle)["now"] != state["now"], "the slider did not move"
    assert after_png != before_png, f"{name}: the figure's pixels did not change"
    assert not browser.errors_on_page(page)
    assert cell.locator(".lecture12-image").count() == 1
    assert cell.locator(ERROR_STATUS).count() == 0
