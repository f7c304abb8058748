"""Build hook: ship the *student edition* of ``notebooks/`` in the wheel, as ``lecture12/student_edition/``.

The instructor notebooks (with their ``### BEGIN SOLUTION`` regions) stay at the top of the repository and
are never copied into the package: whatever a student's environment installs (``pip install .``, a wheel,
the hub's venv, the Docker image, Binder) carries only the edition that ``lecture12 student`` writes, made
here at build time by :mod:`lecture12.editions` from this source tree (its imports are in
``build-system.requires``), so that ``lecture12 lab`` opens it with no checkout in sight.
With ``LECTURE12_QUIZ_KEY=service`` in the environment (``make hub-env``: the hub's students) the quiz
bank goes in without its key (no answers, no per-choice feedback); the hub's quiz service checks answers.
Everything else about the build is in ``pyproject.toml``.
"""

import json
import os
import subprocess
import sys
from pathlib import Path

from setuptools import setup
from setuptools.command.build_py import build_py

ROOT = Path(__file__).resolve().parent
NOTEBOOKS = ROOT / "notebooks"
WRITE_EDITION = "import sys; from lecture12.editions import write_student_edition as w; w(*sys.argv[1:])"


class BuildPyWithStudentEdition(build_py):
    """``build_py`` that also writes the student edition of ``notebooks/`` into the built package."""

    def run(self):
        super().run()
        if self.editable_mode:  # an editable install is a checkout: it reads notebooks/ directly
            return
        target = Path(self.build_lib) / "lecture12" / "student_edition"
        if target.exists():
            self.spawn(["rm", "-rf", str(target)])
        # pip's isolated build environment reaches its requirements through PYTHONPATH: keep it, source first
        path = os.pathsep.join(p for p in (str(ROOT), os.environ.get("PYTHONPATH", "")) if p)
        env = {**os.environ, "PYTHONPATH": path, "MPLBACKEND": "Agg", "OPENBLAS_NUM_THREADS": "1"}
        done = subprocess.run(
            [sys.executable, "-c", WRITE_EDITION, str(NOTEBOOKS), str(target)],
            cwd=ROOT,
            env=env,
            capture_output=True,
            text=True,
        )
        if done.returncode:
            raise SystemExit(f"lecture12: could not write the student edition:\n{done.stderr[-3000:]}")
        key = os.environ.get("LECTURE12_QUIZ_KEY", "ship")
        if key not in ("ship", "service"):
            raise SystemExit(f"LECTURE12_QUIZ_KEY: expected 'ship' or 'service', got {key!r}")
        if key == "service":
            sys.path.insert(0, str(ROOT))
            from lecture12._quizbank import strip_key

            for path in sorted((Path(self.build_lib) / "lecture12" / "quizzes").glob("chapter_*.json")):
                path.write_text(json.dumps(strip_key(json.loads(path.read_text())), indent=1) + "\n")


setup(cmdclass={"build_py": BuildPyWithStudentEdition})
