"""Drive the course in a real browser: JupyterLab 4 served locally, Debian's Chromium via playwright.

Shared by ``tests/test_browser_notebooks.py`` and ``benchmarks/slider_latency.py``. Nothing here is a test.

- :class:`LabServer` starts ``jupyter lab`` on 127.0.0.1 with a free port, a random token, fresh workspace
  and settings directories (autosave, news and update checks off, notebook windowing off so every cell's
  output is in the DOM) and ``--LabApp.expose_app_in_browser=True`` so the page has ``window.jupyterapp``.
  Its root is a temporary copy of the notebooks, so a run never writes outputs into the checkout.
- :func:`launch_chromium` starts ``/usr/bin/chromium`` (never a playwright-downloaded browser).
- :func:`open_notebook` / :func:`run_all_cells` open a notebook, accept a "Select Kernel" dialog, run every
  cell and wait until the kernel is idle and every widget has rendered.
"""

from __future__ import annotations

import json
import os
import re
import secrets
import shutil
import subprocess
import sys
import tempfile
import time
import urllib.request
from pathlib import Path

from lecture12.environment import NO_DELAY_SERVER_OPTION, kernel_environment

from . import free_port

CHROMIUM = "/usr/bin/chromium"
CHROMIUM_ARGS = [
    "--no-sandbox",
    "--disable-gpu",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--no-first-run",
]
ROOT = Path(__file__).resolve().parents[2]

# JupyterLab user settings for a quiet, deterministic page
_SETTINGS = {
    "@jupyterlab/docmanager-extension/plugin.jupyterlab-settings": {"autosave": False},
    "@jupyterlab/apputils-extension/notification.jupyterlab-settings": {
        "fetchNews": "false",
        "checkForUpdates": False,
    },
    "@jupyterlab/notebook-extension/tracker.jupyterlab-settings": {"windowingMode": "none"},
}


def chromium_available() -> bool:
    return os.access(CHROMIUM, os.X_OK)


def playwright_or_skip():
    """Return ``playwright.sync_api``; skip the test without Chromium (fail instead under ``CI=true``)."""
    import pytest

    if not chromium_available():
        message = f"{CHROMIUM} is missing (apt-get install chromium)"
        if os.environ.get("CI") == "true":
            pytest.fail(message)
        pytest.skip(message)
    return pytest.importorskip("playwright.sync_api")


class LabServer:
    """``jupyter lab`` serving a temporary copy of ``notebook_dir``; use as a context manager.

    Its kernels get the environment of ``lecture12 lab`` (one BLAS thread). ``quiet`` (the default) sets
    the user settings above, for tests; ``quiet=False`` leaves every setting at JupyterLab's default, as a
    new student has it (notebook windowing "contentVisibility": a cell off screen is in the DOM, not laid
    out; autosave on).
    """

    def __init__(
        self,
        notebook_dir: Path | str,
        *,
        startup_timeout: float = 90.0,
        nodelay: bool = True,
        quiet: bool = True,
    ):
        self.source = Path(notebook_dir)
        if not self.source.is_dir():
            raise ValueError(f"notebook_dir: expected a directory, got {str(notebook_dir)!r}")
        self.startup_timeout = startup_timeout
        self.nodelay = nodelay  # the kernel websocket of `lecture12 lab` (False: jupyter_server's own)
        self.quiet = quiet
        self.port = free_port()
        self.token = secrets.token_hex(16)
        self.process: subprocess.Popen | None = None
        self._tmp: tempfile.TemporaryDirectory | None = None

    @property
    def base_url(self) -> str:
        return f"http://127.0.0.1:{self.port}"

    def url(self, notebook: str) -> str:
        """The notebook in a workspace of its own (no tabs restored from an earlier page)."""
        self._pages = getattr(self, "_pages", 0) + 1
        return f"{self.base_url}/lab/workspaces/page{self._pages}/tree/{notebook}?reset&token={self.token}"

    def api(self, path: str, method: str = "GET"):
        request = urllib.request.Request(
            f"{self.base_url}/api/{path}", method=method, headers={"Authorization": f"token {self.token}"}
        )
        with urllib.request.urlopen(request, timeout=10) as response:
            body = response.read()
        return json.loads(body) if body else None

    def __enter__(self) -> LabServer:
        self._tmp = tempfile.TemporaryDirectory(prefix="lecture12-lab-")
        tmp = Path(self._tmp.name)
        self.root = tmp / "notebooks"
        shutil.copytree(self.source, self.root, ignore=shutil.ignore_patterns(".ipynb_checkpoints"))
        settings = tmp / "settings"
        settings.mkdir()
        for name, value in _SETTINGS.items() if self.quiet else ():
            path = settings / name
            path.parent.mkdir(parents=True, exist_ok=True)
            path.write_text(json.dumps(value))
        (tmp / "workspaces").mkdir()
        env = {
            **kernel_environment(),  # as `lecture12 lab` starts Jupyter
            "PYTHONPATH": os.pathsep.join(filter(None, [str(ROOT), os.environ.get("PYTHONPATH")])),
        }
        env.pop("MPLBACKEND", None)  # the kernel picks the inline backend, as for a student
        env["JUPYTER_CONFIG_DIR"] = str(tmp / "config")  # no user config leaks in
        env["JUPYTER_RUNTIME_DIR"] = str(tmp / "runtime")
        self.log = open(tmp / "lab.log", "w")  # noqa: SIM115 - closed in __exit__
        self.process = subprocess.Popen(
            [
                sys.executable,
                "-m",
                "jupyterlab",
                "--no-browser",
                "--ip=127.0.0.1",
                f"--port={self.port}",
                f"--IdentityProvider.token={self.token}",
                f"--LabApp.workspaces_dir={tmp / 'workspaces'}",
                f"--LabApp.user_settings_dir={settings}",
                "--LabApp.expose_app_in_browser=True",
                f"--ServerApp.root_dir={self.root}",
                *([NO_DELAY_SERVER_OPTION] if self.nodelay else []),
                *(["--allow-root"] if hasattr(os, "geteuid") and os.geteuid() == 0 else []),
            ],
            env=env,
            stdout=self.log,
            stderr=subprocess.STDOUT,
            cwd=self.root,
        )
        deadline = time.monotonic() + self.startup_timeout
        while time.monotonic() < deadline:
            if self.process.poll() is not None:
                raise RuntimeError(f"jupyter lab exited early:\n{Path(self.log.name).read_text()[-3000:]}")
            try:
                self.api("status")
                return self
            except OSError:
                time.sleep(0.3)
        self.__exit__(None, None, None)
        raise RuntimeError("jupyter lab did not start in time")

    def shutdown_kernels(self) -> None:
        """Stop every running kernel (frees the shared cores between notebooks)."""
        for session in self.api("sessions"):
            try:
                self.api(f"sessions/{session['id']}", method="DELETE")
            except OSError:
                pass

    def __exit__(self, *exc) -> None:
        if self.process is not None and self.process.poll() is None:
            try:
                self.shutdown_kernels()
            except OSError:
                pass
            self.process.terminate()
            try:
                self.process.wait(15)
            except subprocess.TimeoutExpired:
                self.process.kill()
                self.process.wait(5)
        if getattr(self, "log", None):
            self.log.close()
        if self._tmp is not None:
            self._tmp.cleanup()
            self._tmp = None


def launch_chromium(playwright, **kwargs):
    """Debian's Chromium, headless. Never ``playwright install``."""
    return playwright.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_ARGS, **kwargs)


# --- the page ---------------------------------------------------------------------------------------

_KERNEL_STATUS = """() => {
  const panel = window.jupyterapp && window.jupyterapp.shell.currentWidget;
  const kernel = panel && panel.sessionContext && panel.sessionContext.session
    && panel.sessionContext.session.kernel;
  return kernel ? kernel.status : null;
}"""

_BUSY_CELLS = """() => Array.from(document.querySelectorAll('.jp-Notebook .jp-InputArea-prompt'))
  .filter(e => e.textContent.includes('*')).length"""


def open_notebook(page, server: LabServer, notebook: str, *, timeout: float = 90.0) -> None:
    """Open a notebook and wait for its kernel; accepts a "Select Kernel" dialog if one appears."""
    page.goto(server.url(notebook), wait_until="domcontentloaded", timeout=timeout * 1000)
    page.wait_for_function(
        "() => window.jupyterapp && document.querySelector('.jp-Notebook')", timeout=timeout * 1000
    )
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        dialog = page.locator(".jp-Dialog")
        if dialog.count() and "Select Kernel" in dialog.first.inner_text():
            dialog.locator(".jp-mod-accept").first.click()
        if page.evaluate(_KERNEL_STATUS) == "idle":
            return
        page.wait_for_timeout(200)
    raise TimeoutError(f"{notebook}: the kernel did not become idle ({page.evaluate(_KERNEL_STATUS)})")


def wait_idle(page, *, timeout: float = 240.0, settle: float = 0.5) -> None:
    """Wait until the kernel is idle, no cell shows ``[*]`` and that has held for ``settle`` seconds."""
    deadline = time.monotonic() + timeout
    quiet_since = None
    while time.monotonic() < deadline:
        idle = page.evaluate(_KERNEL_STATUS) == "idle" and page.evaluate(_BUSY_CELLS) == 0
        if idle:
            quiet_since = quiet_since or time.monotonic()
            if time.monotonic() - quiet_since >= settle:
                return
        else:
            quiet_since = None
        page.wait_for_timeout(100)
    raise TimeoutError("the kernel did not go idle")


def run_all_cells(page, *, timeout: float = 240.0) -> None:
    """Run every cell (``notebook:run-all-cells``), then wait for the kernel to go idle."""
    page.evaluate("() => { window.jupyterapp.commands.execute('notebook:run-all-cells'); }")
    page.wait_for_timeout(300)
    wait_idle(page, timeout=timeout)


_UNEXECUTED = """() => window.jupyterapp.shell.currentWidget.content.widgets
  .map((cell, index) => [cell, index])
  .filter(([cell]) => cell.model.type === 'code' && !cell.model.executionCount)
  .map(([, index]) => index)"""


def wait_all_executed(page, *, timeout: float = 240.0) -> list[int]:
    """Wait until every code cell has an execution count; return the indices of those that still have none.

    After a cell fails, JupyterLab clears the ``[*]`` of the cells still queued behind it (even when Run All
    goes on past a ``raises-exception`` cell), so an idle kernel with no ``[*]`` does not yet mean that they
    have run: this waits for the counts themselves.
    """
    deadline = time.monotonic() + timeout
    while True:
        missing = page.evaluate(_UNEXECUTED)
        if not missing or time.monotonic() > deadline:
            wait_idle(page, timeout=max(10.0, deadline - time.monotonic()))
            return page.evaluate(_UNEXECUTED)
        page.wait_for_timeout(200)


def errors_on_page(page) -> list[str]:
    """Texts of error outputs and of stderr outputs that carry a traceback."""
    return page.evaluate(
        """() => {
      const out = [];
      for (const e of document.querySelectorAll(
          '.jp-OutputArea-output[data-mime-type="application/vnd.jupyter.error"]'))
        out.push(e.innerText.slice(0, 2000));
      for (const e of document.querySelectorAll(
          '.jp-OutputArea-output[data-mime-type="application/vnd.jupyter.stderr"]'))
        if (/Traceback|Error/.test(e.innerText)) out.push(e.innerText.slice(0, 2000));
      return out;
    }"""
    )


def cell_locator(page, index: int):
    """The ``index``-th cell of the notebook in the current tab."""
    panel = page.evaluate("() => window.jupyterapp.shell.currentWidget.id")
    return page.locator(f'[id="{panel}"] .jp-Notebook .jp-Cell').nth(index)


#: a picture's text alternative: an image's alt, or the aria-label of an element whose role is img
TEXT_ALTERNATIVE = "el => el.tagName === 'IMG' ? el.getAttribute('alt') : el.getAttribute('aria-label')"

#: a digest of what a figure shows: its pixels for a <canvas> (the live widget's picture), its bytes' URL for
#: an <img>; equal digests, the same picture
DIGEST = """el => {
  if (el.tagName !== 'CANVAS') return el.currentSrc || el.src;
  if (!el.width || !el.height) return 'empty';
  const data = el.getContext('2d').getImageData(0, 0, el.width, el.height).data;
  let hash = 2166136261;
  for (let i = 0; i < data.length; i += 1) hash = Math.imul(hash ^ data[i], 16777619);
  return `${el.width}x${el.height}:${(hash >>> 0).toString(16)}`;
}"""


def picture_digest(locator) -> str:
    """A digest of the picture a figure element shows (:data:`DIGEST`): equal for the same pixels."""
    return locator.evaluate(DIGEST)


# --- latency probe ----------------------------------------------------------------------------------
#
# Method: a capture-phase ``keydown`` listener on the document records ``event.timeStamp`` (the time the
# browser created the input event, on the ``performance.now()`` clock). A MutationObserver on the demo's
# output sees the figure change: for an ``<img>`` whose ``src`` changes (ipywidgets.Image) or an ``<img>``
# that is inserted (the inline backend's output), it waits for ``img.decode()`` (the pixels are decoded and
# ready to paint), then for the next ``requestAnimationFrame`` callback, and records ``performance.now()``
# there: the frame that paints the new figure. A ``<canvas>`` (the live widget's picture) has its new pixels
# when its ``data-shown`` changes (figure.js draws, then says which frame it drew), so only the frame is
# waited for; so is it for a text label. Latency is
# paint time minus keydown time.

_PROBE = """([root, kind]) => {
  const probe = {keys: [], paints: [], changes: [], decodes: [], kind};
  const painted = () => requestAnimationFrame(() => {
    probe.paints.push(performance.now());
    probe.waiters = probe.waiters.filter(done => !done());
  });
  const decoded = img => {
    probe.changes.push(performance.now());
    const done = () => { probe.decodes.push(performance.now()); painted(); };
    img.decode().then(done, done);
  };
  probe.onkey = e => probe.keys.push(e.timeStamp);
  document.addEventListener('keydown', probe.onkey, true);
  probe.observer = new MutationObserver(mutations => {
    let text = false;
    for (const m of mutations) {
      if (kind === 'img' && m.type === 'attributes' && m.target.tagName === 'IMG') decoded(m.target);
      if (kind === 'img' && m.type === 'attributes' && m.target.tagName === 'CANVAS') {
        probe.changes.push(performance.now()); probe.decodes.push(performance.now()); painted();
      }
      if (kind === 'newimg' && m.type === 'childList')
        for (const node of m.addedNodes) {
          if (node.nodeType !== 1) continue;
          const imgs = node.tagName === 'IMG' ? [node] : Array.from(node.querySelectorAll('img'));
          imgs.forEach(decoded);
        }
      if (kind === 'text' && (m.type === 'characterData' || m.type === 'childList')) text = true;
    }
    if (text) painted();
  });
  const options = {subtree: true, childList: true, characterData: kind === 'text'};
  if (kind === 'img') { options.attributes = true; options.attributeFilter = ['src', 'data-shown']; }
  probe.observer.observe(root, options);
  // resolves with the probe's state once more than `paints` paints are recorded, or after `ms`: a caller
  // waits for a paint without polling the page (polling takes the main thread the paint needs)
  const state = () => ({keys: probe.keys.slice(), paints: probe.paints.slice(),
                        changes: probe.changes.slice(), decodes: probe.decodes.slice()});
  probe.waiters = [];
  probe.after = (paints, ms) => new Promise(resolve => {
    const done = () => probe.paints.length > paints && (resolve(state()), true);
    if (done()) return;
    probe.waiters.push(done);
    setTimeout(() => resolve(state()), ms);
  });
  if (window.__probe) window.__probe.stop();
  probe.stop = () => {
    probe.observer.disconnect();
    document.removeEventListener('keydown', probe.onkey, true);
  };
  window.__probe = probe;
}"""


def install_probe(page, root, kind: str) -> None:
    """Watch ``root`` (an element handle) for figure updates of ``kind`` ('img', 'newimg' or 'text')."""
    if kind not in ("img", "newimg", "text"):
        raise ValueError(f"kind: expected 'img', 'newimg' or 'text', got {kind!r}")
    page.evaluate(_PROBE, [root, kind])


def probe_after(page, paints: int, timeout: float) -> dict:
    """Wait in the page (no polling from here) until the probe has more than ``paints`` paints, or
    ``timeout`` seconds have passed; return :func:`probe_state`'s dictionary."""
    return page.evaluate("([n, ms]) => window.__probe.after(n, ms)", [paints, timeout * 1000])


def probe_state(page) -> dict:
    """What the probe saw: the times of each ``keys`` (keydown), ``paints`` (the frame that paints a new
    figure) and, for an image, ``changes`` (its ``src`` set) and ``decodes`` (its pixels decoded)."""
    return page.evaluate(
        "() => { const p = window.__probe; return {keys: p.keys.slice(), paints: p.paints.slice(),"
        " changes: p.changes.slice(), decodes: p.decodes.slice()}; }"
    )


#: a slider's focusable part: ipywidgets 8's noUiSlider handle, or the course's labelled
#: ``<input type=range>`` (``lecture12.widgets.controls``)
SLIDER_HANDLES = ".noUi-handle, .lecture12-slider input[type=range]"


def slider_state(handle) -> dict:
    """``{'now', 'min', 'max'}`` of a slider handle: a noUiSlider handle (ipywidgets 8 sliders) or a native
    range input (the course's labelled sliders; a log slider's position is the exponent)."""
    return handle.evaluate(
        "h => h.tagName === 'INPUT' ? {now: +h.value, min: +h.min, max: +h.max}"
        " : {now: +h.getAttribute('aria-valuenow'), min: +h.getAttribute('aria-valuemin'),"
        " max: +h.getAttribute('aria-valuemax')}"
    )


def slider_keys(page, handle):
    """A keyboard actuator for a slider: each call presses one arrow key on its focused handle; the
    direction flips at the ends of the range."""
    direction = ["ArrowRight"]

    def act() -> None:
        state = slider_state(handle)
        if state["now"] >= state["max"] - 1e-12:
            direction[0] = "ArrowLeft"
        elif state["now"] <= state["min"] + 1e-12:
            direction[0] = "ArrowRight"
        handle.focus()
        page.keyboard.press(direction[0])

    def flip() -> None:
        direction[0] = "ArrowLeft" if direction[0] == "ArrowRight" else "ArrowRight"

    act.flip = flip  # for a step that changed nothing (a value past where the figure saturates)
    return act


def toggle_keys(page, buttons):
    """A keyboard actuator for ``ipywidgets.ToggleButtons``: focus the next option's button, press Space."""

    def act() -> None:
        active = buttons.evaluate_all("bs => bs.findIndex(b => b.classList.contains('mod-active'))")
        buttons.nth((active + 1) % buttons.count()).focus()
        page.keyboard.press("Space")

    return act


def checkbox_keys(page, checkbox):
    """A keyboard actuator for a checkbox: focus it, press Space."""

    def act() -> None:
        checkbox.focus()
        page.keyboard.press("Space")

    return act


def keyboard_actuator(page, output):
    """The first slider, else toggle buttons, else checkbox in ``output`` (a locator), as an actuator.

    Returns ``(kind, act)`` with kind 'slider', 'toggle' or 'checkbox', or ``(None, None)``."""
    handles = output.locator(SLIDER_HANDLES)
    if handles.count():
        return "slider", slider_keys(page, handles.first)
    toggles = output.locator(".widget-toggle-buttons button")
    if toggles.count() > 1:
        return "toggle", toggle_keys(page, toggles)
    checkboxes = output.locator(".widget-checkbox input[type=checkbox]")
    if checkboxes.count():
        return "checkbox", checkbox_keys(page, checkboxes.first)
    return None, None


def step_latencies(page, act, steps: int, *, timeout: float = 1.0, gap: float = 0.12) -> dict:
    """Call the actuator ``act`` (one key press) ``steps`` times, each after the previous figure painted.

    Returns ``{'latencies': [ms, ...], 'extra_paints': n}``. A key press that paints nothing in ``timeout``
    turns a slider round once; after 40 such presses in a row it raises.
    """
    latencies = []
    start = probe_state(page)
    misses = 0
    while len(latencies) < steps:
        before = probe_state(page)
        act()
        deadline = time.monotonic() + timeout
        while True:
            now = probe_state(page)
            if len(now["paints"]) > len(before["paints"]) and len(now["keys"]) > len(before["keys"]):
                break
            if time.monotonic() > deadline:
                break
            page.wait_for_timeout(2)
        if len(now["paints"]) == len(before["paints"]):
            # nothing changed: past this value the figure may not change any more; turn round, once
            misses += 1
            if misses > 40 or not hasattr(act, "flip"):
                raise TimeoutError(f"no figure update within {timeout} s of a key press")
            if misses == 1:
                act.flip()
            continue
        misses = 0
        latencies.append(now["paints"][len(before["paints"])] - now["keys"][-1])
        page.wait_for_timeout(gap * 1000)
    final = probe_state(page)
    paints = len(final["paints"]) - len(start["paints"])
    return {"latencies": latencies, "extra_paints": paints - steps}


def fast_drag(page, handle, presses: int, *, interval: float = 0.016, quiet: float = 1.5) -> dict:
    """Press an arrow key ``presses`` times ``interval`` s apart on a slider handle (a fast drag), then wait
    until nothing has painted for ``quiet`` s. Returns how many figures were painted, when the last one was
    after the last key press (ms), and the slider's final value."""
    handle.focus()
    state = slider_state(handle)
    direction = "ArrowRight" if state["now"] <= (state["min"] + state["max"]) / 2 else "ArrowLeft"
    before = probe_state(page)
    for _ in range(presses):
        page.keyboard.down(direction)
        page.keyboard.up(direction)
        page.wait_for_timeout(interval * 1000)
    last_count, last_change = -1, time.monotonic()
    while time.monotonic() - last_change < quiet:
        count = len(probe_state(page)["paints"])
        if count != last_count:
            last_count, last_change = count, time.monotonic()
        page.wait_for_timeout(20)
    after = probe_state(page)
    keys = after["keys"][len(before["keys"]) :]
    paints = after["paints"][len(before["paints"]) :]
    return {
        "presses": len(keys),
        "paints": len(paints),
        "settle_ms": (paints[-1] - keys[-1]) if paints and keys else float("nan"),
        "final_value": slider_state(handle)["now"],
    }


# --- accessibility (axe-core) -----------------------------------------------------------------------
#
# axe-core comes from ./node_modules (pinned in package-lock.json, installed by ``make install`` with
# ``npm ci``); it is injected into the page as an inline script, so nothing is fetched at run time.

AXE = ROOT / "node_modules" / "axe-core" / "axe.min.js"
#: WCAG 2.0 and 2.1, levels A and AA
WCAG_TAGS = ("wcag2a", "wcag2aa", "wcag21a", "wcag21aa")


#: nbconvert's alt text for an image that has none: not a description
PLACEHOLDER_ALT = "No description has been provided for this image"

#: Violations that are not ours to fix or not real, each with the reason: (rule id, a regular expression
#: matched against the element's selector and HTML) -> reason. Empty: there are none today.
FALSE_POSITIVES: dict[tuple[str, str], str] = {}


def axe_available() -> bool:
    return AXE.is_file()


def require_axe_and_browser():
    """``playwright.sync_api``; skip without Chromium or axe-core (fail instead under ``CI=true``)."""
    import pytest

    if not axe_available():
        message = f"{AXE} is missing (make install runs npm ci)"
        if os.environ.get("CI") == "true":
            pytest.fail(f"{message}; CI must run the accessibility tests")
        pytest.skip(message)
    return playwright_or_skip()


def real_violations(violations: list[dict]) -> list[dict]:
    """The violations not listed in FALSE_POSITIVES."""
    return [
        v
        for v in violations
        if not any(
            rule == v["rule"] and re.search(where, f"{v['target']} {v['html']}")
            for rule, where in FALSE_POSITIVES
        )
    ]


def describe_violations(violations: list[dict]) -> str:
    return "\n".join(
        f"- {v.get('where', '')} {v['rule']} ({v['impact']}): {v['help']}\n    {v['target']}\n    {v['html']}"
        f"\n    {v['summary']}"
        for v in violations
    )


def inject_axe(page) -> None:
    """Put axe-core into the page (once): ``window.axe``."""
    if not page.evaluate("() => typeof window.axe === 'object'"):
        page.add_script_tag(content=AXE.read_text())
        page.wait_for_function("() => typeof window.axe === 'object'")


def run_axe(page, context=None, *, tags=WCAG_TAGS) -> list[dict]:
    """Run axe-core with the WCAG rule ``tags`` over ``context`` (an axe context: a selector, a list of
    selectors, ``{'include': [...], 'exclude': [...]}``; None for the whole document).

    Returns the violations, one entry per rule and element:
    ``{'rule', 'impact', 'help', 'target', 'html', 'summary'}``.
    """
    inject_axe(page)
    return page.evaluate(
        """async ([context, tags]) => {
      const options = {runOnly: {type: 'tag', values: tags}, resultTypes: ['violations']};
      const results = await window.axe.run(context === null ? document : context, options);
      const out = [];
      for (const v of results.violations)
        for (const node of v.nodes)
          out.push({rule: v.id, impact: v.impact, help: v.help, target: node.target.join(' '),
                    html: node.html.slice(0, 300), summary: (node.failureSummary || '').slice(0, 400)});
      return out;
    }""",
        [context, list(tags)],
    )
