"""The scrubber export: a scene's frames in the live widget's own front end, for a slide deck.

A deck's scrubber is the live widget's labelled slider and figure (``web/slider.js``, ``web/figure.js``),
fed with a full precomputed sweep instead of a kernel: ``web/deck.js`` hands the two components a model
each, as anywidget does in JupyterLab, and puts every frame on the page before the first paint. The slider
steps through the sweep (its readout and spoken value say the parameter's value); the picture's ``alt``
follows it, and the status line is a polite live region. It needs no kernel and no network: the frames,
the modules and their styles are inline (markup: ``web/scrubber.html``).
"""

from __future__ import annotations

import base64
import hashlib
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
        One ``<div class='lecture12-scrubber'>`` with its frames, modules, styles and loader inline; its
        JSON lists per frame the image (``src``), its text alternative (``alt``), the status line
        (``caption``) and the value as the slider says it (``valuetext``).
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
    spoken = [param.format(frame.value) for frame in frames]
    captions = [
        f"{param.label} = {text} — {frame.status}" for text, frame in zip(spoken, frames, strict=True)
    ]
    alts = [scene.describe({**values, parameter: frame.value}, frame.status) for frame in frames]
    start = min(range(len(frames)), key=lambda i: _distance(frames[i].value, values[parameter]))
    keys = [json.dumps([i]) for i in range(len(frames))]  # figure.js's key of the slider's step i
    payload = json.dumps(
        {
            "src": sources,
            "alt": alts,
            "caption": captions,
            "valuetext": spoken,
            "keys": keys,
            "start": start,
            "slider": {
                "description": param.label,
                "value": start,
                "min": 0,
                "max": len(frames) - 1,
                "step": 1,
                "labels": spoken,
                "readout": True,
                "readout_format": "d",
                "units": "",
                "disabled": False,
                "continuous_update": True,
            },
            "figure": {
                "uid": "deck-" + hashlib.sha1("".join(sources).encode()).hexdigest()[:16],
                "value": keys[start],
                "alt": alts[start],
                "status": captions[start],
                "kinds": ["range"],
                "budget": sum(len(frame.png) for frame in frames) + 1,
            },
            "modules": {"slider": _module("slider.js"), "figure": _module("figure.js")},
        }
    ).replace("</", "<\\/")  # no "</script>" inside the script element
    uid = "lecture12-scrubber-" + hashlib.sha1(payload.encode()).hexdigest()[:12]
    css = "\n".join(_web(name) for name in ("slider.css", "figure.css", "deck.css"))
    return string.Template(_web("scrubber.html").strip()).substitute(
        uid=uid, css=css, data=payload, script=_web("deck.js")
    )


@cache
def _module(name: str) -> str:
    """Return a front-end module's source in base64, for an import from a data: URL."""
    return base64.b64encode(_web(name).encode("utf-8")).decode("ascii")


def _distance(a, b) -> float:
    try:
        return abs(float(a) - float(b))
    except (TypeError, ValueError):
        return 0.0 if a == b else 1.0
