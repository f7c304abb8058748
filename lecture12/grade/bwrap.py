"""The bubblewrap command line of a grading sandbox: its namespaces, mounts, environment and start.

See :mod:`lecture12.grade.sandbox` for what the sandbox is for. Everything here is the one description of
what a student's code sees: the system's ``/usr`` and Python read-only, the sandbox edition at
:data:`INSIDE` (and over the package's own folders), fresh tmpfs ``/tmp`` and ``/dev/shm``, a read-only
``/dev``, a cleared environment, cwd ``/``, and the seccomp filter of :mod:`lecture12.grade.seccomp`.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

from lecture12.grade import seccomp

__all__ = ["BOOT", "BWRAP", "INSIDE", "NOBODY", "available", "command", "environment"]

NOBODY = 65534
#: where the sandbox finds its own code and the sandbox edition
INSIDE = "/opt/l12sandbox"
#: how the worker starts: no '' (the working folder) on its path, its own folder first
BOOT = (
    "import sys; sys.path[:] = [{inside!r}] + [p for p in sys.path if p not in ('', '.')]; "
    "from l12sandbox.worker import main; main()"
)
BWRAP = "/usr/bin/bwrap"
HOW_TO_FIX = (
    "install bubblewrap (as root: apt-get install bubblewrap) and, when not root, allow unprivileged user "
    "namespaces (sysctl kernel.unprivileged_userns_clone=1 or kernel.apparmor_restrict_unprivileged_userns=0)"
)


def available() -> str:
    """Return why sandboxes cannot run here ('' when they can)."""
    if not Path(BWRAP).is_file():
        return f"{BWRAP} is missing"
    if seccomp.available():
        return seccomp.available()
    result = subprocess.run(
        [BWRAP, *_namespaces(), "--ro-bind", "/", "/", "--proc", "/proc", "--dev", "/dev", "true"],
        capture_output=True,
        text=True,
        check=False,
    )
    if result.returncode != 0:
        return f"bwrap cannot create namespaces here: {result.stderr.strip()[:300]}"
    return ""


def _namespaces(zygote: bool = False) -> list[str]:
    """Return bwrap's namespace options; a zygote keeps what it needs to make students' boxes, no more."""
    flags = ["--unshare-pid", "--unshare-net", "--unshare-ipc", "--unshare-uts", "--unshare-cgroup-try"]
    # namespaces and mounts; the bounding set; ending a box whose worker runs as the slot's uid (as root)
    making = ["CAP_SYS_ADMIN", "CAP_SETPCAP", "CAP_KILL"] if zygote else []
    if os.geteuid() == 0:  # run by root bwrap would keep every capability; each student drops to its uid
        making = ["CAP_SETUID", "CAP_SETGID", *making]
        flags += ["--cap-drop", "ALL"]
    else:
        flags.append("--unshare-user")
    return flags + [item for cap in making for item in ("--cap-add", cap)]  # one capability per option


def _mounts(edition: Path, tmpfs: int) -> list[str]:
    """Return the sandbox's mounts: system and Python read-only, the edition, a tmpfs; nothing else."""
    import lecture12

    # The tmpfs first: a checkout (and so its venv) may itself live under /tmp, and a bind made before
    # the tmpfs would be hidden by it; binds under /tmp then land inside the tmpfs.
    made = {"/", "/tmp"}
    args: list[str] = ["--perms", "01777", "--size", str(tmpfs), "--tmpfs", "/tmp"]
    made.add("/opt")
    bound: list[str] = []  # the trees bound from the host (the folders made for them are empty)

    def parents(path: str) -> None:
        parts = Path(path).parts
        for i in range(2, len(parts)):
            folder = str(Path(*parts[:i]))
            if folder not in made:
                made.add(folder)
                args.extend(["--perms", "0755", "--dir", folder])

    def bind(source: str, target: str | None = None) -> None:
        target = target or source
        parents(target)
        args.extend(["--ro-bind", source, target])
        made.add(target)
        bound.append(target)

    bind("/usr")
    for name in ("bin", "lib", "lib64", "sbin"):
        path = Path("/") / name
        if path.is_symlink():
            args.extend(["--symlink", os.readlink(path), str(path)])
        elif path.is_dir():
            bind(str(path))
    for name in ("/etc/ld.so.cache", "/etc/localtime"):
        if Path(name).exists():
            bind(name)
    prefixes = {str(Path(p).resolve()) for p in (sys.base_prefix, sys.prefix)}
    args += ["--perms", "0755", "--dir", "/opt"]
    for prefix in sorted(prefixes):
        if not prefix.startswith("/usr"):
            bind(prefix)
    # The edition goes over every copy of the real package that lies in a tree the sandbox sees (one
    # installed in the venv): a student could read or import it. A copy elsewhere (a checkout on
    # PYTHONPATH) is not mounted at all, and binding over it would only make its path, the instructor's
    # clone, appear inside.
    copies = [Path(lecture12.__file__).resolve().parent]
    copies += [(Path(entry or os.getcwd()) / "lecture12").resolve() for entry in sys.path]
    for copy in copies:
        inside = any(copy.is_relative_to(tree) for tree in bound)
        if inside and (copy / "__init__.py").is_file() and str(copy) not in made:
            bind(str(edition / "lecture12"), str(copy))
    bind(str(edition / "l12sandbox"), f"{INSIDE}/l12sandbox")
    bind(str(edition / "lecture12"), f"{INSIDE}/lecture12")
    if (edition / "matplotlib").is_dir():
        bind(str(edition / "matplotlib"), f"{INSIDE}/matplotlib")
    args += ["--proc", "/proc", "--dev", "/dev"]
    args += ["--perms", "01777", "--size", str(tmpfs), "--tmpfs", "/dev/shm", "--remount-ro", "/dev"]
    return args


def _under_tmp(mounts: list[str]) -> list[str]:
    """Return the read-only binds under /tmp (outermost only), which each student's fresh /tmp binds again."""
    targets = [mounts[i + 2] for i, arg in enumerate(mounts) if arg == "--ro-bind"]
    under = [target for target in targets if target.startswith("/tmp/")]
    return [path for path in under if not any(path.startswith(other + "/") for other in under)]


def environment(control_fd: int, uid: int = NOBODY, isolated: bool = True) -> dict[str, str]:
    """Return the worker's whole environment (bwrap clears everything else)."""
    return {
        "L12_ISOLATED": "1" if isolated else "0",
        "PATH": "/usr/bin:/bin",
        "HOME": "/tmp",
        "PYTHONHASHSEED": "0",
        "MPLBACKEND": "Agg",
        "MPLCONFIGDIR": "/tmp/.matplotlib",
        "L12_FONT_CACHE": f"{INSIDE}/matplotlib",
        "OPENBLAS_NUM_THREADS": "1",
        "OMP_NUM_THREADS": "1",
        "MKL_NUM_THREADS": "1",
        "L12_UID": str(uid),
        "L12_CONTROL_FD": str(control_fd),
    }


def command(
    edition: Path,
    tmpfs: int,
    control_fd: int,
    seccomp_fd: int,
    uid: int = NOBODY,
    student_seccomp_fd: int = -1,
) -> list[str]:
    """Return the bwrap command line of a slot's sandbox running the worker as its zygote.

    The sandbox's own filter is ``seccomp_fd`` (:func:`seccomp.filter_fd` with ``zygote=True``); each
    student's box installs the full one, read once from ``student_seccomp_fd``, and runs as ``uid`` when root.
    """
    env = environment(control_fd, uid)
    mounts = _mounts(edition, tmpfs)
    env["L12_SECCOMP_FD"], env["L12_TMPFS"] = str(student_seccomp_fd), str(tmpfs)
    env["L12_TMP_BINDS"] = ":".join(_under_tmp(mounts))
    setenv = [item for key, value in env.items() for item in ("--setenv", key, value)]
    python = str(Path(sys.prefix) / "bin" / "python")
    return [
        BWRAP,
        *_namespaces(zygote=True),
        "--die-with-parent",
        "--new-session",
        "--clearenv",
        *setenv,
        *mounts,
        "--seccomp",
        str(seccomp_fd),
        "--chdir",
        "/",
        python,
        "-s",
        "-B",
        "-c",
        BOOT.format(inside=INSIDE),
    ]
