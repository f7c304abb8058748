"""One contract over every interactive of the course, driven headless through its real controls."""

import inspect
import os
import re
import subprocess
import sys
import warnings
from pathlib import Path

import pytest
from support.widget_helpers import PNG_MAGIC, grid, make

from lecture12 import widgets
from lecture12.widgets import FACTORIES, Interactive

ROOT = Path(__file__).resolve().parent.parent


def artist_count(figure):
    return sum(len(ax.get_children()) for ax in figure.axes), len(figure.axes)


def run_python(script: str) -> subprocess.CompletedProcess:
    env = {**os.environ, "PYTHONPATH": str(ROOT), "MPLBACKEND": "Agg"}
    return subprocess.run(
        [sys.executable, "-c", script], env=env, capture_output=True, text=True, timeout=120
    )


def test_every_chapter_has_an_interactive():
    assert sorted(chapter for _, chapter in FACTORIES.values()) == list(range(10))


def test_the_registry_is_every_module_with_a_scene():
    """A module that defines a scene but is missing from FACTORIES (no CHAPTER, no factory) is caught."""
    package = ROOT / "lecture12" / "widgets"
    with_scene = {
        path.stem
        for path in package.glob("*.py")
        if re.search(r"^class \w+\(Scene\):", path.read_text(), re.M)
    }
    assert with_scene == set(FACTORIES)
    assert set(FACTORIES) <= set(widgets.__all__)


@pytest.fixture(params=sorted(FACTORIES, key=lambda name: FACTORIES[name][1]))
def widget(request):
    return make(request.param)


def test_builds_with_a_status_and_a_png(widget):
    assert isinstance(widget, Interactive)
    assert widget.controls, "an interactive needs at least one control"
    assert widget.main_parameter in widget.controls
    assert widget.status_text and not widget.status_text.startswith("error")
    assert widget.png.startswith(PNG_MAGIC)
    assert "application/vnd.jupyter.widget-view+json" in widget._repr_mimebundle_()


def test_factories_can_be_called_again(widget):
    """Re-running a demo cell calls the factory a second time."""
    name = type(widget.scene).__module__.rsplit(".", 1)[1]
    second = getattr(widgets, name)()
    assert type(widget.scene) is type(second.scene)
    assert second.main_parameter in second.controls


def test_update_is_keyworded_by_the_control_names(widget):
    parameters = inspect.signature(widget.scene.update).parameters
    assert set(parameters) == set(widget.controls)
    assert all(p.kind is inspect.Parameter.KEYWORD_ONLY for p in parameters.values())


@pytest.mark.slow
def test_every_control_over_its_whole_range(widget):
    figure, shape = widget.figure, artist_count(widget.figure)
    defaults = widget.values
    for name, control in widget.controls.items():
        images = set()
        for value in grid(widget, name):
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
    other = {name: grid(widget, name)[0] for name in widget.controls}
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
    assert widget.image.status == widget.status_text  # announced in the live status line too


def test_scrubber_is_self_contained(widget):
    html = widget.scrubber_html()
    assert html.count("data:image/png;base64,") >= 2
    assert "lecture12-scrubber" in html
    assert "http://" not in html and "https://" not in html


# --- text alternatives ------------------------------------------------------------------------------


@pytest.mark.slow
def test_the_alt_text_names_the_values_shown_and_follows_every_control(widget):
    """The image's text alternative is the scene's title, every value shown and the status line; moving
    any control changes it."""
    assert widget.alt_text.startswith(widget.scene.title + ", ")
    for name, control in widget.controls.items():
        for value in grid(widget, name, 3):
            before = widget.alt_text
            changed = control.value != value
            control.value = value
            alt = widget.alt_text
            assert alt == widget.image.alt and alt.endswith(": " + widget.status_text)
            for other, param in widget.scene.params.items():
                assert f"{param.label} = {param.format(widget.controls[other].value)}" in alt, (name, alt)
            if changed:
                assert alt != before, f"moving {name!r} to {value!r} left the alt text as it was"


@pytest.mark.slow
def test_a_scene_needs_no_ipywidgets():
    """A scene, its parameters and its scrubber work in a process where ipywidgets cannot be imported."""
    script = (
        "import sys\n"
        "sys.modules['ipywidgets'] = None\n"
        "sys.modules['anywidget'] = None\n"
        "from lecture12.widgets import FACTORIES, export\n"
        "from lecture12.widgets.pid_cart import PIDCart\n"
        "scene = PIDCart()\n"
        "status = scene.update(**scene.defaults)\n"
        "assert scene.render().startswith(b'\\x89PNG') and status\n"
        "assert 'data:image/png' in export.scrubber_html(scene, scene.defaults, sweep=[0.0, 1.0])\n"
        "assert len(FACTORIES) == 10\n"
    )
    result = run_python(script)
    assert result.returncode == 0, result.stderr


@pytest.mark.slow
def test_factory_survives_a_direct_submodule_import():
    """Importing a widget's module first (as a test or a benchmark does) must not shadow its factory."""
    script = (
        "from lecture12.widgets.pid_cart import PIDCart\n"
        "from lecture12 import widgets\n"
        "assert isinstance(widgets.pid_cart().scene, PIDCart)\n"
        "assert isinstance(widgets.pid_cart().scene, PIDCart)\n"
    )
    result = run_python(script)
    assert result.returncode == 0, result.stderr
