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


def new_figure(width: float = 7.2, height: float = 3.0, dpi: int = 100) -> Figure:
    """A figure on its own Agg canvas, sized in inches at ``dpi`` pixels per inch."""
    figure = Figure(figsize=(width, height), dpi=dpi, layout="constrained")
    FigureCanvasAgg(figure)
    return figure


def png_bytes(figure: Figure, *, compress_level: int = 1) -> bytes:
    """Encode the figure's current Agg buffer as an RGB PNG (it must have been drawn).

    This sits on every slider step, so it is a direct encoder: the rows with PNG filter type 0 and one
    zlib stream, about twice as fast as Pillow at level 1 for these mostly flat figures, and lossless.

    Examples
    --------
    >>> figure = new_figure(2, 1, dpi=50)
    >>> figure.canvas.draw()
    >>> png_bytes(figure)[:8]
    b'\\x89PNG\\r\\n\\x1a\\n'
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


# --- chapters 5 to 9 (eigenvalues, tracking, LQR, Riccati, quadrotor) --------------------------------
