"""Build hook: ship the top-level ``notebooks/`` inside the wheel as ``lecture12/notebooks/`` (package data).

The notebooks stay at the top of the repository (where the course and its tests look for them); a regular,
non-editable install (``pip install .``, a wheel, the Docker image, Binder) finds them in the package.
Everything else about the build is in ``pyproject.toml``.
"""

from pathlib import Path

from setuptools import setup
from setuptools.command.build_py import build_py

NOTEBOOKS = Path(__file__).resolve().parent / "notebooks"


class BuildPyWithNotebooks(build_py):
    """``build_py`` that also copies ``notebooks/*.ipynb`` into the built package."""

    def run(self):
        super().run()
        if self.editable_mode:  # an editable install reads the checkout's notebooks/ directly
            return
        target = Path(self.build_lib) / "lecture12" / "notebooks"
        self.mkpath(str(target))
        for notebook in sorted(NOTEBOOKS.glob("*.ipynb")):
            self.copy_file(str(notebook), str(target / notebook.name))


setup(cmdclass={"build_py": BuildPyWithNotebooks})
