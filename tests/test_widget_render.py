"""The render path of ``widgets._base.Interactive``: synchronous from Python, coalesced from the browser,
frames rendered ahead that equal the frames rendered live, and the PNG encoder."""

from __future__ import annotations

import asyncio
import base64
import importlib.util
import io

import ipywidgets
import numpy as np
import pytest
from PIL import Image

from lecture12 import plots, widgets
from lecture12.widgets import FACTORIES
from lecture12.widgets._base import _slider_neighbours

AVAILABLE = [
    name for name, (module, _) in FACTORIES.items() if importlib.util.find_spec(f"lecture12.widgets.{module}")
]


def pixels(png: bytes) -> np.ndarray:
    return np.asarray(Image.open(io.BytesIO(png)).convert("RGB"))


class Counter:
    """Counts a widget's ``update`` calls and the images it sends."""

    def __init__(self, widget):
        self.updates = 0
        self.images = 0
        original = widget.update

        def update(**params):
            self.updates += 1
            return original(**params)

        widget.update = update
        widget.image.observe(self._on_image, names="value")

    def _on_image(self, change):
        self.images += 1


def from_browser(control, value):
    """Set a control the way a slider message from the browser does."""
    control.set_state({"value": value})


async def settle(widget, timeout: float = 30.0):
    """Let the event loop run until the widget has nothing scheduled (its frames rendered ahead)."""
    loop = asyncio.get_running_loop()
    deadline = loop.time() + timeout
    while widget._scheduled or widget._wakeup is not None or widget._ahead_handle is not None:
        assert loop.time() < deadline, "the widget kept rendering"
        await asyncio.sleep(0.005)


def test_a_python_change_refreshes_synchronously():
    widget = widgets.p_gain()
    count = Counter(widget)
    for k in (0.5, 1.5, 2.5):
        widget.controls["k"].value = k
        assert f"k = {k:.2f}" in widget.status_text
    assert count.updates == 3
    assert count.images == 3


def test_a_browser_burst_renders_once_with_the_final_value():
    widget = widgets.p_gain()
    count = Counter(widget)
    values = [round(0.1 + 0.1 * i, 10) for i in range(1, 51) if 0.1 + 0.1 * i <= 5.0]
    values += [2.0] * (50 - len(values))

    async def burst():
        for value in values:
            from_browser(widget.controls["k"], value)
        assert count.images == 0  # nothing rendered inside the message handlers
        await settle(widget)

    asyncio.run(burst())
    assert len(values) == 50
    assert count.images == 1
    assert "k = 2.00" in widget.status_text
    reference = widgets.p_gain()
    reference.controls["k"].value = 2.0
    np.testing.assert_array_equal(pixels(widget.png), pixels(reference.png))
    # the rendering ahead is bounded: one live frame, the neighbours, one resync of the artists
    assert count.updates <= 2 + 2 * widget.precompute


def test_a_drag_spread_over_loop_turns_never_falls_behind():
    widget = widgets.p_gain()
    count = Counter(widget)

    async def drag():
        for i in range(50):
            from_browser(widget.controls["k"], round(0.2 + 0.09 * i, 10))
            if i % 10 == 9:
                await asyncio.sleep(0)  # the kernel gets a turn every tenth message
        await settle(widget)

    asyncio.run(drag())
    assert count.images <= 5
    assert f"k = {round(0.2 + 0.09 * 49, 10):.2f}" in widget.status_text


def test_flush_runs_the_scheduled_refresh_now():
    widget = widgets.p_gain()

    async def step():
        from_browser(widget.controls["k"], 3.0)
        assert "k = 0.80" in widget.status_text
        widget.flush()
        assert "k = 3.00" in widget.status_text
        widget.flush()  # nothing pending: a no-op

    asyncio.run(step())


def test_the_next_slider_step_is_rendered_ahead():
    widget = widgets.p_gain()
    count = Counter(widget)

    async def steps():
        from_browser(widget.controls["k"], 1.0)
        await settle(widget)
        before = count.updates
        from_browser(widget.controls["k"], float(np.nextafter(1.1, 2.0)))  # a browser's float arithmetic
        widget.flush()
        assert count.updates == before  # shown from the frames rendered ahead
        assert "k = 1.10" in widget.status_text
        await settle(widget)

    asyncio.run(steps())
    # after the hand stops, the artists again match the controls
    assert widget.line.get_ydata()[50] == pytest.approx(np.exp(-1.1 * 1.0), rel=1e-6)


def test_rendering_ahead_can_be_turned_off():
    widget = widgets.p_gain()
    widget.precompute = 0
    count = Counter(widget)

    async def step():
        from_browser(widget.controls["k"], 1.0)
        await settle(widget)

    asyncio.run(step())
    assert count.updates == 1


@pytest.mark.parametrize("name", AVAILABLE)
def test_a_frame_rendered_ahead_equals_the_frame_rendered_live(name):
    """The contract the frame cache relies on: the figure is a function of the control values."""
    widget = getattr(widgets, name)()
    if widget.precompute == 0:
        pytest.skip(f"{name} renders nothing ahead")
    sliders = [
        (n, c)
        for n, c in widget.controls.items()
        if isinstance(c, ipywidgets.FloatSlider | ipywidgets.IntSlider | ipywidgets.FloatLogSlider)
    ]
    if not sliders:
        pytest.skip(f"{name} has no slider")
    control_name, control = next(((n, c) for n, c in sliders if n == widget.main_parameter), sliders[0])

    target = _slider_neighbours(control, 1)[0]

    async def move():
        from_browser(control, target)  # a slider step from the browser: its neighbours are rendered ahead
        await settle(widget)

    asyncio.run(move())
    cached = {key: base64.b64decode(url.split(b",", 1)[1]) for key, (url, _) in widget._cache.items()}
    assert len(cached) > 2, "nothing was rendered ahead"
    for key, png in cached.items():
        fresh = getattr(widgets, name)()
        for param, value in key:
            fresh.controls[param].value = value  # each refreshes synchronously; the last one counts
        np.testing.assert_array_equal(pixels(png), pixels(fresh.png), err_msg=f"{name} at {key}")


def test_png_bytes_is_lossless():
    widget = widgets.p_gain()
    rgb = np.asarray(widget.figure.canvas.buffer_rgba())[:, :, :3]
    np.testing.assert_array_equal(pixels(plots.png_bytes(widget.figure)), rgb)
    np.testing.assert_array_equal(pixels(plots.png_bytes(widget.figure, compress_level=0)), rgb)
    with pytest.raises(ValueError, match="compress_level"):
        plots.png_bytes(widget.figure, compress_level=12)
