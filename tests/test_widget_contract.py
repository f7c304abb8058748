"""One contract over every interactive of the course, driven headless through its real controls."""

import inspect
import warnings

import ipywidgets
import numpy as np
import pytest

from lecture12 import widgets
from lecture12.widgets import FACTORIES, Interactive

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def grid(control, count=7):
    """Values spanning a control's whole range, both ends included."""
    if isinstance(control, ipywidgets.Checkbox | ipywidgets.ToggleButton):
        return [not control.value, control.value]
    if hasattr(control, "options"):
        return [option[1] if isinstance(option, tuple) else option for option in control.options]
    if isinstance(control, ipywidgets.FloatLogSlider):
        return [float(control.base**e) for e in np.linspace(control.min, control.max, count)]
    if isinstance(control, ipywidgets.IntSlider | ipywidgets.BoundedIntText):
        return sorted({int(v) for v in np.linspace(control.min, control.max, count)})
    return [float(v) for v in np.linspace(control.min, control.max, count)]


def artist_count(figure):
    return sum(len(ax.get_children()) for ax in figure.axes), len(figure.axes)


def test_every_chapter_has_an_interactive():
    assert sorted(chapter for _, chapter in FACTORIES.values()) == list(range(10))


@pytest.fixture(params=sorted(FACTORIES, key=lambda name: FACTORIES[name][1]))
def widget(request):
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        return getattr(widgets, request.param)()


def test_builds_with_a_status_and_a_png(widget):
    assert isinstance(widget, Interactive)
    assert widget.controls, "an interactive needs at least one control"
    assert widget.main_parameter in widget.controls
    assert widget.status_text and not widget.status_text.startswith("error")
    assert widget.png.startswith(PNG_MAGIC)
    assert "application/vnd.jupyter.widget-view+json" in widget._repr_mimebundle_()


def test_update_is_keyworded_by_the_control_names(widget):
    parameters = inspect.signature(widget.update).parameters
    assert set(parameters) == set(widget.controls)
    assert all(p.kind is inspect.Parameter.KEYWORD_ONLY for p in parameters.values())


def test_every_control_over_its_whole_range(widget):
    figure, shape = widget.figure, artist_count(widget.figure)
    defaults = widget.values
    for name, control in widget.controls.items():
        images = set()
        for value in grid(control):
            with warnings.catch_warnings():
                warnings.simplefilter("error")
                control.value = value
            assert widget.status_text, f"{name}={value!r}: empty status"
            assert not widget.status_text.startswith("error"), f"{name}={value!r}: {widget.status_text}"
            assert widget.png.startswith(PNG_MAGIC)
            images.add(widget.png)
        assert len(images) > 1, f"moving {name!r} across its range never changed the figure"
        control.value = defaults[name]
    # updated in place: same figure, same artists
    assert widget.figure is figure
    assert artist_count(widget.figure) == shape


def test_update_is_pure(widget):
    first_status = widget.update(**widget.values)
    first = widget.render()
    other = {name: grid(control)[0] for name, control in widget.controls.items()}
    widget.update(**other)
    widget.render()
    assert widget.update(**widget.values) == first_status
    assert widget.render() == first


def test_error_in_update_is_shown_in_the_widget(widget, monkeypatch):
    def broken(**params):
        raise RuntimeError("boom")

    monkeypatch.setattr(widget, "update", broken)
    widget.refresh()
    assert widget.status_text == "error: RuntimeError: boom"
    assert "boom" in widget.status.value and "traceback" in widget.status.value


def test_scrubber_is_self_contained(widget):
    html = widget.scrubber_html()
    assert html.count("data:image/png;base64,") >= 2
    assert "type='range'" in html
    assert "http://" not in html and "https://" not in html
