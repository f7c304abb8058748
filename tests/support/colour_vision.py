"""Colour-vision and contrast measures for the figures (used by ``tests/test_colour_vision.py``).

- :func:`ciede2000`: the CIEDE2000 colour difference of two CIELAB colours (Sharma, Wu and Dalal 2005).
- :func:`simulate`: how a colour looks with a colour-vision deficiency (colorspacious: Machado, Oliveira
  and Fernandes 2009, at full severity).
- :func:`contrast_ratio`: WCAG 2.1's contrast ratio of two sRGB colours.
- :func:`series`: the series of a figure, read from its artists: every line or collection that is in a
  legend or that the widget updates, with the colour it is drawn in (alpha composited over the axes) and
  its style (line style and marker).
- :func:`flash_area`: the pixels of a frame change that count as a flash by WCAG 2.3.1's definition.

Nothing here is a test.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from colorspacious import cspace_convert
from matplotlib.collections import Collection, LineCollection, PathCollection
from matplotlib.colors import to_rgba
from matplotlib.lines import Line2D

#: colour-vision deficiencies simulated, at full severity (dichromacy)
DEFICIENCIES = ("deuteranomaly", "protanomaly", "tritanomaly")
VISIONS = ("normal", *DEFICIENCIES)


def ciede2000(lab1, lab2) -> float:
    """CIEDE2000 difference of two CIELAB colours (kL = kC = kH = 1)."""
    L1, a1, b1 = (float(v) for v in lab1)
    L2, a2, b2 = (float(v) for v in lab2)
    C1, C2 = math.hypot(a1, b1), math.hypot(a2, b2)
    C_mean = (C1 + C2) / 2
    G = 0.5 * (1 - math.sqrt(C_mean**7 / (C_mean**7 + 25.0**7)))
    a1p, a2p = (1 + G) * a1, (1 + G) * a2
    C1p, C2p = math.hypot(a1p, b1), math.hypot(a2p, b2)
    h1p = math.degrees(math.atan2(b1, a1p)) % 360 if C1p else 0.0
    h2p = math.degrees(math.atan2(b2, a2p)) % 360 if C2p else 0.0
    dLp = L2 - L1
    dCp = C2p - C1p
    if C1p * C2p == 0:
        dhp = 0.0
    elif abs(h2p - h1p) <= 180:
        dhp = h2p - h1p
    elif h2p - h1p > 180:
        dhp = h2p - h1p - 360
    else:
        dhp = h2p - h1p + 360
    dHp = 2 * math.sqrt(C1p * C2p) * math.sin(math.radians(dhp / 2))
    Lp_mean = (L1 + L2) / 2
    Cp_mean = (C1p + C2p) / 2
    if C1p * C2p == 0:
        hp_mean = h1p + h2p
    elif abs(h1p - h2p) <= 180:
        hp_mean = (h1p + h2p) / 2
    elif h1p + h2p < 360:
        hp_mean = (h1p + h2p + 360) / 2
    else:
        hp_mean = (h1p + h2p - 360) / 2
    T = (
        1
        - 0.17 * math.cos(math.radians(hp_mean - 30))
        + 0.24 * math.cos(math.radians(2 * hp_mean))
        + 0.32 * math.cos(math.radians(3 * hp_mean + 6))
        - 0.20 * math.cos(math.radians(4 * hp_mean - 63))
    )
    d_theta = 30 * math.exp(-(((hp_mean - 275) / 25) ** 2))
    R_C = 2 * math.sqrt(Cp_mean**7 / (Cp_mean**7 + 25.0**7))
    S_L = 1 + 0.015 * (Lp_mean - 50) ** 2 / math.sqrt(20 + (Lp_mean - 50) ** 2)
    S_C = 1 + 0.045 * Cp_mean
    S_H = 1 + 0.015 * Cp_mean * T
    R_T = -math.sin(math.radians(2 * d_theta)) * R_C
    return math.sqrt((dLp / S_L) ** 2 + (dCp / S_C) ** 2 + (dHp / S_H) ** 2 + R_T * (dCp / S_C) * (dHp / S_H))


def simulate(rgb, vision: str) -> np.ndarray:
    """An sRGB colour (components 0..1) as seen with ``vision`` ('normal' or one of DEFICIENCIES)."""
    rgb = np.asarray(rgb, dtype=float)[:3]
    if vision == "normal":
        return rgb
    if vision not in DEFICIENCIES:
        raise ValueError(f"vision: expected 'normal' or one of {DEFICIENCIES}, got {vision!r}")
    space = {"name": "sRGB1+CVD", "cvd_type": vision, "severity": 100}
    return np.clip(cspace_convert(rgb, space, "sRGB1"), 0, 1)


def difference(rgb1, rgb2, vision: str = "normal") -> float:
    """CIEDE2000 distance of two sRGB colours as seen with ``vision``."""
    lab1 = cspace_convert(simulate(rgb1, vision), "sRGB1", "CIELab")
    lab2 = cspace_convert(simulate(rgb2, vision), "sRGB1", "CIELab")
    return ciede2000(lab1, lab2)


def relative_luminance(rgb) -> float:
    """WCAG 2.1 relative luminance of an sRGB colour (components 0..1)."""
    channels = np.asarray(rgb, dtype=float)[:3]
    linear = np.where(channels <= 0.04045, channels / 12.92, ((channels + 0.055) / 1.055) ** 2.4)
    return float(linear @ [0.2126, 0.7152, 0.0722])


def contrast_ratio(rgb1, rgb2) -> float:
    """WCAG 2.1 contrast ratio, from 1 (same) to 21 (black on white)."""
    high, low = sorted((relative_luminance(rgb1), relative_luminance(rgb2)), reverse=True)
    return (high + 0.05) / (low + 0.05)


def over(rgba, background) -> np.ndarray:
    """``rgba`` composited over an opaque ``background``."""
    rgba = np.asarray(to_rgba(rgba), dtype=float)
    return rgba[:3] * rgba[3] + np.asarray(to_rgba(background)[:3]) * (1 - rgba[3])


@dataclass(frozen=True)
class Series:
    """One series of a figure: what a reader must tell apart from the other series."""

    label: str
    rgb: tuple[float, float, float]
    style: tuple
    axes_index: int


def _style(artist) -> tuple:
    if isinstance(artist, Line2D):
        linestyle = artist.get_linestyle() if len(artist.get_xdata()) != 1 else "None"
        marker = artist.get_marker()
        marker = None if marker in (None, "", "None", " ", "none") else str(marker)
        linestyle = None if linestyle in ("None", "", " ", "none") else linestyle
        return ("line", linestyle, marker)
    if isinstance(artist, LineCollection):
        return ("segments", tuple(str(s) for s in artist.get_linestyle()))
    if isinstance(artist, PathCollection):
        filled = len(artist.get_facecolor()) and artist.get_facecolor()[0][3] > 0
        return ("markers", "filled" if filled else "hollow")
    return (type(artist).__name__,)


def _colour(artist, background) -> np.ndarray:
    if isinstance(artist, Line2D):
        colour = to_rgba(artist.get_color(), artist.get_alpha())
        return over(colour, background)
    face = artist.get_facecolor() if not isinstance(artist, LineCollection) else []
    if len(face) and face[0][3] > 0:
        colour = face[0]
    else:
        colour = artist.get_edgecolor()[0]
    alpha = artist.get_alpha()
    colour = to_rgba(colour, alpha if alpha is not None else colour[3])
    return over(colour, background)


def _label(artist) -> str:
    label = artist.get_label() or ""
    return "" if label.startswith("_") else label


def series(figure) -> list[Series]:
    """The series of ``figure``: lines and collections with a legend label or updated by the widget
    (``animated``), with their drawn colour and their style."""
    found = []
    for index, ax in enumerate(figure.axes):
        background = ax.get_facecolor()
        for artist in [*ax.lines, *ax.collections]:
            if not isinstance(artist, Line2D | Collection):
                continue
            if not (_label(artist) or artist.get_animated()):
                continue
            if isinstance(artist, Collection) and not (
                len(artist.get_facecolor()) or len(artist.get_edgecolor())
            ):
                continue
            name = _label(artist) or f"{type(artist).__name__} #{len(found)} in axes {index}"
            rgb = tuple(float(c) for c in _colour(artist, background))
            found.append(Series(name, rgb, _style(artist), index))
    return found


def legend_groups(figure) -> list[set[str]]:
    """The labels shown together in each legend of ``figure`` (its own and its axes')."""
    legends = [*figure.legends, *(ax.get_legend() for ax in figure.axes)]
    return [{text.get_text() for text in legend.get_texts()} for legend in legends if legend is not None]


def must_differ(figure, first: Series, second: Series) -> bool:
    """Two series a reader must tell apart: in the same axes, or side by side in one legend."""
    if first.axes_index == second.axes_index:
        return True
    return any({first.label, second.label} <= group for group in legend_groups(figure))


def flash_area(before: np.ndarray, after: np.ndarray) -> int:
    """Pixels whose change from ``before`` to ``after`` (RGB images, 0..255) is half a flash (WCAG 2.3.1):
    a change in relative luminance of at least 10% of the maximum where the darker state is below 0.80."""

    def luminance(image):
        channels = image[..., :3].astype(float) / 255
        linear = np.where(channels <= 0.04045, channels / 12.92, ((channels + 0.055) / 1.055) ** 2.4)
        return linear @ [0.2126, 0.7152, 0.0722]

    first, second = luminance(before), luminance(after)
    return int(((np.abs(first - second) >= 0.1) & (np.minimum(first, second) < 0.8)).sum())
