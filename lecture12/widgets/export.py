"""The scrubber export: a scene's frames as a self-contained HTML player for a slide deck.

A range input steps through precomputed frames of one parameter. It needs no kernel and no network: the
frames are inline PNGs and the script is inline. The markup and the script are the package files
``web/scrubber.html`` and ``web/scrubber.js``. Each frame carries its text alternative, which the image's
``alt`` follows as the scrubber moves; the caption is a polite live region.
"""

from __future__ import annotations

import base64
import hashlib
import html
import json
import string
from functools import cache
from importlib.resources import files
from typing import Any

from lecture12.widgets.scene import Scene

__all__ = ["scrubber_html"]


@cache
def _web(name: str) -> str:
    return (files("lecture12.widgets") / "web" / name).read_text(encoding="utf-8")


def scrubber_html(
    scene: Scene, values: dict[str, Any], *, parameter: str | None = None, sweep=None, dpi=None
) -> str:
    """Render the scrubber over ``parameter`` (default: the main parameter), the others at ``values``.

    Parameters
    ----------
    scene : Scene
        The scene to draw; its artists are left as ``values`` draws them.
    values : dict
        The value of every parameter; the swept one's value is the frame the scrubber opens on.
    parameter : str, optional
        The parameter to sweep.
    sweep : sequence, optional
        The values to sweep (default: ``scene.sweep_values``).
    dpi : float, optional
        Resolution of the frames (default: the scene's own).

    Returns
    -------
    str
        One ``<div class='lecture12-scrubber'>`` with its frames and script inline.
    """
    parameter = parameter or scene.main_parameter
    if parameter not in scene.params:
        raise ValueError(f"parameter: expected one of {sorted(scene.params)}, got {parameter!r}")
    param = scene.params[parameter]
    with scene.resolution(dpi):
        frames = scene.frames(values, parameter, sweep)
    if not frames:
        raise ValueError(f"sweep: expected at least one value of {parameter!r}, got none")
    sources = [f"data:image/png;base64,{base64.b64encode(frame.png).decode()}" for frame in frames]
    spoken = [f"{param.label} = {param.format(frame.value)}" for frame in frames]
    data = {
        "src": sources,
        "caption": [f"{text} — {frame.status}" for text, frame in zip(spoken, frames, strict=True)],
        "alt": [scene.describe({**values, parameter: frame.value}, frame.status) for frame in frames],
        "valuetext": spoken,
    }
    start = min(range(len(frames)), key=lambda i: _distance(frames[i].value, values[parameter]))
    payload = json.dumps(data).replace("</", "<\\/")  # no "</script>" inside the script element
    uid = "lecture12-scrubber-" + hashlib.sha1(payload.encode()).hexdigest()[:12]
    return string.Template(_web("scrubber.html").strip()).substitute(
        uid=uid,
        src=sources[start],
        alt=html.escape(data["alt"][start]),
        last=len(frames) - 1,
        start=start,
        label=html.escape(param.label),
        valuetext=html.escape(spoken[start]),
        caption=html.escape(data["caption"][start]),
        data=payload,
        script=_web("scrubber.js"),
    )


def _distance(a, b) -> float:
    try:
        return abs(float(a) - float(b))
    except (TypeError, ValueError):
        return 0.0 if a == b else 1.0
