"""One factory per interactive of the lecture: ``lecture12.widgets.pid_cart()`` and so on.

Each factory returns an :class:`~lecture12.widgets.live.Interactive` (display it by leaving it last in a
cell) around its chapter's :class:`~lecture12.widgets.scene.Scene`, whose ``update(**values)`` is pure and
runs without a browser.

The registry is read off the modules: a module of this package that sets ``CHAPTER`` and defines a
factory of its own name is a chapter's interactive. Adding one is adding its module. The factories are
bound here after their modules are imported, so the package attribute is the factory and stays the
factory however the submodule is imported later.

The scenes import no ipywidgets; the live view (``Interactive``, ``control_for``) is imported when a
factory is first called or one of those names is first asked for.
"""

import importlib
import pkgutil

from lecture12.widgets.params import Param, value_grid
from lecture12.widgets.scene import Scene

#: the modules every interactive shares (the only ones that are not a chapter's); the live view and the
#: controls are not imported until a widget is shown
_MACHINERY = frozenset(
    {"ahead", "binding", "controls", "export", "figure", "frames", "live", "params", "scene"}
)


def _discover() -> dict[str, tuple[str, int]]:
    found = {}
    for info in sorted(pkgutil.iter_modules(__path__), key=lambda info: info.name):
        if info.ispkg or info.name.startswith("_") or info.name in _MACHINERY:
            continue
        module = importlib.import_module(f"{__name__}.{info.name}")
        factory = getattr(module, info.name, None)
        if hasattr(module, "CHAPTER") and callable(factory):
            globals()[info.name] = factory
            found[info.name] = (info.name, module.CHAPTER)
    return dict(sorted(found.items(), key=lambda item: item[1][1]))


#: factory name -> (module, chapter), in chapter order
FACTORIES = _discover()

__all__ = ["FACTORIES", "Interactive", "Param", "Scene", "control_for", "value_grid", *FACTORIES]


def __getattr__(name: str):
    if name == "Interactive":
        from lecture12.widgets.live import Interactive

        return Interactive
    if name == "control_for":
        from lecture12.widgets.binding import control_for

        return control_for
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
