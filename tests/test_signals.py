"""Exogenous signals: disturbances and references."""

import numpy as np
import pytest

import lecture12 as l12


@pytest.mark.parametrize(
    ("call", "error", "pattern"),
    [
        (lambda: l12.pulse(1.0, 2.0, 1.0), ValueError, "stop must be after start"),
    ],
)
def test_bad_input_names_the_argument(call, error, pattern):
    with pytest.raises(error, match=pattern):
        call()


@pytest.mark.parametrize(
    "signal",
    [
        l12.constant(0.4),
        l12.constant([0.1, -0.2]),
        l12.pulse(1.5, 0.3, 0.7),
        l12.setpoint(2.0),
        l12.sine(2.0, 3.0),
    ],
    ids=repr,
)
def test_sampling_agrees_with_the_value_at_each_time(signal):
    t = np.linspace(0.0, 1.0, 11)
    pointwise = np.array([np.asarray(signal(float(s)), dtype=float) for s in t])
    np.testing.assert_allclose(signal.sample(t), pointwise, rtol=1e-15, atol=0)
