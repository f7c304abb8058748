"""The public API: curated, documented, and every function with a runnable example."""

import inspect

import lecture12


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
