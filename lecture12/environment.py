"""The environment of the course's Jupyter servers and kernels, shared by `lecture12 lab` and the slides."""

from __future__ import annotations

import os

__all__ = ["BLAS_THREADS", "NO_DELAY_SERVER_OPTION", "kernel_environment"]

#: the Jupyter server option of `lecture12 lab` and of every student's server on the hub: the kernel
#: websocket sends each message at once, not after the peer's delayed ACK (see ``lecture12.wire``)
NO_DELAY_SERVER_OPTION = "--ServerApp.kernel_websocket_connection_class=lecture12.wire.NoDelayConnection"

#: the variables that set how many threads numpy's BLAS may start
BLAS_THREADS = ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS")


def kernel_environment() -> dict[str, str]:
    """Return the environment for Jupyter and its kernels: one BLAS thread unless the user chose otherwise.

    The course multiplies tiny matrices; on a busy machine extra BLAS threads only contend, and a
    widget update can get ten times slower.

    Returns
    -------
    dict
        A copy of ``os.environ`` with each of :data:`BLAS_THREADS` set to ``"1"`` where it was unset.
    """
    env = os.environ.copy()
    for name in BLAS_THREADS:
        env.setdefault(name, "1")
    return env
