"""Running a chapter in a kernel: every cell, plus each demo's scrubber from the demo cell's own value.

After a ``demo`` cell runs, the builder asks the kernel for the scrubber of that cell's value (``Out[n]``,
the object the factory call returned), which must have ``scrubber_html(dpi=None) -> str``. No global
"latest widget" is consulted, and the injected code imports only the public :func:`demo_scrubber`.
"""

from __future__ import annotations

import os
import tempfile
from dataclasses import dataclass, field
from pathlib import Path

from lecture12.chapter import Chapter, Role
from lecture12.environment import kernel_environment
from lecture12.slides._plan import PACKAGE, SlideBuildError

KERNEL_NAME = "python3"
#: dots per inch of the scrubber frames: the widgets draw at 100 dpi for a laptop screen
SCRUBBER_DPI = 150
_SETUP_CODE = "%config InlineBackend.figure_formats = ['retina']"
_SCRUBBER_CODE = (
    "from lecture12.slides import demo_scrubber as _l12_demo_scrubber\n"
    "_l12_demo_scrubber(Out.get({count}), dpi={dpi})"
)


@dataclass(frozen=True)
class Executed:
    """What a run left besides the cells' outputs: each demo's scrubber page and the widget state."""

    #: cell index -> the scrubber's HTML
    scrubbers: dict[int, str] = field(default_factory=dict)
    #: model id -> widget state, as nbclient recorded it from the kernel's comm messages
    widget_state: dict = field(default_factory=dict)
    #: model id -> {buffer path: buffer}
    widget_buffers: dict = field(default_factory=dict)


def demo_scrubber(value, *, dpi: float | None = None):
    """Run inside a chapter's kernel: the scrubber of a demo cell's value, as an HTML display object.

    Parameters
    ----------
    value : object
        What the ``demo`` cell evaluated to: a lecture12 interactive, with ``scrubber_html(dpi=None)``.
    dpi : float, optional
        Draw the frames at this resolution (a projector wants more pixels than a laptop screen).

    Raises
    ------
    RuntimeError
        If the value has no ``scrubber_html``.
    """
    from IPython.display import HTML

    scrubber_html = getattr(value, "scrubber_html", None)
    if not callable(scrubber_html):
        raise RuntimeError(
            "the cell tagged 'demo' built no lecture12 interactive: its value is "
            f"{type(value).__name__} {str(value)[:40]!r} (it should be one factory call such as "
            "widgets.p_gain())"
        )
    return HTML(scrubber_html(dpi=dpi))


def kernel_env() -> dict[str, str]:
    """Return the kernel's environment: the course's (one BLAS thread), this package first, inline figures."""
    env = kernel_environment()
    env["PYTHONPATH"] = os.pathsep.join(p for p in (str(PACKAGE.parent), env.get("PYTHONPATH")) if p)
    # pytest and headless shells set MPLBACKEND=Agg, which would keep figures out of the outputs
    env["MPLBACKEND"] = "module://matplotlib_inline.backend_inline"
    env.setdefault("PYDEVD_DISABLE_FILE_VALIDATION", "1")
    return env


def execute(chapter: Chapter, notebook, folder: Path, timeout: int) -> Executed:
    """Run every cell of ``notebook`` (a copy of ``chapter.notebook``) in a fresh kernel in ``folder``.

    Raises
    ------
    nbclient.exceptions.CellExecutionError
        If a cell fails (a demo whose value has no scrubber, too).
    SlideBuildError
        If the kernel dies; the message ends with what the kernel wrote to stderr.
    """
    from nbclient import NotebookClient
    from nbclient.exceptions import CellExecutionError

    client = NotebookClient(
        notebook,
        timeout=timeout,
        kernel_name=KERNEL_NAME,
        resources={"metadata": {"path": str(folder)}},
        allow_errors=False,
        store_widget_state=True,
    )
    demos = {cell.index for cell in chapter.cells_with(Role.DEMO)}
    # the kernel's stderr goes to a file, not the terminal (it greets with a warning on every start); it is
    # shown if the kernel dies
    with tempfile.TemporaryFile() as kernel_stderr:
        try:
            return _run_cells(client, demos, stderr=kernel_stderr)
        except CellExecutionError:
            raise
        except Exception as error:
            kernel_stderr.seek(0)
            lines = kernel_stderr.read().decode(errors="replace").splitlines()
            log = "\n".join(line for line in lines if "without encryption" not in line).strip()
            if not log:
                raise
            message = f"{type(error).__name__}: {error}\nthe kernel said:\n{log[-3000:]}"
            raise SlideBuildError(message) from error


def _hidden(client, source: str, index: int):
    """Run code the deck does not show; ``execute_cell`` stores what it ran at ``nb.cells[index]``."""
    from nbformat.v4 import new_code_cell

    own = client.nb.cells[index]
    try:
        return client.execute_cell(new_code_cell(source), index, store_history=False)
    finally:
        client.nb.cells[index] = own


def _run_cells(client, demos: set[int], *, stderr) -> Executed:
    notebook = client.nb
    scrubbers: dict[int, str] = {}
    with client.setup_kernel(env=kernel_env(), stderr=stderr):
        reply = client.wait_for_reply(client.kc.kernel_info())
        if reply is not None and "language_info" in reply["content"]:
            notebook.metadata["language_info"] = reply["content"]["language_info"]
        if notebook.cells:
            _hidden(client, _SETUP_CODE, 0)
        for index, cell in enumerate(notebook.cells):
            if cell.cell_type != "code":
                continue
            client.execute_cell(cell, index, execution_count=client.code_cells_executed + 1)
            if index in demos:
                scrubbers[index] = _scrubber(client, cell, index)
    return Executed(scrubbers, client.widget_state, client.widget_buffers)


def _scrubber(client, cell, index: int) -> str:
    """Fetch the scrubber of the demo cell's value, from the kernel's output history by its own count."""
    results = [o for o in cell.outputs if o.get("output_type") == "execute_result"]
    count = results[-1].get("execution_count") if results else None
    if count is None:
        raise SlideBuildError(
            f"cell {index} (tagged demo) built no lecture12 interactive: it has no value (it should end in "
            "one factory call such as widgets.p_gain())"
        )
    result = _hidden(client, _SCRUBBER_CODE.format(count=int(count), dpi=SCRUBBER_DPI), index)
    pages = [o["data"]["text/html"] for o in result.outputs if "text/html" in o.get("data", {})]
    if not pages:
        raise SlideBuildError(f"cell {index} (tagged demo): the kernel returned no scrubber")
    return pages[-1]
