"""Every figure can be read with a colour-vision deficiency, at 200% zoom, and never flashes.

- Series that must be told apart (every pair of lines or marker sets in one axes or side by side in one
  legend, read from the figure's artists) are at least MIN_DIFFERENCE apart in CIEDE2000 under normal
  vision and simulated deuteranopia, protanopia and tritanopia, or else differ by line style or marker.
- Series stand out from the axes at 3:1 (WCAG 1.4.11, graphics), text at 4.5:1 (1.4.3; 3:1 if large).
- Text in figures is at least 10 pt as the browser shows it (the PNG is shown at its own pixel size).
- Scrubbing through a widget's precomputed frames never changes enough of the picture to flash (2.3.1).
"""

from __future__ import annotations

import io
import itertools
import warnings

import numpy as np
import pytest
from matplotlib.colors import to_rgb
from matplotlib.text import Text
from PIL import Image
from support.colour_vision import (
    DEFICIENCIES,
    VISIONS,
    ciede2000,
    contrast_ratio,
    difference,
    flash_area,
    must_differ,
    over,
    series,
    simulate,
)

from lecture12 import plots, widgets
from lecture12.widgets import FACTORIES

#: CIEDE2000 below which two series colours count as confusable (about where "similar" begins)
MIN_DIFFERENCE = 12.0
MIN_TEXT_PT = 10.0
#: WCAG 2.3.1: a flash may cover at most 25% of a 10 degree field, 341 x 256 px at the usual distance
FLASH_PIXELS = 0.25 * 341 * 256
CSS_DPI = 96  # a CSS pixel is 1/96 inch; the browser shows the figure's PNG one pixel per CSS pixel

NAMES = sorted(FACTORIES, key=lambda name: FACTORIES[name][1])


@pytest.fixture(scope="module", params=NAMES)
def widget(request):
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        return getattr(widgets, request.param)()


def figure_of(widget):
    return widget.figure


def name_of(widget) -> str:
    """The scene's class name (the live view wraps a scene), else the widget's."""
    return type(getattr(widget, "scene", widget)).__name__


# --- the measures themselves ------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("lab1", "lab2", "expected"),
    [  # pairs 1, 7, 17, 18 and 25 of Sharma, Wu and Dalal (2005), Table 1
        ((50.0, 2.6772, -79.7751), (50.0, 0.0, -82.7485), 2.0425),
        ((50.0, 0.0, 0.0), (50.0, -1.0, 2.0), 2.3669),
        ((50.0, 2.5, 0.0), (73.0, 25.0, -18.0), 27.1492),
        ((50.0, 2.5, 0.0), (61.0, -5.0, 29.0), 22.8977),
        ((60.2574, -34.0099, 36.2677), (60.4626, -34.1751, 39.4387), 1.2644),
    ],
)
def test_ciede2000_matches_the_published_pairs(lab1, lab2, expected):
    assert ciede2000(lab1, lab2) == pytest.approx(expected, abs=1e-4)
    assert ciede2000(lab2, lab1) == pytest.approx(expected, abs=1e-4)


def test_the_simulation_confuses_what_it_should():
    red, green = to_rgb("#d62728"), to_rgb("#2ca02c")  # matplotlib's tab:red and tab:green
    assert difference(red, green) > 40
    assert difference(red, green, "deuteranomaly") < MIN_DIFFERENCE
    orange = to_rgb("#ff7f0e")  # tab:orange and tab:green: alike without red cones
    assert difference(orange, green) > 40
    assert difference(orange, green, "protanomaly") < MIN_DIFFERENCE
    blue, purple = to_rgb("#1f77b4"), to_rgb("#9467bd")
    assert difference(blue, purple) > MIN_DIFFERENCE
    assert difference(blue, purple, "protanomaly") < MIN_DIFFERENCE
    with pytest.raises(ValueError, match="vision"):
        simulate(red, "achromatopsia")


def test_wcag_contrast_ratio():
    assert contrast_ratio((0, 0, 0), (1, 1, 1)) == pytest.approx(21.0)
    assert contrast_ratio(to_rgb("#767676"), (1, 1, 1)) == pytest.approx(4.54, abs=0.01)
    assert contrast_ratio(to_rgb("#959595"), (1, 1, 1)) == pytest.approx(2.99, abs=0.01)


# --- the palette --------------------------------------------------------------------------------------

SERIES_COLOURS = ("state", "second", "input", "unstable", "marginal", "reference")  # prediction: dashed


def test_the_palette_series_colours_are_apart_under_every_vision():
    for a, b in itertools.combinations(SERIES_COLOURS, 2):
        for vision in VISIONS:
            distance = difference(to_rgb(plots.COLORS[a]), to_rgb(plots.COLORS[b]), vision)
            assert distance >= MIN_DIFFERENCE, f"{a} and {b}: CIEDE2000 {distance:.1f} ({vision})"


def test_the_palette_stands_out_from_white_and_from_the_stable_region():
    for name in (*SERIES_COLOURS, "target"):
        for background in ("white", plots.COLORS["stable"]):
            ratio = contrast_ratio(to_rgb(plots.COLORS[name]), to_rgb(background))
            assert ratio >= 3.0, f"{name} on {background}: {ratio:.2f}:1"


# --- every figure ---------------------------------------------------------------------------------------


def test_series_are_told_apart_under_every_colour_vision(widget):
    figure = figure_of(widget)
    found = series(figure)
    assert len(found) >= 1
    problems = []
    for a, b in itertools.combinations(found, 2):
        if a.style != b.style or not must_differ(figure, a, b):
            continue  # told apart by line style or marker, whatever the colour
        worst = min(VISIONS, key=lambda vision: difference(a.rgb, b.rgb, vision))
        distance = difference(a.rgb, b.rgb, worst)
        if distance < MIN_DIFFERENCE:
            problems.append(f"{a.label!r} and {b.label!r}: CIEDE2000 {distance:.1f} ({worst}), same style")
    assert not problems, f"{name_of(widget)}:\n" + "\n".join(problems)


def test_series_stand_out_from_the_axes(widget):
    figure = figure_of(widget)
    for item in series(figure):
        background = to_rgb(figure.axes[item.axes_index].get_facecolor())
        ratio = contrast_ratio(item.rgb, background)
        assert ratio >= 3.0, f"{name_of(widget)}: {item.label!r} is {ratio:.2f}:1 on its axes"


def visible_texts(figure):
    """The texts the figure draws: tick labels only for ticks inside the axes' view."""
    hidden = set()
    for ax in figure.axes:
        for axis in (ax.xaxis, ax.yaxis):
            low, high = sorted(axis.get_view_interval())
            span = (high - low) or 1.0
            for tick in [*axis.get_major_ticks(), *axis.get_minor_ticks()]:
                if not low - 1e-9 * span <= tick.get_loc() <= high + 1e-9 * span:
                    hidden.update({id(tick.label1), id(tick.label2)})
    for text in figure.findobj(Text):
        if id(text) in hidden or not text.get_visible() or not text.get_text().strip():
            continue
        if text.get_alpha() != 0:
            yield text


def test_figure_text_is_legible_at_200_percent(widget):
    figure = figure_of(widget)
    small = []
    for text in visible_texts(figure):
        shown_pt = text.get_fontsize() * figure.dpi / CSS_DPI
        if shown_pt < MIN_TEXT_PT - 1e-9:
            small.append(f"{text.get_text()!r}: {shown_pt:.1f} pt")
    assert not small, f"{name_of(widget)}: text under {MIN_TEXT_PT:g} pt: {small}"


def test_figure_text_is_not_cut_off(widget):
    figure = figure_of(widget)
    figure.canvas.draw()
    width, height = figure.bbox.width, figure.bbox.height
    cut = []
    for text in visible_texts(figure):
        box = text.get_window_extent()
        if box.x0 < -1 or box.y0 < -1 or box.x1 > width + 1 or box.y1 > height + 1:
            cut.append(text.get_text())
    assert not cut, f"{name_of(widget)}: text outside the figure: {cut}"


def test_figure_text_has_aa_contrast_on_what_is_behind_it(widget):
    figure = figure_of(widget)
    figure.canvas.draw()
    pixels = np.asarray(figure.canvas.buffer_rgba())[:, :, :3]
    height = pixels.shape[0]
    weak = []
    for text in visible_texts(figure):
        box = text.get_window_extent()
        rows = slice(max(0, int(height - box.y1)), min(height, int(height - box.y0) + 1))
        cols = slice(max(0, int(box.x0)), int(box.x1) + 1)
        patch = pixels[rows, cols].reshape(-1, 3)
        if not len(patch):
            continue
        colours, counts = np.unique(patch, axis=0, return_counts=True)
        behind = colours[counts.argmax()] / 255  # the commonest colour in the text's box is its ground
        colour = over(text.get_color(), behind)
        large = text.get_fontsize() * figure.dpi / CSS_DPI >= (14 if text.get_weight() == "bold" else 18)
        ratio = contrast_ratio(colour, behind)
        if ratio < (3.0 if large else 4.5):
            weak.append(f"{text.get_text()!r}: {ratio:.2f}:1")
    assert not weak, f"{name_of(widget)}: text under AA contrast: {weak}"


@pytest.mark.slow
def test_scrubbing_never_flashes(widget):
    frames = [np.asarray(Image.open(io.BytesIO(png)).convert("RGB")) for _, png, _ in widget.frames()]
    assert len(frames) >= 2
    worst = max(flash_area(a, b) for a, b in itertools.pairwise(frames))
    assert worst < FLASH_PIXELS, f"{name_of(widget)}: {worst} px change like a flash between frames"


def test_flash_area_counts_a_real_flash():
    black = np.zeros((300, 400, 3), dtype=np.uint8)
    white = np.full_like(black, 255)
    assert flash_area(black, white) == 300 * 400 >= FLASH_PIXELS
    grey = np.full_like(black, 240)  # both states light (luminance 0.87 and 1): not a flash
    assert flash_area(white, grey) == 0


@pytest.mark.parametrize("vision", DEFICIENCIES)
def test_simulation_of_grey_is_grey(vision):
    assert np.allclose(simulate((0.5, 0.5, 0.5), vision), 0.5, atol=0.02)
