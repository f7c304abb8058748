"""The Chapter 5 interactive: the eigenvalues of the continuous and the sampled PD loop."""

from __future__ import annotations

import numpy as np
import pytest
from support.widget_helpers import assert_render_changes, drive, make, offsets_as_complex, sweep

import lecture12 as l12


@pytest.fixture
def placement():
    return make("eigenvalue_placement")


def test_placement_defaults_read_the_lecture(placement):
    assert placement.values == {"Kp": 1.0, "Kd": 2.0, "T": pytest.approx(0.1)}
    assert placement.status_text.startswith("Both poles in the left half-plane: exponentially stable.")
    np.testing.assert_allclose(offsets_as_complex(placement.scene.poles), [-1, -1], atol=1e-6)


def test_placement_sweep_plots_the_package_eigenvalues(placement):
    plant = l12.double_integrator()
    for values, status in sweep(placement, ["Kp", "Kd", "T"], count=4):
        K = [[values["Kp"], values["Kd"]]]
        A_cl = l12.closed_loop(plant.A, plant.B, K)
        np.testing.assert_allclose(
            offsets_as_complex(placement.scene.poles), np.sort_complex(np.linalg.eigvals(A_cl)), atol=1e-9
        )
        sampled = l12.discretize(plant, values["T"])
        A_sampled = l12.closed_loop(sampled.A, sampled.B, K)
        np.testing.assert_allclose(
            offsets_as_complex(placement.scene.sampled),
            np.sort_complex(np.linalg.eigvals(A_sampled)),
            atol=1e-9,
        )
        continuous = l12.classify(A_cl)
        if continuous == "exponentially stable":
            assert status.startswith("Both poles in the left half-plane")
        else:
            assert continuous in status.lower()
        sampled_unstable = l12.classify(A_sampled, discrete=True) == "unstable"
        assert ("digital loop is unstable" in status) == sampled_unstable


def test_placement_kd_zero_is_marginal_and_negative_kp_unstable(placement):
    status = drive(placement, Kd=0.0, Kp=1.0)
    assert "marginally stable" in status and "+1.00i" in status
    assert "unstable" in drive(placement, Kp=-1.0, Kd=2.0).split(".")[0].lower()
    assert "double pole at 0" in drive(placement, Kp=0.0, Kd=0.0)


def test_placement_long_sample_period_breaks_a_stable_loop(placement):
    status = drive(placement, Kp=8.0, Kd=6.0, T=0.6)
    assert status.startswith("Both poles in the left half-plane")
    assert "digital loop is unstable" in status and "sample period is too long" in status
    assert "outside the view" in status


def test_placement_render_changes(placement):
    assert_render_changes(placement, "Kd", 0.0)
    assert_render_changes(placement, "T", 0.5)
