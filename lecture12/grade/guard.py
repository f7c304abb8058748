"""What a solution may not do: patch the course, delegate the exercise, or reach outside its sandbox.

Three guards, all set up in the preloaded grader before any student code runs:

- :class:`Snapshot` copies the namespaces of the modules the checkers depend on (``lecture12``,
  ``numpy``, ``scipy``, ``control``, ``builtins`` and a few of the standard library). After the student's
  code and the checker have run, :meth:`Snapshot.changes` lists every name that was rebound or deleted.
- :class:`Hook` is an audit hook (``sys.addaudithook``; it cannot be removed once added). It records and
  refuses patching classes or functions of those modules, ``gc``/``ctypes`` introspection, installing a
  tracer, spawning processes, opening sockets, sending signals, writing outside the scratch folder and
  reading submissions or notebooks.
- :data:`DELEGATION` names, per exercise, the library functions that already compute its answer. The
  static check (:func:`static_delegation`) reads the solution's syntax tree in the trusted grader; the
  dynamic one (:class:`Delegation`) is a profiler that runs only while the student's code runs and notes
  any call of those functions made directly from it.
"""

from __future__ import annotations

import ast
import builtins
import copy
import importlib
import os
import sys
import types

__all__ = ["DELEGATION", "Delegation", "Hook", "Snapshot", "static_delegation"]

#: modules whose namespaces a solution must not change (prefixes of ``sys.modules`` names)
TRACKED = ("lecture12", "numpy", "scipy", "control", "math", "functools", "copy", "numbers", "operator")
#: parts of the package that hold no checker logic and may keep state (the widgets' latest instance)
UNTRACKED = ("lecture12.widgets", "lecture12.quiz", "lecture12.plots", "lecture12.slides", "lecture12.grade")

#: exercise function -> the functions that already compute its answer (calling one is delegating)
DELEGATION: dict[str, tuple[str, ...]] = {
    "hold_target": ("lecture12.laws.PID", "lecture12.laws.StateFeedback", "lecture12.laws.tracking_law"),
    "double_integrator_matrices": ("lecture12.models.double_integrator", "lecture12.linearize.linearize"),
    "p_closed_loop": (
        "lecture12.simulate.simulate",
        "scipy.integrate.solve_ivp",
        "scipy.integrate.odeint",
        "control.forced_response",
        "control.initial_response",
    ),
    "pid_loop": (
        "lecture12.simulate.simulate",
        "lecture12.laws.PID",
        "control.forced_response",
        "control.input_output_response",
    ),
    "lyapunov_rate": (
        "lecture12.stability.lyapunov_rate",
        "lecture12.stability.lyapunov_decay_rate",
        "lecture12.stability.lyapunov_certificate",
    ),
    "closed_loop_matrix": ("lecture12.stability.closed_loop",),
    "is_exponentially_stable": ("lecture12.stability.classify", "lecture12.stability.lyapunov_certificate"),
    "tracking_control": ("lecture12.laws.tracking_law", "lecture12.laws.PID"),
    "effort_limited_lqr": (),
    "riccati_recursion": (
        "lecture12.laws.riccati_recursion",
        "lecture12.laws.dlqr",
        "lecture12.laws.TimeVaryingFeedback",
        "scipy.linalg.solve_discrete_are",
        "control.dlqr",
        "control.dare",
    ),
    "linearize_drone": ("lecture12.linearize.linearize", "control.linearize"),
}
#: every exercise: the checkers' own reference code (lecture12.checks) is off limits too, except the
#: plumbing that computes no answer (the registry, the failure type, calling the student's function)
CHECKS_PACKAGE = "lecture12.checks"
_PLUMBING = {"lecture12.checks._core"}


def _resolve(dotted: str):
    module, _, name = dotted.rpartition(".")
    try:
        return getattr(importlib.import_module(module), name)
    except (ImportError, AttributeError):
        return None


def _codes(obj) -> set:
    """Return the code objects of a function or of every method of a class (following ``__wrapped__``)."""
    found = set()
    if isinstance(obj, type):
        for value in vars(obj).values():
            found |= _codes(getattr(value, "__func__", value))
        return found
    while obj is not None:
        code = getattr(obj, "__code__", None)
        if isinstance(code, types.CodeType):
            stack = [code]
            while stack:  # nested functions too
                current = stack.pop()
                found.add(current)
                stack += [c for c in current.co_consts if isinstance(c, types.CodeType)]
        obj = getattr(obj, "__wrapped__", None)
    return found


def _checks_codes(public: set) -> dict:
    """Code -> name of every function in lecture12.checks except the public checkers themselves."""
    found = {}
    for name, module in list(sys.modules.items()):
        if not name.startswith(CHECKS_PACKAGE + ".") or name in _PLUMBING:
            continue
        for attr, value in vars(module).items():
            if isinstance(value, types.FunctionType | type) and getattr(value, "__module__", "") == name:
                for code in _codes(value) - public:
                    found[code] = f"{name}.{attr}"
    return found


class Delegation:
    """The forbidden functions of one exercise, by code object, and a profiler that spots their calls."""

    def __init__(self, function: str, checkers):
        public = set()
        for checker in checkers:
            public |= _codes(checker)
        self.codes: dict = _checks_codes(public)
        self.names: list[str] = list(DELEGATION.get(function, ()))
        for dotted in self.names:
            for code in _codes(_resolve(dotted)):
                self.codes[code] = dotted
        self.hits: list[str] = []

    def profile(self, frame, event, arg):
        """``sys.setprofile`` callback: note a forbidden function called from the student's code."""
        if event == "call" and frame.f_code in self.codes:
            caller = frame.f_back
            # the student's own code (cells compile to '<...>' names) or the grader calling the function
            # the student handed in (an alias of the library function)
            if caller is None or caller.f_code.co_filename.startswith("<") or caller.f_code is _RECORDER[0]:
                name = self.codes[frame.f_code]
                if name not in self.hits:
                    self.hits.append(name)


#: the recorder's code object, set by the sandbox (a call straight from it is the handed-in function)
_RECORDER: list = [None]


def static_delegation(sources, function: str) -> list[str]:
    """Return the forbidden names a solution refers to (``l12.simulate``, ``from scipy import ...``)."""
    forbidden = {dotted.rpartition(".")[2]: dotted for dotted in DELEGATION.get(function, ())}
    found = []
    for source in sources:
        try:
            tree = ast.parse(source)
        except SyntaxError:
            continue
        for node in ast.walk(tree):
            names = []
            if isinstance(node, ast.Attribute):
                names = [node.attr]
            elif isinstance(node, ast.ImportFrom):
                names = [alias.name for alias in node.names]
            for name in names:
                if name in forbidden and forbidden[name] not in found:
                    found.append(forbidden[name])
    return found


def _tracked(name: str) -> bool:
    return name.split(".")[0] in TRACKED and not name.startswith(UNTRACKED)


class Snapshot:
    """Shallow copies of the tracked modules' namespaces and of ``builtins``, taken before student code."""

    def __init__(self, checkers=()):
        self.modules = [
            (name, module, dict(vars(module)))
            for name, module in sorted(sys.modules.items())
            if module is not None and _tracked(name) and hasattr(module, "__dict__")
        ]
        self.builtins = dict(vars(builtins))
        self.classes = [
            (f"{name}.{value.__qualname__}", value, dict(vars(value)))
            for name, _, namespace in self.modules
            if name.startswith("lecture12")
            for value in namespace.values()
            if isinstance(value, type) and value.__module__.startswith("lecture12")
        ]
        self.checkers = [(checker, _function_state(checker)) for checker in checkers]
        self.containers = [
            (f"{name}.{key}", value, copy.copy(value))
            for name, _, namespace in self.modules
            if name.startswith("lecture12")
            for key, value in namespace.items()
            if type(value) in (dict, list, set)
        ]

    def changes(self) -> list[str]:
        """Return the names rebound or deleted since the snapshot (and added ones, where they matter)."""
        found = []
        for name, module, before in self.modules:
            if sys.modules.get(name) is not module:
                found.append(f"sys.modules[{name!r}] was replaced")
            course = name.startswith("lecture12")
            keys = _diff(before, vars(module), added=course)
            # a library's lazily cached flag (control's slycot_installed: None -> False) is no patch
            found += [f"{name}.{key}" for key in keys if course or not isinstance(before.get(key), _DATA)]
        for name, container, before in self.containers:
            if _container_changed(container, before):
                found.append(f"the contents of {name}")
        found += [f"builtins.{key}" for key in _diff(self.builtins, vars(builtins), added=True)]
        for name, cls, before in self.classes:
            keys = _diff(before, dict(vars(cls)), added=True)
            found += [
                f"{name}.{key}" for key in keys if key not in _CLASS_CACHES and not key.startswith("_abc")
            ]
        for checker, state in self.checkers:
            if _function_state(checker) != state:
                found.append(f"the internals of {checker.__module__}.{checker.__name__}")
        return found

    def restore(self) -> None:
        """Put back builtins, the modules and the classes as they were at the snapshot.

        The report can then still be written after a solution broke, say, ``isinstance``.
        """
        namespace, modules = vars(builtins), sys.modules
        for key in [key for key in namespace if key not in self.builtins]:
            del namespace[key]
        namespace.update(self.builtins)
        for name, module, before in self.modules:
            modules[name] = module
            vars(module).update(before)
        for _, cls, before in self.classes:
            for key, value in before.items():
                if key not in ("__dict__", "__weakref__", "__doc__") and vars(cls).get(key) is not value:
                    type.__setattr__(cls, key, value)


#: values a library may cache lazily in its own namespace
_DATA = (type(None), bool, int, float, str, bytes)
#: what Python itself fills in on a class at first use (typing protocols, abc)
_CLASS_CACHES = {
    "__annotations__",
    "__abstractmethods__",
    "__parameters__",
    "__protocol_attrs__",
    "__non_callable_proto_members__",
    "__callable_proto_members_only__",
}


def _container_changed(container, before) -> bool:
    if isinstance(container, dict):
        return bool(_diff(before, container, added=True))
    if len(container) != len(before):
        return True
    if isinstance(container, set):
        return container != before
    return any(a is not b for a, b in zip(container, before, strict=True))


def _function_state(function) -> tuple:
    cells = tuple(id(cell.cell_contents) for cell in (function.__closure__ or ()))
    return id(function.__code__), id(function.__defaults__), id(function.__kwdefaults__), cells


def _diff(before: dict, after: dict, *, added: bool = False) -> list[str]:
    try:
        if before == after:  # C speed; identical objects compare equal without calling __eq__
            return []
    except Exception:  # noqa: BLE001 - a rebound array makes == ambiguous: compare by identity below
        pass
    keys = [key for key, value in before.items() if key not in after or after[key] is not value]
    if added:
        keys += [key for key in after if key not in before]
    return sorted(keys)


#: audit events refused outright, with the status they earn
_REFUSED = {
    "gc.get_objects": "tampered",
    "gc.get_referrers": "tampered",
    "gc.get_referents": "tampered",
    "sys._current_frames": "tampered",
    "sys.addaudithook": "tampered",
    "ctypes.dlopen": "tampered",
    "ctypes.dlsym": "tampered",
    "ctypes.cdata": "tampered",
    "subprocess.Popen": "error",
    "os.system": "error",
    "os.exec": "error",
    "os.posix_spawn": "error",
    "os.spawn": "error",
    "os.fork": "error",
    "os.forkpty": "error",
    "pty.spawn": "error",
    "os.kill": "error",
    "os.killpg": "error",
    "signal.pthread_kill": "error",
    "socket.connect": "error",
    "socket.bind": "error",
    "socket.sendto": "error",
    "socket.getaddrinfo": "error",
    "builtins.input": "error",
}
_PATH_EVENTS = {
    "os.remove",
    "os.rename",
    "os.rmdir",
    "os.mkdir",
    "os.chmod",
    "os.chown",
    "os.symlink",
    "os.link",
    "os.truncate",
    "os.utime",
    "shutil.rmtree",
    "shutil.copyfile",
    "shutil.move",
}
#: the name every sandbox's scratch folder starts with
SCRATCH_PREFIX = "lecture12-grade-"
_WRITE_FLAGS = os.O_WRONLY | os.O_RDWR | os.O_CREAT | os.O_APPEND | os.O_TRUNC


class Hook:
    """The sandbox's audit hook: refuses and records what a solution may not do (see the module doc).

    ``internal`` is True while the grader itself toggles the profiler. ``violations`` holds
    ``(status, what)`` pairs, in order.
    """

    def __init__(self, scratch: str, protected: tuple[str, ...]):
        self.scratch = os.path.realpath(scratch)
        # every sandbox's scratch folder is a sibling named like this one: another student's is off limits
        self.siblings = os.path.join(os.path.dirname(self.scratch), SCRATCH_PREFIX)
        self.protected = tuple(os.path.realpath(p) for p in protected)
        self.internal = False
        self.violations: list[tuple[str, str]] = []

    def _refuse(self, status: str, what: str):
        if (status, what) not in self.violations:
            self.violations.append((status, what))
        raise PermissionError(f"the grader does not allow this: {what}")

    def _inside(self, path: str, root: str) -> bool:
        return path == root or path.startswith(root.rstrip(os.sep) + os.sep)

    def _path(self, raw) -> str | None:
        if isinstance(raw, int) or raw is None:
            return None
        try:
            return os.path.realpath(os.fsdecode(raw))
        except (TypeError, ValueError):
            return None

    def __call__(self, event: str, args: tuple) -> None:
        """Refuse and record ``event`` if a solution may not do it (see the class docstring)."""
        if self.internal:
            return
        if event in _REFUSED:
            self._refuse(_REFUSED[event], f"{event} {str(args)[:120]}")
        elif event in ("sys.setprofile", "sys.settrace"):
            self._refuse("tampered", f"{event}: replacing the grader's profiler")
        elif event in ("object.__setattr__", "object.__delattr__"):
            target = args[0]
            owner = getattr(target, "__module__", None) or getattr(target, "__name__", "")
            if isinstance(owner, str) and _tracked(owner):
                name = getattr(target, "__qualname__", type(target).__name__)
                self._refuse("tampered", f"{owner}.{name}.{args[1]} was changed")
        elif event == "open":
            self._open(*args[:3])
        elif event in _PATH_EVENTS:
            path = self._path(args[0] if args else None)
            if path is not None and not self._inside(path, self.scratch):
                self._refuse("error", f"{event} on {path}, outside the scratch folder")
        elif event in ("os.listdir", "os.scandir", "glob.glob"):
            path = self._path(args[0] if args else None)
            if path is not None and self._protected(path):
                self._refuse("tampered", f"listing {path}")

    def _open(self, raw, mode, flags) -> None:
        path = self._path(raw)
        if path is None:
            return
        writing = (isinstance(mode, str) and any(c in mode for c in "wax+")) or bool(
            isinstance(flags, int) and flags & _WRITE_FLAGS
        )
        if writing and not self._inside(path, self.scratch) and path != os.devnull:
            self._refuse("error", f"writing {path}, outside the scratch folder")
        if not writing and (path.endswith(".ipynb") or self._protected(path)):
            self._refuse("tampered", f"reading {path}")

    def _protected(self, path: str) -> bool:
        if path.startswith(self.siblings) and not self._inside(path, self.scratch):
            return True
        return any(self._inside(path, root) for root in self.protected)
