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

__all__ = ["new_figure", "png_bytes", "complex_plane", "COLORS"]

COLORS = {
    "state": "#1f77b4",
    "second": "#ff7f0e",
    "target": "#444444",
    "input": "#2ca02c",
    "stable": "#d8f0d8",
    "unstable": "#d62728",
    "marginal": "#9467bd",
    "prediction": "#8c564b",
}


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
    """Put a one-row legend above the axes, outside the data area, so blitted traces never cover it."""
    options = dict(loc="lower left", bbox_to_anchor=(0.0, 1.0), ncol=4, fontsize=8, frameon=False)
    return ax.legend(**{**options, **kwargs})


def cart_track(ax, *, xlim: tuple[float, float], target: float):
    """Draw a horizontal track with the dashed target; return the cart marker (move it with ``set_data``)."""
    ax.set_xlim(*xlim)
    ax.set_ylim(-1.0, 1.0)
    ax.set_yticks([])
    ax.set_xlabel("position")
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
