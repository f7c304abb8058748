"""A deck in headless Chromium with the network cut off: reveal.js starts, math typesets, the scrubber scrubs.

Skipped when /usr/bin/chromium is missing, except under CI=true, where that is a failure.
"""

from __future__ import annotations

from pathlib import Path

import pytest
from test_slides import DEMO_NOTE, expected_structure, synthetic_notebook

from lecture12 import slides

pytestmark = [pytest.mark.browser, pytest.mark.slow]  # a built deck in Chromium

ARTIFACTS = Path(__file__).resolve().parent.parent / "test-artifacts"


@pytest.fixture(scope="module")
def deck(tmp_path_factory):
    folder = tmp_path_factory.mktemp("notebooks")
    notebook = synthetic_notebook(
        folder / "02_synthetic.ipynb", title="Feedback, synthetic", extra_subslide=True
    )
    (built,) = slides.build(folder, tmp_path_factory.mktemp("slides"))
    return built, notebook


class Offline:
    """A page whose every request that is not a local file (or 127.0.0.1) is aborted and recorded."""

    def __init__(self, browser, *, width=1280, height=800):
        self.blocked: list[str] = []
        self.failed: list[str] = []
        self.errors: list[str] = []
        self.page = browser.new_page(viewport={"width": width, "height": height})
        self.page.route("**/*", self._route)
        self.page.on(
            "requestfailed", lambda request: self.failed.append(f"{request.url[:120]} {request.failure}")
        )
        self.page.on("pageerror", lambda error: self.errors.append(str(error)))

    def _route(self, route):
        url = route.request.url
        if url.startswith(("file://", "data:", "http://127.0.0.1", "http://localhost")):
            route.continue_()
        else:
            self.blocked.append(url)
            route.abort()

    def open(self, path: Path):
        self.page.goto(path.resolve().as_uri())
        return self.page

    def assert_clean(self):
        assert self.blocked == [], f"the page tried the network: {self.blocked}"
        assert self.failed == [], f"requests failed: {self.failed}"
        assert self.errors == [], f"script errors: {self.errors}"


def test_the_deck_runs_offline_and_its_scrubber_scrubs(chromium, deck):
    built, notebook = deck
    ARTIFACTS.mkdir(exist_ok=True)
    browser = Offline(chromium)
    page = browser.open(built.path)
    page.wait_for_function("window.Reveal && Reveal.isReady()", timeout=20_000)
    page.wait_for_function("document.documentElement.getAttribute('data-mathjax') === 'done'", timeout=30_000)

    horizontal, leaves = expected_structure(notebook)
    assert page.evaluate("Reveal.getTotalSlides()") == leaves
    assert page.evaluate("Reveal.getHorizontalSlides().length") == horizontal
    # MathJax drew the title slide's equations as SVG
    title = "Reveal.getSlides()[0].querySelectorAll"
    assert page.evaluate(f"{title}('mjx-container svg').length") == 2
    assert page.evaluate(f"{title}('mjx-container[display=\"true\"]').length") == 1
    assert page.locator(".slides mjx-container").count() == 2 + 18  # and the 18 on "Things to try"
    page.screenshot(path=str(ARTIFACTS / "slides-title.png"))

    # go to the demo's slide
    indices = page.evaluate(
        "(() => { const s = document.querySelector('.lecture12-scrubber').closest('section');"
        " Reveal.slide(Reveal.getIndices(s).h, Reveal.getIndices(s).v); return Reveal.getIndices(); })()"
    )
    page.wait_for_timeout(800)
    scrubber = page.locator(".lecture12-scrubber")
    image, slider, caption = (
        scrubber.locator(".lecture12-image"),
        scrubber.locator("input[type=range]"),
        scrubber.locator(".lecture12-status"),
    )
    assert scrubber.is_visible()
    before = {
        "src": image.get_attribute("data-shown"),
        "caption": caption.inner_text(),
        "pixels": image.screenshot(),
    }
    start = int(slider.input_value())
    assert "gain k = 0.8 " in before["caption"].lower()

    # the keyboard moves the slider, not the slides
    slider.focus()
    for _ in range(4):
        page.keyboard.press("ArrowRight")
    page.wait_for_timeout(300)
    assert int(slider.input_value()) == start + 4
    # the live widget's labelled slider: named by its label, saying the value it shows
    assert page.get_by_role("slider", name="Gain k").count() == 1
    assert slider.get_attribute("aria-valuetext") == "1.8 1/s"
    assert page.evaluate("Reveal.getIndices()") == indices
    after = {
        "src": image.get_attribute("data-shown"),
        "caption": caption.inner_text(),
        "pixels": image.screenshot(),
    }
    assert after["src"] != before["src"] and after["caption"] != before["caption"]
    assert after["pixels"] != before["pixels"]
    assert "gain k = 1.8 " in after["caption"].lower()
    page.screenshot(path=str(ARTIFACTS / "slides-scrubber.png"))

    # setting the value and dispatching input (what a drag does) jumps to any frame
    last = int(slider.get_attribute("max"))
    slider.evaluate(f"(el) => {{ el.value = {last}; el.dispatchEvent(new Event('input')); }}")
    page.wait_for_function(
        "el => el.textContent.toLowerCase().includes('gain k = 5.0 ')",
        arg=caption.element_handle(),
        timeout=5000,
    )
    assert image.screenshot() != after["pixels"]
    browser.assert_clean()


def test_the_index_opens_offline_and_links_the_deck(chromium, deck):
    built, _ = deck
    browser = Offline(chromium, width=1000, height=600)
    page = browser.open(built.path.parent / "index.html")
    link = page.get_by_role("link", name="Feedback, synthetic")
    assert link.get_attribute("href") == built.path.name
    link.click()
    page.wait_for_function("window.Reveal && Reveal.isReady()", timeout=20_000)
    browser.assert_clean()


def test_a_projector_sized_window_shows_the_whole_demo_slide(chromium, deck):
    built, _ = deck
    browser = Offline(chromium, width=1920, height=1080)
    page = browser.open(built.path)
    page.wait_for_function("window.Reveal && Reveal.isReady()", timeout=20_000)
    page.evaluate(
        "(() => { const s = document.querySelector('.lecture12-scrubber').closest('section');"
        " const i = Reveal.getIndices(s); Reveal.slide(i.h, i.v, 99); })()"
    )
    page.wait_for_timeout(800)
    # the figure, the slider, the caption and the fragment after them all fit on the screen
    scrubber = ".lecture12-scrubber"
    for selector in (f"{scrubber} .lecture12-image", f"{scrubber} input", f"{scrubber} .lecture12-status"):
        box = page.locator(selector).bounding_box()
        assert box and box["y"] >= 0 and box["y"] + box["height"] <= 1080, selector
    fragment = page.locator("section.present .fragment").last
    box = fragment.bounding_box()
    assert box and box["y"] + box["height"] <= 1080
    page.screenshot(path=str(ARTIFACTS / "slides-projector.png"))
    browser.assert_clean()


def test_a_slide_taller_than_the_screen_is_zoomed_to_fit(chromium, deck):
    built, _ = deck
    browser = Offline(chromium)
    page = browser.open(built.path)
    page.wait_for_function("window.Reveal && Reveal.isReady()", timeout=20_000)
    page.wait_for_function("document.documentElement.getAttribute('data-mathjax') === 'done'", timeout=30_000)
    fit = page.evaluate(
        """(() => {
        const slide = Array.from(Reveal.getSlides()).find(s => s.textContent.includes('Things to try'));
        const i = Reveal.getIndices(slide);
        Reveal.slide(i.h, i.v);
        const box = slide.querySelector(':scope > .lecture12-fit');
        return {zoom: box.style.zoom, scroll: slide.scrollHeight, client: slide.clientHeight};
    })()"""
    )
    assert fit["zoom"] and float(fit["zoom"]) < 1, fit
    assert float(fit["zoom"]) >= slides.MIN_ZOOM and fit["scroll"] <= fit["client"] + 1, fit
    page.wait_for_timeout(800)
    page.screenshot(path=str(ARTIFACTS / "slides-zoomed-to-fit.png"))
    browser.assert_clean()


def test_the_speaker_view_shows_the_notes_of_the_demo_slide(chromium, deck):
    built, _ = deck
    context = chromium.new_context(viewport={"width": 1280, "height": 800})
    blocked = []

    def route(route):
        if route.request.url.startswith(("file://", "data:", "about:")):
            route.continue_()
        else:
            blocked.append(route.request.url)
            route.abort()

    context.route("**/*", route)
    page = context.new_page()
    page.goto(built.path.resolve().as_uri())
    page.wait_for_function("window.Reveal && Reveal.isReady()", timeout=20_000)
    # the demo slide, before its fragment is shown: the notes cell after the fragment still belongs to it
    page.evaluate(
        "(() => { const s = document.querySelector('.lecture12-scrubber').closest('section');"
        " const i = Reveal.getIndices(s); Reveal.slide(i.h, i.v, -1); })()"
    )
    with context.expect_page() as opened:
        page.keyboard.press("s")
    speaker = opened.value
    speaker.wait_for_function(
        f"(document.querySelector('.speaker-controls-notes') || {{}}).innerText?.includes('{DEMO_NOTE}')",
        timeout=20_000,
    )
    speaker.screenshot(path=str(ARTIFACTS / "slides-speaker-view.png"))
    assert blocked == []
    context.close()
