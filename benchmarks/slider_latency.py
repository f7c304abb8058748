"""How fast do the course's sliders feel, and how fast does the course run headless?

Three measurements, each against a reference measured in the same run (the machines are shared and noisy,
so only medians and ratios to a same-run reference mean anything):

1. Slider latency in real Chromium + JupyterLab (``--browser``): for every chapter widget in
   ``lecture12.widgets.FACTORIES`` that exists, the time from the ``keydown`` on its main slider to the frame
   that paints the updated figure (method: ``tests/support/browser.py``, "latency probe"). References on the
   same page: the FLOOR (an ipywidgets slider wired to an HTML label: the bare round trip), the same floor on
   the course's labelled slider (``floor/labelled``, ``lecture12.widgets.controls``, which the widgets use)
   and the USUAL PATTERN (``ipywidgets.interact`` redrawing a same-size figure through the inline
   backend). Also a fast drag: many key presses 16 ms apart; it reports how many figures were painted,
   when the last one was and whether it shows the final value.
2. Kernel side (``--kernel``): ``update(**params)`` and ``render()`` time of every widget over its slider.
   ``--visited``: a drag over values already visited (the frames are on the page), against the floor on
   the same page, directly and through a TCP relay on 127.0.0.1 that adds ``2 * --link-delay`` ms of round
   trip between browser and server.
   ``--student``: what a student's key press gets (:func:`chapter_latency`): each real chapter after Run
   All in a Lab started as ``lecture12 lab`` starts it, its first widget's first slider, 20 keys 250 ms
   apart, first over values the hand has not visited, then over the same values again, beside the floor
   in the same Lab; directly and through the relay.
3. Headless course (``--headless``): every ``notebooks/NN_*.ipynb`` executed with nbclient, against the
   floor of executing a notebook that only imports ``lecture12``.

Run from the repository root::

    PYTHONPATH=$PWD python benchmarks/slider_latency.py            # all three
    PYTHONPATH=$PWD python benchmarks/slider_latency.py --browser --steps 30
    PYTHONPATH=$PWD python benchmarks/slider_latency.py --student --chapters 0,2,3,4,5,6,7,8,9
"""

from __future__ import annotations

import argparse
import base64
import importlib.util
import io
import json
import os
import platform
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))  # the checkout, whose tests.support is a package

from tests.support import browser  # noqa: E402  (the browser tests' harness)

FIGSIZE = (7.2, 3.0)


def available_factories() -> list[str]:
    from lecture12.widgets import FACTORIES

    return [
        name
        for name, (module, _) in FACTORIES.items()
        if importlib.util.find_spec(f"lecture12.widgets.{module}")
    ]


SLIDER_KINDS = ("float", "int", "log")


def benchmark_controls(widget) -> list[tuple[str, str, int]]:
    """The controls the benchmark moves: the main parameter if it is a slider, else the first slider, else
    toggle buttons or a checkbox; and also the first slider when that is another one (chapter 8's horizon
    N, whose every step once redrew the background). Each as its name, its kind ('slider', 'toggle',
    'checkbox') and its index among the widget's controls of that kind (their order on the page)."""
    kinds = {
        name: "slider" if param.kind in SLIDER_KINDS else "toggle" if param.kind == "choice" else "checkbox"
        for name, param in widget.scene.params.items()
    }
    for wanted in ("slider", "toggle", "checkbox"):
        names = [name for name, kind in kinds.items() if kind == wanted]
        if names:
            name = widget.main_parameter if widget.main_parameter in names else names[0]
            chosen = [(name, wanted, names.index(name))]
            if wanted == "slider" and names[0] != name:
                chosen.append((names[0], wanted, 0))
            return chosen
    raise LookupError(f"{type(widget.scene).__name__} has no slider, toggle or checkbox")


def benchmark_control(widget) -> tuple[str, str, int]:
    """The widget's first benchmark control (see :func:`benchmark_controls`)."""
    return benchmark_controls(widget)[0]


def control_values(widget, name: str, samples: int) -> list:
    """Values across a control's range, on its step grid: the package's own grid."""
    from lecture12.widgets import value_grid

    return value_grid(widget.scene.params[name], samples)


def percentile(values, q) -> float:
    return float(np.percentile(np.asarray(values, dtype=float), q))


def machine() -> str:
    cpu = "unknown CPU"
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    load = ", ".join(f"{x:.2f}" for x in os.getloadavg()) if hasattr(os, "getloadavg") else "?"
    system = f"{platform.system()} {platform.release()}"
    return f"{platform.node()}: {cpu}, {os.cpu_count()} cores, {system}, load average {load}"


# --- 2. kernel side --------------------------------------------------------------------------------------


def kernel_side(names, samples: int = 25, rounds: int = 3) -> dict:
    """``update`` and ``render`` times over each widget's benchmark controls, interleaved over ``rounds``
    rounds. Rows are labelled like the browser's (``riccati_stepper[N]`` for a second control)."""
    import lecture12.widgets as widgets

    built = {name: getattr(widgets, name)() for name in names}
    rows = {}
    for name, widget in built.items():
        for position, (control_name, _, _) in enumerate(benchmark_controls(widget)):
            rows[f"{name}[{control_name}]" if position else name] = (widget, control_name)
    times = {label: {"update": [], "render": [], "refresh": []} for label in rows}
    for _ in range(rounds):
        for label, (widget, control_name) in rows.items():
            control = widget.controls[control_name]
            base = widget.values
            grid = control_values(widget, control_name, samples)
            for value in grid:
                start = time.perf_counter()
                widget.update(**{**base, control_name: value})
                middle = time.perf_counter()
                widget.render()
                end = time.perf_counter()
                times[label]["update"].append((middle - start) * 1e3)
                times[label]["render"].append((end - middle) * 1e3)
            for value in grid[::-1]:
                start = time.perf_counter()
                control.value = value  # the whole path of a change made in Python: update, render, send
                times[label]["refresh"].append((time.perf_counter() - start) * 1e3)
            control.value = base[control_name]
    out = {}
    for label, t in times.items():
        total = [u + r for u, r in zip(t["update"], t["render"], strict=True)]
        out[label] = {
            "update_ms": statistics.median(t["update"]),
            "render_ms": statistics.median(t["render"]),
            "total_ms": statistics.median(total),
            "total_p95_ms": percentile(total, 95),
            "refresh_ms": statistics.median(t["refresh"]),
            "png_kb": len(rows[label][0].png) / 1024,
        }
    return out


# --- 1. slider latency in the browser -------------------------------------------------------------------

FLOOR_CELL = """\
floor_slider = W.FloatSlider(value=0.8, min=0.1, max=5.0, step=0.1, description="floor k")
floor_label = W.HTML("k = 0.80")
floor_slider.observe(lambda change: setattr(floor_label, "value", f"k = {change['new']:.2f}"), names="value")
W.VBox([floor_slider, floor_label])"""

# the same floor on the course's labelled slider (lecture12.widgets.controls, what the widgets use)
LABELLED_FLOOR_CELL = """\
from lecture12.widgets.controls import Slider
labelled_slider = Slider(value=0.8, min=0.1, max=5.0, step=0.1, description="labelled k")
labelled_label = W.HTML("k = 0.80")
show = lambda change: setattr(labelled_label, "value", f"k = {change['new']:.2f}")  # noqa: E731
labelled_slider.observe(show, names="value")
W.VBox([labelled_slider, labelled_label])"""

INTERACT_CELL = f"""\
t = np.linspace(0, 5, 251)
def show(k=0.8):
    fig, ax = plt.subplots(figsize={FIGSIZE}, dpi=100, layout="constrained")
    ax.axhline(0, color="0.3", ls="--", lw=1, label="target")
    ax.plot(t, np.exp(-k * t), lw=2, label="x(t)")
    ax.set_xlim(0, 5); ax.set_ylim(-0.05, 1.05); ax.set_xlabel("t [s]"); ax.set_ylabel("x(t)")
    ax.legend(loc="upper right")
    plt.show()
W.interact(show, k=W.FloatSlider(value=0.8, min=0.1, max=5.0, step=0.1));"""


def benchmark_notebook(path: Path, names) -> list[dict]:
    """Write the benchmark notebook; returns one row per measurement: its label, probe kind, cell index
    (after the import cell), and for a chapter widget its factory and control (name, kind, index)."""
    import nbformat

    import lecture12.widgets as widgets

    cells = [
        nbformat.v4.new_code_cell(
            "%matplotlib inline\nimport ipywidgets as W\nimport matplotlib.pyplot as plt\n"
            "import numpy as np\nfrom lecture12 import widgets"
        ),
        nbformat.v4.new_code_cell(FLOOR_CELL),
        nbformat.v4.new_code_cell(LABELLED_FLOOR_CELL),
        nbformat.v4.new_code_cell(INTERACT_CELL),
    ]
    floor = ("k", "slider", 0)
    layout = [
        {"label": "floor", "probe": "text", "cell": 1, "widget": None, "control": floor},
        {"label": "floor/labelled", "probe": "text", "cell": 2, "widget": None, "control": floor},
        {"label": "interact", "probe": "newimg", "cell": 3, "widget": None, "control": floor},
    ]
    for name in names:
        controls = benchmark_controls(getattr(widgets, name)())
        cells.append(nbformat.v4.new_code_cell(f"widgets.{name}()"))
        shipped = len(cells) - 1
        # the same widget without frames rendered ahead: every step renders live
        cells.append(nbformat.v4.new_code_cell(f"cold = widgets.{name}()\ncold.precompute = 0\ncold"))
        for suffix, cell in (("", shipped), ("/live", shipped + 1)):
            for position, control in enumerate(controls):
                extra = f"[{control[0]}]" if position else ""
                label = f"{name}{extra}{suffix}"
                layout.append(
                    {"label": label, "probe": "img", "cell": cell, "widget": name, "control": control}
                )
    if "riccati_stepper" in names:
        # the same-run reference: the horizon slider as it was before its fix, its time axis following N
        cells.append(nbformat.v4.new_code_cell(FOLLOWING_LIMITS_CELL))
        control = ("N", "slider", 0)
        row = {"label": "riccati_stepper[N]/before", "probe": "img", "cell": len(cells) - 1}
        layout.append({**row, "widget": "riccati_stepper", "control": control, "reference": True})
    notebook = nbformat.v4.new_notebook(cells=cells)
    notebook.metadata["kernelspec"] = {"name": "python3", "display_name": "Python 3", "language": "python"}
    nbformat.write(notebook, path)
    return layout


#: chapter 8's widget before the horizon fix: every step of N moved the time axis, so the background was
#: redrawn instead of blitted
FOLLOWING_LIMITS_CELL = """\
from lecture12.widgets.live import Interactive
from lecture12.widgets.riccati_stepper import RiccatiStepper

class TimeAxisFollowsN(RiccatiStepper):
    def update(self, **values):
        status = super().update(**values)
        for ax in self.axes:
            if ax.get_xlim() != (-0.5, values["N"] + 0.5):
                ax.set_xlim(-0.5, values["N"] + 0.5)
                self.invalidate()
        return status

Interactive(TimeAxisFollowsN())"""


def image_bytes(img) -> bytes:
    data = img.evaluate(
        """async img => { if (img.tagName === 'CANVAS') return img.toDataURL('image/png').split(',')[1];
        const r = await fetch(img.src); const b = new Uint8Array(await r.arrayBuffer());
        let s = '';
        for (let i = 0; i < b.length; i += 8192) s += String.fromCharCode(...b.subarray(i, i + 8192));
        return btoa(s); }"""
    )
    return base64.b64decode(data)


def same_pixels(a: bytes, b: bytes) -> bool:
    from PIL import Image

    first = np.asarray(Image.open(io.BytesIO(a)).convert("RGB"), dtype=int)
    second = np.asarray(Image.open(io.BytesIO(b)).convert("RGB"), dtype=int)
    # a lossy encoding may differ by a few levels; a different figure differs by far more
    return first.shape == second.shape and float(np.abs(first - second).mean()) < 0.5


def browser_latency(names, steps: int, rounds: int, artifacts: Path, *, nodelay: bool = True) -> dict:
    from playwright.sync_api import sync_playwright

    import lecture12.widgets as widgets

    results: dict[str, dict] = {}
    with tempfile.TemporaryDirectory() as tmp:
        layout = benchmark_notebook(Path(tmp) / "bench.ipynb", names)
        with browser.LabServer(tmp, nodelay=nodelay) as server, sync_playwright() as p:
            chromium = browser.launch_chromium(p)
            page = chromium.new_page(viewport={"width": 1280, "height": 1000})
            browser.open_notebook(page, server, "bench.ipynb")
            browser.run_all_cells(page)
            page.wait_for_timeout(1500)
            errors = browser.errors_on_page(page)
            if errors:
                raise RuntimeError("the benchmark notebook failed:\n" + "\n".join(errors))
            for round_index in range(rounds):
                for row in layout:
                    label, kind, widget_name = row["label"], row["probe"], row["widget"]
                    control_name, control_kind, control_index = row["control"]
                    cell = browser.cell_locator(page, row["cell"])
                    cell.scroll_into_view_if_needed()
                    # the floor's probe watches only its label: the slider's own readout changes at once
                    watched = ".widget-html" if kind == "text" else ".jp-Cell-outputArea"
                    output = cell.locator(watched).first.element_handle()
                    browser.install_probe(page, output, kind)
                    if control_kind == "slider":
                        handle = cell.locator(browser.SLIDER_HANDLES).nth(control_index)
                        act = browser.slider_keys(page, handle)
                    elif control_kind == "toggle":
                        group = cell.locator(".widget-toggle-buttons").nth(control_index)
                        act = browser.toggle_keys(page, group.locator("button"))
                    else:
                        box = cell.locator(".widget-checkbox input[type=checkbox]").nth(control_index)
                        act = browser.checkbox_keys(page, box)
                    record = results.setdefault(
                        label, {"latencies": [], "extra_paints": 0, "control": control_kind}
                    )
                    browser.wait_idle(page, settle=0.3)
                    try:
                        measured = browser.step_latencies(page, act, steps)
                    except TimeoutError as error:
                        cell.screenshot(path=str(artifacts / f"latency-{_file_name(label)}-timeout.png"))
                        raise TimeoutError(f"{label} ({control_kind}): {error}") from None
                    print(f"{label}: p50 {statistics.median(measured['latencies']):.1f} ms", file=sys.stderr)
                    record["latencies"] += measured["latencies"]
                    record["extra_paints"] += measured["extra_paints"]
                    if round_index == rounds - 1:
                        shot = _file_name(label)
                        cell.screenshot(path=str(artifacts / f"latency-{shot}.png"))
                        if control_kind != "slider":
                            continue
                        if widget_name:
                            param = getattr(widgets, widget_name)().scene.params[control_name]
                            presses = drag_presses(handle, param.step)
                        else:  # the floor and interact sliders: step 0.1 over [0.1, 5]
                            presses = drag_presses(handle, 0.1)
                        drag = browser.fast_drag(page, handle, presses=presses)
                        browser.wait_idle(page)
                        record["drag"] = drag
                        if kind == "img" and not row.get("reference"):
                            record["drag"]["final_figure_ok"] = final_figure_matches(
                                cell, widget_name, control_name
                            )
                        cell.screenshot(path=str(artifacts / f"latency-{shot}-after-drag.png"))
            chromium.close()
    floor = results["floor"]["latencies"]
    floor_p50, floor_p95 = statistics.median(floor), percentile(floor, 95)
    for record in results.values():
        record["p50"] = statistics.median(record["latencies"])
        record["p95"] = percentile(record["latencies"], 95)
        record["p50_ratio"] = record["p50"] / floor_p50
        record["p95_ratio"] = record["p95"] / floor_p95
        record["p95_to_p50_ratio"] = record["p95"] / floor_p50
    return results


def drag_presses(handle, step: float, wanted: int = 25) -> int:
    """As many presses as fit between the slider's position and the far end of its range (at most 25)."""
    state = browser.slider_state(handle)
    room = max(state["max"] - state["now"], state["now"] - state["min"])
    return max(2, min(wanted, int(round(room / step))))


def _file_name(label: str) -> str:
    return label.replace("/", "-").replace("[", "-").replace("]", "")


def final_figure_matches(cell, name: str, moved: str) -> bool:
    """Does the image on the page equal a headless render of the widget at the sliders' values on the
    page (read from every slider of the cell, so an earlier row's moves count too)?"""
    import lecture12.widgets as widgets

    widget = getattr(widgets, name)()
    sliders = [n for n, param in widget.scene.params.items() if param.kind in SLIDER_KINDS]
    handles = cell.locator(browser.SLIDER_HANDLES)
    page_values = {}
    for index, slider_name in enumerate(sliders):
        param = widget.scene.params[slider_name]
        now = browser.slider_state(handles.nth(index))["now"]
        if param.kind == "log":  # the page's slider moves the exponent
            now = float(f"{param.base**now:.12g}")
        page_values[slider_name] = int(round(now)) if param.kind == "int" else float(now)
    for slider_name, value in page_values.items():
        widget.controls[slider_name].value = value
    shown = image_bytes(cell.locator(".lecture12-image").first)
    value = page_values[moved]
    # the slider's arithmetic in the browser can leave the last digit different; try the neighbours
    for candidate in (value, float(np.nextafter(value, np.inf)), float(np.nextafter(value, -np.inf))):
        if isinstance(value, int):
            candidate = int(round(candidate))
        widget.controls[moved].value = candidate
        if same_pixels(shown, widget.png):
            return True
    return False


# --- 1b. a drag over values already visited, on a fast and on a slow link -------------------------------


class DelayRelay:
    """A TCP relay on 127.0.0.1 that delays every chunk by ``delay`` seconds each way (netem is not here).

    The browser talks to ``port``; the relay talks to ``target`` (the Lab server). Each direction keeps its
    order, and a chunk is written ``delay`` after it was read, so a round trip grows by ``2 * delay``.
    """

    def __init__(self, target: int, delay: float):
        import asyncio
        import threading

        self.target, self.delay = target, delay
        self.loop = asyncio.new_event_loop()
        ready = threading.Event()

        async def serve():
            self.server = await asyncio.start_server(self._connect, "127.0.0.1", 0)
            self.port = self.server.sockets[0].getsockname()[1]
            ready.set()

        self.thread = threading.Thread(target=self.loop.run_forever, daemon=True)
        self.thread.start()
        asyncio.run_coroutine_threadsafe(serve(), self.loop)
        if not ready.wait(10):
            raise RuntimeError("the delaying relay did not start")

    async def _connect(self, reader, writer):
        import asyncio

        upstream_reader, upstream_writer = await asyncio.open_connection("127.0.0.1", self.target)
        await asyncio.gather(
            self._pipe(reader, upstream_writer), self._pipe(upstream_reader, writer), return_exceptions=True
        )

    async def _pipe(self, reader, writer):
        import asyncio

        queue: asyncio.Queue = asyncio.Queue()

        async def deliver():
            while True:
                due, chunk = await queue.get()
                if chunk is None:
                    break
                await asyncio.sleep(max(0.0, due - self.loop.time()))
                writer.write(chunk)
                await writer.drain()
            writer.close()

        sender = asyncio.ensure_future(deliver())
        try:
            while chunk := await reader.read(65536):
                queue.put_nowait((self.loop.time() + self.delay, chunk))
        finally:
            queue.put_nowait((self.loop.time() + self.delay, None))
            await sender

    def close(self) -> None:
        self.loop.call_soon_threadsafe(self.server.close)
        self.loop.call_soon_threadsafe(self.loop.stop)
        self.thread.join(5)


def pattern_keys(page, handle, run: int = 5):
    """A keyboard actuator that goes ``run`` steps right, then ``run`` left, and again: the same values."""
    sequence = ["ArrowRight"] * run + ["ArrowLeft"] * run
    pressed = [0]

    def act() -> None:
        handle.focus()
        page.keyboard.press(sequence[pressed[0] % len(sequence)])
        pressed[0] += 1

    return act


def visited_latency(names, steps: int, artifacts: Path, *, delay: float = 0.05) -> dict:
    """Slider to pixels over values already visited, beside the floor, directly and through a relay.

    One Lab server, two copies of one notebook (the floor's cell and each widget): the first page talks to
    Lab directly, the second through a :class:`DelayRelay` adding ``2 * delay`` of round trip. On each
    page, each slider first visits 5 steps right and 5 back (the kernel draws them), then ``steps`` key
    presses go over the same values, 250 ms apart; the floor (ipywidgets slider -> HTML label) is measured
    the same way on the same page.
    """
    import nbformat
    from playwright.sync_api import sync_playwright

    cells = [
        nbformat.v4.new_code_cell("import ipywidgets as W\nfrom lecture12 import widgets"),
        nbformat.v4.new_code_cell(FLOOR_CELL),
    ]
    cells += [nbformat.v4.new_code_cell(f"widgets.{name}()") for name in names]
    notebook = nbformat.v4.new_notebook(cells=cells)
    notebook.metadata["kernelspec"] = {"name": "python3", "display_name": "Python 3", "language": "python"}
    results: dict = {}
    with tempfile.TemporaryDirectory() as tmp:
        for copy in ("direct", "slow"):
            nbformat.write(notebook, Path(tmp) / f"{copy}.ipynb")
        with browser.LabServer(tmp) as server, sync_playwright() as p:
            relay = DelayRelay(server.port, delay)
            chromium = browser.launch_chromium(p)
            try:
                for link in ("direct", "slow"):
                    page = chromium.new_page(viewport={"width": 1280, "height": 1000})
                    if link == "slow":
                        server.port, direct_port = relay.port, server.port
                    try:
                        browser.open_notebook(page, server, f"{link}.ipynb", timeout=180)
                    finally:
                        if link == "slow":
                            server.port = direct_port
                    browser.run_all_cells(page)
                    page.wait_for_timeout(1500)
                    errors = browser.errors_on_page(page)
                    if errors:
                        raise RuntimeError("the benchmark notebook failed:\n" + "\n".join(errors))
                    for index, label in enumerate(["floor", *names], start=1):
                        cell = browser.cell_locator(page, index)
                        cell.scroll_into_view_if_needed()
                        handle = cell.locator(browser.SLIDER_HANDLES).first
                        watched = ".widget-html" if label == "floor" else ".jp-Cell-outputArea"
                        kind = "text" if label == "floor" else "img"
                        browser.install_probe(page, cell.locator(watched).first.element_handle(), kind)
                        act = pattern_keys(page, handle)
                        try:
                            browser.step_latencies(page, act, 10, timeout=5.0, gap=0.25)  # the visit
                        except TimeoutError as error:
                            cell.screenshot(
                                path=str(artifacts / f"visited-{link}-{_file_name(label)}-timeout.png")
                            )
                            raise TimeoutError(f"{link} {label}: {error}") from None
                        browser.wait_idle(page, settle=0.5)
                        measured = browser.step_latencies(page, act, steps, timeout=5.0, gap=0.25)
                        row = results.setdefault(label, {})
                        row[link] = measured["latencies"]
                        p50 = statistics.median(measured["latencies"])
                        print(f"{link} {label}: p50 {p50:.1f} ms", file=sys.stderr)
                        cell.screenshot(path=str(artifacts / f"visited-{link}-{_file_name(label)}.png"))
                    page.close()
            finally:
                chromium.close()
                relay.close()
    floor = {link: results["floor"][link] for link in ("direct", "slow")}
    out = {"delay_ms": 2000 * delay, "rows": {}}
    for label, row in results.items():
        stats = {}
        for link in ("direct", "slow"):
            stats[f"{link}_p50"] = statistics.median(row[link])
            stats[f"{link}_p95"] = percentile(row[link], 95)
            stats[f"{link}_p50_ratio"] = stats[f"{link}_p50"] / statistics.median(floor[link])
            stats[f"{link}_p95_ratio"] = stats[f"{link}_p95"] / percentile(floor[link], 95)
        stats["slow_over_direct_p50"] = stats["slow_p50"] / stats["direct_p50"]
        stats["steps"] = len(row["direct"])
        out["rows"][label] = stats
    return out


# --- 1c. what a student's key press gets: the real chapters after Run All --------------------------------

#: the issue's key sequence: 5 steps right, then 5 back, twice (20 keys, 250 ms apart)
STUDENT_PATTERN = (["ArrowRight"] * 5 + ["ArrowLeft"] * 5) * 2

#: the first widget's cell: the first cell of the chapter with a live widget and a slider in its output
_FIRST_WIDGET = """() => {
  const panel = window.jupyterapp.shell.currentWidget;
  const cells = Array.from(document.querySelectorAll(`[id="${panel.id}"] .jp-Notebook .jp-Cell`));
  return cells.findIndex(cell => cell.querySelector('.lecture12-interactive')
    && cell.querySelector('.lecture12-slider input[type=range], .noUi-handle'));
}"""


def paced_steps(page, handle, pattern, *, period: float = 0.25, timeout: float = 3.0) -> dict:
    """Press ``pattern``'s keys on a slider, one every ``period`` seconds (later if a paint takes longer).

    Returns, per key: ``latencies`` (keydown -> the first paint after it, ms; None: nothing painted within
    ``timeout``), ``to_src`` and ``to_decoded`` (keydown -> the image's ``src`` set, -> its pixels decoded;
    None for a text probe) and ``new`` (the key took the slider to a value it had not been at before in
    this call; its starting value counts as visited).
    """
    position, seen = 0, {0}
    out: dict[str, list] = {"latencies": [], "to_src": [], "to_decoded": [], "new": []}
    for key in pattern:
        position += 1 if key in ("ArrowRight", "ArrowUp") else -1
        out["new"].append(position not in seen)
        seen.add(position)
        start = time.monotonic()
        before = browser.probe_state(page)
        handle.focus()
        page.keyboard.press(key)
        now = browser.probe_after(page, len(before["paints"]), timeout)
        pressed = now["keys"][len(before["keys"])] if len(now["keys"]) > len(before["keys"]) else None
        for name, series in (("latencies", "paints"), ("to_src", "changes"), ("to_decoded", "decodes")):
            new_times = now[series][len(before[series]) :]
            out[name].append(new_times[0] - pressed if new_times and pressed is not None else None)
        rest = period - (time.monotonic() - start)
        if rest > 0:
            page.wait_for_timeout(rest * 1000)
    return out


def _shut_down(page) -> None:
    """Stop the kernel of the notebook in ``page``'s current tab (frees the shared cores)."""
    page.evaluate("() => window.jupyterapp.shell.currentWidget.sessionContext.shutdown()")


def chapter_latency(
    notebooks: Path, artifacts: Path, *, chapters=None, links=("direct", "slow"), delay: float = 0.05
) -> dict:
    """Slider to pixels as a student gets it, in each real chapter after Run All, beside the floor.

    One Lab server, started as ``lecture12 lab`` starts it (its kernel environment, the TCP_NODELAY
    websocket) with JupyterLab's default settings, serving a copy of the chapter notebooks and a floor
    notebook (an ipywidgets FloatSlider -> HTML label). On each link (``direct``; ``slow``: through a
    :class:`DelayRelay` adding ``2 * delay`` of round trip), the floor notebook stays open in a page of its
    own; each chapter opens in a fresh page, runs with Run All, and its first widget's first slider gets
    the key sequence :data:`STUDENT_PATTERN` twice: pass 1 (a new user's first moves: the values to the
    right were not visited by hand, only perhaps rendered ahead) and pass 2 (the same values again:
    visited). The floor gets the same 20 keys after each chapter. Latency: keydown -> the new figure
    decoded and painted (``tests/support/browser.py``'s probe).
    """
    import nbformat
    from playwright.sync_api import sync_playwright

    paths = sorted(notebooks.glob("[0-9][0-9]_*.ipynb"))
    if chapters is not None:
        paths = [path for path in paths if int(path.name[:2]) in chapters]
    results: dict = {"links": {}, "delay_ms": 2000 * delay}
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp) / "course"
        folder.mkdir()
        for path in paths:
            (folder / path.name).write_bytes(path.read_bytes())
        floor_nb = nbformat.v4.new_notebook(
            cells=[nbformat.v4.new_code_cell("import ipywidgets as W"), nbformat.v4.new_code_cell(FLOOR_CELL)]
        )
        floor_nb.metadata["kernelspec"] = {
            "name": "python3",
            "display_name": "Python 3",
            "language": "python",
        }
        nbformat.write(floor_nb, folder / "floor.ipynb")
        with browser.LabServer(folder, quiet=False) as server, sync_playwright() as p:
            relay = DelayRelay(server.port, delay)
            chromium = browser.launch_chromium(p)
            direct_port = server.port
            try:
                for link in links:
                    server.port = relay.port if link == "slow" else direct_port
                    rows = results["links"].setdefault(link, {"floor": {"latencies": []}, "chapters": {}})
                    floor_page = chromium.new_page(viewport={"width": 1280, "height": 1000})
                    browser.open_notebook(floor_page, server, "floor.ipynb", timeout=180)
                    browser.run_all_cells(floor_page)
                    floor_cell = browser.cell_locator(floor_page, 1)
                    floor_handle = floor_cell.locator(browser.SLIDER_HANDLES).first
                    browser.install_probe(
                        floor_page, floor_cell.locator(".widget-html").first.element_handle(), "text"
                    )
                    for path in paths:
                        page = chromium.new_page(viewport={"width": 1280, "height": 1000})
                        page.bring_to_front()
                        browser.open_notebook(page, server, path.name, timeout=180)
                        started = time.monotonic()
                        browser.run_all_cells(page, timeout=600)
                        run_all_s = time.monotonic() - started
                        errors = browser.errors_on_page(page)
                        index = page.evaluate(_FIRST_WIDGET)
                        if index < 0:
                            print(f"{link} {path.name}: no widget with a slider", file=sys.stderr)
                            _shut_down(page)
                            page.close()
                            continue
                        cell = browser.cell_locator(page, index)
                        cell.scroll_into_view_if_needed()
                        handle = cell.locator(browser.SLIDER_HANDLES).first
                        label = handle.evaluate("h => h.labels && h.labels[0] ? h.labels[0].textContent : ''")
                        output = cell.locator(".jp-Cell-outputArea").first.element_handle()
                        browser.install_probe(page, output, "img")
                        page.wait_for_timeout(250)
                        held = cell.locator(".lecture12-figure").first
                        passes = {}
                        for name in ("first", "visited"):
                            frames_before = held.get_attribute("data-frames")
                            passes[name] = paced_steps(page, handle, STUDENT_PATTERN)
                            passes[name]["frames_before"] = frames_before
                        png_kb = held.evaluate("f => f.dataset.frameBytes / f.dataset.frames / 1024")
                        cell.screenshot(path=str(artifacts / f"student-{link}-{path.stem}.png"))
                        _shut_down(page)
                        page.close()
                        floor_page.bring_to_front()
                        floor = paced_steps(floor_page, floor_handle, STUDENT_PATTERN)
                        rows["floor"]["latencies"] += floor["latencies"]
                        rows["chapters"][path.stem] = {
                            "slider": label,
                            "run_all_s": run_all_s,
                            "errors": len(errors),
                            "png_kb": png_kb,
                            **passes,
                            "floor": floor["latencies"],
                        }
                        summary = ", ".join(
                            f"{name} p50 {_p50(passes[name]['latencies']):.1f} ms" for name in passes
                        )
                        print(
                            f"{link} {path.stem} [{label}]: {summary}; floor p50 "
                            f"{_p50(floor['latencies']):.1f} ms; load {os.getloadavg()[0]:.2f}",
                            file=sys.stderr,
                        )
                    _shut_down(floor_page)
                    floor_page.close()
            finally:
                server.port = direct_port
                chromium.close()
                relay.close()
    return summarize_chapters(results)


def _p50(latencies) -> float:
    measured = [x for x in latencies if x is not None]
    return statistics.median(measured) if measured else float("nan")


def _stats(latencies) -> dict:
    measured = [x for x in latencies if x is not None]
    if not measured:
        return {"n": 0, "missed": len(latencies), "p50": float("nan"), "p95": float("nan")}
    return {
        "n": len(measured),
        "missed": len(latencies) - len(measured),
        "p50": statistics.median(measured),
        "p95": percentile(measured, 95),
    }


def summarize_chapters(results: dict) -> dict:
    """Medians and p95 per chapter and pass, and their ratios to the same link's floor (pooled)."""
    for rows in results["links"].values():
        floor = _stats(rows["floor"]["latencies"])
        rows["floor"].update(floor)
        for row in rows["chapters"].values():
            first, visited = row["first"], row["visited"]
            cuts = {
                "first": first["latencies"],
                "first_new": [x for x, new in zip(first["latencies"], first["new"], strict=True) if new],
                "visited": visited["latencies"],
            }
            for name, latencies in cuts.items():
                stats = _stats(latencies)
                stats["p50_ratio"] = stats["p50"] / floor["p50"]
                stats["p95_ratio"] = stats["p95"] / floor["p95"]
                row[f"{name}_stats"] = stats
    links = results["links"]
    if "direct" in links and "slow" in links:
        for name, row in links["slow"]["chapters"].items():
            direct = links["direct"]["chapters"].get(name)
            if direct:
                row["visited_over_direct_p50"] = row["visited_stats"]["p50"] / direct["visited_stats"]["p50"]
    return results


# --- 3. headless course ---------------------------------------------------------------------------------


def execute(path: Path, cwd: Path) -> float:
    import nbclient
    import nbformat

    notebook = nbformat.read(path, as_version=4)
    client = nbclient.NotebookClient(
        notebook, timeout=600, kernel_name="python3", resources={"metadata": {"path": cwd}}
    )
    start = time.perf_counter()
    client.execute()
    return time.perf_counter() - start


def headless_course(repeats: int, notebook_dir: Path) -> dict:
    import nbformat

    notebooks = sorted(notebook_dir.glob("[0-9][0-9]_*.ipynb"))
    os.environ["PYTHONPATH"] = os.pathsep.join(filter(None, [str(ROOT), os.environ.get("PYTHONPATH")]))
    with tempfile.TemporaryDirectory() as tmp:
        floor_path = Path(tmp) / "floor.ipynb"
        floor_nb = nbformat.v4.new_notebook(cells=[nbformat.v4.new_code_cell("import lecture12")])
        nbformat.write(floor_nb, floor_path)
        floors, times = [], {}
        for _ in range(repeats):
            floors.append(execute(floor_path, Path(tmp)))
            for path in notebooks:
                times.setdefault(path.name, []).append(execute(path, notebook_dir))
        floors.append(execute(floor_path, Path(tmp)))
    floor = statistics.median(floors)
    per_notebook = {name: statistics.median(values) for name, values in times.items()}
    return {
        "floor_s": floor,
        "notebooks": {name: {"s": s, "ratio": s / floor} for name, s in per_notebook.items()},
        "total_s": sum(per_notebook.values()),
    }


# --- report ---------------------------------------------------------------------------------------------


def report(results: dict) -> str:
    lines = [f"machine: {results['machine']}", f"command: {results['command']}", ""]
    if "kernel" in results:
        lines += [
            "Kernel-side update (median over the slider's range; goal update + render <= 15 ms)",
            "| widget | update ms | render ms | total ms | total p95 ms | slider event -> image ms "
            "| image kB |",
            "| --- | ---: | ---: | ---: | ---: | ---: | ---: |",
        ]
        for name, r in results["kernel"].items():
            lines.append(
                f"| {name} | {r['update_ms']:.2f} | {r['render_ms']:.2f} | {r['total_ms']:.2f} | "
                f"{r['total_p95_ms']:.2f} | {r['refresh_ms']:.2f} | {r['png_kb']:.1f} |"
            )
        lines.append("")
    if "browser" in results:
        b = results["browser"]
        lines += [
            "Slider latency, keydown -> updated figure painted (goal: p50 <= 2x floor, p95 <= 4x floor)",
            "| widget | control | steps | p50 ms | p95 ms | p50 / floor p50 | p95 / floor p95 "
            "| p95 / floor p50 "
            "| fast drag: presses, figures, last figure after last key (ms), final figure right |",
            "| --- | --- | ---: | ---: | ---: | ---: | ---: | ---: | --- |",
        ]
        for name, r in b.items():
            drag = r.get("drag", {})
            ok = drag.get("final_figure_ok", "-")
            cells = [
                name,
                r.get("control", "slider"),
                str(len(r["latencies"])),
                f"{r['p50']:.1f}",
                f"{r['p95']:.1f}",
                f"{r['p50_ratio']:.2f}x",
                f"{r['p95_ratio']:.2f}x",
                f"{r['p95_to_p50_ratio']:.2f}x",
                f"{drag.get('presses', '-')}, {drag.get('paints', '-')}, "
                f"{drag.get('settle_ms', float('nan')):.0f}, {ok}",
            ]
            lines.append("| " + " | ".join(cells) + " |")
        lines.append("")
    if "visited" in results:
        v = results["visited"]
        lines += [
            "A drag over values already visited: keydown -> figure painted, on a direct link and through a "
            f"relay adding {v['delay_ms']:.0f} ms of round trip (goal: direct p50 <= 0.5x and p95 <= 1x the "
            "floor; slow p50 within 1.5x of direct)",
            "| slider | steps | direct p50 ms | direct p95 ms | / floor p50 | / floor p95 | slow p50 ms "
            "| slow p95 ms | slow / direct p50 |",
            "| --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: |",
        ]
        for name, r in v["rows"].items():
            lines.append(
                f"| {name} | {r['steps']} | {r['direct_p50']:.1f} | {r['direct_p95']:.1f} "
                f"| {r['direct_p50_ratio']:.2f}x | {r['direct_p95_ratio']:.2f}x | {r['slow_p50']:.1f} "
                f"| {r['slow_p95']:.1f} | {r['slow_over_direct_p50']:.2f}x |"
            )
        lines.append("")
    if "student" in results:
        lines += student_report(results["student"])
    if "headless" in results:
        h = results["headless"]
        lines += [
            f"Headless course (nbclient; floor = a kernel that imports lecture12: {h['floor_s']:.2f} s; "
            "goal <= 1.5x per notebook)",
            "| notebook | s | / floor |",
            "| --- | ---: | ---: |",
        ]
        for name, r in h["notebooks"].items():
            lines.append(f"| {name} | {r['s']:.2f} | {r['ratio']:.2f}x |")
        lines.append(f"| total | {h['total_s']:.2f} | |")
    return "\n".join(lines)


def student_report(student: dict) -> list[str]:
    """The chapters' table: per link and chapter, each pass's p50 and p95 and their ratios to the floor."""
    lines = []
    for link, rows in student["links"].items():
        floor = rows["floor"]
        where = (
            "direct"
            if link == "direct"
            else f"through a relay adding {student['delay_ms']:.0f} ms of round trip"
        )
        lines += [
            f"Each chapter after Run All, its first widget's first slider, 20 keys 250 ms apart ({where}); "
            f"floor (FloatSlider -> HTML, same Lab, after each chapter): p50 {floor['p50']:.1f} ms, "
            f"p95 {floor['p95']:.1f} ms over {floor['n']} keys",
            "| chapter | slider | image kB | pass 1: p50 ms | p95 ms | p50 / floor | p95 / floor "
            "| pass 1, new values only: p50 ms | p50 / floor | pass 2 (visited): p50 ms | p95 ms "
            "| p50 / floor | p95 / floor | missed keys |"
            + (" visited: slow / direct p50 |" if link == "slow" else ""),
            "| --- | --- " + "| ---: " * 12 + "|" + (" ---: |" if link == "slow" else ""),
        ]
        for name, row in rows["chapters"].items():
            first, new, visited = row["first_stats"], row["first_new_stats"], row["visited_stats"]
            cells = [
                name,
                row["slider"],
                f"{row['png_kb']:.1f}",
                f"{first['p50']:.1f}",
                f"{first['p95']:.1f}",
                f"{first['p50_ratio']:.2f}x",
                f"{first['p95_ratio']:.2f}x",
                f"{new['p50']:.1f}",
                f"{new['p50_ratio']:.2f}x",
                f"{visited['p50']:.1f}",
                f"{visited['p95']:.1f}",
                f"{visited['p50_ratio']:.2f}x",
                f"{visited['p95_ratio']:.2f}x",
                str(first["missed"] + visited["missed"]),
            ]
            if link == "slow":
                cells.append(f"{row.get('visited_over_direct_p50', float('nan')):.2f}x")
            lines.append("| " + " | ".join(cells) + " |")
        lines.append("")
    return lines


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--browser", action="store_true", help="slider latency in Chromium")
    parser.add_argument("--kernel", action="store_true", help="kernel-side update + render time")
    parser.add_argument("--headless", action="store_true", help="execute the course with nbclient")
    parser.add_argument(
        "--visited",
        action="store_true",
        help="a drag over values already visited, direct and through a delaying relay, beside the floor",
    )
    parser.add_argument(
        "--student",
        action="store_true",
        help="what a student's key press gets: each real chapter after Run All, its first widget's first "
        "slider, 20 keys 250 ms apart (5 right, 5 left, twice), then the same again over visited values, "
        "beside the floor in the same Lab; direct and through the delaying relay",
    )
    parser.add_argument(
        "--chapters", default="", help="--student: comma-separated chapter numbers (default: all)"
    )
    parser.add_argument(
        "--links", default="direct,slow", help="--student: 'direct', 'slow' or both (default direct,slow)"
    )
    parser.add_argument(
        "--link-delay", type=float, default=50.0, help="--visited: ms the relay adds each way (default 50)"
    )
    parser.add_argument(
        "--nagle",
        action="store_true",
        help="jupyter_server's own kernel websocket (Nagle on), not the one of `lecture12 lab` (TCP_NODELAY)",
    )
    parser.add_argument("--steps", type=int, default=15, help="slider steps per widget per round")
    parser.add_argument("--rounds", type=int, default=2, help="rounds over all widgets (interleaved)")
    parser.add_argument("--repeats", type=int, default=1, help="headless executions per notebook")
    parser.add_argument(
        "--widgets", default="", help="comma-separated factory names (default: all that exist)"
    )
    parser.add_argument("--notebooks", type=Path, default=ROOT / "notebooks", help="the chapter notebooks")
    parser.add_argument("--json", type=Path, help="also write the raw results here")
    parser.add_argument("--artifacts", type=Path, default=ROOT / "test-artifacts")
    args = parser.parse_args(argv)
    links = tuple(link for link in args.links.split(",") if link)
    if not links or set(links) - {"direct", "slow"}:
        parser.error(f"--links: expected 'direct', 'slow' or both, comma-separated, got {args.links!r}")
    try:
        chapters = {int(n) for n in args.chapters.split(",") if n} or None
    except ValueError:
        parser.error(f"--chapters: expected comma-separated chapter numbers, got {args.chapters!r}")
    if not (args.browser or args.kernel or args.headless or args.visited or args.student):
        args.browser = args.kernel = args.headless = True
    names = [n for n in args.widgets.split(",") if n] or available_factories()
    args.artifacts.mkdir(parents=True, exist_ok=True)
    results: dict = {"machine": machine(), "command": " ".join(["python", *sys.argv])}
    if args.kernel:
        results["kernel"] = kernel_side(names)
    if args.browser:
        if not browser.chromium_available():
            print(f"{browser.CHROMIUM} is missing; skipping the browser measurement", file=sys.stderr)
        else:
            results["browser"] = browser_latency(
                names, args.steps, args.rounds, args.artifacts, nodelay=not args.nagle
            )
    if args.visited:
        results["visited"] = visited_latency(names, args.steps, args.artifacts, delay=args.link_delay / 1000)
    if args.student:
        results["student"] = chapter_latency(
            args.notebooks, args.artifacts, chapters=chapters, links=links, delay=args.link_delay / 1000
        )
    if args.headless:
        results["headless"] = headless_course(args.repeats, args.notebooks)
    text = report(results)
    print(text)
    if args.json:
        args.json.write_text(json.dumps(results, indent=1, default=float))
    return 0


if __name__ == "__main__":
    sys.exit(main())
