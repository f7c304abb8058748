"""Handing out the course: the student edition in a git repository, pulled into each home by nbgitpuller.

The hub keeps a bare repository (``course.git``, readable by every student) whose ``main`` branch holds the
student edition (:func:`lecture12.editions.write_student_edition`). :func:`publish` writes the edition of
the current notebooks into it and commits only when something changed.

Each student's server starts through :func:`main` (``python -m lecture12.hub.course``), run as the
student: it calls nbgitpuller's ``GitPuller`` on ``~/lecture12`` and then becomes ``jupyterhub-singleuser``
with the kernel websocket of :mod:`lecture12.wire` (here and in the Kubernetes image alike).
On the first start that clones the edition; on a later start nbgitpuller merges the new commits with
``-Xours``, so a notebook the student changed keeps the student's version, a file they deleted comes back,
and files the instructor added or changed but the student did not touch are updated. This is nbgitpuller's
documented merge behaviour; it is what "update without overwriting the student's work" means here.
"""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
from collections.abc import Callable, Iterator
from pathlib import Path

from lecture12.environment import NO_DELAY_SERVER_OPTION

__all__ = ["BRANCH", "COURSE_FOLDER", "commit_edition", "main", "publish", "pull"]

BRANCH = "main"
#: the folder in each student's home that holds their copy
COURSE_FOLDER = "lecture12"
_AUTHOR = ["-c", "user.name=lecture12 hub", "-c", "user.email=lecture12-hub@localhost"]


def _git(*args: str, cwd: Path | None = None) -> str:
    done = subprocess.run(["git", *_AUTHOR, *args], cwd=cwd, check=True, capture_output=True, text=True)
    return done.stdout.strip()


def commit_edition(write: Callable[[Path], object], repo: Path, *, message: str) -> str | None:
    """Commit the notebooks ``write(folder)`` puts in ``folder`` to ``repo``'s ``main`` (made if missing).

    The one place an edition enters a course repository: the hub's :func:`publish` and the student's own
    copy of ``lecture12 lab`` (:mod:`lecture12.lab`) both go through it, and both copies are then
    updated by :func:`pull`, the same merge.

    Parameters
    ----------
    write : callable
        Writes the edition's notebooks into the folder it is given (the old ``*.ipynb`` are removed first,
        so a notebook the edition dropped is dropped from the branch).
    repo : Path
        The bare git repository.
    message : str
        The commit message.

    Returns
    -------
    str or None
        The new commit's hash, or None when the edition did not change.
    """
    repo = Path(repo)
    if not (repo / "HEAD").exists():
        repo.parent.mkdir(parents=True, exist_ok=True)
        _git("init", "--quiet", "--bare", f"--initial-branch={BRANCH}", str(repo))
    with tempfile.TemporaryDirectory(prefix="lecture12-publish-") as tmp:
        work = Path(tmp) / "work"
        _git("clone", "--quiet", str(repo), str(work))
        _git("checkout", "--quiet", "-B", BRANCH, cwd=work)
        for old in work.glob("*.ipynb"):
            old.unlink()
        write(work)
        _git("add", "--all", ".", cwd=work)
        if not _git("status", "--porcelain", cwd=work):
            return None
        _git("commit", "--quiet", "-m", message, cwd=work)
        _git("push", "--quiet", "origin", f"HEAD:{BRANCH}", cwd=work)
        return _git("rev-parse", "HEAD", cwd=work)


def pull(repo: Path, target: Path) -> Iterator[str]:
    """Bring ``target`` up to date with ``repo``'s ``main`` through nbgitpuller; yield git's output lines.

    The first pull clones; a later one merges with ``-Xours`` (see the module's docstring): a notebook the
    student changed keeps the student's version, one they did not touch is updated.
    """
    from nbgitpuller.pull import GitPuller

    yield from GitPuller(f"file://{repo}", str(target), branch=BRANCH, depth=0).pull()


def publish(notebook_dir: Path, repo: Path, *, message: str = "Student edition") -> str | None:
    """Commit the student edition of ``notebook_dir`` to the bare repository ``repo`` (made if missing).

    Parameters
    ----------
    notebook_dir : Path
        The course notebooks (with solutions).
    repo : Path
        The bare git repository the students pull from.
    message : str
        The commit message.

    Returns
    -------
    str or None
        The new commit's hash, or None when the edition did not change.
    """
    from lecture12 import editions

    repo = Path(repo)
    commit = commit_edition(
        lambda work: editions.write_student_edition(Path(notebook_dir), work), repo, message=message
    )
    # students pull as themselves: the repository must be readable (and its folders enterable) by all, and
    # marked safe in a system config of its own (git ignores safe.directory given on the command line)
    subprocess.run(["chmod", "-R", "a+rX", str(repo)], check=True)
    gitconfig = repo.parent / "gitconfig"
    gitconfig.write_text(f"[include]\n\tpath = /etc/gitconfig\n[safe]\n\tdirectory = {repo}\n")
    gitconfig.chmod(0o644)
    return commit


def main(argv: list[str] | None = None) -> None:
    """Pull the course into ``~/lecture12`` with nbgitpuller, then exec ``jupyterhub-singleuser argv...``.

    The repository comes from ``$LECTURE12_COURSE_REPO``. A failed pull is reported in the server's log and
    the server starts anyway: the student keeps what they have.
    """
    argv = sys.argv[1:] if argv is None else argv
    repo = os.environ.get("LECTURE12_COURSE_REPO")
    if repo:
        target = Path.home() / COURSE_FOLDER
        try:
            for line in pull(Path(repo), target):
                print(f"nbgitpuller: {line}", file=sys.stderr)
        except Exception as error:  # noqa: BLE001 - never keep a student out of their server over a pull
            print(f"lecture12: could not update {target} from {repo}: {error}", file=sys.stderr)
    sys.stderr.flush()
    option = NO_DELAY_SERVER_OPTION.split("=", 1)[0]
    if not any(arg.startswith(option) for arg in argv):
        argv = [NO_DELAY_SERVER_OPTION, *argv]  # Nagle off, see lecture12.wire
    os.execv(sys.executable, [sys.executable, "-m", "jupyterhub.singleuser", *argv])


if __name__ == "__main__":
    main()
