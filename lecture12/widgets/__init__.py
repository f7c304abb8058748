"""One factory per interactive of the lecture: ``lecture12.widgets.pid_cart()`` and so on.

Each factory returns an :class:`~lecture12.widgets._base.Interactive`; display it by leaving it last in a
cell. Its ``update(**params)`` is pure and can be called without a browser.

Each module is named like its factory. The factories are imported here, after their modules, so the package
attribute is the factory and stays the factory however the submodule is imported later.
"""

from lecture12.widgets._base import Interactive
from lecture12.widgets.eigenvalue_placement import eigenvalue_placement
from lecture12.widgets.feedback_cart import feedback_cart
from lecture12.widgets.integrator_pulse import integrator_pulse
from lecture12.widgets.lqr_tradeoff import lqr_tradeoff
from lecture12.widgets.p_gain import p_gain
from lecture12.widgets.pid_cart import pid_cart
from lecture12.widgets.quadrotor_hover import quadrotor_hover
from lecture12.widgets.riccati_stepper import riccati_stepper
from lecture12.widgets.stability_flavours import stability_flavours
from lecture12.widgets.tracking_wind import tracking_wind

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

__all__ = [
    "FACTORIES",
    "Interactive",
    "eigenvalue_placement",
    "feedback_cart",
    "integrator_pulse",
    "lqr_tradeoff",
    "p_gain",
    "pid_cart",
    "quadrotor_hover",
    "riccati_stepper",
    "stability_flavours",
    "tracking_wind",
]
