"""The student edition in real Chromium + JupyterLab: Run All reaches every cell of every chapter.

A student who opens a chapter and presses Run All gets the whole chapter: each unsolved exercise's check
cell shows its hint, and every cell after it still runs, the demo's live figure included. One JupyterLab
server serves the edition (written by ``lecture12.editions``) for the whole module. Screenshots go to
``test-artifacts/``. Skipped when /usr/bin/chromium is missing, except under ``CI=true``.
"""

from __future__ import annotations

from pathlib import Path

import browser
import pytest

from lecture12 import checks, editions
from lecture12.chapter import Role, course_notebooks, read_chapter

pytestmark = pytest.mark.browser

ROOT = Path(__file__).resolve().parents[1]
ARTIFACTS = ROOT / "test-artifacts"
CHAPTERS = course_notebooks()

_CELLS = """() => window.jupyterapp.shell.currentWidget.content.widgets.map(cell => ({
  type: cell.model.type,
  count: cell.model.type === 'code' ? cell.model.executionCount : null,
  output: cell.model.type === 'code' ? (cell.node.querySelector('.jp-OutputArea') || {}).innerText || '' : '',
}))"""


@pytest.fixture(scope="module")
def lab(tmp_path_factory):
    playwright_api = browser.playwright_or_skip()
    edition = tmp_path_factory.mktemp("student")
    editions.write_student_edition(ROOT / "notebooks", edition)
    with browser.LabServer(edition) as server, playwright_api.sync_playwright() as p:
        chromium = browser.launch_chromium(p)
        try:
            yield edition, server, chromium
        finally:
            chromium.close()


@pytest.mark.parametrize("number", sorted(CHAPTERS), ids=[CHAPTERS[n].stem for n in sorted(CHAPTERS)])
def test_run_all_in_the_student_edition_reaches_every_cell(lab, number):
    edition, server, chromium = lab
    name = CHAPTERS[number].name
    chapter = read_chapter(edition / name)
    ARTIFACTS.mkdir(exist_ok=True)
    page = chromium.new_page(viewport={"width": 1280, "height": 1000})
    try:
        browser.open_notebook(page, server, name)
        browser.run_all_cells(page)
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
                assert "CheckFailed" not in cells[i]["output"], (
                    f"{name} cell {i}: {cells[i]['output'][:300]!r}"
                )
                assert "NotImplementedError" not in cells[i]["output"], f"{name} cell {i} needed an exercise"

        (demo,) = chapter.cells_with(Role.DEMO)
        _assert_live(page, name, demo.index)
    finally:
        page.screenshot(path=str(ARTIFACTS / f"student-{CHAPTERS[number].stem}.png"), full_page=True)
        page.close()
        server.shutdown_kernels()


def _assert_live(page, name: str, index: int) -> None:
    """The demo shows one widget figure, and operating its control redraws it."""
    cell = browser.cell_locator(page, index)
    images = cell.locator("img.widget-image")
    assert images.count() == 1, f"{name} cell {index}: {images.count()} widget figures, expected one"
    kind, act = browser.keyboard_actuator(page, cell)
    assert kind, f"{name} cell {index}: the demo has no control"
    cell.scroll_into_view_if_needed()
    before = images.first.get_attribute("src")
    assert before.startswith("data:image/png;base64,")
    act()
    page.wait_for_function(
        "([img, src]) => img.getAttribute('src') !== src", arg=[images.first.element_handle(), before]
    )
