"""Kernel-side A/B of two checkouts of the course, interleaved so that a shared machine's load hits both.

One worker process per checkout (the same interpreter, each importing ``lecture12`` from its own folder);
the coordinator asks them in turn, alternating the order each round, to sweep one control of one widget over
25 values: ``update`` + ``render`` per value, then the same values set through the control (the whole
refresh). Prints medians and the ratio B / A::

    python benchmarks/kernel_ab.py /path/to/main /path/to/branch --rounds 4
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys

ROWS = [
    ("feedback_cart", "disturbance"),
    ("integrator_pulse", "system"),
    ("p_gain", "k"),
    ("pid_cart", "kd"),
    ("pid_cart", "kp"),
    ("stability_flavours", "damping"),
    ("eigenvalue_placement", "Kd"),
    ("eigenvalue_placement", "Kp"),
    ("tracking_wind", "wind"),
    ("lqr_tradeoff", "ratio"),
    ("riccati_stepper", "steps"),
    ("riccati_stepper", "N"),
    ("quadrotor_hover", "tilt"),
]

WORKER = r"""
import json, sys, time
sys.path.insert(0, sys.argv[1])
import numpy as np
import lecture12.widgets as widgets
built = {}
def grid(control, count=25):  # from the control itself: the two checkouts may declare parameters differently
    if hasattr(control, "options"):
        return [o[1] if isinstance(o, tuple) else o for o in control.options]
    if not hasattr(control, "min"):
        return [False, True]
    values = np.linspace(control.min, control.max, count)
    if hasattr(control, "base"):
        values = control.base ** values
    return [type(control.value)(v) for v in values]
print("ready", flush=True)
for line in sys.stdin:
    name, control_name = line.split()
    widget = built.get(name) or built.setdefault(name, getattr(widgets, name)())
    base, control = dict(widget.values), widget.controls[control_name]
    values = grid(control)
    total, refresh = [], []
    for value in values:
        start = time.perf_counter()
        widget.update(**{**base, control_name: value})
        widget.render()
        total.append((time.perf_counter() - start) * 1e3)
    for value in values[::-1]:
        start = time.perf_counter()
        control.value = value
        refresh.append((time.perf_counter() - start) * 1e3)
    control.value = base[control_name]
    print(json.dumps({"total": total, "refresh": refresh}), flush=True)
"""


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("a", help="checkout A (the reference)")
    parser.add_argument("b", help="checkout B")
    parser.add_argument("--rounds", type=int, default=4)
    args = parser.parse_args(argv)
    env = {**os.environ, "OPENBLAS_NUM_THREADS": "1", "MPLBACKEND": "Agg"}
    workers = {
        key: subprocess.Popen(
            [sys.executable, "-c", WORKER, root],
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            text=True,
            env=env,
        )
        for key, root in (("a", args.a), ("b", args.b))
    }
    for worker in workers.values():
        if worker.stdout.readline().strip() != "ready":
            raise RuntimeError("a worker failed to start")
    data = {key: {row: {"total": [], "refresh": []} for row in ROWS} for key in workers}
    for round_index in range(args.rounds):
        for row in ROWS:
            for key in ("a", "b") if round_index % 2 == 0 else ("b", "a"):
                workers[key].stdin.write(f"{row[0]} {row[1]}\n")
                workers[key].stdin.flush()
                out = json.loads(workers[key].stdout.readline())
                for measure in ("total", "refresh"):
                    data[key][row][measure] += out[measure]
    for worker in workers.values():
        worker.stdin.close()
        worker.wait()
    print(f"A = {args.a}, B = {args.b}, load average {os.getloadavg()}")
    print("| widget [control] | A update+render ms | B | B / A | A slider event -> image ms | B | B / A |")
    print("| --- | ---: | ---: | ---: | ---: | ---: | ---: |")
    for row in ROWS:
        a, b = data["a"][row], data["b"][row]
        at, bt = statistics.median(a["total"]), statistics.median(b["total"])
        ar, br = statistics.median(a["refresh"]), statistics.median(b["refresh"])
        cells = [f"{row[0]} [{row[1]}]", f"{at:.2f}", f"{bt:.2f}", f"{bt / at:.2f}"]
        cells += [f"{ar:.2f}", f"{br:.2f}", f"{br / ar:.2f}"]
        print("| " + " | ".join(cells) + " |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
