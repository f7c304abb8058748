"""One factory per interactive of the lecture: ``lecture12.widgets.pid_cart()`` and so on.

Each factory returns an :class:`~lecture12.widgets._base.Interactive`; display it by leaving it last in a
cell. Its ``update(**params)`` is pure and can be called without a browser.
"""

from __future__ import annotations

import importlib

from lecture12.widgets._base import Interactive

#: factory name -> (module, chapter)
FACTORIES = {
    "feedback_cart": ("feedback_cart", 0),
    "integrator_pulse": ("integrator_pulse", 1),
    "p_gain": ("p_gain", 2),
    "pid_cart": ("pid_cart", 3),
    "stability_flavours": ("stability_flavours", 4),
    "eigenvalue_placement": ("eigenvalue_placement", 5),
    "tracking_wind": ("tracking_wind", 6),
    "lqr_tradeoff": ("lqr_tradeoff", 7),
    "riccati_stepper": ("riccati_stepper", 8),
    "quadrotor_hover": ("quadrotor_hover", 9),
}

__all__ = ["Interactive", "FACTORIES", *FACTORIES]


def __getattr__(name: str):
    if name in FACTORIES:
        module = importlib.import_module(f"lecture12.widgets.{FACTORIES[name][0]}")
        factory = getattr(module, name)
        globals()[name] = factory  # the import bound the submodule to this name; the factory wins
        return factory
    raise AttributeError(f"module 'lecture12.widgets' has no attribute {name!r}")
