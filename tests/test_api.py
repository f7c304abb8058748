"""The public API: curated, documented, and every function with a runnable example."""

import inspect

import pytest

import lecture12
from lecture12 import controllers, plots


def test_every_public_name_has_a_numpydoc_example():
    missing = []
    for name in lecture12.__all__:
        obj = getattr(lecture12, name)
        doc = inspect.getdoc(obj) or ""
        if "Examples" not in doc or ">>>" not in doc:
            missing.append(name)
    assert not missing, f"no doctest example: {missing}"


def test_init_reexports_and_defines_nothing():
    for name in lecture12.__all__:
        assert getattr(lecture12, name).__module__.startswith("lecture12."), name


def test_the_lazy_api_lists_every_name_and_refuses_others():
    assert set(lecture12.__all__) <= set(dir(lecture12))
    with pytest.raises(AttributeError, match="no attribute 'lqrr'"):
        lecture12.lqrr  # noqa: B018 - the attribute access is the test


@pytest.mark.slow
def test_a_submodule_is_an_attribute_of_the_fresh_package_as_it_was_when_it_loaded_eagerly():
    """``l12.laws.riccati_recursion`` in a notebook or a solution works right after ``import lecture12``."""
    import subprocess
    import sys

    probe = (
        "import lecture12 as l12; "
        "print(l12.laws.riccati_recursion is l12.riccati_recursion, l12.stability.__name__, "
        "callable(l12.simulate), callable(l12.linearize))"
    )
    done = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, check=True)
    assert done.stdout.split() == ["True", "lecture12.stability", "True", "True"]


# Parameters with a default that are the data of the computation rather than options, and may be passed
# by position: the PID gains after kp, the operating point (as in linearize(f, x_e, u_e)), a model's
# physical parameters and a signal's parameters. Every other defaulted parameter is keyword-only.
POSITIONAL_DATA = {
    "PID": {"kd", "ki"},
    "StateFeedback": {"x_e", "u_e"},
    "PlanarQuadrotor": {"mass", "inertia", "gravity"},
    "sine": {"amplitude", "omega"},
    "new_figure": {"width", "height"},
}
PUBLIC_CALLABLES = {
    f"{module.__name__}.{name}": getattr(module, name)
    for module in (lecture12, controllers, plots)
    for name in module.__all__
    if callable(getattr(module, name))
}


@pytest.mark.parametrize("name", sorted(PUBLIC_CALLABLES))
def test_options_are_keyword_only(name):
    signature = inspect.signature(PUBLIC_CALLABLES[name])
    name = name.rpartition(".")[2]
    positional_options = [
        parameter.name
        for parameter in signature.parameters.values()
        if parameter.kind is inspect.Parameter.POSITIONAL_OR_KEYWORD
        and parameter.default is not inspect.Parameter.empty
        and parameter.name not in POSITIONAL_DATA.get(name, set())
    ]
    assert not positional_options, f"{name}{signature}: put {positional_options} after *"
