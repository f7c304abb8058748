"""``lecture12 lab`` from a wheel: the student's work lives in their own folder and survives an upgrade.

As a student meets it: build the wheel, install it into a fresh venv, run ``lecture12 lab``, save an edit
through Jupyter's contents API (what Lab's Save does), stop it with SIGTERM, install a newer wheel, run it
again. The venv reuses this environment's packages (a ``.pth`` line) so that nothing is downloaded.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import signal
import subprocess
import sys
import sysconfig
import time
import urllib.request
from pathlib import Path

import nbformat
import pytest
from support import free_port

pytestmark = pytest.mark.slow  # JupyterLab servers over an installed wheel

FIRST, SECOND = "00_you_know_the_physics.ipynb", "01_state_space.ipynb"
JUNK = shutil.ignore_patterns(".git", ".venv", "build", "dist", "*.egg-info", "node_modules", "test-*")


def _run(command, **kwargs):
    """Run ``command``; by default without this run's PYTHONPATH, which could show pip another lecture12."""
    kwargs.setdefault("env", {k: v for k, v in os.environ.items() if k != "PYTHONPATH"})
    done = subprocess.run(command, capture_output=True, text=True, **kwargs)
    assert done.returncode == 0, f"{command}\n{done.stdout[-2000:]}\n{done.stderr[-4000:]}"
    return done


def _wheel(source: Path, out: Path) -> Path:
    _run(
        [sys.executable, "-m", "pip", "wheel", "--quiet", "--no-deps", "-w", str(out), str(source)],
        timeout=900,
    )
    (wheel,) = out.glob("lecture12-*.whl")
    return wheel


def _site(venv: Path) -> Path:
    code = "import sysconfig; print(sysconfig.get_path('purelib'))"
    return Path(_run([str(venv / "bin" / "python"), "-c", code]).stdout.strip())


def _dependencies(folder: Path) -> Path:
    """This environment's installed packages, linked one by one, without its own (editable) lecture12."""
    folder.mkdir()
    for entry in Path(sysconfig.get_path("purelib")).iterdir():
        if (
            not entry.name.lower().startswith(("lecture12", "__editable__", "l12sandbox"))
            and entry.suffix != ".pth"
        ):
            (folder / entry.name).symlink_to(entry)
    return folder


def _link_shared(shared: Path, target: Path) -> None:
    """Link JupyterLab's and the widgets' data files (outside site-packages) into the new venv, one by one."""
    for entry in shared.iterdir():
        inside = (
            [entry / name for name in ("schemas", "static", "themes")] if entry.name == "lab" else [entry]
        )
        for path in inside:
            link = target / path.relative_to(shared)
            link.parent.mkdir(parents=True, exist_ok=True)
            link.symlink_to(path)


def _newer_source(source: Path, target: Path) -> None:
    """A copy of ``source`` as version 0.1.1 whose first lesson cell of chapters 0 and 1 changed."""
    shutil.copytree(source, target, ignore=JUNK)  # without the first build's build/
    pyproject = target / "pyproject.toml"
    pyproject.write_text(pyproject.read_text().replace('version = "0.1.0"', 'version = "0.1.1"', 1))
    for name in (FIRST, SECOND):
        path = target / "notebooks" / name
        notebook = nbformat.read(path, as_version=4)
        notebook.cells[0].source = "EDITION TWO\n\n" + notebook.cells[0].source
        nbformat.write(notebook, path)


def _descendants(pid: int) -> set[int]:
    children: dict[int, list[int]] = {}
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        children.setdefault(int(fields[1]), []).append(int(stat.parent.name))
    found, todo = set(), [pid]
    while todo:
        for child in children.get(todo.pop(), []):
            found.add(child)
            todo.append(child)
    return found


def _alive(pid: int) -> bool:
    try:
        return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0] != "Z"
    except OSError:
        return False


class _Lab:
    """``lecture12 lab --no-browser`` of the venv, on a free port, until :meth:`stop`."""

    def __init__(self, venv: Path, env: dict, cwd: Path, log: Path):
        self.port, self.token, self.log = free_port(), env["JUPYTER_TOKEN"], log
        command = [str(venv / "bin" / "lecture12"), "lab", "--no-browser", "--port", str(self.port)]
        with open(log, "w") as out:
            self.process = subprocess.Popen(command, env=env, cwd=cwd, stdout=out, stderr=subprocess.STDOUT)
        deadline = time.monotonic() + 180
        while "Ctrl-C stops it" not in log.read_text():
            assert self.process.poll() is None and time.monotonic() < deadline, log.read_text()[-3000:]
            time.sleep(0.3)

    def api(self, path: str, method: str = "GET", body=None):
        data = None if body is None else json.dumps(body).encode()
        request = urllib.request.Request(
            f"http://127.0.0.1:{self.port}/{path}",
            data=data,
            method=method,
            headers={"Authorization": f"token {self.token}", "Content-Type": "application/json"},
        )
        with urllib.request.urlopen(request, timeout=30) as response:
            return json.loads(response.read() or b"null")

    def stop(self) -> set[int]:
        """SIGTERM ``lecture12 lab`` alone, as a service manager would; return what still runs of it."""
        tree = self.tree = _descendants(self.process.pid)
        self.process.send_signal(signal.SIGTERM)
        self.process.wait(60)
        deadline = time.monotonic() + 30
        while any(_alive(pid) for pid in tree) and time.monotonic() < deadline:
            time.sleep(0.2)
        return {pid for pid in tree if _alive(pid)}

    def kill(self) -> None:
        for pid in {*_descendants(self.process.pid), *getattr(self, "tree", ()), self.process.pid}:
            try:
                os.kill(pid, signal.SIGKILL)
            except OSError:
                pass


@pytest.mark.slow
def test_a_students_saved_edit_survives_an_upgrade_and_the_untouched_notebook_is_updated(
    tmp_path, course_wheel
):
    _newer_source(course_wheel.source, tmp_path / "source2")  # the shared wheel is the older one
    first, second = course_wheel.wheel, _wheel(tmp_path / "source2", tmp_path / "dist2")

    venv = tmp_path / "venv"
    _run([sys.executable, "-m", "venv", "--without-pip", str(venv)])
    (_site(venv) / "course-dependencies.pth").write_text(f"{_dependencies(tmp_path / 'deps')}\n")
    _link_shared(Path(sys.prefix) / "share" / "jupyter", venv / "share" / "jupyter")
    install = [sys.executable, "-m", "pip", "--python", str(venv / "bin" / "python"), "install", "--quiet"]
    _run([*install, "--no-deps", "--no-index", str(first)], timeout=600)

    home, elsewhere = tmp_path / "home", tmp_path / "elsewhere"
    home.mkdir()
    elsewhere.mkdir()
    env = {
        k: v
        for k, v in os.environ.items()
        if k not in ("PYTHONPATH", "VIRTUAL_ENV") and not k.startswith("JUPYTER")
    }
    env.update(
        HOME=str(home),
        JUPYTER_TOKEN="t" + os.urandom(16).hex(),
        JUPYTER_RUNTIME_DIR=str(tmp_path / "runtime"),
        JUPYTER_CONFIG_DIR=str(tmp_path / "config"),
        OPENBLAS_NUM_THREADS="1",
    )
    env.pop("MPLBACKEND", None)
    folder = home / "lecture12"  # the default --dir

    lab = _Lab(venv, env, elsewhere, tmp_path / "lab1.log")
    try:
        printed = lab.log.read_text().strip().splitlines()
        url = next(line.strip() for line in printed if "token=" in line)
        assert re.fullmatch(rf"http://127\.0\.0\.1:{lab.port}/lab/tree/{FIRST}\?token={lab.token}", url)
        assert printed[-1] == "(Ctrl-C stops it.)" and len(printed) <= 8, printed  # quiet: no server log
        notification = lab.api("lab/api/settings/@jupyterlab/apputils-extension:notification")
        assert notification["schema"]["properties"]["fetchNews"]["default"] == "false"  # no news pop-up

        saved = lab.api(f"api/contents/{FIRST}?content=1")
        assert saved["content"]["cells"][0]["source"].startswith("# ")
        saved["content"]["cells"][0]["source"] = "MY NOTES on chapter 0"
        lab.api(
            f"api/contents/{FIRST}",
            "PUT",
            {"type": "notebook", "format": "json", "content": saved["content"]},
        )
        kernel = lab.api("api/kernels", "POST", {"name": "python3"})
        assert lab.api("api/kernels")[0]["id"] == kernel["id"]
        deadline = time.monotonic() + 60
        while len(_descendants(lab.process.pid)) < 2:  # jupyter-lab and its kernel
            assert time.monotonic() < deadline, _descendants(lab.process.pid)
            time.sleep(0.3)
        assert lab.stop() == set()  # SIGTERM stopped Jupyter and the kernel with it
    finally:
        lab.kill()
    installed = Path(
        _run(
            [
                str(venv / "bin" / "python"),
                "-c",
                "import lecture12.chapter as c; print(c.student_edition_dir())",
            ],
            cwd=elsewhere,
            env=env,
        ).stdout.strip()
    )
    assert str(venv) in str(installed)
    assert "MY NOTES" not in (installed / FIRST).read_text()  # the edit went to the student's folder
    assert "MY NOTES" in (folder / FIRST).read_text()

    _run([*install, "--no-deps", "--no-index", "--upgrade", str(second)], timeout=600)
    assert "EDITION TWO" in (installed / SECOND).read_text()
    lab = _Lab(venv, env, elsewhere, tmp_path / "lab2.log")
    try:
        assert "updated" in lab.log.read_text() and "keep your version" in lab.log.read_text()
        mine = nbformat.read(folder / FIRST, as_version=4)  # still a notebook after the merge
        assert mine.cells[0].source == "MY NOTES on chapter 0"
        assert nbformat.read(folder / SECOND, as_version=4).cells[0].source.startswith("EDITION TWO")
        served = lab.api(f"api/contents/{FIRST}?content=1")["content"]["cells"][0]["source"]
        assert served == "MY NOTES on chapter 0"
        assert lab.stop() == set()
    finally:
        lab.kill()
