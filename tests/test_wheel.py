"""A regular install carries the course: build the wheel, install it into a fresh venv, use it from elsewhere.

The instructor notebooks live at the top of the repository; the wheel ships only their student edition, made
at build time (``setup.py``), and no solution. This is what the Docker image, Binder, the hub's venv and a
PyPI release rely on. The instructor commands take the notebooks from a checkout or ``--notebooks DIR``.
The venv gets its dependencies from the package index as any user's would (pip's cache makes that quick).
"""

from __future__ import annotations

import os
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

pytestmark = pytest.mark.slow  # builds and installs the wheel

ROOT = Path(__file__).resolve().parents[1]
NOTEBOOKS = sorted(p.name for p in (ROOT / "notebooks").glob("[0-9][0-9]_*.ipynb"))


def _run(command, **kwargs):
    done = subprocess.run(command, capture_output=True, text=True, **kwargs)
    assert done.returncode == 0, f"{command}\n{done.stdout[-2000:]}\n{done.stderr[-4000:]}"
    return done


def test_a_wheel_ships_the_student_edition_and_its_instructor_commands_ask_for_the_notebooks(
    tmp_path, course_wheel
):
    wheel = course_wheel.wheel  # built from a clean copy of the checkout
    with zipfile.ZipFile(wheel) as archive:
        names = archive.namelist()
        shipped = sorted(Path(n).name for n in names if n.startswith("lecture12/student_edition/"))
        wire = "lecture12/wire.py" in names  # every student server's websocket class
        notebooks = [n for n in names if n.endswith(".ipynb")]
        with_solutions = [n for n in notebooks if b"BEGIN SOLUTION" in archive.read(n)]
    assert shipped == NOTEBOOKS
    assert wire
    assert with_solutions == []  # no instructor notebook, no solution region in any notebook of the wheel
    assert [Path(n).name for n in notebooks] == shipped

    venv = tmp_path / "venv"
    _run([sys.executable, "-m", "venv", "--without-pip", str(venv)])  # this pip installs into it
    _run(
        [
            sys.executable,
            "-m",
            "pip",
            "--python",
            str(venv / "bin" / "python"),
            "install",
            "--quiet",
            str(wheel),
        ],
        timeout=900,
    )
    elsewhere = tmp_path / "elsewhere"  # no checkout in sight: nothing can come from ROOT
    elsewhere.mkdir()
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "VIRTUAL_ENV")}
    env.update(MPLBACKEND="Agg", OPENBLAS_NUM_THREADS="1")
    located = _run(
        [
            str(venv / "bin" / "python"),
            "-c",
            "import lecture12, lecture12.cli as c; print(lecture12.__file__, c.LAB_NOTEBOOKS)",
        ],
        cwd=elsewhere,
        env=env,
    ).stdout
    assert str(venv) in located and str(ROOT) not in located and "student_edition" in located

    lecture12 = str(venv / "bin" / "lecture12")
    for command in (["student", "OUT"], ["slides", "DECKS"], ["grade", "SUBS", "--out", "G"]):
        refused = subprocess.run(
            [lecture12, *command], cwd=elsewhere, env=env, capture_output=True, text=True
        )
        assert refused.returncode != 0 and "Traceback" not in refused.stderr, refused.stderr
        assert f"lecture12 {command[0]}: needs the instructor notebooks" in refused.stderr
        assert "--notebooks DIR" in refused.stderr
    instructor = ["--notebooks", str(ROOT / "notebooks")]
    done = _run([lecture12, *instructor, "student", "OUT"], cwd=elsewhere, env=env)
    assert f"wrote {len(NOTEBOOKS)} student notebooks" in done.stdout
    assert sorted(p.name for p in (elsewhere / "OUT").glob("*.ipynb")) == NOTEBOOKS
    packaged = Path(located.split()[-1])  # what `lecture12 lab` opens: the same edition, byte for byte
    for name in NOTEBOOKS:
        assert (packaged / name).read_bytes() == (elsewhere / "OUT" / name).read_bytes(), name
    _run([lecture12, *instructor, "slides", "DECKS", "--chapters", "0"], cwd=elsewhere, env=env, timeout=600)
    decks = list((elsewhere / "DECKS").rglob("00_*.html"))
    assert decks and (elsewhere / "DECKS" / "index.html").exists()
