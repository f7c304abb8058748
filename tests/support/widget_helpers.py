"""What the widget tests share: building a widget, the values to drive it through, setting them as a
student or the browser does, and reading the figure back."""

from __future__ import annotations

import asyncio
import importlib
import io
import itertools
import warnings

import numpy as np
from PIL import Image

from lecture12 import widgets
from lecture12.widgets.params import value_grid

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def make(name: str):
    """Build a widget through its factory, as a notebook does (warnings are errors)."""
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        return getattr(widgets, name)()


def module_of(widget):
    """The chapter module of a widget (its constants: ``T_FINAL``, ``DT``, ...)."""
    return importlib.import_module(type(widget.scene).__module__)


def grid(widget, name: str, count: int | None = 7) -> list:
    """Values over a parameter's whole range, ends included, on its step grid (the package's own grid)."""
    return value_grid(widget.scene.params[name], count)


def sliders(widget) -> list[str]:
    """The names of a widget's slider parameters."""
    return [name for name, param in widget.scene.params.items() if param.kind in ("float", "int", "log")]


def drive(widget, **values) -> str:
    """Set controls the way a student does (through ``control.value``), warnings as errors; the status."""
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        for name, value in values.items():
            widget.controls[name].value = value
    status = widget.status_text
    assert_ok(status, values)
    return status


def drive_and_render(widget, **values) -> str:
    """:func:`drive`, then draw the figure as it stands (warnings as errors)."""
    status = drive(widget, **values)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        widget.render()
    return status


def sweep(widget, names: list[str], count: int = 5):
    """Every combination of ``count`` values of each named parameter, driven through the controls."""
    for combination in itertools.product(*(grid(widget, name, count) for name in names)):
        values = dict(zip(names, combination, strict=True))
        yield values, drive(widget, **values)


def assert_ok(status: str, values=None) -> None:
    assert status.strip(), f"empty status line for {values}"
    assert not status.startswith("error"), f"{values}: {status}"


def assert_render_changes(widget, name: str, value) -> None:
    before = widget.render()
    drive(widget, **{name: value})
    assert widget.render() != before, f"the figure did not change when {name} changed"


def line_xy(line):
    return np.asarray(line.get_xdata(), dtype=float), np.asarray(line.get_ydata(), dtype=float)


def curve(widget, label: str) -> tuple[np.ndarray, np.ndarray]:
    """The data of the line with this legend label, as the widget last drew it."""
    for axes in widget.figure.axes:
        for line in axes.get_lines():
            if line.get_label() == label:
                return line_xy(line)
    raise KeyError(label)


def offsets_as_complex(scatter) -> np.ndarray:
    points = np.asarray(scatter.get_offsets(), dtype=float)
    return np.sort_complex(points[:, 0] + 1j * points[:, 1])


def status_number(status: str, label: str) -> float:
    """The number printed right after ``label`` in a status line."""
    tail = status.split(label, 1)[1].strip()
    return float(tail.split()[0].rstrip(",.()"))


def pixels(png: bytes) -> np.ndarray:
    return np.asarray(Image.open(io.BytesIO(png)).convert("RGB"))


def from_browser(control, value):
    """Set a control the way a slider message from the browser does (ipywidgets' ``set_state``)."""
    control.set_state({"value": value})


async def settle(widget, timeout: float = 30.0):
    """Let the event loop run until the widget has nothing scheduled (its frames rendered ahead)."""
    loop = asyncio.get_running_loop()
    deadline = loop.time() + timeout
    while widget.pending:
        assert loop.time() < deadline, "the widget kept rendering"
        await asyncio.sleep(0.005)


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
