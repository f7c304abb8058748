"""``lecture12 lab``: the student's own copy of the course, opened in JupyterLab.

A wheel installs the student edition inside ``site-packages``, where every file is in the wheel's RECORD:
an upgrade, a reinstall or an uninstall deletes it, and with it whatever a student saved there. So
``lecture12 lab`` never opens the installed edition itself. It keeps a folder of the student's
(``~/lecture12`` by default) made and updated exactly as each student's home on the hub
(:mod:`lecture12.hub.course`): the installed edition is committed to a course repository kept inside the
folder (``.git/lecture12-edition.git``), and nbgitpuller pulls it. The first run clones; a run after an
upgrade merges, so a notebook the student changed keeps the student's version and one they did not touch
is updated.

Jupyter runs quietly (warnings only) with a token of ours, and the command prints the one URL to open,
chapter 0, once the server answers. SIGTERM and SIGHUP are passed on to Jupyter, which stops its kernels
before it exits; Ctrl-C goes to Jupyter as in a terminal.
"""

from __future__ import annotations

import json
import os
import secrets
import shutil
import signal
import subprocess
import sys
import tempfile
import time
import urllib.request
from collections.abc import Callable
from pathlib import Path
from urllib.parse import quote

from lecture12.environment import NO_DELAY_SERVER_OPTION, kernel_environment
from lecture12.hub import course

__all__ = ["DEFAULT_FOLDER", "EDITION_REPO", "LabError", "copy_notebooks", "jupyter_command", "run", "sync"]

#: the student's folder when ``--dir`` is not given (the same name as on the hub)
DEFAULT_FOLDER = Path("~") / course.COURSE_FOLDER
#: the course repository the folder is pulled from, inside the folder's own git directory
EDITION_REPO = Path(".git") / "lecture12-edition.git"
#: how long ``lecture12 lab`` waits for Jupyter to answer before it says so
STARTUP_TIMEOUT = 120.0


class LabError(RuntimeError):
    """``lecture12 lab`` cannot make or open the student's folder; the message says why and what to do."""


def _version() -> str:
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("lecture12")
    except PackageNotFoundError:
        return "unknown"


def copy_notebooks(edition: Path) -> Callable[[Path], None]:
    """Return the writer of :func:`sync` for an edition already written (the one a wheel installs)."""

    def write(work: Path) -> None:
        for notebook in sorted(edition.glob("*.ipynb")):
            shutil.copyfile(notebook, work / notebook.name)

    return write


def sync(write: Callable[[Path], object], folder: Path) -> str:
    """Make or update the student's ``folder`` from the edition ``write`` writes; return what happened.

    Parameters
    ----------
    write : callable
        Writes the student edition's notebooks into the folder it is given: :func:`copy_notebooks` of the
        installed edition, or :func:`lecture12.editions.write_student_edition` of a checkout's notebooks.
    folder : Path
        The student's folder. Made if missing; otherwise it must be one that ``lecture12 lab`` made.

    Returns
    -------
    str
        One line for the student: made, updated or already up to date.

    Raises
    ------
    LabError
        git is missing, the folder exists but is not a copy of the course, or the first copy failed.
    """
    folder = Path(folder).expanduser().absolute()
    repo = folder / EDITION_REPO
    if shutil.which("git") is None:
        raise LabError("needs git to keep your copy of the course (install git, e.g. apt-get install git)")
    if folder.exists() and not repo.exists():
        if not folder.is_dir() or any(folder.iterdir()):
            raise LabError(
                f"--dir: {str(folder)!r} exists and is not a copy of the course that lecture12 lab made; "
                "choose another folder with --dir, or move it away"
            )
        folder.rmdir()
    message = f"lecture12 {_version()} student edition"
    if not folder.exists():
        folder.parent.mkdir(parents=True, exist_ok=True)
        staging = Path(tempfile.mkdtemp(prefix=".lecture12-edition-", dir=folder.parent))
        try:
            course.commit_edition(write, staging / "repo.git", message=message)
            _drain(course.pull(staging / "repo.git", folder))
            (staging / "repo.git").rename(repo)
        except (OSError, subprocess.CalledProcessError) as error:
            raise LabError(f"could not copy the course into {str(folder)!r}: {error}") from None
        finally:
            shutil.rmtree(staging, ignore_errors=True)
        subprocess.run(["git", "remote", "set-url", "origin", f"file://{repo}"], cwd=folder, check=True)
        return f"copied the course into {folder}"
    try:
        commit = course.commit_edition(write, repo, message=message)
        _drain(course.pull(repo, folder))
    except (OSError, subprocess.CalledProcessError) as error:  # keep what the student has, and say so
        return f"could not update {folder} to {message} ({error}); opening it as it is"
    if commit is None:
        return f"your copy of the course: {folder}"
    return f"updated {folder} to {message} (the notebooks you changed keep your version)"


def _drain(lines) -> None:
    for _ in lines:  # nbgitpuller's git output: the student needs none of it
        pass


def jupyter_command(folder: Path, *, no_browser: bool, ip: str, port: int | None) -> list[str]:
    """Return the ``jupyter lab`` command line of ``lecture12 lab`` for ``folder``, chapter 0 first."""
    command = [
        sys.executable,
        "-m",
        "jupyterlab",  # this interpreter's JupyterLab, whatever is on PATH
        f"--ServerApp.root_dir={folder}",
        NO_DELAY_SERVER_OPTION,
        "--ServerApp.log_level=WARN",  # the student needs the URL, not the server's start-up log
        "--LabApp.log_level=WARN",
    ]
    if no_browser:
        command += ["--no-browser", f"--ip={ip}"]
    if port:
        command.append(f"--port={port}")
    if hasattr(os, "geteuid") and os.geteuid() == 0:
        command.append("--allow-root")  # containers and CI boxes run as root; Jupyter refuses otherwise
    first_chapter = sorted(Path(folder).glob("00_*.ipynb"))
    if first_chapter:  # open the course on chapter 0; the file browser lists the rest
        command.append(str(first_chapter[0].resolve()))
    return command


def _server_url(process: subprocess.Popen, token: str, runtime_dir: Path) -> str | None:
    """Wait until the server of ``process`` answers; return its base URL, or None if it exited."""
    info = runtime_dir / f"jpserver-{process.pid}.json"
    deadline = time.monotonic() + STARTUP_TIMEOUT
    while time.monotonic() < deadline and process.poll() is None:
        try:
            url = json.loads(info.read_text())["url"]
            request = urllib.request.Request(f"{url}api/status", headers={"Authorization": f"token {token}"})
            with urllib.request.urlopen(request, timeout=5):
                return url
        except (OSError, ValueError, KeyError):
            time.sleep(0.2)
    return None


def run(command: list[str], *, chapter: str | None, log=print) -> int:
    """Run ``command`` (from :func:`jupyter_command`) until Jupyter exits; print its URL once it answers.

    Parameters
    ----------
    command : list of str
        The ``jupyter lab`` command line.
    chapter : str or None
        The notebook the printed URL opens (a name in the server's root), or None for the file browser.
    log : callable
        Where the URL line goes.

    Returns
    -------
    int
        Jupyter's exit code.
    """
    from jupyter_core.paths import jupyter_runtime_dir

    env = kernel_environment()
    token = env.setdefault("JUPYTER_TOKEN", secrets.token_urlsafe(24))  # in the environment, not in `ps`
    process = subprocess.Popen(command, env=env)
    # Ctrl-C reaches Jupyter from the terminal (it asks before it stops); we wait for it
    previous = {signal.SIGINT: signal.signal(signal.SIGINT, signal.SIG_IGN)}
    for stop in (signal.SIGTERM, signal.SIGHUP):
        previous[stop] = signal.signal(stop, lambda signum, _frame: process.send_signal(signum))
    try:
        url = _server_url(process, token, Path(jupyter_runtime_dir()))
        if url is not None:
            page = f"{url}lab/tree/{quote(chapter)}" if chapter else f"{url}lab"
            log(f"\nThe course is running. Open it at:\n\n    {page}?token={token}\n\n(Ctrl-C stops it.)")
        return process.wait()
    finally:
        if process.poll() is None:
            process.terminate()
            process.wait()
        for number, handler in previous.items():
            signal.signal(number, handler)
