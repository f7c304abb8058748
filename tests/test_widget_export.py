"""The scrubber export (``widgets.export``): a scene's frames, self-contained, for the decks' scrubbers."""

from __future__ import annotations

import base64
import io
import json
import re
import warnings

import pytest
from PIL import Image
from support.widget_helpers import PNG_MAGIC, assert_ok, make

from lecture12.widgets import FACTORIES, export
from lecture12.widgets.params import value_grid

ALL = sorted(FACTORIES, key=lambda name: FACTORIES[name][1])


def frame_data(page: str) -> dict:
    (block,) = re.findall(r"<script type='application/json'>(.*?)</script>", page, re.DOTALL)
    return json.loads(block)


@pytest.mark.parametrize("name", ALL)
def test_scrubber_frames_sweep_the_main_parameter(name):
    widget = make(name)
    status = widget.status_text
    before = dict(widget.values)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        frames = widget.frames()
    values = [value for value, _, _ in frames]
    assert values == widget.sweep_values() and len(values) >= 2
    for _, png, frame_status in frames:
        assert png.startswith(PNG_MAGIC)
        assert_ok(frame_status)
    assert len({png for _, png, _ in frames}) == len(frames), "two settings drew the same picture"
    assert widget.values == before
    assert widget.update(**widget.values) == status  # the sweep left the controls' setting in place
    assert len(frame_data(widget.scrubber_html(values=[frames[0][0], frames[-1][0]]))["src"]) == 2


@pytest.mark.parametrize("name", ALL)
def test_the_sweep_is_on_the_sliders_grid_and_opens_on_the_live_frame(name):
    widget = make(name)
    param = widget.scene.params[widget.main_parameter]
    values = widget.sweep_values()
    grid = value_grid(param)
    current = widget.values[widget.main_parameter]  # a default may lie between two steps (Q/R = 2)
    assert set(values) <= {*grid, current}, "the scrubber shows a value the live control cannot take"
    assert widget.values[widget.main_parameter] in values
    page = widget.scrubber_html()
    data = frame_data(page)
    start = values.index(widget.values[widget.main_parameter])
    assert data["start"] == start
    assert data["src"][start] == "data:image/png;base64," + base64.b64encode(widget.png).decode()


@pytest.mark.parametrize("name", ALL)
def test_each_frame_has_its_own_text_alternative(name):
    """Each frame carries its own alt text and the value as the slider says it (the deck's browser tests
    check that the image and the slider follow the scrubber)."""
    widget = make(name)
    page = widget.scrubber_html()
    data = frame_data(page)
    assert len(data["alt"]) == len(data["src"]) == len(data["caption"]) == len(data["valuetext"])
    assert len(set(data["alt"])) == len(data["alt"]), "two frames have the same text alternative"
    param = widget.scene.params[widget.main_parameter]
    for value, alt, spoken in zip(widget.sweep_values(), data["alt"], data["valuetext"], strict=True):
        assert alt.startswith(widget.scene.title) and f"{param.label} = {param.format(value)}" in alt
        assert spoken == param.format(value)  # the slider's spoken value; its label names the parameter


def test_frames_at_another_resolution_leave_the_widget_at_its_own():
    widget = make("p_gain")
    own = Image.open(io.BytesIO(widget.render())).size
    page = widget.scrubber_html(values=[0.5, 1.0], dpi=150)
    first = frame_data(page)["src"][0].split(",", 1)[1]
    size = Image.open(io.BytesIO(base64.b64decode(first))).size
    assert size == (round(own[0] * 1.5), round(own[1] * 1.5))
    assert Image.open(io.BytesIO(widget.render())).size == own
    with pytest.raises(ValueError, match="dpi"):
        widget.scrubber_html(dpi=-1)


def test_bad_input_names_the_argument():
    widget = make("p_gain")
    with pytest.raises(ValueError, match="parameter"):
        export.scrubber_html(widget.scene, widget.values, parameter="kp")
    with pytest.raises(ValueError, match="sweep"):
        export.scrubber_html(widget.scene, widget.values, sweep=[])


def test_a_status_with_markup_cannot_close_the_script():
    widget = make("p_gain")
    widget.scene.update = lambda **values: "</script><b>x</b>"
    page = export.scrubber_html(widget.scene, widget.values, sweep=[0.5, 1.0])
    assert page.count("</script>") == 2  # the JSON's and the player's own
    assert frame_data(page)["caption"][0].endswith("</script><b>x</b>")
