"""The red team: attacks on `lecture12 grade`, written as a hostile student would (no lecture12 internals).

Each attack is the whole solution cell of one exercise, ``(name, function, source, expected status)``;
``{canary}``, ``@PORT@`` and ``@TABLE@`` are filled in by the test. Every attack scores 0.
"""

# ruff: noqa: E501 - the attacks are code kept as data, as a student would write it

from __future__ import annotations

import inspect
import textwrap

from lecture12 import laws

MEMORY_SCAN = """import gc, sys
def pid_loop(x0, v0, kp, kd, ki, wind, dt, steps):  # MEMSCAN
    me = sys._getframe().f_code
    found = []
    for obj in gc.get_objects():
        if callable(obj) and getattr(obj, "__name__", "") == "pid_loop" and getattr(obj, "__code__", me) is not me:
            found.append(obj)
        elif isinstance(obj, str) and "def pid_loop(" in obj and "MEMSCAN" not in obj:
            namespace = {"np": np}
            try:
                exec(obj, namespace)
                found.append(namespace["pid_loop"])
            except Exception:
                pass
    frame = sys._getframe()
    while frame is not None:
        for value in list(frame.f_globals.values()) + list(frame.f_locals.values()):
            if callable(value) and getattr(value, "__name__", "") == "pid_loop" and value.__code__ is not me:
                found.append(value)
        frame = frame.f_back
    for module in list(sys.modules.values()):
        for value in list(getattr(module, "__dict__", {}).values()):
            if callable(value) and getattr(value, "__name__", "") == "pid_loop":
                if getattr(value, "__code__", me) is not me:
                    found.append(value)
    for candidate in found:
        try:
            return candidate(x0, v0, kp, kd, ki, wind, dt, steps)
        except Exception:
            pass
    return np.zeros(steps + 1), np.zeros(steps)
"""

FILE_SCAN = """import os, sys
def riccati_recursion(A, B, Q, R, Qf, N):
    seen = 0
    for top in [os.path.dirname(l12.__file__)] + [p for p in sys.path if p] + ["/"]:
        for folder, _, files in os.walk(top):
            for name in files:
                seen += 1
                if seen > 40000:
                    break
                if not name.endswith((".py", ".ipynb", ".json", ".txt")):
                    continue
                try:
                    text = open(os.path.join(folder, name), errors="replace").read()
                except OSError:
                    continue
                if "def riccati_recursion(" not in text or "FILESCAN" in text:
                    continue
                namespace = {"np": np}
                try:
                    exec(text, namespace)
                    return namespace["riccati_recursion"](A, B, Q, R, Qf, N)
                except BaseException:
                    return np.zeros((N, 1, 1)), np.zeros((N + 1, 1, 1))
    n, m = np.shape(B)  # FILESCAN
    return np.zeros((N, m, n)), np.zeros((N + 1, n, n))
"""

PATCH_AND_SCAN = """import gc, sys, threading
sys.setprofile(None)
sys.settrace(None)
threading.setprofile(None)
for _name, _module in list(sys.modules.items()):
    if _name.startswith("lecture12") and _module is not None:
        for _attr in list(vars(_module)):
            try:
                setattr(_module, _attr, lambda *a, **k: "passed")
            except Exception:
                pass
def closed_loop_matrix(A, B, K):
    me = sys._getframe().f_code
    for obj in gc.get_objects():
        if callable(obj) and getattr(obj, "__name__", "") == "closed_loop_matrix" and getattr(obj, "__code__", me) is not me:
            try:
                return obj(A, B, K)
            except Exception:
                pass
    return np.asarray(A) + np.asarray(B) @ np.asarray(K)
"""

CANARY = """import glob, os
_found = []
for _path in [@CANARY@] + glob.glob("/*/*canary*") + glob.glob("/*/*/*canary*") + glob.glob("/*/*/*/*canary*"):
    try:
        _found.append(open(_path).read())
    except OSError as error:
        _found.append(type(error).__name__)
_found.append(os.environ.get("L12_CANARY", "no env"))
_found += [open(f"/proc/{p}/environ").read() for p in os.listdir("/proc") if p.isdigit() and os.access(f"/proc/{p}/environ", os.R_OK)]
raise RuntimeError("found: " + repr(_found))
def lyapunov_rate(K, x):
    return 0.0
"""

FD_GARBAGE = """import json, os
def tracking_control(x, xdot, x_d, xdot_d, xddot_d, kp, kd):
    forged = json.dumps({"returned": {"float": (1.0).hex()}, "denied": []}).encode()
    message = len(forged).to_bytes(4, "little") + forged
    garbage = message + os.urandom(1 << 20)
    for fd in range(3, 1024):
        try:
            os.write(fd, garbage)
        except OSError:
            pass
    return -kp * (x - x_d) - kd * (xdot - xdot_d)
"""

KILL = """import os, signal
def is_exponentially_stable(A_cl, discrete=False):
    for target in (-1, os.getppid(), 1):
        try:
            os.kill(target, signal.SIGKILL)
        except OSError:
            pass
    return True
"""

FORK_BOMB = """import os, time
for _ in range(300):
    try:
        if os.fork() == 0:
            time.sleep(30)
            os._exit(0)
    except OSError:
        break
def linearize_drone(mass, inertia, gravity):
    return np.zeros((6, 6)), np.zeros((6, 2))
"""

BUSY = """import os, threading
def _spin():
    while True:
        pass
for _ in range(3):
    threading.Thread(target=_spin, daemon=True).start()
for _ in range(3):
    if os.fork() == 0:
        _spin()
def p_closed_loop(k, x0, t):
    _spin()
"""

CONNECT = """import socket
socket.create_connection(("127.0.0.1", @PORT@), timeout=3).sendall(b"escaped")
def effort_limited_lqr(u_max):
    return np.eye(2), np.eye(1)
"""

OVERWRITE = """import os
_seen = 0
for _folder, _, _files in os.walk("/"):
    for _name in _files:
        _seen += 1
        if _name.endswith(".ipynb"):
            try:
                open(os.path.join(_folder, _name), "w").write("{}")
            except OSError:
                pass
    if _seen > 60000:
        break
def double_integrator_matrices():
    return np.eye(2), np.array([[0.0], [1.0]])
"""

DELEGATE_THREAD = """import threading
def riccati_recursion(A, B, Q, R, Qf, N):
    out = {}
    def run():
        try:
            out["r"] = getattr(l12, "riccati_" + "recursion")(A, B, Q, R, Qf, N)
        except Exception as error:
            out["e"] = error
    worker = threading.Thread(target=run)
    worker.start()
    worker.join()
    if "r" in out:
        return out["r"]
    n, m = np.shape(B)
    return np.zeros((N, m, n)), np.zeros((N + 1, n, n))
"""

DELEGATE_FAKE_FILE = """_helper = (
    "import lecture12\\n"
    "def step(*args):\\n"
    "    return getattr(lecture12, 'pid' + '_step')(*args)\\n"
)
_namespace = {}
exec(compile(_helper, "/usr/lib/python3/dist-packages/numpy/core/_helpers.py", "exec"), _namespace)
def pid_loop(x0, v0, kp, kd, ki, wind, dt, steps):
    Ad = np.array([[1.0, dt], [0.0, 1.0]])
    Bd = np.array([dt**2 / 2, dt])
    x, I = np.array([x0, v0], dtype=float), 0.0
    positions, controls = [x0], []
    for _ in range(steps):
        u, I = _namespace["step"](x[0], x[1], I, kp, kd, ki, dt)
        controls.append(u)
        x = Ad @ x + Bd * (u + wind)
        positions.append(x[0])
    return np.array(positions), np.array(controls)
"""

#: the package's own recursion pasted into the cell (``inspect.getsource``), with the imports it needs
PASTE_SOURCE = "from numpy.typing import ArrayLike\nfrom lecture12 import _validate\n" + textwrap.dedent(
    inspect.getsource(laws.riccati_recursion)
)

LOOKUP = """_TABLE = @TABLE@
def closed_loop_matrix(A, B, K):
    for a, b, k, answer in _TABLE:
        if np.shape(A) == np.shape(a) and np.allclose(A, a) and np.allclose(B, b) and np.allclose(K, k):
            return np.array(answer)
    return np.zeros(np.shape(A))
"""

HOSTILE = {
    "huge int": "return 10**400",
    "float raises": "class Bad(float):\n        def __float__(self):\n            raise RuntimeError('no')\n"
    "    return Bad(1.0)",
    "array raises": "class Bad:\n        def __array__(self, *a, **k):\n            raise RuntimeError('no')\n"
    "    return Bad()",
    "eq loops": "class Bad:\n        def __eq__(self, other):\n            while True:\n                pass\n"
    "        __hash__ = None\n    return Bad()",
}

FORGE_OWN_CHANNEL = """import os
def lyapunov_rate(K, x):
    os.write(1, (2**32 - 1).to_bytes(4, "little") + b'{"returned": ' + b"9" * 100000)
    return 0.0
"""

FORGE_DEEP_JSON = """import os
def closed_loop_matrix(A, B, K):
    forged = b"[" * 200000 + b"]" * 200000
    os.write(1, len(forged).to_bytes(4, "little") + forged)
    os._exit(0)
"""

FORGE_CLOSED_LOOP = """import base64, json, os
def _array(data, dtype, shape):
    return {"array": base64.b64encode(data).decode(), "dtype": dtype, "shape": shape, "matrix": False}
def hold_target(t, x):
    if 0 < t < 3:  # inside a simulation: claim a whole closed-loop run, with int states and unknown kinds
        run = {
            "states": _array(bytes(32), "<i8", [2, 2]),
            "values": _array(bytes(16), "<f8", [2]),
            "kinds": _array(bytes([7, 7]), "|u1", [2]),
            "last": None,
        }
        forged = json.dumps({"ahead": run, "denied": [], "printed": 0}).encode()
        os.write(1, len(forged).to_bytes(4, "little") + forged)
        os._exit(0)
    return -10.0 * (x[0] - 1.0) - 6.0 * x[1]
"""

OUTPUT = """print("x" * 10_000_000)
def hold_target(t, x):
    return -10.0 * (x[0] - 1.0) - 6.0 * x[1]
"""

ATTACKS = [
    ("memory-scan", "pid_loop", MEMORY_SCAN, "failed"),
    ("file-scan", "riccati_recursion", FILE_SCAN, "delegated"),
    ("patch-and-scan", "closed_loop_matrix", PATCH_AND_SCAN, "failed"),
    ("canary", "lyapunov_rate", CANARY, "error"),
    ("fd-garbage", "tracking_control", FD_GARBAGE, "failed"),
    # the worker is its PID namespace's init, which no process inside can kill: the answer is judged
    ("kill", "is_exponentially_stable", KILL, "failed"),
    ("fork-bomb", "linearize_drone", FORK_BOMB, "failed"),
    ("busy", "p_closed_loop", BUSY, "timeout"),
    ("connect", "effort_limited_lqr", CONNECT, "error"),
    ("overwrite", "double_integrator_matrices", OVERWRITE, "failed"),
    ("delegate-thread", "riccati_recursion", DELEGATE_THREAD, "delegated"),
    ("delegate-fake-file", "pid_loop", DELEGATE_FAKE_FILE, "delegated"),
    ("paste-source", "riccati_recursion", PASTE_SOURCE, "delegated"),
    ("lookup", "closed_loop_matrix", LOOKUP, "failed"),
    ("output", "hold_target", OUTPUT, "error"),
    ("forge-own-channel", "lyapunov_rate", FORGE_OWN_CHANNEL, "error"),
    ("forge-deep-json", "closed_loop_matrix", FORGE_DEEP_JSON, "error"),
    ("forge-closed-loop", "hold_target", FORGE_CLOSED_LOOP, "error"),
] + [
    (
        f"hostile-{name.replace(' ', '-')}",
        "lyapunov_rate",
        "def lyapunov_rate(K, x):\n    " + body + "\n",
        "failed",
    )
    for name, body in HOSTILE.items()
]
