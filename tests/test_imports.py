"""The package's imports point one way (the layers of ``tools/import_graph.py``) and never go round."""

from __future__ import annotations

import importlib.util
import shutil
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
_spec = importlib.util.spec_from_file_location("import_graph", ROOT / "tools" / "import_graph.py")
graph = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(graph)


def test_no_circle_no_upward_import_no_unlayered_module():
    assert graph.problems() == []


def test_the_layers_are_the_designed_ones():
    order = [name for layer in graph.LAYERS for name in layer]
    for upper, lower in [
        ("cli", "slides"),
        ("slides", "chapter"),
        ("editions", "chapter"),
        ("chapter", "widgets"),
        ("widgets", "plots"),
        ("plots", "simulate"),
        ("simulate", "laws"),
        ("laws", "models"),
        ("models", "_validate"),
    ]:
        assert graph.layer_of(upper) < graph.layer_of(lower), (upper, lower)
    assert len(order) == len(set(order))
    assert {"grade", "hub"} <= set(order)  # layered before they exist


@pytest.mark.slow
def test_developers_md_shows_the_real_imports():
    document = graph.DEVELOPERS.read_text(encoding="utf-8")
    assert graph.current(document) == graph.block(graph.diagram()), (
        "DEVELOPERS.md's import diagram is stale: run python tools/import_graph.py --write"
    )
    assert graph.main(["--check"]) == 0


@pytest.fixture
def package(tmp_path) -> Path:
    """A copy of the package's Python files, to break on purpose."""
    shutil.copytree(ROOT / "lecture12", tmp_path / "lecture12", ignore=shutil.ignore_patterns("__pycache__"))
    return tmp_path


def _append(package: Path, module: str, line: str) -> None:
    path = package / "lecture12" / module
    path.write_text(path.read_text(encoding="utf-8") + f"\n\ndef _broken():\n    {line}\n", encoding="utf-8")


def test_the_copy_is_clean_and_a_missing_layer_member_is_fine(package):
    (package / "lecture12" / "editions.py").unlink()  # like grade or hub before they land
    assert graph.problems(package) == []


@pytest.mark.parametrize(
    ("module", "line", "complaints"),
    [
        (
            "models.py",
            "from lecture12 import cli",
            ["lecture12.models imports lecture12.cli: cli is a layer above models", "import circle"],
        ),
        ("plots.py", "from lecture12.widgets import p_gain", ["plots imports lecture12.widgets.p_gain"]),
        (
            "chapter/_read.py",
            "from . import _model, _source\nfrom .. import slides",
            ["slides is a layer above"],
        ),
        (
            "simulate.py",
            "import matplotlib.pyplot as plt",
            ["imports matplotlib, which __init__ and the layers"],
        ),
        ("plots.py", "import ipywidgets", ["lecture12.plots imports ipywidgets, which plots"]),
        (
            "laws.py",
            "from .stability import classify",
            [],
        ),  # the same layer: allowed while it makes no circle
        ("stability.py", "from lecture12.laws import lqr", ["import circle between modules"]),
    ],
)
def test_a_bad_import_is_caught(package, module, line, complaints):
    _append(package, module, line)
    if module == "stability.py":
        _append(package, "laws.py", "from lecture12 import stability")
    found = "\n".join(graph.problems(package))
    for complaint in complaints:
        assert complaint in found, found
    if not complaints:
        assert found == ""


def test_a_module_of_no_layer_is_named(package):
    (package / "lecture12" / "gradebook.py").write_text("from lecture12 import chapter\n")
    assert graph.problems(package) == ["gradebook is in no layer: add it to LAYERS in tools/import_graph.py"]


@pytest.mark.slow
def test_a_stale_diagram_fails_the_check(tmp_path):
    stale = tmp_path / "DEVELOPERS.md"
    text = graph.DEVELOPERS.read_text()
    stale.write_text(text.replace("editions    -> chapter, checks", "editions    -> chapter"))
    assert stale.read_text() != text
    assert graph.main(["--check", "--developers", str(stale)]) == 1
    assert graph.main(["--write", "--developers", str(stale)]) == 0
    assert graph.main(["--check", "--developers", str(stale)]) == 0


HEAVY = ("numpy", "scipy", "control", "matplotlib")


def _loaded_after(statement: str) -> list[str]:
    import subprocess
    import sys

    probe = f"import sys\n{statement}\nprint(sorted(m for m in {HEAVY!r} if m in sys.modules))"
    done = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, check=True)
    return eval(done.stdout)  # a list of names, printed by the probe


def test_the_students_server_wire_loads_no_course_numerics():
    """Every student's server imports ``lecture12.wire``: it must not pull in the course's numerics.

    numpy, scipy, python-control and matplotlib are about 75 MiB more in each student's server, which broke
    the hub's memory budget once.
    """
    assert _loaded_after("import lecture12.wire") == []
    assert _loaded_after("import lecture12.hub.course") == []  # the module every student's server starts as


@pytest.mark.slow
def test_the_package_loads_a_public_name_only_when_it_is_used():
    assert _loaded_after("import lecture12") == []
    assert "numpy" in _loaded_after("from lecture12 import lqr")


def _imported(path: Path) -> set[str]:
    import ast

    found = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            found |= {alias.name for alias in node.names}
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            found.add(node.module)
            if "." not in node.module:  # from a package import a module
                found |= {f"{node.module}.{alias.name}" for alias in node.names}
    return found


def test_the_trusted_side_imports_only_the_protocol_and_the_codec_of_the_sandbox_package():
    allowed = {"l12sandbox", "l12sandbox.protocol", "l12sandbox.plain"}
    reached = {}
    for path in sorted((ROOT / "lecture12").rglob("*.py")):
        inside = {name for name in _imported(path) if name.split(".")[0] == "l12sandbox"}
        if inside - allowed:
            reached[str(path.relative_to(ROOT))] = sorted(inside - allowed)
    assert reached == {}
    users = {
        str(path.relative_to(ROOT))
        for path in (ROOT / "lecture12").rglob("*.py")
        if any(name.split(".")[0] == "l12sandbox" for name in _imported(path))
    }
    assert users and all(user.startswith("lecture12/grade/") for user in users), users


def test_the_sandbox_package_imports_only_the_standard_library_numpy_and_the_sandbox_edition():
    import sys

    allowed_roots = set(sys.stdlib_module_names) | {"numpy", "l12sandbox"}
    edition = {"lecture12", "lecture12._stepping", "lecture12._grading", "lecture12.checks"}
    edition |= {"lecture12.quiz", "lecture12.widgets", "control", "scipy.integrate", "scipy.linalg"}
    wrong = {}
    for path in sorted((ROOT / "l12sandbox").rglob("*.py")):
        names = {name for name in _imported(path) if name.split(".")[0] not in allowed_roots}
        if names - edition:
            wrong[path.name] = sorted(names - edition)
    assert wrong == {}
