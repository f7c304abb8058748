import os

os.environ.setdefault("MPLBACKEND", "Agg")
# as `lecture12 lab` does: tiny matrices want one BLAS thread (kernels started by tests inherit it)
for _name in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_name, "1")

import matplotlib  # noqa: E402
import pytest  # noqa: E402

matplotlib.use("Agg")


@pytest.fixture(autouse=True)
def _close_figures():
    yield
    import matplotlib.pyplot as plt

    plt.close("all")


@pytest.fixture(scope="session")
def as_root():
    """Skip unless the tests may make real Unix users (root, useradd, /usr/bin/python3)."""
    from support.class_users import root_or_skip

    root_or_skip()


@pytest.fixture(scope="module")
def chromium():
    """Headless /usr/bin/chromium, one per module (skipped without it; a failure under ``CI=true``)."""
    from support import browser

    sync_api = browser.playwright_or_skip()
    with sync_api.sync_playwright() as playwright:
        launched = browser.launch_chromium(playwright)
        yield launched
        launched.close()


@pytest.fixture(scope="session")
def course_decks(tmp_path_factory):
    """Every chapter's slide deck, built once for the session (the build takes minutes; the slide tests and
    the accessibility tests read the same decks). ``.decks``, ``.outdir``, ``.seconds``."""
    import time
    import types
    from pathlib import Path

    from lecture12 import slides

    notebooks = Path(__file__).resolve().parent.parent / "notebooks"
    outdir = tmp_path_factory.mktemp("course-decks")
    started = time.perf_counter()
    decks = slides.build(notebooks, outdir)
    return types.SimpleNamespace(decks=decks, outdir=outdir, seconds=time.perf_counter() - started)


@pytest.fixture(scope="session")
def course_wheel(tmp_path_factory):
    """The course's wheel, built once a session from a clean copy of the checkout (a stale ``build/`` in
    the checkout could otherwise hide a missing file). Read-only: ``.wheel``, and ``.source``, the copy it
    was built from (copy it to change it). The wheel tests and the lab-upgrade tests share it."""
    import shutil
    import subprocess
    import sys
    import types
    from pathlib import Path

    root = Path(__file__).resolve().parent.parent
    built = tmp_path_factory.mktemp("course-wheel")
    source, dist = built / "source", built / "dist"
    junk = shutil.ignore_patterns(".git", ".venv", "build", "dist", "*.egg-info", "node_modules", "test-*")
    shutil.copytree(root, source, ignore=junk)
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}  # could show pip another lecture12
    command = [sys.executable, "-m", "pip", "wheel", "--quiet", "--no-deps", "-w", str(dist), str(source)]
    done = subprocess.run(command, capture_output=True, text=True, env=env, timeout=900)
    assert done.returncode == 0, f"{command}\n{done.stdout[-2000:]}\n{done.stderr[-4000:]}"
    (wheel,) = dist.glob("lecture12-*.whl")
    return types.SimpleNamespace(wheel=wheel, source=source)


@pytest.fixture(scope="session")
def course_edition(tmp_path_factory):
    """The real course's student edition (``lecture12 student``'s folder), written once a session.
    Read-only: a test that changes it, serves it or runs notebooks in it works on a copy of its own."""
    from lecture12 import editions
    from lecture12.chapter import notebook_dir

    folder = tmp_path_factory.mktemp("course-edition")
    editions.write_student_edition(notebook_dir(), folder)
    return folder


#: the modules whose tests use the images that test_images builds once a session (each has ``start``)
IMAGE_MODULES = ("test_images", "test_class_in_containers")


def _is_image_test(item) -> bool:
    module = getattr(item, "module", None)  # doctests and notebook cells have none
    return getattr(module, "__name__", "") in IMAGE_MODULES


def _is_notebook_cell(item) -> bool:
    return item.path.suffix == ".ipynb"  # nbval's items: the chapter notebooks run cell by cell


@pytest.hookimpl(tryfirst=True)  # before ``-m`` deselects
def pytest_collection_modifyitems(session, config, items):
    """The chapter notebooks' cells are slow tests (each notebook runs in a kernel of its own). The image
    tests last: their build runs in the background meanwhile (see test_images.Prepared)."""
    for item in items:
        if _is_notebook_cell(item):
            item.add_marker(pytest.mark.slow)
    items.sort(key=_is_image_test)  # stable: every other test keeps its order


def pytest_collection_finish(session):
    """Start building the images now, if their tests will run: most of it is waiting for the network."""
    for module in {item.module for item in session.items if _is_image_test(item)}:
        module.start()  # one build for the session, whichever module asks first


def pytest_sessionfinish(session, exitstatus):
    """Remove the images' build, once every module that uses it has run (or stopped early)."""
    import sys

    module = sys.modules.get("test_images")
    if module is not None:
        module.stop()
