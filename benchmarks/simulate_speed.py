"""Benchmark: simulate() against python-control and scipy on the issue's workload.

Workload: a 10-second closed loop at 1 kHz (10,000 steps) of the double integrator under PID
(Kp = 2, Kd = 1.5, Ki = 1) with a constant wind of 0.4, from x0 = [-1, 0].

Every method is timed in the same run (median of repeats, interleaved) and its error is measured against
the exact solution, computed independently as expm of the augmented closed loop at each sample time.

Run: ``python benchmarks/simulate_speed.py [--repeats 15] [--write benchmarks/RESULTS.md]``
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import time

import control
import numpy as np
import scipy
import scipy.integrate
import scipy.linalg

import lecture12 as l12

KP, KD, KI, WIND = 2.0, 1.5, 1.0, 0.4
T_FINAL, DT = 10.0, 1e-3
X0 = np.array([-1.0, 0.0])

# closed loop in the state [position, velocity, integral] with the wind as input
M = np.array([[0.0, 1.0, 0.0], [-KP, -KD, -KI], [1.0, 0.0, 0.0]])
G = np.array([[0.0], [1.0], [0.0]])
TIMES = DT * np.arange(int(round(T_FINAL / DT)) + 1)


def exact_solution() -> np.ndarray:
    """xi(t) = expm([[M, G w], [0, 0]] t) [xi0; 1], evaluated at every sample (an independent oracle)."""
    big = np.zeros((4, 4))
    big[:3, :3] = M
    big[:3, 3] = G[:, 0] * WIND
    start = np.array([*X0, 0.0, 1.0])
    step = scipy.linalg.expm(big * DT)
    out = np.empty((TIMES.size, 3))
    state = start
    # re-anchor every 1000 samples with a fresh expm so rounding cannot accumulate
    for k in range(TIMES.size):
        if k % 1000 == 0:
            state = scipy.linalg.expm(big * TIMES[k]) @ start
        out[k] = state[:3]
        state = step @ state
    return out[:, :2]


def run_simulate():
    return l12.simulate(
        l12.double_integrator(),
        X0,
        T_FINAL,
        policy=l12.PID(KP, KD, KI),
        disturbance=l12.constant(WIND),
        dt=DT,
    ).x


CLOSED = control.ss(M, G, np.eye(3), 0)


def run_forced_response():
    response = control.forced_response(CLOSED, TIMES, WIND * np.ones_like(TIMES), X0=[*X0, 0.0])
    return response.states[:2].T


def run_input_output_response():
    response = control.input_output_response(
        CLOSED, TIMES, WIND * np.ones_like(TIMES), X0=[*X0, 0.0], solve_ivp_kwargs=dict(rtol=1e-8, atol=1e-10)
    )
    return response.states[:2].T


def run_solve_ivp():
    def rate(t, xi):
        return M @ xi + G[:, 0] * WIND

    solution = scipy.integrate.solve_ivp(rate, (0, T_FINAL), [*X0, 0.0], t_eval=TIMES, rtol=1e-8, atol=1e-10)
    return solution.y[:2].T


METHODS = {
    "lecture12.simulate": run_simulate,
    "control.forced_response": run_forced_response,
    "control.input_output_response (rtol 1e-8)": run_input_output_response,
    "scipy solve_ivp RK45 (rtol 1e-8)": run_solve_ivp,
}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=15)
    parser.add_argument(
        "--write", metavar="FILE", help="replace the 'simulate' section of this markdown file"
    )
    args = parser.parse_args()

    exact = exact_solution()
    times = {name: [] for name in METHODS}
    errors = {}
    for _ in range(args.repeats):
        for name, method in METHODS.items():  # interleaved, so machine noise hits all alike
            start = time.perf_counter()
            states = method()
            times[name].append(time.perf_counter() - start)
            errors[name] = float(np.abs(states - exact).max())
    reference = statistics.median(times["control.forced_response"])
    lines = [
        "## simulate() vs python-control and scipy",
        "",
        f"Workload: double integrator + PID (Kp={KP}, Kd={KD}, Ki={KI}), constant wind {WIND}, "
        f"{T_FINAL:g} s at {1 / DT:g} Hz ({TIMES.size - 1} steps). "
        f"Median of {args.repeats} interleaved repeats; error = max |x - exact| over all samples and both "
        "states, exact = expm of the augmented closed loop.",
        "",
        f"Machine: {platform.machine()}, {platform.python_implementation()} {platform.python_version()}, "
        f"numpy {np.__version__}, scipy {scipy.__version__}, control {control.__version__}.",
        f"Command: `{_blas_prefix()}python benchmarks/simulate_speed.py "
        f"--repeats {args.repeats} --write benchmarks/RESULTS.md`",
        "",
        "| method | median time [ms] | time / forced_response | max error |",
        "| --- | ---: | ---: | ---: |",
    ]
    for name in METHODS:
        median = statistics.median(times[name])
        lines.append(f"| {name} | {median * 1e3:.2f} | {median / reference:.3f} | {errors[name]:.1e} |")
    text = "\n".join(lines) + "\n"
    print(text)
    if args.write:
        _replace_section(args.write, "## simulate() vs python-control and scipy", text)


def _blas_prefix() -> str:
    threads = os.environ.get("OPENBLAS_NUM_THREADS")
    return f"OPENBLAS_NUM_THREADS={threads} " if threads else ""


def _replace_section(path: str, heading: str, text: str) -> None:
    from pathlib import Path

    file = Path(path)
    old = file.read_text() if file.exists() else "# Benchmark results\n"
    if heading in old:
        before, _, rest = old.partition(heading)
        after = rest[rest.find("\n## ") + 1 :] if "\n## " in rest else ""
        new = before + text + ("\n" + after if after else "")
    else:
        new = old.rstrip("\n") + "\n\n" + text
    file.write_text(new)


if __name__ == "__main__":
    main()
