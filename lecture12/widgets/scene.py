"""A scene: the figure of one interactive, drawn from plain values. No ipywidgets here.

A chapter's scene subclasses :class:`Scene` and provides

- ``params``: its parameters as data (:class:`~lecture12.widgets.params.Param`), keyed by the keyword
  arguments of ``update``; ``main_parameter`` names the one a slide deck's scrubber sweeps;
- ``title``: what the figure shows, the start of its text alternative;
- ``build(figure)``: create the axes and artists once, registering the ones that change with
  :meth:`Scene.dynamic`; everything else is drawn once and kept as a background;
- ``update(**values) -> str``: set the dynamic artists' data for those values (``set_data``, never a new
  artist) and return the status line. Views call it through :meth:`Scene.draw`, which remembers the
  values the artists show. It must be pure: the picture is a function of the values, which is
  what lets the live view render frames ahead (a scene that cannot be pure sets ``pure = False``). Call
  :meth:`Scene.invalidate` if something static changed.

:meth:`Scene.render` blits the dynamic artists over the cached background on the figure's Agg canvas and
returns a PNG. The live view (``widgets.live``) and the scrubber export (``widgets.export``) both drive a
scene through this interface.
"""

from __future__ import annotations

import contextlib
from typing import Any, ClassVar, NamedTuple

from lecture12 import plots
from lecture12.widgets.params import Param, value_grid

__all__ = ["Frame", "Scene"]


class Frame(NamedTuple):
    """One precomputed picture of a scene: the swept parameter's value, the PNG and the status line."""

    value: Any
    png: bytes
    status: str


class Scene:
    """Base class of the course's figures; see the module docstring."""

    #: the parameters, keyed by ``update``'s keyword arguments, in the order the controls appear
    params: ClassVar[dict[str, Param]] = {}
    #: the parameter a slide deck's scrubber sweeps
    main_parameter: ClassVar[str] = ""
    #: what the figure shows (its text alternative is this, the values shown and the status line)
    title: ClassVar[str] = ""
    #: figure size in inches, and its resolution in the live widget
    figsize: ClassVar[tuple[float, float]] = (7.2, 3.0)
    dpi: ClassVar[int] = 100
    #: how many frames a scrubber precomputes over a slider's range
    sweep_frames: ClassVar[int] = 21
    #: the figure is a function of the values alone (frames may be rendered ahead and cached)
    pure: ClassVar[bool] = True

    def __init_subclass__(cls, **kwargs):
        """Check that a scene's main parameter is one of its params."""
        super().__init_subclass__(**kwargs)
        if cls.params and cls.main_parameter not in cls.params:
            raise TypeError(f"{cls.__name__}.main_parameter {cls.main_parameter!r} is not one of its params")

    def __init__(self):
        self.figure = plots.new_figure(*self.figsize, dpi=self.dpi)
        self._dynamic: list = []
        self._background = None
        #: the values the dynamic artists were last set for by :meth:`draw` (None: unknown)
        self.drawn: dict[str, Any] | None = None
        self.build(self.figure)

    # --- provided by each chapter's scene ---------------------------------------------------------------

    def build(self, figure) -> None:  # pragma: no cover - abstract
        """Create the axes and artists."""
        raise NotImplementedError

    def update(self, **values) -> str:  # pragma: no cover - abstract
        """Set the dynamic artists for ``values`` and return the status line."""
        raise NotImplementedError

    # --- for the scenes ---------------------------------------------------------------------------------

    def dynamic(self, *artists):
        """Mark artists as the ones ``update`` changes; returns the first for convenience."""
        for artist in artists:
            artist.set_animated(True)
            self._dynamic.append(artist)
        return artists[0] if artists else None

    def invalidate(self) -> None:
        """Something static (limits, labels, resolution) changed: redraw the background on the next render."""
        self._background = None

    # --- for the views ----------------------------------------------------------------------------------

    def draw(self, values: dict[str, Any]) -> str:
        """Set the dynamic artists for ``values`` (``update``), remember them as ``drawn``; return the status.

        Views change the artists only through here, so ``drawn`` always says what the figure shows.
        """
        self.drawn = None  # an update that raises leaves the artists unknown
        status = self.update(**values)
        self.drawn = dict(values)
        return status

    @property
    def defaults(self) -> dict[str, Any]:
        """The values the widget opens with."""
        return {name: param.default for name, param in self.params.items()}

    def render(self) -> bytes:
        """Draw the figure (the dynamic artists blitted on the cached background) and return a PNG."""
        canvas = self.figure.canvas
        if self._background is None:
            canvas.draw()
            self._background = canvas.copy_from_bbox(self.figure.bbox)
        else:
            canvas.restore_region(self._background)
        for artist in self._dynamic:
            if artist.get_visible():
                self.figure.draw_artist(artist)
        return plots.png_bytes(self.figure)

    def describe(self, values: dict[str, Any], status: str) -> str:
        """Write the text alternative: what the figure shows, for which values, what the status line says."""
        return f"{self.title}, {self.values_text(values)}: {status}"

    def values_text(self, values: dict[str, Any]) -> str:
        """Say the values as the controls show them: ``"Kp (stiffness) = 2, Kd (damping) = 0.5"``."""
        return ", ".join(f"{p.label} = {p.format(values[name])}" for name, p in self.params.items())

    def sweep_values(self, parameter: str, values: dict[str, Any]) -> list:
        """List the values of ``parameter`` a scrubber shows when the others are at ``values``.

        ``sweep_frames`` values on the slider's step grid (both ends included), plus the current one, so the
        scrubber opens on exactly the frame the live widget shows.
        """
        param = self.params[parameter]
        grid = value_grid(param, self.sweep_frames if param.kind in ("float", "int", "log") else None)
        if param.kind in ("float", "int", "log") and values[parameter] not in grid:
            grid = sorted([*grid, values[parameter]])
        return grid

    def frames(self, values: dict[str, Any], parameter: str | None = None, sweep=None) -> list[Frame]:
        """Render a :class:`Frame` for each value of one parameter, the others at ``values``.

        The parameter defaults to the main one and the values to its sweep. The artists are left as
        ``values`` draws them.
        """
        parameter = parameter or self.main_parameter
        if parameter not in self.params:
            raise ValueError(f"parameter: expected one of {sorted(self.params)}, got {parameter!r}")
        sweep = self.sweep_values(parameter, values) if sweep is None else list(sweep)
        out = []
        try:
            for value in sweep:
                status = self.draw({**values, parameter: value})
                out.append(Frame(value, self.render(), status))
        finally:
            self.draw(values)
        return out

    @contextlib.contextmanager
    def resolution(self, dpi: float | None):
        """Draw at ``dpi`` inside the block (a projector wants more pixels), then at the scene's own again."""
        own = self.figure.get_dpi()
        if not dpi or dpi == own:
            yield
            return
        if not dpi > 0:
            raise ValueError(f"dpi: expected a positive number, got {dpi!r}")
        self.figure.set_dpi(dpi)
        self.invalidate()
        try:
            yield
        finally:
            self.figure.set_dpi(own)
            self.invalidate()
