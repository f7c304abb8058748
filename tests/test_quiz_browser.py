"""The quiz in real Chromium + JupyterLab, by keyboard only: Tab reaches every choice and Check button,
Space picks, Enter checks, the feedback shows and is announced by a polite live region, focus is visible.

A one-cell notebook (``quiz.show(3)``) keeps the page small. Screenshot: ``test-artifacts/quiz-keyboard.png``.
Skipped when /usr/bin/chromium is missing, except under ``CI=true``, where that is a failure.
"""

from __future__ import annotations

from pathlib import Path

import nbformat
import pytest
from support import browser

from lecture12 import quiz

pytestmark = [pytest.mark.browser, pytest.mark.slow]  # JupyterLab and Chromium

ROOT = Path(__file__).resolve().parents[1]
ARTIFACTS = ROOT / "test-artifacts"
AXE = ROOT / "node_modules" / "axe-core" / "axe.min.js"  # npm ci installs it (package-lock.json)
CHAPTER = 3

# the focused element, described as a screen reader would name it
_FOCUSED = """() => {
  const e = document.activeElement;
  const label = e.closest('label');
  const style = getComputedStyle(e);
  return {tag: e.tagName, type: e.type || '', name: label ? label.textContent.trim() : e.textContent.trim(),
          checked: !!e.checked, outline: style.outlineStyle, width: parseFloat(style.outlineWidth)};
}"""


@pytest.fixture(scope="module")
def quiz_page(tmp_path_factory):
    playwright_api = browser.playwright_or_skip()
    folder = tmp_path_factory.mktemp("quiz-notebook")
    notebook = nbformat.v4.new_notebook(
        cells=[
            nbformat.v4.new_code_cell("from lecture12 import quiz"),
            nbformat.v4.new_code_cell("quiz.show(3)"),
        ]
    )
    notebook.metadata["kernelspec"] = {"name": "python3", "display_name": "Python 3", "language": "python"}
    nbformat.write(notebook, folder / "quiz.ipynb")
    with browser.LabServer(folder) as server, playwright_api.sync_playwright() as p:
        chromium = browser.launch_chromium(p)
        page = chromium.new_page(viewport={"width": 1100, "height": 1400})
        try:
            browser.open_notebook(page, server, "quiz.ipynb")
            browser.run_all_cells(page)
            page.wait_for_selector(".lecture12-quiz .widget-radio-box input", timeout=60_000)
            yield page
        finally:
            ARTIFACTS.mkdir(exist_ok=True)
            page.screenshot(path=str(ARTIFACTS / "quiz-keyboard.png"), full_page=True)
            page.close()
            server.shutdown_kernels()
            chromium.close()


def test_the_quiz_is_operated_with_the_keyboard_and_announces_its_verdict(quiz_page):
    page = quiz_page
    bank = quiz.load(CHAPTER)
    first = bank.questions[0]
    assert page.locator(".lecture12-quiz .lecture12-quiz-question").count() == len(bank.questions)
    live = page.locator(".lecture12-quiz [role=status][aria-live=polite]")
    assert live.count() == 1

    # start on the first choice of question 1, then walk with Tab only
    page.locator(".lecture12-quiz .widget-radio-box input").first.focus()
    order = [page.evaluate(_FOCUSED)]
    for _ in range(5):
        page.keyboard.press("Tab")
        order.append(page.evaluate(_FOCUSED))
    assert [f["name"] for f in order[:4]] == [first.label(i) for i in range(4)], "each choice is named"
    assert order[4]["tag"] == "BUTTON" and order[4]["name"] == "Check answer 1"
    assert order[5]["type"] == "radio" and order[5]["name"] == bank.questions[1].label(0)
    rings = [(f["outline"], f["width"]) for f in order]
    assert all(style != "none" and width >= 2 for style, width in rings), f"focus must be visible: {rings}"

    # a wrong pick with Space, Check with Enter: its own feedback, announced
    wrong = (first.answer + 1) % 4
    page.locator(".lecture12-quiz .widget-radio-box input").nth(wrong).focus()
    page.keyboard.press("Space")
    for _ in range(4 - wrong):
        page.keyboard.press("Tab")
    assert page.evaluate(_FOCUSED)["name"] == "Check answer 1"
    page.keyboard.press("Enter")
    feedback = page.locator(".lecture12-quiz .lecture12-quiz-question").first.locator(
        ".lecture12-quiz-feedback"
    )
    feedback.wait_for(timeout=10_000)
    assert "Not quite." in feedback.inner_text()
    page.wait_for_function(
        "() => document.querySelector('.lecture12-quiz [role=status]').textContent.includes('Not quite')",
        timeout=10_000,
    )

    # the right one: Right!, and the score in the live region
    page.locator(".lecture12-quiz .widget-radio-box input").nth(first.answer).focus()
    page.keyboard.press("Space")
    for _ in range(4 - first.answer):
        page.keyboard.press("Tab")
    page.keyboard.press("Enter")
    page.wait_for_function(
        "() => document.querySelector('.lecture12-quiz [role=status]').textContent.includes('Right!')",
        timeout=10_000,
    )
    # wrong, then right: the first try stays 0, the question counts as answered
    total = len(bank.questions)
    assert f"Score: first try 0 of {total}; 1 of {total} answered" in live.text_content()
    score = page.locator(".lecture12-quiz").get_by_text("Score: first try").first.inner_text()
    assert f"first try 0 of {total}; 1 of {total} answered" in score
    assert "Right!" in feedback.inner_text()
    page.locator(".lecture12-quiz").first.scroll_into_view_if_needed()


def test_axe_finds_no_wcag_a_or_aa_violation_in_the_quiz(quiz_page):
    if not AXE.exists():
        pytest.skip(f"{AXE} is missing (npm ci)")
    page = quiz_page
    page.add_script_tag(path=str(AXE))
    result = page.evaluate(
        """async () => {
      const r = await axe.run(document.querySelector('.lecture12-quiz'),
        {runOnly: {type: 'tag', values: ['wcag2a', 'wcag2aa', 'wcag21a', 'wcag21aa']}});
      return r.violations.map(v => `${v.id} (${v.impact}): ${v.nodes.length} nodes, e.g. ${v.nodes[0].html}`);
    }"""
    )
    assert result == [], result
