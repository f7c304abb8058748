"""The frames on the page, in real JupyterLab + Chromium: what the kernel drew stays on the page.

One notebook with chapter 2's widget. After a few key steps, the kernel is made busy (a ``time.sleep`` run
through the page's kernel connection): key steps back over the visited values still change the picture,
its alt text and the status live region at once, while the kernel is still busy, so no kernel round trip
was needed. A step to a value never drawn waits for the kernel. Then Python has the last value (the
truth), a change made in Python shows on the page, and a fast mouse drag over visited values sends fewer
messages to the kernel than it visits values, and a key press over a visited value sends its value to the
kernel after the frame that paints it, not before. Skipped when /usr/bin/chromium is missing, except under
``CI=true``.
"""

from __future__ import annotations

import json
import re
import statistics
import time
from pathlib import Path

import pytest
from support import browser, page_model

pytestmark = [pytest.mark.browser, pytest.mark.slow]  # JupyterLab and Chromium

ARTIFACTS = Path(__file__).resolve().parents[1] / "test-artifacts"

#: the widget's page budget in these tests: some 20 of its frames, not the whole range of its slider
BUDGET = 450_000

_KERNEL = "() => window.jupyterapp.shell.currentWidget.sessionContext.session.kernel"

# run code in the notebook's kernel without a cell; window.__done[id] = its stdout once it has finished
_EXECUTE = f"""([id, code]) => {{
  const kernel = ({_KERNEL})();
  window.__done = window.__done || {{}};
  let out = '';
  const future = kernel.requestExecute({{code, store_history: false}});
  future.onIOPub = msg => {{ if (msg.header.msg_type === 'stream') out += msg.content.text; }};
  future.done.then(() => {{ window.__done[id] = out; }});
}}"""

# every comm message the page sends to the kernel, counted
_COUNT = f"""() => {{
  const kernel = ({_KERNEL})();
  window.__sent = 0;
  window.__log = [];
  kernel.anyMessage.connect((_, args) => {{
    if (args.direction === 'send' && args.msg.header.msg_type === 'comm_msg') {{
      window.__sent += 1;
      window.__log.push(performance.now().toFixed(0) + ' ' + JSON.stringify(args.msg.content.data));
    }}
  }});
}}"""


def _notebook(folder: Path) -> None:
    import nbformat

    # a budget of some 20 of its frames (22 kB each), so the page cannot hold the slider's whole range (50)
    cells = [
        nbformat.v4.new_code_cell(
            f"from lecture12 import widgets\nw = widgets.p_gain()\nw.image.budget = {BUDGET}\nw"
        )
    ]
    notebook = nbformat.v4.new_notebook(cells=cells)
    notebook.metadata["kernelspec"] = {"name": "python3", "display_name": "Python 3", "language": "python"}
    nbformat.write(notebook, folder / "frames.ipynb")


@pytest.fixture(scope="module")
def wire() -> list:
    """Every message on the page's kernel websockets, as ``(direction, message)``, in order."""
    return []


def _watch(wire: list):
    """Record the messages of a kernel websocket (JupyterLab 4's v1 protocol) into ``wire``."""

    def record(direction: str, payload) -> None:
        if isinstance(payload, bytes | bytearray):
            wire.append((direction, page_model.decode_v1(bytes(payload))))

    def watch(websocket) -> None:
        if "/api/kernels/" in websocket.url and "/channels" in websocket.url:
            websocket.on("framesent", lambda payload: record("sent", payload))
            websocket.on("framereceived", lambda payload: record("received", payload))

    return watch


@pytest.fixture(scope="module")
def page(tmp_path_factory, wire):
    playwright_api = browser.playwright_or_skip()
    folder = tmp_path_factory.mktemp("frames")
    _notebook(folder)
    with browser.LabServer(folder) as server, playwright_api.sync_playwright() as p:
        chromium = browser.launch_chromium(p)
        try:
            page = chromium.new_page(viewport={"width": 1100, "height": 800})
            page.on("websocket", _watch(wire))
            browser.open_notebook(page, server, "frames.ipynb")
            browser.run_all_cells(page)
            assert not browser.errors_on_page(page)
            page.evaluate(_COUNT)
            yield page
        finally:
            chromium.close()


def _run(page, code: str, *, wait: bool = True, timeout: float = 60.0) -> str | None:
    """Run ``code`` in the kernel; with ``wait``, return its stdout once it has finished."""
    run_id = f"run{time.monotonic_ns()}"
    page.evaluate(_EXECUTE, [run_id, code])
    if not wait:
        return run_id
    page.wait_for_function(f"() => window.__done && '{run_id}' in window.__done", timeout=timeout * 1000)
    return page.evaluate(f"() => window.__done['{run_id}']")


def _kernel_status(page) -> str:
    return page.evaluate(f"() => ({_KERNEL})().status")


def _shown(page) -> dict:
    """What the figure shows: the frame's key (``data-shown``), its pixels, its text alternative, the status
    line and the slider's position."""
    image = page.locator(".lecture12-image")
    return {
        "src": image.get_attribute("data-shown"),
        "pixels": browser.picture_digest(image),
        "alt": image.get_attribute("aria-label"),
        "status": page.locator(".lecture12-status").inner_text(),
        "slider": page.locator(".lecture12-slider input[type=range]").input_value(),
    }


def _described(page, text: str, *, timeout: float = 30_000) -> None:
    """Wait until the figure's text alternative (the canvas's aria-label) says ``text``."""
    page.wait_for_function(
        "t => document.querySelector('.lecture12-image').getAttribute('aria-label').includes(t)",
        arg=text,
        timeout=timeout,
    )


def _gain(text: str) -> str:
    """The gain the alt text names ("Gain k = 1.1 1/s")."""
    found = re.search(r"Gain k = ([0-9.]+)", text)
    assert found, text
    return found.group(1)


def _press(page, key: str, before: dict, *, timeout: float = 10.0) -> dict:
    """Press ``key`` on the slider and wait until the picture changed; return what is shown then."""
    slider = page.locator(".lecture12-slider input[type=range]")
    slider.focus()
    page.keyboard.press(key)
    page.wait_for_function(
        "src => document.querySelector('.lecture12-image').dataset.shown !== src",
        arg=before["src"],
        timeout=timeout * 1000,
    )
    return _shown(page)


def test_visited_values_are_painted_by_the_page_while_the_kernel_is_busy(page):
    shown = _shown(page)
    assert _gain(shown["alt"]) == "0.8" and shown["alt"].endswith(shown["status"])
    visited = [shown]
    for key in ["ArrowRight"] * 3:  # 0.9, 1.0, 1.1: each drawn by the kernel and sent to the page
        visited.append(_press(page, key, visited[-1]))
    assert [_gain(v["alt"]) for v in visited] == ["0.8", "0.9", "1.0", "1.1"]
    browser.wait_idle(page)

    sleeping = _run(page, "import time; time.sleep(12)", wait=False)
    page.wait_for_function(f"() => ({_KERNEL})().status === 'busy'")
    started = time.monotonic()
    back = []
    for _ in range(3):  # back over the visited values: the page paints them
        back.append(_press(page, "ArrowLeft", back[-1] if back else visited[-1], timeout=3.0))
    assert time.monotonic() - started < 6.0 and _kernel_status(page) == "busy"
    for now, then in zip(back, reversed(visited[:-1]), strict=True):
        assert (now["src"], now["pixels"], now["alt"], now["status"]) == (
            then["src"],
            then["pixels"],
            then["alt"],
            then["status"],
        )
        assert now["alt"].endswith(": " + now["status"])
        assert f"k = {float(_gain(now['alt'])):.2f}" in now["status"]

    # a value the kernel never drew waits for the kernel
    page.locator(".lecture12-slider input[type=range]").focus()
    page.keyboard.press("End")
    page.wait_for_timeout(1000)
    still = _shown(page)
    assert _kernel_status(page) == "busy" and (still["src"], still["pixels"]) == (
        back[-1]["src"],
        back[-1]["pixels"],
    )
    page.wait_for_function(f"() => window.__done && '{sleeping}' in window.__done", timeout=30_000)
    _described(page, "Gain k = 5", timeout=20_000)
    last = _shown(page)
    assert last["alt"].endswith(": " + last["status"]) and "k = 5.00" in last["status"]
    browser.wait_idle(page)
    # the kernel got every value: the last one is the truth in Python
    assert _run(page, "print(w.controls['k'].value, w.alt_text == w.image.alt)").split() == ["5.0", "True"]

    # a change made in Python shows on the page, a visited value as a value never drawn
    for value in (0.9, 2.5):
        _run(page, f"w.controls['k'].value = {value}")
        _described(page, f"Gain k = {value:g}")
        now = _shown(page)
        assert f"k = {value:.2f}" in now["status"] and now["slider"] == f"{value:g}"
    ARTIFACTS.mkdir(exist_ok=True)
    page.locator(".lecture12-interactive").screenshot(path=str(ARTIFACTS / "frames-on-the-page.png"))


def test_a_fast_mouse_drag_over_visited_values_sends_few_messages(page):
    browser.wait_idle(page)
    slider = page.locator(".lecture12-slider input[type=range]")
    box = slider.bounding_box()
    y = box["y"] + box["height"] / 2
    # the thumb's track runs 0.1..5.0 over the input's width (less a thumb's width at each end)
    x_of = lambda k: box["x"] + 8 + (box["width"] - 16) * (k - 0.1) / 4.9  # noqa: E731
    _run(page, "w.controls['k'].value = 2.5")
    _described(page, "Gain k = 2.5")
    shown = _shown(page)
    for _ in range(5):  # 2.6 .. 3.0, each a key step, so the kernel draws them
        shown = _press(page, "ArrowRight", shown)
    assert _gain(shown["alt"]) == "3.0"
    browser.wait_idle(page)

    page.evaluate(
        """() => { window.__alts = [];
        const image = document.querySelector('.lecture12-image');
        new MutationObserver(() => window.__alts.push(image.getAttribute('aria-label')))
          .observe(image, {attributes: true, attributeFilter: ['aria-label']}); }"""
    )
    page.mouse.move(x_of(3.0), y)
    page.mouse.down()
    sent = page.evaluate("() => window.__sent")
    started = time.monotonic()
    for i in range(24):  # back and forth over 2.5..3.0 in about 0.6 s
        page.mouse.move(x_of(2.5 + 0.5 * abs(((i * 0.25) % 2) - 1)), y)
        page.wait_for_timeout(25)
    during = page.evaluate("() => window.__sent") - sent
    seconds = time.monotonic() - started
    alts = page.evaluate("() => window.__alts")
    page.mouse.up()
    # the picture and its alt text followed the hand, over every visited value, in the page
    assert len(alts) >= 12 and len({_gain(alt) for alt in alts}) >= 5, alts
    # ... and the kernel heard of it at most every 250 ms, fewer times than the picture changed
    report = (during, len(alts), seconds, page.evaluate("() => window.__log.slice(-8)"))
    assert during <= seconds / 0.25 + 2 and during < len(alts) / 2, report
    final = _shown(page)
    browser.wait_idle(page)
    # the drag's end reached Python exactly
    value = _run(page, "print(w.controls['k'].value)").strip()
    assert f"{float(value):g}" == final["slider"] and f"Gain k = {float(value):.3g}" in final["alt"]


def test_a_visited_value_is_painted_before_its_value_leaves_for_the_kernel(page):
    browser.wait_idle(page)
    _run(page, "w.controls['k'].value = 2.0")
    _described(page, "Gain k = 2.0 1/s:")
    shown = _shown(page)
    for _ in range(2):  # 2.1, 2.2: drawn by the kernel, now on the page
        shown = _press(page, "ArrowRight", shown)
    browser.wait_idle(page)
    # the time of the animation frame after each change of the picture, and of each message to the kernel
    page.evaluate(
        f"""() => {{ window.__painted = []; window.__sent_at = [];
        const image = document.querySelector('.lecture12-image');
        new MutationObserver(() => requestAnimationFrame(() => window.__painted.push(performance.now())))
          .observe(image, {{attributes: true, attributeFilter: ['data-shown']}});
        ({_KERNEL})().anyMessage.connect((_, args) => {{
          if (args.direction === 'send' && args.msg.header.msg_type === 'comm_msg')
            window.__sent_at.push(performance.now());
        }}); }}"""
    )
    back = _press(page, "ArrowLeft", shown)  # 2.1, held by the page
    assert _gain(back["alt"]) == "2.1"
    page.wait_for_function("() => window.__sent_at.length > 0")
    sent, painted = page.evaluate("() => [window.__sent_at, window.__painted]")
    # the key's message to the kernel did not take the main thread before the frame that paints its picture
    assert painted and sent[0] > painted[0], (sent, painted)
    browser.wait_idle(page)
    assert _run(page, "print(w.controls['k'].value)").strip() == "2.1"


def test_a_visited_value_is_on_the_canvas_in_the_task_of_its_key_press(page):
    """The frames around the one shown are kept decoded, so a key step to one of them draws its pixels while
    the key press is handled: the next animation frame paints it, with no decode to wait for."""
    browser.wait_idle(page)
    _run(page, "w.controls['k'].value = 3.5")
    _described(page, "Gain k = 3.5")
    shown = [_shown(page)]
    for _ in range(3):  # 3.6, 3.7, 3.8: drawn by the kernel, now on the page
        shown.append(_press(page, "ArrowRight", shown[-1]))
    browser.wait_idle(page)
    decoded = int(page.locator(".lecture12-figure").get_attribute("data-decoded"))
    assert 4 <= decoded <= 15, decoded
    # what the canvas shows when the range input's "change" reaches a listener added after the slider's
    page.evaluate(
        f"""() => {{ window.__in_task = [];
        const input = document.querySelector('.lecture12-slider input[type=range]');
        window.__in_task_listener = () => {{
          const canvas = document.querySelector('.lecture12-image');
          const label = canvas.getAttribute('aria-label');
          window.__in_task.push([canvas.dataset.shown, ({browser.DIGEST})(canvas), label]);
        }};
        input.addEventListener('change', window.__in_task_listener); }}"""
    )
    try:
        now = shown[-1]
        for _ in range(3):  # back to 3.7, 3.6, 3.5
            now = _press(page, "ArrowLeft", now)
        seen = page.evaluate("() => window.__in_task")
    finally:
        page.evaluate(
            """() => document.querySelector('.lecture12-slider input[type=range]')
                .removeEventListener('change', window.__in_task_listener)"""
        )
    wanted = [(then["src"], then["pixels"], then["alt"]) for then in reversed(shown[:-1])]
    assert [tuple(s) for s in seen] == wanted, (seen, wanted)
    browser.wait_idle(page)
    assert _run(page, "print(w.controls['k'].value)").strip() == "3.5"


def _comm_data(message: dict) -> dict:
    return message["content"].get("data") or {} if message["header"]["msg_type"] == "comm_msg" else {}


def _frames_received(messages) -> dict[str, int]:
    """The frames the kernel sent (custom messages with a PNG buffer): key -> bytes, in order of arrival."""
    frames = {}
    for direction, message in messages:
        data = _comm_data(message)
        content = data.get("content") or {}
        if direction == "received" and data.get("method") == "custom" and "frame" in content:
            frames.pop(content["frame"], None)
            frames[content["frame"]] = sum(len(b) for b in message["buffers"])
    return frames


def _updates_sent(messages) -> list:
    return [
        _comm_data(m)["state"]
        for direction, m in messages
        if direction == "sent" and _comm_data(m).get("method") == "update"
    ]


# the hand's events on the slider (seen before the slider's own handler: capture phase), and each change of
# the picture's alt text, in one log in the order they happened
_RECORD_HAND = """() => {
  const input = document.querySelector('.lecture12-slider input[type=range]');
  const image = document.querySelector('.lecture12-image');
  window.__hand = [];
  window.__seen = [];
  for (const kind of ['input', 'change'])
    document.addEventListener(kind, (event) => {
      if (event.target !== input) return;
      window.__hand.push([performance.now(), Number(input.value), kind]);
      window.__seen.push(['hand', Number(input.value)]);
    }, true);
  new MutationObserver(() => window.__seen.push(['alt', image.getAttribute('aria-label')]))
    .observe(image, {attributes: true, attributeFilter: ['aria-label']});
}"""


def test_the_class_benchmarks_model_predicts_the_messages_of_a_drag(page, wire):
    """The class benchmark's client (tests/support/page_model.py) sends what the page sends for a drag.

    The kernel renders the nearest steps ahead only (``sweep`` off) and the page has room for all, so the
    drag goes past what the page holds without frames dropped at the edge of a budget (where a few bytes
    decide which frame goes first); ``test_page_model.py`` and ``test_widget_live.py`` check the sweep.
    """
    browser.wait_idle(page)
    _run(page, "w.sweep = False\nw.image.budget = 8 * 2**20")
    try:
        _model_predicts_a_drag(page, wire)
    finally:
        _run(page, f"w.sweep = True\nw.image.budget = {BUDGET}")


def _model_predicts_a_drag(page, wire) -> None:
    _run(page, "w.controls['k'].value = 2.5")
    _described(page, "Gain k = 2.5")
    shown = _shown(page)
    for _ in range(5):  # 2.6 .. 3.0, each a key step: the kernel draws them and renders ahead around them
        shown = _press(page, "ArrowRight", shown)
    browser.wait_idle(page, settle=1.5)
    # what the page holds, as the kernel knows it (the page asks again for any it dropped)
    held = json.loads(_run(page, "import json\nprint(json.dumps(w.page_frames))"))
    assert set(held) <= set(_frames_received(list(wire)))
    opened = [
        m["content"]["data"]["state"]
        for d, m in list(wire)
        if d == "received" and m["header"]["msg_type"] == "comm_open"
    ]
    slider_state = next(s for s in opened if {"min", "max", "step", "value"} <= s.keys())
    control = {key: slider_state.get(key) for key in ("min", "max", "step", "base")} | {"value": 3.0}
    seconds = _run(
        page,
        "import time\nstarted = time.perf_counter()\nw.frames(values=[0.15, 0.25, 0.35, 0.45])\n"
        "print((time.perf_counter() - started) / 4)",
    )
    kernel = page_model.Kernel(
        render=float(seconds), frame_bytes=round(statistics.median(held.values())), sweep=False
    )
    browser.wait_idle(page, settle=1.0)

    slider = page.locator(".lecture12-slider input[type=range]")
    box = slider.bounding_box()
    y = box["y"] + box["height"] / 2
    x_of = lambda k: box["x"] + 8 + (box["width"] - 16) * (k - 0.1) / 4.9  # noqa: E731
    page.evaluate(_RECORD_HAND)
    start = len(wire)
    page.mouse.move(x_of(3.0), y)
    page.mouse.down()
    path = [2.5 + 0.5 * abs(((i * 0.125) % 2) - 1) for i in range(96)]  # over visited values
    path += [3.0 + 0.075 * i for i in range(1, 25)]  # out to 4.8, past what the page holds
    path += [4.8 - 0.05 * i for i in range(1, 13)]  # and back to 4.2
    for k in path:  # a hand's pace, some 20 moves a second, so the drag lasts seconds, not one hold
        page.mouse.move(x_of(k), y)
        page.wait_for_timeout(30)
    page.mouse.up()
    # the kernel answers and renders ahead; then nothing more comes
    quiet, count = time.monotonic(), len(wire)
    while time.monotonic() - quiet < 2.0:
        page.wait_for_timeout(200)
        if len(wire) != count:
            quiet, count = time.monotonic(), len(wire)
    browser.wait_idle(page)
    during = list(wire)[start:]
    sent, received = _updates_sent(during), _frames_received(during)

    hand = page.evaluate("() => window.__hand")
    t0 = hand[0][0]
    script = [page_model.Step((t - t0) / 1000, value, kind == "change") for t, value, kind in hand]
    predicted = page_model.predict(script, [control], ["range"], 0, held=held, kernel=kernel)
    report = {
        "steps": len(script),
        "updates sent": len(sent),
        "predicted": predicted.updates,
        "frames received": len(received),
        "predicted frames": predicted.frames,
        "render s": kernel.render,
        "sent": [s.get("value") for s in sent],
        "predicted sent": [round(v, 3) for _, v in predicted.sent],
    }
    # the page merges steps (how many depends on how many moves the browser delivered under the box's load:
    # 84 of 132 on a busy CI run, where 44 were sent; the model's count below is the test)
    assert len(script) >= 60 and len(sent) < len(script), report
    # over the visited values the picture followed the hand, and only the hand: no echo of a message sent
    # earlier took it back to a value the hand had left
    seen = page.evaluate("() => window.__seen")
    hand_value, moves = None, 0
    for kind, what in seen:
        if kind == "hand":
            hand_value, moves = what, moves + 1
        elif moves <= 96:
            assert float(_gain(what)) == pytest.approx(hand_value), (what, hand_value, seen[:120])
    assert abs(predicted.updates - len(sent)) <= 0.1 * len(sent), report
    assert abs(predicted.frames - len(received)) <= max(1, 0.1 * len(received)), report
    # the drag's end reached Python, as the model says it does
    value = float(_run(page, "print(w.controls['k'].value)"))
    assert value == pytest.approx(script[-1].value) == pytest.approx(predicted.sent[-1][1]), report


def test_the_page_keeps_its_frames_within_the_widgets_budget(page):
    browser.wait_idle(page)
    figure = page.locator(".lecture12-figure")
    held = lambda: (int(figure.get_attribute("data-frames")), int(figure.get_attribute("data-frame-bytes")))  # noqa: E731
    # what was drawn and rendered ahead (in the kernel's idle time, after the page opened) is on the page
    page.wait_for_function("() => +document.querySelector('.lecture12-figure').dataset.frameBytes > 200000")
    budget = 100_000  # four or five frames of this figure
    _run(page, f"w.image.budget = {budget}\nw.controls['k'].value = 1.0")
    _described(page, "Gain k = 1.0 1/s:")
    try:
        shown = _shown(page)
        for key in ["ArrowRight"] * 8 + ["ArrowLeft"] * 8:  # out to 1.8 and back: frames dropped, asked again
            now = _press(page, key, shown)
            step = 0.1 if key == "ArrowRight" else -0.1
            assert float(_gain(now["alt"])) == pytest.approx(float(_gain(shown["alt"])) + step)
            assert now["alt"].endswith(": " + now["status"])
            frames, size = held()
            assert size <= budget and 1 <= frames <= 5, (frames, size)
            shown = now
        browser.wait_idle(page)
        frames, size = held()
        assert size <= budget and 1 <= frames <= 5, (frames, size)
    finally:
        _run(page, "w.image.budget = 8 * 2**20")
