"""A regular install carries the course: build the wheel, install it into a fresh venv, use it from elsewhere.

The notebooks live at the top of the repository; the wheel ships them as package data (``setup.py``). This
is what the Docker image, Binder and a PyPI release rely on. The venv gets its dependencies from the package
index as any user's would (pip's cache makes that quick here).
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
NOTEBOOKS = sorted(p.name for p in (ROOT / "notebooks").glob("[0-9][0-9]_*.ipynb"))


def _run(command, **kwargs):
    done = subprocess.run(command, capture_output=True, text=True, **kwargs)
    assert done.returncode == 0, f"{command}\n{done.stdout[-2000:]}\n{done.stderr[-4000:]}"
    return done


def test_a_wheel_in_a_fresh_venv_writes_the_student_edition_and_a_deck(tmp_path):
    # from a clean copy: a stale build/ in the checkout could otherwise hide a missing file
    source = tmp_path / "source"
    junk = shutil.ignore_patterns(".git", ".venv", "build", "dist", "*.egg-info", "node_modules", "test-*")
    shutil.copytree(ROOT, source, ignore=junk)
    dist = tmp_path / "dist"
    _run([sys.executable, "-m", "pip", "wheel", "--quiet", "--no-deps", "-w", str(dist), str(source)])
    (wheel,) = (tmp_path / "dist").glob("lecture12-*.whl")
    with zipfile.ZipFile(wheel) as archive:
        shipped = sorted(Path(n).name for n in archive.namelist() if n.startswith("lecture12/notebooks/"))
        wire = "lecture12/wire.py" in archive.namelist()  # every student server's websocket class
    assert shipped == NOTEBOOKS
    assert wire

    venv = tmp_path / "venv"
    _run([sys.executable, "-m", "venv", str(venv)])
    _run([str(venv / "bin" / "python"), "-m", "pip", "install", "--quiet", str(wheel)], timeout=900)
    elsewhere = tmp_path / "elsewhere"  # no checkout in sight: nothing can come from ROOT
    elsewhere.mkdir()
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "VIRTUAL_ENV")}
    env.update(MPLBACKEND="Agg", OPENBLAS_NUM_THREADS="1")
    located = _run(
        [
            str(venv / "bin" / "python"),
            "-c",
            "import lecture12, lecture12.cli as c; print(lecture12.__file__, c.NOTEBOOKS)",
        ],
        cwd=elsewhere,
        env=env,
    ).stdout
    assert str(venv) in located and str(ROOT) not in located

    lecture12 = str(venv / "bin" / "lecture12")
    done = _run([lecture12, "student", "OUT"], cwd=elsewhere, env=env)
    assert f"wrote {len(NOTEBOOKS)} student notebooks" in done.stdout
    assert sorted(p.name for p in (elsewhere / "OUT").glob("*.ipynb")) == NOTEBOOKS
    _run([lecture12, "slides", "DECKS", "--chapters", "0"], cwd=elsewhere, env=env, timeout=600)
    decks = list((elsewhere / "DECKS").rglob("00_*.html"))
    assert decks and (elsewhere / "DECKS" / "index.html").exists()
