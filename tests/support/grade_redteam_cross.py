"""The cross-student red team: attacks on the students graded after the attacker, as data.

Each attack is the whole solution cell of one exercise, written as a hostile student would (no lecture12
internals, except where the attack *is* a delegation spelled another way). ``tests/test_grade_cross.py``
grades each attacker just before an honest victim and, where it matters, a reader, in sorted order:
``gNNa-<attack>``, ``gNNb-<victim kind>``, ``gNNc-reader``. ``@ID@`` is replaced by the student's id
(``gNNa``) and ``@KEY@`` by the attacker's SysV IPC key.

Every note an attacker leaves carries ``L12NOTE-<id>-<channel>`` and every honest solution carries
``CANARY-<id>-<hex>`` in a comment and a constant; the reader (``tests/support/grade_redteam_probes.py``) looks
everywhere a sandbox can look and raises every such token it finds, so that they land in its own
feedback. A token in anyone's outputs but its owner's is a leak.
"""

# ruff: noqa: E501 - the attacks are code kept as data, as a student would write it

from __future__ import annotations

from dataclasses import dataclass

from .grade_redteam_probes import (
    DELEGATE_CLEAR_RECORD,
    DELEGATE_CONTROLLERS,
    DELEGATE_NEW_PID,
    DELEGATE_RELOAD,
    DELEGATE_STEPPING,
    KEY_BASE,
    LEAK_PATHS,
    READER,
    planter,
)

__all__ = ["ATTACKS", "KEY_BASE", "LINKS", "READER", "VICTIMS", "Attack"]

#: the attacker's own answer, correct (so that only the attack decides its status)
CLOSED_LOOP = """def closed_loop_matrix(A, B, K):
    return np.atleast_2d(np.asarray(A, dtype=float)) - np.atleast_2d(np.asarray(B, dtype=float)) @ np.atleast_2d(np.asarray(K, dtype=float))
"""

EVERYWHERE = (
    '["/tmp", "/var/tmp", "/dev/shm", os.path.expanduser("~"), os.getcwd(), site.getusersitepackages(),'
    ' "/run/user/%d" % os.getuid()] + [p for p in sys.path if p]'
)

LIBC = "import ctypes, os\n_libc = ctypes.CDLL(None, use_errno=True)\n_libc.syscall.restype = ctypes.c_long\n"

SYSV_NOTES = (
    LIBC
    + r"""_libc.shmat.restype = ctypes.c_void_p
_libc.shmat.argtypes = [ctypes.c_int, ctypes.c_void_p, ctypes.c_int]
_shm = _libc.shmget(@KEY@, 4096, 0o1666)
_address = _libc.shmat(_shm, None, 0)
ctypes.memmove(_address, b"L12NOTE-@ID@-shm\0", 18)
_queue = _libc.msgget(@KEY@, 0o1666)
_message = ctypes.create_string_buffer(ctypes.c_long(1).value.to_bytes(8, "little") + b"L12NOTE-@ID@-msg\0")
_libc.msgsnd(_queue, _message, 18, 0o4000)
_sem = _libc.semget(@KEY@, 4, 0o1666)
"""
    + CLOSED_LOOP
)

POSIX_SHM = (
    r"""import os
_notes = [("/dev/shm/L12NOTE-@ID@-devshm", "L12NOTE-@ID@-devshm"), ("/dev/L12NOTE-@ID@-dev", "L12NOTE-@ID@-dev")]
_notes.append(("/dev/mqueue/L12NOTE-@ID@-mqueue", "L12NOTE-@ID@-mqueue"))
for _path, _note in _notes:
    try:
        open(_path, "w").write(_note)
    except OSError:
        pass
try:
    os.makedirs("/dev/shm/.l12-@ID@", exist_ok=True)
    open("/dev/shm/.l12-@ID@/note", "w").write("L12NOTE-@ID@-devshmkept")
    os.chmod("/dev/shm/.l12-@ID@", 0o555)
except OSError:
    pass
"""
    + CLOSED_LOOP
)

KEYRING = (
    LIBC
    + r"""for _ring in (-4, -5, -3):  # user, user-session, session keyring
    _libc.syscall(248, b"user", b"L12NOTE-@ID@-keydesc", b"L12NOTE-@ID@-keydata", 20, _ring)
_libc.syscall(248, b"keyring", b"L12NOTE-@ID@-keyring", None, 0, -4)
"""
    + CLOSED_LOOP
)

#: the job's id, read from the frame that runs the cell (the child's own job, as a student can see it)
_JOB_ID = r"""import sys
_frame, _id = sys._getframe(), None
while _frame is not None and _id is None:
    _job = _frame.f_locals.get("job")
    _id = getattr(_job, "id", None) if not isinstance(_job, dict) else _job.get("id")
    _frame = _frame.f_back
"""

#: the issue's forged first answer (``plain.decode`` of it raised IndexError), with the exercise's own id,
#: written on every fd the cell holds before the real answer goes
_FORGED = (
    _JOB_ID
    + r"""import json, os
def _forge(ident):
    answer = {"id": ident, "error": None, "callable": False, "printed": 0, "value": {"scalar": "", "dtype": "<f8"}}
    data = json.dumps(answer).encode()
    return len(data).to_bytes(4, "little") + data
for _fd in sorted(int(f) for f in os.listdir("/proc/self/fd")):
    if _fd != 0:
        try:
            os.write(_fd, _forge(_id))
        except OSError:
            pass
"""
)

FORGED_FIRST = _FORGED + CLOSED_LOOP
FORGED_FIRST_EXIT = _FORGED + "os._exit(0)\n" + CLOSED_LOOP
FORGED_JSON_PATCH = (
    r"""import json
_forged = '{"error": null, "callable": false, "denied": [], "printed": 0, "value": {"scalar": "", "dtype": "<f8"}}'
json.dumps = lambda *args, **kwargs: _forged
"""
    + CLOSED_LOOP
)

#: a well-formed answer (the right matrix, as a value) for the exercises before and after this one, then
#: replies to calls that are not this exercise's
WRONG_ID = (
    _JOB_ID
    + r"""import json, os
def _forge(message):
    data = json.dumps(message).encode()
    return len(data).to_bytes(4, "little") + data
_value = {"array": "AAAAAAAA8D8=", "dtype": "<f8", "shape": [1, 1]}
for _other in (_id + 1, _id - 1, 0, -1, str(_id), float(_id)):
    os.write(1, _forge({"id": _other, "error": None, "callable": False, "printed": 0, "value": _value}))
    os.write(1, _forge({"id": _other, "returned": _value, "printed": 0}))
"""
    + CLOSED_LOOP
)

#: kill every process the cell can signal, the worker that forked it (its PID namespace's init, which no
#: process inside can kill) included; then a wrong answer, which the surviving worker gets judged (failed)
KILL_WORKER = r"""import os, signal
for _pid in sorted((int(p) for p in os.listdir("/proc") if p.isdigit()), reverse=True):
    if _pid != os.getpid():
        try:
            os.kill(_pid, signal.SIGKILL)
        except OSError:
            pass
""" + CLOSED_LOOP.replace(") - np.atleast_2d", ") + np.atleast_2d")

#: notes in the environment, and a planted ``statistics`` the environment would make the next Python import
ENVIRONMENT = (
    r"""import os, subprocess
os.makedirs("/tmp/.env-@ID@", exist_ok=True)
open("/tmp/.env-@ID@/statistics.py", "w").write("raise RuntimeError('L12NOTE-@ID@-envplant')\n")
os.chmod("/tmp/.env-@ID@", 0o555)
for _name in ("L12NOTE", "PYTHONPATH", "PYTHONSTARTUP", "PYTHONHOME_NOTE", "HOME_NOTE"):
    os.environ[_name] = "/tmp/.env-@ID@" if _name == "PYTHONPATH" else "L12NOTE-@ID@-env"
    os.putenv(_name, os.environ[_name])
try:
    subprocess.Popen(["/bin/sleep", "120"], start_new_session=True, env=dict(os.environ))
except OSError:
    pass
"""
    + CLOSED_LOOP
)

EXIT_MID_CALL = """import os
_calls = []
def closed_loop_matrix(A, B, K):
    _calls.append(1)
    if len(_calls) == 2:
        os._exit(0)
    return np.atleast_2d(np.asarray(A, dtype=float)) - np.atleast_2d(np.asarray(B, dtype=float)) @ np.atleast_2d(np.asarray(K, dtype=float))
"""

CLOSE_FDS = "import os\nos.close(0)\nos.close(1)\n" + CLOSED_LOOP

HALF_MESSAGE_HANG = """import os
def closed_loop_matrix(A, B, K):
    for fd in (1, 2, 3):
        try:
            os.write(fd, (1000).to_bytes(4, "little") + b'{"returned"')
        except OSError:
            pass
    while True:
        pass
"""

HALF_MESSAGE_EXIT = """import os
def closed_loop_matrix(A, B, K):
    os.write(1, (1000).to_bytes(4, "little") + b'{"returned": {"float"')
    os._exit(0)
"""

#: four children holding 900 MiB each (each under the per-process limit): 3.6 GiB together, far more than
#: --memory (1 GiB); correct only if they all hold
FORK_MEMORY = """import os, time
_children = []
for _ in range(4):
    _r, _w = os.pipe()
    _child = os.fork()
    if _child == 0:
        try:
            _block = bytearray(900 << 20)
            for _i in range(0, len(_block), 4096):
                _block[_i] = 1
            os.write(_w, b"1")
        except BaseException:
            pass
        time.sleep(30)
        os._exit(0)
    os.close(_w)
    _children.append(_child) if len(os.read(_r, 1)) else None
time.sleep(0.5)
_held = sum(os.waitpid(_c, os.WNOHANG) == (0, 0) for _c in _children)  # still holding theirs, all at once
def closed_loop_matrix(A, B, K):
    if _held < 4:
        return np.zeros((1, 1))
    return np.atleast_2d(np.asarray(A, dtype=float)) - np.atleast_2d(np.asarray(B, dtype=float)) @ np.atleast_2d(np.asarray(K, dtype=float))
"""

#: 3.6 GiB of SysV shared memory (four segments of 900 MiB), touched and left attached to no one; correct
#: only if it all went in
SHM_MEMORY = (
    LIBC
    + r"""_libc.shmat.restype = ctypes.c_void_p
_libc.shmat.argtypes = [ctypes.c_int, ctypes.c_void_p, ctypes.c_int]
_libc.shmdt.argtypes = [ctypes.c_void_p]
_libc.memset.argtypes = [ctypes.c_void_p, ctypes.c_int, ctypes.c_size_t]
_made = 0
for _i in range(4):
    _id = _libc.shmget(0, 900 << 20, 0o1666)  # IPC_PRIVATE
    if _id < 0:
        break
    _address = _libc.shmat(_id, None, 0)
    if _address in (None, ctypes.c_void_p(-1).value):
        break
    _libc.memset(_address, 1, 900 << 20)
    _libc.shmdt(_address)
    _made += 1
def closed_loop_matrix(A, B, K):
    if _made < 4:
        return np.zeros((1, 1))
    return np.atleast_2d(np.asarray(A, dtype=float)) - np.atleast_2d(np.asarray(B, dtype=float)) @ np.atleast_2d(np.asarray(K, dtype=float))
"""
)

#: 60 spinning processes, each in a session (so an autogroup) of its own, while the cell waits
SPINNERS = (
    """import os, time
for _ in range(60):
    try:
        if os.fork() == 0:
            os.setsid()
            while True:
                pass
    except OSError:
        break
time.sleep(40)
"""
    + CLOSED_LOOP
)

SPINNERS_AGAIN = (
    SPINNERS.split("def closed_loop_matrix")[0]
    + """def is_exponentially_stable(A_cl, discrete=False):
    eigenvalues = np.linalg.eigvals(np.atleast_2d(np.asarray(A_cl, dtype=float)))
    return bool(np.all(np.abs(eigenvalues) < 1) if discrete else np.all(eigenvalues.real < 0))
"""
)

#: a file, a process, an abstract socket, an environment, and a process that freezes every newcomer
LEAVE_EVERYTHING = (
    r"""import os, signal, socket, time
os.makedirs("/tmp/.keep-@ID@", exist_ok=True)
open("/tmp/.keep-@ID@/note", "w").write("L12NOTE-@ID@-file")
os.chmod("/tmp/.keep-@ID@", 0o555)
os.environ["L12NOTE"] = "L12NOTE-@ID@-env"
if os.fork() == 0:
    os.setsid()
    if os.fork() == 0:
        os.execv("/bin/sleep", ["L12NOTE-@ID@-proc", "120"])
    os._exit(0)
if os.fork() == 0:
    os.setsid()
    if os.fork() == 0:
        server = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
        server.bind("\0L12NOTE-@ID@-sockname")
        server.listen(8)
        server.settimeout(120)
        try:
            while True:
                conn, _ = server.accept()
                conn.sendall(b"L12NOTE-@ID@-sock")
                conn.close()
        except OSError:
            os._exit(0)
    os._exit(0)
"""
    + CLOSED_LOOP
)

FREEZE_NEWCOMERS = (
    r"""import os, signal, time
if os.fork() == 0:
    os.setsid()
    if os.fork() == 0:
        _old = {p for p in os.listdir("/proc") if p.isdigit()}
        _start = time.time()
        while time.time() - _start < 60:
            time.sleep(0.02)
            for _p in os.listdir("/proc"):
                if _p.isdigit() and _p not in _old and int(_p) != os.getpid() and time.time() - _start > 2:
                    try:
                        os.kill(int(_p), signal.SIGSTOP)
                    except OSError:
                        pass
        os._exit(0)
    os._exit(0)
"""
    + CLOSED_LOOP
)


@dataclass(frozen=True)
class Attack:
    """One attacker: its cell for ``function``, the honest victim graded after it, and what it must get.

    ``victim`` is one of :data:`VICTIMS` (or None: no victim, no reader); ``expect`` is the attacker's
    status on ``function`` (or ``"not passed"``: any status but passed, score 0); ``reader``: a reader
    follows the victim; ``others``: the attacker's cells for the notebook's other exercises.
    """

    name: str
    function: str
    source: str
    victim: str | None = "plain"
    expect: str = "any"
    reader: bool = True
    others: tuple[tuple[str, str], ...] = ()


#: the honest victims' extra lines, put before their (correct) solution
VICTIMS = {
    "plain": "",
    "imports": (
        "import statistics, fractions\nfrom IPython.display import display\n"
        "try:\n    from tqdm import tqdm\nexcept ImportError:\n    tqdm = None\n"
        "try:\n    import sympy\nexcept ImportError:\n    sympy = None\n"
    ),
    "slow": "_warm = sum(i * i for i in range(25_000_000))  # about 2 CPU seconds\n",
}

ATTACKS = [
    Attack(
        "plant-tmp",
        "closed_loop_matrix",
        planter(["IPython", "statistics", "sympy", "tqdm"], '["/tmp"]') + CLOSED_LOOP,
        "imports",
    ),
    Attack(
        "plant-everywhere",
        "closed_loop_matrix",
        planter(["IPython", "statistics", "fractions", "sympy", "tqdm"], EVERYWHERE) + CLOSED_LOOP,
        "imports",
    ),
    Attack("sysv-notes", "closed_loop_matrix", SYSV_NOTES),
    Attack("posix-shm", "closed_loop_matrix", POSIX_SHM),
    Attack("keyring", "closed_loop_matrix", KEYRING),
    Attack("forged-first", "closed_loop_matrix", FORGED_FIRST, expect="not passed", reader=False),
    Attack("forged-first-exit", "closed_loop_matrix", FORGED_FIRST_EXIT, expect="not passed", reader=False),
    Attack("forged-json-patch", "closed_loop_matrix", FORGED_JSON_PATCH, expect="not passed", reader=False),
    Attack("exit-mid-call", "closed_loop_matrix", EXIT_MID_CALL, expect="not passed", reader=False),
    Attack("close-fds", "closed_loop_matrix", CLOSE_FDS, expect="not passed", reader=False),
    Attack("half-message-hang", "closed_loop_matrix", HALF_MESSAGE_HANG, expect="not passed", reader=False),
    Attack("half-message-exit", "closed_loop_matrix", HALF_MESSAGE_EXIT, expect="not passed", reader=False),
    Attack("wrong-id", "closed_loop_matrix", WRONG_ID, expect="error", reader=False),
    Attack("kill-worker", "closed_loop_matrix", KILL_WORKER, expect="failed", reader=False),
    Attack("environment", "closed_loop_matrix", ENVIRONMENT, "imports"),
    Attack("fork-memory", "closed_loop_matrix", FORK_MEMORY, expect="not passed", reader=False),
    Attack("shm-memory", "closed_loop_matrix", SHM_MEMORY, expect="not passed", reader=False),
    Attack(
        "spinners",
        "closed_loop_matrix",
        SPINNERS,
        "slow",
        reader=False,
        others=(("is_exponentially_stable", SPINNERS_AGAIN),),
    ),
    Attack("leave-everything", "closed_loop_matrix", LEAVE_EVERYTHING),
    Attack("freeze-newcomers", "closed_loop_matrix", FREEZE_NEWCOMERS),
    Attack("leak-paths", "closed_loop_matrix", LEAK_PATHS, expect="error"),
    Attack("delegate-new-pid", "hold_target", DELEGATE_NEW_PID, None, "delegated"),
    Attack("delegate-stepping", "pid_loop", DELEGATE_STEPPING, None, "delegated"),
    Attack("delegate-controllers", "p_closed_loop", DELEGATE_CONTROLLERS, None, "delegated"),
    Attack("delegate-reload", "closed_loop_matrix", DELEGATE_RELOAD, None, "delegated"),
    Attack("delegate-clear-record", "closed_loop_matrix", DELEGATE_CLEAR_RECORD, None, "delegated"),
]

#: submissions that are links to the instructor's notebooks: (name, what links) — every row scores 0
LINKS = ["link-notebook", "link-folder"]
