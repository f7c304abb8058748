"""``deploy/Dockerfile``'s two images, built here and searched layer by layer for what no student may read.

There is no Docker daemon and no registry of images here, so the images are built with Debian's podman
(as root, ``--runtime runc``, ``--network host`` for the package index) from a base made with mmdebstrap:
Debian bookworm's own Python with git and tini, its ``EXTERNALLY-MANAGED`` marker removed so that pip
installs into it as into ``python:3.11-slim``. That base is ``PYTHON_BASE``; the chart's hub image cannot
be pulled here, so ``HUB_BASE`` is the Dockerfile's own ``runtime`` stage built from it, which has what the
hub stage counts on the chart's image for (the chart's JupyterHub, 5.5.0, and tornado) and so runs the
quiz service (``tests/test_class_in_containers.py``). The base is kept as a tar file under
``$TMPDIR/lecture12-image-base/``, named by its recipe, so a second run skips mmdebstrap; each run imports
it into a podman store of its own, removed at the session's end, so its images never meet another run's.

Each image is exported (``podman save``) and every layer is unpacked on its own and searched, as
``docker save IMAGE | tar x`` would let anyone who can pull it: each file, each wheel's contents, and each
git repository's objects. A file deleted by a later layer is still in the layer that added it, so the
final file tree (``tests/test_student_reach.py``) is not enough. The students' image holds no
reference-solution line and no quiz answer or feedback; the hub image holds the quiz key (its service checks
the answers) and no solution line. What counts as either is in ``tests/support/solution_lines.py``.

The build reaches the package index with this machine's pip settings (``pip config list``: files and
``PIP_*``): the settings go into the build as an ``/etc/pip.conf``, and every local path they name (the CA
bundle, a find-links folder, a constraints file, a ``file://`` index) is mounted read-only at its own path.
Where podman, mmdebstrap or runc is missing, the test installs it with apt-get; not as root, or if that
fails, it skips, and under ``CI=true`` it fails instead.
"""

from __future__ import annotations

import hashlib
import json
import os
import shlex
import shutil
import subprocess
import sys
import tarfile
import tempfile
import threading
import time
import zipfile
from pathlib import Path

import pytest
from support import solution_lines, student_reach

pytestmark = pytest.mark.slow  # builds the two images

ROOT = Path(__file__).resolve().parents[1]
DOCKERFILE = ROOT / "deploy" / "Dockerfile"
TOOLS = {"podman": "podman", "mmdebstrap": "mmdebstrap", "runc": "runc"}  # command: Debian package
#: mmdebstrap's arguments for the base, but the output file; the cached base is named by their hash
BASE_RECIPE = [
    "--variant=minbase",
    "--include=python3,python3-venv,python3-pip,python-is-python3,git,ca-certificates,tini",
    '--aptopt=Acquire::Check-Valid-Until "false"',
    '--customize-hook=rm -f "$1"/usr/lib/python3*/EXTERNALLY-MANAGED',
    "bookworm",
]
MIRROR = "http://deb.debian.org/debian"
#: where the base is kept from one run to the next (mmdebstrap takes minutes), one file per recipe
BASE_CACHE = Path(tempfile.gettempdir()) / "lecture12-image-base"
BASE = "localhost/lecture12-test-base:latest"
IMAGES = {
    "runtime": "localhost/lecture12-test-runtime:latest",
    "hub": "localhost/lecture12-test-hub:latest",
    "singleuser": "localhost/lecture12-test-singleuser:latest",
}


def _tools() -> None:
    """podman, mmdebstrap and runc, installed with apt-get where missing; skip (fail under CI) when that
    cannot be done: not root, or apt-get failed."""
    missing = [package for command, package in TOOLS.items() if not shutil.which(command)]
    problem = "podman builds these images as root (--runtime runc)" if os.geteuid() != 0 else None
    if missing and problem is None:
        env = {**os.environ, "DEBIAN_FRONTEND": "noninteractive"}
        install = ["apt-get", "install", "-y", "-q", "--no-install-recommends", *missing]
        for argv in (["apt-get", "update", "-q"], install):
            done = subprocess.run(argv, capture_output=True, text=True, env=env, stdin=subprocess.DEVNULL)
            if done.returncode:
                problem = f"{shlex.join(argv)} exited {done.returncode}: {done.stderr[-1000:]}"
                break
        missing = [package for command, package in TOOLS.items() if not shutil.which(command)]
        problem = problem or (f"{', '.join(missing)} still missing after apt-get" if missing else None)
    if problem:
        if os.environ.get("CI") == "true":
            pytest.fail(f"{problem}; CI must build the images")
        pytest.skip(problem)


def _run(argv: list[str], *, timeout: float, log: Path | None = None) -> str:
    """Run ``argv`` (no standard input); its output, or fail with the end of it."""
    done = subprocess.run(argv, capture_output=True, text=True, timeout=timeout, stdin=subprocess.DEVNULL)
    if log is not None:
        log.write_text(done.stdout + done.stderr)
    if done.returncode:
        output = (done.stdout + done.stderr)[-4000:]
        pytest.fail(f"{shlex.join(argv[:6])} ... exited {done.returncode}:\n{output}")
    return done.stdout


def base_archive() -> Path:
    """The Debian base as a tar file, made with mmdebstrap unless the cache holds the one of this recipe."""
    key = hashlib.sha256(json.dumps([BASE_RECIPE, MIRROR]).encode()).hexdigest()[:16]
    archive = BASE_CACHE / f"bookworm-{key}.tar"
    if not archive.exists():
        BASE_CACHE.mkdir(mode=0o700, exist_ok=True)
        partial = archive.with_suffix(f".{os.getpid()}.partial.tar")
        try:
            _run(["mmdebstrap", "--quiet", *BASE_RECIPE, str(partial), MIRROR], timeout=900)
            partial.rename(archive)  # whole or not at all, beside another run making the same
        finally:
            partial.unlink(missing_ok=True)
    return archive


def _local_paths(value: str) -> list[str]:
    """The local paths a pip setting names (a value may hold several, space-separated). For a ``file://``
    index (``.../simple``) its parent: the index's pages link to files beside it (``../../files/...``)."""
    paths = []
    for token in value.split():
        path = token.removeprefix("file://")
        if path != token:
            path = os.path.dirname(path.rstrip("/"))
        if path.startswith("/") and path != "/" and os.path.exists(path):
            paths.append(path)
    return paths


def pip_settings(work: Path) -> list[str]:
    """``podman build`` volume options that give the build this machine's pip settings and their files."""
    listed = subprocess.run(
        [sys.executable, "-m", "pip", "config", "list"], capture_output=True, text=True, check=True
    ).stdout
    sections: dict[str, dict[str, str]] = {}
    for line in listed.splitlines():
        name, _, value = line.partition("=")
        section, _, key = name.rpartition(".")
        section = "global" if section in (":env:", "") else section
        sections.setdefault(section, {})[key] = value.strip("'\"")  # the environment's come last and win
    config = work / "pip.conf"
    config.write_text(
        "".join(
            f"[{section}]\n" + "".join(f"{key} = {value}\n" for key, value in options.items())
            for section, options in sections.items()
        )
    )
    mounts = {str(config): "/etc/pip.conf"}
    for options in sections.values():
        for value in options.values():
            mounts.update({path: path for path in _local_paths(value)})
    return [f"--volume={source}:{target}:ro" for source, target in mounts.items()]


def build(podman: list[str], target: str, volumes: list[str], work: Path) -> str:
    """Build ``target`` of deploy/Dockerfile from the base, one layer per step as Docker makes them."""
    tag = IMAGES[target]
    argv = [
        *podman,
        "build",
        "--layers",
        "--network=host",
        f"--file={DOCKERFILE}",
        f"--target={target}",
        f"--build-arg=PYTHON_BASE={BASE}",
        f"--build-arg=HUB_BASE={IMAGES['runtime']}",
        *volumes,
        f"--tag={tag}",
        str(ROOT),
    ]
    _run(argv, timeout=1500, log=work / f"build-{target}.log")
    return tag


def _unpack(layer: tarfile.TarFile, into: Path) -> None:
    """The folders and regular files of one layer (no links, devices or owners), readable by root."""
    for member in layer:
        parts = Path(member.name).parts
        if member.name.startswith("/") or ".." in parts or not parts:
            continue
        target = into.joinpath(*parts)
        if member.isdir():
            target.mkdir(parents=True, exist_ok=True)
        elif member.isfile():
            target.parent.mkdir(parents=True, exist_ok=True)
            with layer.extractfile(member) as source, open(target, "wb") as out:
                shutil.copyfileobj(source, out)


def layers(podman: list[str], image: str, work: Path, unpacked: dict[str, Path] | None = None) -> list[Path]:
    """Every layer of ``image``, each unpacked in a folder of its own, with every wheel in it unzipped.

    ``unpacked`` maps a layer's name in the archive (its digest) to its folder: a layer another image
    shares (the hub's base is the students' ``runtime``) is unpacked once."""
    unpacked = {} if unpacked is None else unpacked
    archive = work / f"{image.rsplit('/', 1)[-1].replace(':', '-')}.tar"
    _run([*podman, "save", "--format=docker-archive", f"--output={archive}", image], timeout=600)
    folders = []
    with tarfile.open(archive) as saved:
        (manifest,) = json.load(saved.extractfile("manifest.json"))
        for i, name in enumerate(manifest["Layers"]):
            if name in unpacked:
                folders.append(unpacked[name])
                continue
            folder = unpacked[name] = archive.with_suffix(f".layer{i}")
            with tarfile.open(fileobj=saved.extractfile(name)) as layer:
                _unpack(layer, folder)
            for wheel in folder.rglob("*.whl"):
                with zipfile.ZipFile(wheel) as contents:
                    contents.extractall(wheel.with_name(wheel.name + ".unzipped"))
            folders.append(folder)
    archive.unlink()
    return folders


class Prepared:
    """Both images built and unpacked, in a thread started when the session's tests are collected.

    Building takes minutes of mostly waiting (apt, the package index), so ``conftest.py`` starts it as soon
    as it knows this module will run (:func:`start`) and moves these tests to the end of the session; the
    fixtures then wait for it. Its podman store and work folder are its own, removed by :meth:`remove`.
    """

    def __init__(self):
        self.folder = Path(tempfile.mkdtemp(prefix="lecture12-images-"))
        store = self.folder / "podman"
        self.podman = [
            "podman",
            "--runtime",
            "runc",
            f"--root={store / 'root'}",
            f"--runroot={store / 'run'}",
        ]
        self.built: dict[str, str] = {}
        self.layers: dict[str, list[Path]] = {}
        self.problem: BaseException | None = None
        self.seconds = 0.0
        self.thread = threading.Thread(target=self._run, name="lecture12-images", daemon=True)

    def _run(self) -> None:
        started = time.monotonic()
        try:
            _tools()
            _run([*self.podman, "import", str(base_archive()), BASE], timeout=300)
            volumes = pip_settings(self.folder)
            build(self.podman, "runtime", volumes, self.folder)  # the hub's base (see above)
            for target in ("hub", "singleuser"):  # the students' image second: it reuses the builder
                self.built[target] = build(self.podman, target, volumes, self.folder)
            unpacked: dict[str, Path] = {}
            for target, image in self.built.items():
                self.layers[target] = layers(self.podman, image, self.folder, unpacked)
        except BaseException as error:  # noqa: BLE001 - a skip, a failure or a bug: told by the fixtures
            self.problem = error
        self.seconds = time.monotonic() - started

    def wait(self) -> Prepared:
        """Wait for the build; raise what stopped it (a skip stays a skip)."""
        self.thread.join(timeout=3600)
        if self.thread.is_alive():
            pytest.fail("building the images took more than an hour")
        if self.problem is not None:
            raise self.problem
        return self

    def remove(self) -> None:
        """Remove every container and image of the store, and the work folder."""
        if self.thread.is_alive():
            self.thread.join(timeout=600)
        if (self.folder / "podman").exists():
            for verb in (
                ["rm", "--all", "--force"],
                ["rmi", "--all", "--force"],
                ["system", "reset", "--force"],
            ):
                subprocess.run(
                    [*self.podman, *verb], capture_output=True, timeout=300, stdin=subprocess.DEVNULL
                )
        shutil.rmtree(self.folder, ignore_errors=True)


_PREPARED: list[Prepared] = []


def start() -> Prepared:
    """Start building the images in the background (once a session); return the build."""
    if not _PREPARED:
        _PREPARED.append(Prepared())
        _PREPARED[0].thread.start()
    return _PREPARED[0]


def stop() -> None:
    """Remove the session's build, if one was started."""
    while _PREPARED:
        _PREPARED.pop().remove()


@pytest.fixture(scope="module")
def prepared():
    """The session's build (started early by conftest.py, or now), waited for; conftest.py removes it at
    the session's end (tests/test_class_in_containers.py runs the same images)."""
    build = start().wait()
    print(f"\nimages built and unpacked in {build.seconds:.0f} s (in the background)")
    return build


@pytest.fixture(scope="module")
def podman(prepared):
    """``podman`` on the build's own store (its images never meet another run's)."""
    return prepared.podman


@pytest.fixture(scope="module")
def built(prepared):
    """Both images built: ``{target: tag}``."""
    return prepared.built


@pytest.fixture(scope="module")
def images(prepared):
    """Each image's layers unpacked: ``{target: [layer folder, ...]}``."""
    return prepared.layers


@pytest.mark.slow
def test_no_layer_of_the_students_image_holds_a_solution_line_or_the_quiz_key(images):
    secrets, key = solution_lines.secret_lines(), solution_lines.quiz_key()
    assert len(secrets) >= 25 and len(key) >= 150
    result = student_reach.search(images["singleuser"], {**secrets, **key})
    assert result["found"] == [], result["found"]
    # what was searched: the course repository, the installed package with its bank (without its key) and
    # the student edition, and the wheel it came from
    assert result["gits"] == 1 and result["files"] > 10_000, result
    installed = "usr/local/lib/python3*/*-packages/lecture12"
    bank = [p for layer in images["singleuser"] for p in layer.glob(installed)]
    assert len(bank) == 1 and len(list(bank[0].glob("quizzes/chapter_*.json"))) == 10
    assert len(list(bank[0].glob("student_edition/*.ipynb"))) == 10
    assert [p.name for layer in images["singleuser"] for p in layer.rglob("lecture12-*.whl")]


@pytest.mark.slow
def test_the_hub_image_holds_the_quiz_key_and_no_solution_line(images):
    secrets, key = solution_lines.secret_lines(), solution_lines.quiz_key()
    assert student_reach.search(images["hub"], secrets)["found"] == []
    found = student_reach.search(images["hub"], key)["found"]
    assert any("lecture12/quizzes/chapter_" in path for path, _ in found), found


def _student(podman: list[str], image: str, home: Path) -> list[str]:
    """``podman run`` of one student's container, as the chart starts a pod: the image's user (jovyan,
    1000:100), the student's own volume as home, a network namespace of its own (nothing of the host's
    loopback, no port a classmate could reach or take), and open files capped."""
    home.mkdir()
    os.chown(home, 1000, 100)
    limits = ["--ulimit=nofile=1024:1024", "--ulimit=nproc=4096:4096"]  # runc sets both, at or below ours
    return [*podman, "run", "--rm", "--network=none", *limits, f"--volume={home}:/home/jovyan", image]


@pytest.mark.slow
def test_a_student_starts_in_the_image_and_runs_chapter_3_with_its_sliders(podman, built, tmp_path):
    """The image's start command pulls the edition into the student's own volume and becomes
    jupyterhub-singleuser (here ``--version``: there is no hub to register with); chapter 3 then runs in a
    kernel of the image, its interactive making its widgets, its exercise left to the student."""
    first, second = tmp_path / "ada", tmp_path / "grace"
    started = time.monotonic()
    version = _run([*_student(podman, built["singleuser"], first), *CMD, "--version"], timeout=300)
    seconds = time.monotonic() - started
    assert version.split() == ["5.5.0"]  # the chart's JupyterHub, which deploy/constraints.txt pins
    course = first / "lecture12"
    assert sorted(p.name for p in course.glob("*.ipynb")) == sorted(p.name for p in NOTEBOOKS.glob("*.ipynb"))
    assert (course / "03_pid.ipynb").stat().st_uid == 1000
    assert student_reach.search([first], solution_lines.secret_lines())["found"] == []
    run = _student(podman, built["singleuser"], second)
    probe = _run([*run, "sh", "-c", "ulimit -n; ls /home; cat /proc/net/tcp | wc -l"], timeout=120).split()
    assert probe == ["1024", "jovyan", "1"]  # the cap; one home, the student's own; no socket but its own
    started = time.monotonic()
    executed = _run(
        [*run, "sh", "-c", f"{shlex.join(CMD)} --version >/dev/null 2>&1 && {shlex.join(EXECUTE)}"],
        timeout=600,
    )
    ran = time.monotonic() - started
    outputs = [o for c in json.loads(executed)["cells"] for o in c.get("outputs", [])]
    errors = [(o["ename"], o["evalue"]) for o in outputs if o["output_type"] == "error"]
    assert [name for name, _ in errors] == ["CheckFailed"], errors  # the exercise, not yet written
    assert "not implemented yet" in errors[0][1]
    widgets = [o for o in outputs if "application/vnd.jupyter.widget-view+json" in o.get("data", {})]
    assert len(widgets) >= 2, outputs
    print(f"\nstudent start in a container {seconds:.1f} s; pull and chapter 3 run {ran:.1f} s")


#: the image's start command (its CMD), and chapter 3 run in one of its kernels
CMD = ["python", "-m", "lecture12.hub.course"]
EXECUTE = [
    "jupyter",
    "nbconvert",
    "--to=notebook",
    "--execute",
    "--allow-errors",
    "--stdout",
    "lecture12/03_pid.ipynb",
]
NOTEBOOKS = ROOT / "notebooks"
