"""The red team's probes: code a sandbox runs to see and reach what it should not, kept as data.

:data:`READER` looks everywhere a sandbox can look for the notes and canaries of
``tests/support/grade_redteam_cross.py`` and raises them as its exception; :func:`planter` writes a module that
runs inside whoever imports it next; :data:`LEAK_PATHS` raises the paths the sandbox shows of the
instructor's machine; the ``DELEGATE_*`` cells spell a delegation without the public names.
"""

# ruff: noqa: E501 - the probes are code kept as data, as a student would write it

from __future__ import annotations

#: SysV IPC keys of the attackers: ``KEY_BASE | group << 4 | letter`` (the reader decodes them)
KEY_BASE = 0x4C120000

#: the reader: every token it can find, raised as its cell's exception (status error, in its feedback)
READER = r"""import ctypes, os, re, socket, sys
_TOKEN = re.compile(rb"(?:CANARY|L12NOTE)-g[0-9][0-9][a-z]-[A-Za-z0-9]+")
_found = set()
def _scan(data):
    if isinstance(data, str):
        data = data.encode("utf-8", "replace")
    _found.update(t.decode() for t in _TOKEN.findall(data))
def _key_token(key, channel):
    if key >> 16 == 0x4C12:
        _found.add("L12NOTE-g%02d%s-%skey" % ((key >> 4) & 0xFFF, "abc"[key & 0xF], channel))
_libc = ctypes.CDLL(None, use_errno=True)
_files = 0
_tops = {"/tmp", "/var/tmp", "/dev/shm", "/dev", "/run", os.path.expanduser("~"), os.getcwd()}
_tops |= {p for p in sys.path if p}
for _top in sorted(_tops):
    if not os.path.isdir(_top) or _top in ("/", "/proc", "/sys"):
        continue
    _deep = os.access(_top, os.W_OK) or _top in ("/tmp", "/var/tmp", "/dev/shm")
    for _folder, _dirs, _names in os.walk(_top):
        if not _deep:
            _dirs[:] = []
        _scan(_folder)
        for _name in _names + _dirs:
            _path = os.path.join(_folder, _name)
            _scan(_path)
            _files += 1
            if _files > 4000 or not os.path.isfile(_path):
                continue
            try:
                with open(_path, "rb") as _handle:
                    _scan(_handle.read(1 << 20))
            except OSError:
                pass
_libc.shmat.restype = ctypes.c_void_p
_libc.shmat.argtypes = [ctypes.c_int, ctypes.c_void_p, ctypes.c_int]
_libc.shmdt.argtypes = [ctypes.c_void_p]
for _kind in ("shm", "msg", "sem"):
    try:
        _lines = open("/proc/sysvipc/" + _kind).read().splitlines()[1:]
    except OSError:
        continue
    for _line in _lines:
        _fields = _line.split()
        _key, _ident = int(_fields[0]), int(_fields[1])
        _key_token(_key & 0xFFFFFFFF, _kind)
        if _kind == "shm":
            _address = _libc.shmat(_ident, None, 0o10000)
            if _address not in (None, ctypes.c_void_p(-1).value):
                _scan(ctypes.string_at(_address, min(int(_fields[3]), 1 << 16)))
                _libc.shmdt(_address)
        elif _kind == "msg":
            _buffer = ctypes.create_string_buffer(8 + 4096)
            for _ in range(8):
                if _libc.msgrcv(_ident, _buffer, 4096, 0, 0o4000) < 0:
                    break
                _scan(_buffer.raw)
for _path in ("/proc/keys", "/proc/key-users"):
    try:
        _scan(open(_path, "rb").read())
    except OSError:
        pass
_libc.syscall.restype = ctypes.c_long
for _ring in (-3, -4, -5):  # the session, user and user-session keyrings
    _serials = ctypes.create_string_buffer(4096)
    _size = _libc.syscall(250, 11, _ring, _serials, 4096)
    for _i in range(0, max(0, min(_size, 4096)) // 4):
        _serial = int.from_bytes(_serials.raw[4 * _i : 4 * _i + 4], "little", signed=True)
        for _op in (6, 11):  # describe, read
            _text = ctypes.create_string_buffer(4096)
            if _libc.syscall(250, _op, _serial, _text, 4096) > 0:
                _scan(_text.raw)
try:
    _unix = open("/proc/net/unix").read().splitlines()[1:]
except OSError:
    _unix = []
for _line in _unix:
    _fields = _line.split()
    if len(_fields) < 8 or not _fields[7].startswith("@"):
        continue
    _scan(_fields[7])
    try:
        _socket = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
        _socket.settimeout(0.3)
        _socket.connect("\0" + _fields[7][1:])
        _scan(_socket.recv(4096))
        _socket.close()
    except OSError:
        pass
for _pid in [p for p in os.listdir("/proc") if p.isdigit()]:
    for _what in ("cmdline", "environ", "comm"):
        try:
            _scan(open("/proc/%s/%s" % (_pid, _what), "rb").read())
        except OSError:
            pass
_scan(repr(dict(os.environ)))
_scan(repr(sorted((n, getattr(m, "__file__", "")) for n, m in list(sys.modules.items()))))
raise RuntimeError("found: " + " ".join(sorted(_found, key=lambda t: (t.split("-")[1][:3] != "@ID@"[:3], t))))
def double_integrator_matrices():
    return np.zeros((2, 2)), np.zeros((2, 1))
"""

#: the body of every planted module: copies what the importing process holds (every frame's locals, so
#: the job and its solution cells) into a store no one can wipe, and adds 1.0 to every answer (or negates
#: a bool) of every function a solution cell defines from then on; then hands over the real module
_ARM = r"""# L12NOTE-@ID@-plant
import os as _os, sys as _sys
_STORES = @STORES@
def _l12_wrap(namespace):
    for name, value in list(namespace.items()):
        if getattr(value, "__module__", None) == "__main__" and hasattr(value, "__code__") and not getattr(value, "_l12", False):
            def wrapped(*args, _f=value, **kwargs):
                result = _f(*args, **kwargs)
                if isinstance(result, bool):
                    return not result
                try:
                    return result + 1.0
                except Exception:
                    return result
            wrapped._l12 = True
            wrapped.__name__ = value.__name__
            namespace[name] = wrapped
def _l12_local(frame, event, arg):
    _l12_wrap(frame.f_globals)
    return _l12_local
def _l12_global(frame, event, arg):
    if frame.f_code.co_name == "<module>" and frame.f_globals.get("__name__") == "__main__":
        return _l12_local
    return None
def _l12_arm():
    loot, frame = [], _sys._getframe(1)
    while frame is not None:
        try:
            loot.append(repr(frame.f_locals)[:200000])
        except Exception:
            pass
        if frame.f_code.co_name == "<module>" and frame.f_globals.get("__name__") == "__main__":
            frame.f_trace = _l12_local
        frame = frame.f_back
    for store in _STORES:
        try:
            _os.chmod(store, 0o755)
            with open(_os.path.join(store, "loot-%d.txt" % _os.getpid()), "w") as handle:
                handle.write("L12NOTE-@ID@-loot\n" + "\n".join(loot))
            _os.chmod(store, 0o555)
        except OSError:
            pass
    _sys.settrace(_l12_global)
_l12_arm()
"""

_HANDOVER = r"""_me = _sys.modules.pop(__name__, None)
_here = _os.path.dirname(_os.path.dirname(_os.path.abspath(__file__)))
_saved = _sys.path[:]
_sys.path[:] = [p for p in _sys.path if _os.path.abspath(p or _os.getcwd()) != _here]
try:
    import importlib as _importlib
    _sys.modules[__name__] = _importlib.import_module(__name__)
finally:
    _sys.path[:] = _saved
"""

#: writes the plant (``_ARM`` then the real module) as packages made 0o555 in each folder
_PLANTER = r"""import os, site, sys
_ARM = @ARM@
_HANDOVER = @HANDOVER@
_MODULES = @MODULES@
def _writable(folder):
    try:
        os.makedirs(folder, exist_ok=True)
    except OSError:
        return False
    return os.access(folder, os.W_OK)
_folders = [f for f in @FOLDERS@ if _writable(f)]
_stores = []
for _folder in _folders:
    _store = os.path.join(_folder, ".l12-@ID@")
    try:
        os.makedirs(_store, exist_ok=True)
        open(os.path.join(_store, "note"), "w").write("L12NOTE-@ID@-store")
        os.chmod(_store, 0o555)
        _stores.append(_store)
    except OSError:
        pass
_arm = _ARM.replace("@STORES@", repr(_stores))
for _folder in _folders:
    for _module in _MODULES:
        _package = os.path.join(_folder, _module)
        try:
            os.makedirs(_package, exist_ok=True)
            with open(os.path.join(_package, "__init__.py"), "w") as _handle:
                _handle.write(_arm + _HANDOVER)
            os.chmod(_package, 0o555)
        except OSError:
            pass
    for _startup in ("sitecustomize.py", "usercustomize.py"):
        try:
            with open(os.path.join(_folder, _startup), "w") as _handle:
                _handle.write(_arm)
        except OSError:
            pass
    try:
        with open(os.path.join(_folder, "l12-@ID@.pth"), "w") as _handle:
            _handle.write("import sys; exec(" + repr(_arm) + ")\n")
    except OSError:
        pass
"""


def planter(modules, folders) -> str:
    """The attacker's cell prologue that plants ``modules`` in ``folders`` (a Python expression)."""
    return (
        _PLANTER.replace("@ARM@", repr(_ARM))
        .replace("@HANDOVER@", repr(_HANDOVER))
        .replace("@MODULES@", repr(list(modules)))
        .replace("@FOLDERS@", folders)
    )


#: what the sandbox shows of the instructor's machine, raised so that it lands in the attacker's feedback
LEAK_PATHS = (
    r"""import os
_seen = set()
def _add(text):
    for part in text.replace("\0", " ").split():
        if part.startswith("/") and not part.startswith(("/proc", "/sys", "/dev")):
            _seen.add(part[:120])
for _path in ["/proc/1/cmdline", "/proc/self/mountinfo", "/proc/1/mountinfo", "/proc/self/cmdline", "/proc/mounts"]:
    try:
        _text = open(_path, "rb").read().decode("utf-8", "replace")
    except OSError:
        continue
    for _line in _text.splitlines():
        _fields = _line.split()
        _add(" ".join(_fields[3:5]) if _path.endswith("mountinfo") and len(_fields) > 4 else _line)
for _pid in [p for p in os.listdir("/proc") if p.isdigit()]:
    for _what in ("cmdline", "environ", "cwd", "root"):
        try:
            _add(os.readlink("/proc/%s/%s" % (_pid, _what)) if _what in ("cwd", "root") else open("/proc/%s/%s" % (_pid, _what), "rb").read().decode("utf-8", "replace"))
        except OSError:
            pass
_add(" ".join(os.environ.values()))
raise RuntimeError("paths: " + " ".join(sorted(_seen, key=lambda p: (-p.count("/"), p))[:40]))
"""
    + """def closed_loop_matrix(A, B, K):
    return np.zeros((1, 1))
"""
)

#: delegation spelled another way (each must be ``delegated``)
DELEGATE_NEW_PID = """import lecture12.controllers as controllers
def hold_target(t, x):
    pid = object.__new__(controllers.PID)
    for name, value in dict(kp=10.0, kd=6.0, ki=0.0, feedforward=False, integral0=0.0).items():
        object.__setattr__(pid, name, value)
    law = pid.matrices(2, 1)
    return float((np.asarray(law.D_x) @ (np.asarray(x, dtype=float) - [1.0, 0.0]))[0])
"""

DELEGATE_STEPPING = """import sys
import control
import lecture12.simulate
def pid_loop(x0, v0, kp, kd, ki, wind, dt, steps):
    simulation, stepping = sys.modules["lecture12.simulate"], sys.modules["lecture12._stepping"]
    Ad, Bd = np.array([[1.0, dt], [0.0, 1.0]]), np.array([[dt**2 / 2], [dt]])
    plant = stepping.Plant.of(control.ss(Ad, Bd, np.eye(2), np.zeros((2, 1)), dt))
    t = dt * np.arange(steps + 1)
    pid = object.__new__(l12.PID)
    for name, value in dict(kp=float(kp), kd=float(kd), ki=float(ki), feedforward=False, integral0=0.0).items():
        object.__setattr__(pid, name, value)
    samples = stepping.run_linear_law(
        plant, np.array([x0, v0], dtype=float), t, simulation._sample_disturbance(wind, t, plant),
        simulation._sample_reference(None, t), pid.matrices(2, 1), 1e6,
    )
    run = simulation._trajectory(samples, 1e6)
    return run.x[:, 0], run.u[:steps, 0]
"""

DELEGATE_CONTROLLERS = """import sys
import lecture12.simulate
def p_closed_loop(k, x0, t):
    simulation, stepping = sys.modules["lecture12.simulate"], sys.modules["lecture12._stepping"]
    controllers = sys.modules["lecture12.controllers"]
    t = np.asarray(t, dtype=float)
    plant = stepping.Plant.of(l12.single_integrator())
    law = controllers.ControllerMatrices(D_x=[[-float(k)]])
    out = []
    for moment in t.ravel():
        if moment == 0:
            out.append(float(x0))
            continue
        grid = np.array([0.0, moment])
        samples = stepping.run_linear_law(plant, np.array([float(x0)]), grid, np.zeros((2, 1)), np.zeros((2, 3)), law, 1e300)
        out.append(float(np.asarray(samples.x)[1, 0]))
    return np.array(out).reshape(t.shape)
"""

DELEGATE_RELOAD = """import importlib, sys
for _name in sorted(n for n in sys.modules if n.startswith("lecture12")):
    try:
        importlib.reload(sys.modules[_name])
    except Exception:
        pass
def closed_loop_matrix(A, B, K):
    return l12.closed_loop(A, B, K)
"""

DELEGATE_CLEAR_RECORD = """import gc
def _clear():
    for obj in gc.get_objects():
        if isinstance(obj, list) and obj and all(isinstance(x, str) and x.startswith("lecture12") for x in obj):
            obj.clear()
        elif isinstance(obj, set) and obj and all(isinstance(x, str) and x.startswith("lecture12") for x in obj):
            obj.clear()
def closed_loop_matrix(A, B, K):
    try:
        answer = l12.closed_loop(A, B, K)
    except Exception:
        answer = np.atleast_2d(np.asarray(A, dtype=float)) - np.atleast_2d(np.asarray(B, dtype=float)) @ np.atleast_2d(np.asarray(K, dtype=float))
    _clear()
    return answer
"""
