"""lecture12._validate: an argument error names the argument, what was expected and what arrived."""

import numpy as np
import pytest

import lecture12 as l12

A = [[0.0, 1.0], [0.0, 0.0]]
B = [[0.0], [1.0]]
I2 = np.eye(2)


def test_a_wrong_size_weight_names_what_it_must_match():
    two_inputs = [[0.0, 1.0], [1.0, 0.0]]
    expected = r"R must be 2x2 to match the 2 columns of B \(one per input\), got shape \(1, 1\)"
    with pytest.raises(ValueError, match=expected):
        l12.lqr(A, two_inputs, I2, 1.0)
    with pytest.raises(ValueError, match=expected):
        l12.riccati_recursion(A, two_inputs, I2, 1.0, I2, 3)
    with pytest.raises(ValueError, match=r"R must be 1x1 to match the 1 column of B \(one per input\)"):
        l12.dlqr(A, B, I2, np.eye(2))
    with pytest.raises(ValueError, match="Q must be 2x2 to match A,"):
        l12.lqr(A, B, np.eye(3), 1.0)
    with pytest.raises(ValueError, match="Qf must be 2x2 to match A,"):
        l12.riccati_recursion(A, B, I2, 1.0, np.eye(3), 3)
    with pytest.raises(ValueError, match="Q must be 2x2 to match A_cl,"):
        l12.lyapunov_certificate([[0.0, 1.0], [-1.0, -2.0]], Q=np.eye(3))
