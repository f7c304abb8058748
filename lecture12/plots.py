"""Figure and artist builders shared by the widgets and the slide decks.

Nothing here imports ipywidgets, and nothing here simulates: callers pass the data in.
Figures are plain :class:`matplotlib.figure.Figure` objects on an Agg canvas, never pyplot-managed, so
they are drawn exactly where the caller puts them and never shown twice.
"""

from __future__ import annotations

import struct
import zlib

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.patches import Circle
from numpy.typing import ArrayLike

__all__ = [
    "new_figure",
    "png_bytes",
    "complex_plane",
    "COLORS",
    "SMALL_FONT",
    "STATUS_STYLE",
    "rate_bars",
    "score_distribution",
    "status_counts",
]

#: The course's colours. The series colours (state, second, input, unstable, marginal, reference) are at
#: least 12 apart in CIEDE2000 from each other under normal vision and simulated deuteranopia, protanopia
#: and tritanopia (Okabe and Ito's blue, vermillion and bluish green, plus a dark red, a dark purple and a
#: grey), and at least 3:1 against white (WCAG 1.4.11). The target is always drawn dashed.
#: ``tests/test_colour_vision.py`` checks this and every figure's actual artists.
COLORS = {
    "state": "#0072B2",
    "second": "#D55E00",
    "input": "#009E73",
    "unstable": "#A50026",
    "marginal": "#5C1A6B",
    "reference": "#666666",  # a comparison trace ("same gains, Ki = 0"): 5.7:1 on white
    "prediction": "#D55E00",  # the linear model's prediction, always dashed beside the state
    "target": "#333333",
    "stable": "#E5F5E5",  # the stable region's fill: every series colour is 3:1 on it too
}

#: The smallest font size in a figure, in points at the figures' 100 dpi: about 10 pt as JupyterLab shows
#: the PNG (one image pixel per CSS pixel), legible at 200% zoom.
SMALL_FONT = 10


def new_figure(width: float = 7.2, height: float = 3.0, *, dpi: int = 100) -> Figure:
    """Make a figure on its own Agg canvas, sized in inches at ``dpi`` pixels per inch."""
    figure = Figure(figsize=(width, height), dpi=dpi, layout="constrained")
    FigureCanvasAgg(figure)
    return figure


def png_bytes(figure: Figure, *, compress_level: int = 1) -> bytes:
    r"""Encode the figure's current Agg buffer as an RGB PNG (it must have been drawn).

    This sits on every slider step, so it is a direct encoder: the rows with PNG filter type 0 and one
    zlib stream, about twice as fast as Pillow at level 1 for these mostly flat figures, and lossless.

    Examples
    --------
    >>> figure = new_figure(2, 1, dpi=50)
    >>> figure.canvas.draw()
    >>> png_bytes(figure)[:8]
    b'\x89PNG\r\n\x1a\n'
    """
    if not 0 <= compress_level <= 9:
        raise ValueError(f"compress_level: expected an integer from 0 to 9, got {compress_level!r}")
    pixels = np.asarray(figure.canvas.buffer_rgba())
    height, width = pixels.shape[:2]
    rows = np.empty((height, 1 + 3 * width), dtype=np.uint8)
    rows[:, 0] = 0  # filter type None: for these figures it compresses as well as the others, faster
    rows[:, 1:] = pixels[:, :, :3].reshape(height, 3 * width)
    header = struct.pack(">IIBBBBB", width, height, 8, 2, 0, 0, 0)  # 8-bit RGB, no interlace
    return b"".join(
        [
            b"\x89PNG\r\n\x1a\n",
            _png_chunk(b"IHDR", header),
            _png_chunk(b"IDAT", zlib.compress(rows, compress_level)),
            _png_chunk(b"IEND", b""),
        ]
    )


def _png_chunk(kind: bytes, data: bytes) -> bytes:
    return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data))


def complex_plane(ax, *, discrete: bool = False, extent: float = 3.0) -> None:
    """Axes for eigenvalues: the stable region shaded (left half-plane, or the unit disk if discrete)."""
    ax.axhline(0, color="0.6", lw=0.8)
    ax.axvline(0, color="0.6", lw=0.8)
    if discrete:
        ax.add_patch(Circle((0, 0), 1.0, facecolor=COLORS["stable"], edgecolor="0.3", lw=1.0))
        ax.set_xlim(-1.6, 1.6)
        ax.set_ylim(-1.6, 1.6)
    else:
        ax.axvspan(-1e3, 0, facecolor=COLORS["stable"], edgecolor="none")
        ax.set_xlim(-extent, extent / 3)
        ax.set_ylim(-extent * 0.75, extent * 0.75)
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("Re λ")
    ax.set_ylabel("Im λ")


# --- chapters 0 to 4 (feedback cart, integrators, P gain, PID cart, stability flavours) ---------------


def trace_axes(ax, *, t_final: float, ylim: tuple[float, float], ylabel: str, target: float | None = None):
    """Axes for a signal over time: fixed limits, labels, and the target as a dashed line if given."""
    ax.set_xlim(0.0, t_final)
    ax.set_ylim(*ylim)
    ax.set_xlabel("t [s]")
    ax.set_ylabel(ylabel)
    ax.grid(True, color="0.92", lw=0.8)
    if target is not None:
        ax.axhline(target, color=COLORS["target"], ls="--", lw=1.2, label="target")


def legend_above(ax, **kwargs):
    """Put a legend above the axes, outside the data area, so blitted traces never cover it.

    One row of up to four entries; with ``SMALL_FONT`` text that row may not fit the figure, and then it
    wraps into as many columns as fit (unless ``ncol`` is given).
    """
    options = dict(loc="lower left", bbox_to_anchor=(0.0, 1.0), ncol=4, fontsize=SMALL_FONT, frameon=False)
    options.update(kwargs)
    legend = ax.legend(**options)
    if "ncol" in kwargs:
        return legend
    figure = ax.get_figure()
    renderer = figure.canvas.get_renderer()
    room = figure.bbox.width - ax.get_window_extent(renderer).x0
    ncol = options["ncol"]
    while ncol > 1 and legend.get_window_extent(renderer).width > room:
        ncol -= 1
        legend = ax.legend(**{**options, "ncol": ncol})
    return legend


def cart_track(ax, *, xlim: tuple[float, float], target: float):
    """Draw a horizontal track with the dashed target; return the cart marker (move it with ``set_data``)."""
    ax.set_xlim(*xlim)
    ax.set_ylim(-1.0, 1.0)
    ax.set_yticks([])
    ax.set_xlabel("position [m]")
    ax.axhline(-0.55, color="0.5", lw=1.5)
    ax.axvline(target, color=COLORS["target"], ls="--", lw=1.2)
    (cart,) = ax.plot([], [], marker="s", ms=16, color=COLORS["state"], mec="black", ls="none")
    return cart


def time_leaving_view(t: ArrayLike, y: ArrayLike, ylim: tuple[float, float]) -> float | None:
    """Return the first time at which the plotted signal ``y(t)`` leaves the window ``ylim``, or None."""
    low, high = ylim
    outside = (y < low) | (y > high)
    if not outside.any():
        return None
    return float(t[int(outside.argmax())])


# --- chapters 5 to 9 (eigenvalues, tracking, LQR, Riccati, quadrotor) --------------------------------


def pole_markers(ax, *, color: str, hollow: bool = False, label: str | None = None, size: float = 60):
    """Make an empty scatter for eigenvalues on a complex plane; fill it with ``set_offsets``."""
    if hollow:
        return ax.scatter(
            [], [], s=size * 1.6, facecolors="none", edgecolors=color, lw=1.2, label=label, zorder=3
        )
    return ax.scatter([], [], s=size, color=color, label=label, zorder=4)


# --- the class report (lecture12 report) ---------------------------------------------------------------

#: how the class report draws each grading status: a series colour, and a hatch where two share one
STATUS_STYLE = {
    "passed": (COLORS["input"], ""),
    "failed": (COLORS["second"], ""),
    "error": (COLORS["unstable"], ""),
    "timeout": (COLORS["unstable"], "//"),
    "tampered": (COLORS["marginal"], ""),
    "delegated": (COLORS["marginal"], ".."),
    "not attempted": (COLORS["reference"], ""),
    "missing": (COLORS["reference"], "xx"),
    "late": (COLORS["state"], ""),
}


def score_distribution(panels: dict[str, dict[float, int]], maxima: dict[str, float]) -> Figure:
    """Small multiples, one per chapter: how many students got each score.

    Parameters
    ----------
    panels : dict
        ``panels[title][score] = number of students`` with that chapter score.
    maxima : dict
        ``maxima[title]``: the chapter's points possible (the axis runs from 0 to it).
    """
    columns = min(5, max(1, len(panels)))
    rows = -(-len(panels) // columns) or 1
    figure = new_figure(2.3 * columns, 2.2 * rows)
    axes = figure.subplots(rows, columns, squeeze=False).ravel()
    for ax, (title, counts) in zip(axes, panels.items(), strict=False):
        scores = sorted(counts)
        ax.bar(scores, [counts[s] for s in scores], width=max(maxima[title], 1) / 12, color=COLORS["state"])
        ax.set_xlim(-0.1 * max(maxima[title], 1), 1.1 * max(maxima[title], 1))
        ax.set_title(title, fontsize=SMALL_FONT)
        ax.set_xlabel("score", fontsize=SMALL_FONT)
        ax.set_ylabel("students", fontsize=SMALL_FONT)
        ax.tick_params(labelsize=SMALL_FONT)
        ax.yaxis.get_major_locator().set_params(integer=True)
    for ax in axes[len(panels) :]:
        ax.set_visible(False)
    return figure


def status_counts(labels: list[str], counts: list[dict[str, int]], statuses: list[str]) -> Figure:
    """One horizontal bar per exercise, split into the number of students with each status.

    ``late`` is not a grade: it is drawn as a thin bar of its own under the exercise's bar.

    Parameters
    ----------
    labels : list of str
        The exercises, top to bottom.
    counts : list of dict
        ``counts[i][status]``: students of exercise ``i`` with that status.
    statuses : list of str
        The statuses to draw, in legend order (keys of :data:`STATUS_STYLE`).
    """
    figure = new_figure(7.6, 1.2 + 0.45 * len(labels))
    ax = figure.subplots()
    rows = np.arange(len(labels)) * 1.4
    left = np.zeros(len(labels))
    for status in statuses:
        widths = np.array([float(c.get(status, 0)) for c in counts])
        color, hatch = STATUS_STYLE.get(status, (COLORS["target"], "++"))
        if status == "late":  # not a grade: a thin bar of its own under the exercise's, from 0
            ax.barh(rows + 0.5, widths, height=0.22, color=color, label="late (also counted in its grade)")
            continue
        ax.barh(
            rows, widths, height=0.7, left=left, color=color, hatch=hatch, edgecolor="white", label=status
        )
        left += widths
    ax.set_yticks(rows, labels, fontsize=SMALL_FONT)
    ax.invert_yaxis()
    ax.set_xlabel("students", fontsize=SMALL_FONT)
    ax.tick_params(labelsize=SMALL_FONT)
    ax.xaxis.get_major_locator().set_params(integer=True)
    figure.canvas.draw()
    legend_above(ax)
    return figure


def rate_bars(labels: list[str], rates: list[float]) -> Figure:
    """One horizontal bar per quiz question: the fraction of students right on their first try."""
    figure = new_figure(7.6, 0.9 + 0.3 * len(labels))
    ax = figure.subplots()
    rows = np.arange(len(labels))
    ax.barh(rows, [100 * r for r in rates], color=COLORS["state"])
    ax.set_yticks(rows, labels, fontsize=SMALL_FONT)
    ax.invert_yaxis()
    ax.set_xlim(0, 100)
    ax.set_xlabel("right on the first try [%]", fontsize=SMALL_FONT)
    ax.tick_params(labelsize=SMALL_FONT)
    return figure
