"""The build plan: which chapters to build, which decks are up to date, and OUTDIR's bookkeeping.

Nothing here starts a kernel. A deck is up to date when ``OUTDIR/.lecture12-slides.json`` records, for
its chapter, the same hash of the notebook, of every file of the ``lecture12`` package and of the options.
"""

from __future__ import annotations

import hashlib
import json
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path

from lecture12.chapter import course_notebooks

PACKAGE = Path(__file__).resolve().parents[1]
ASSETS = PACKAGE / "assets"
TEMPLATES = Path(__file__).resolve().parent / "templates"
MANIFEST = ".lecture12-slides.json"
#: bump when the deck format changes in a way the hashed inputs do not show
FORMAT_VERSION = 1


class SlideBuildError(RuntimeError):
    """A deck could not be built: a cell failed, a demo built no widget, or the page would need a network."""


@dataclass(frozen=True)
class Deck:
    """One chapter's deck in OUTDIR."""

    chapter: int
    title: str
    path: Path
    #: the number of slides reveal.js shows (horizontal slides and their vertical sub-slides)
    slides: int
    #: False when the deck was up to date and was not rebuilt
    built: bool
    #: build time in seconds (0 when skipped)
    seconds: float

    def __str__(self) -> str:
        what = f"built in {self.seconds:.1f} s" if self.built else "unchanged, skipped"
        return f"chapter {self.chapter}: {self.path.name} ({self.slides} slides) {what}"


@dataclass(frozen=True)
class Job:
    """One chapter to build (it crosses to a worker process, so it holds only plain values)."""

    chapter: int
    notebook: Path
    target: Path
    #: the hash that makes the deck up to date once it is built
    key: str
    show_solutions: bool
    timeout: int


@dataclass(frozen=True)
class Built:
    """A job that wrote its deck."""

    job: Job
    title: str
    slides: int
    seconds: float


@dataclass(frozen=True)
class Failed:
    """A job that did not; ``message`` names the chapter and says why."""

    job: Job
    message: str


def select(notebook_dir, chapters) -> dict[int, Path]:
    """Choose the chapter notebooks to build: all of ``notebook_dir``'s, or the ``chapters`` asked for."""
    if not Path(notebook_dir).is_dir():
        raise ValueError(f"notebook_dir: expected a folder of chapter notebooks, got {str(notebook_dir)!r}")
    notebooks = course_notebooks(notebook_dir)
    if chapters is None:
        return notebooks
    if isinstance(chapters, str | bytes) or not isinstance(chapters, Iterable):
        raise TypeError(f"chapters: expected None or a list of chapter numbers, got {chapters!r}")
    wanted = list(chapters)
    for number in wanted:
        if not isinstance(number, int) or isinstance(number, bool):
            raise TypeError(f"chapters: expected integer chapter numbers, got {number!r}")
    missing = [n for n in wanted if n not in notebooks]
    if missing:
        raise ValueError(f"chapters: no notebook for chapter(s) {missing}; available: {sorted(notebooks)}")
    return {n: notebooks[n] for n in sorted(set(wanted))}


def plan(
    selected: dict[int, Path],
    outdir: Path,
    manifest: dict,
    *,
    show_solutions: bool,
    force: bool,
    timeout: int,
) -> tuple[dict[int, Deck], list[Job]]:
    """Split the selected chapters into decks that are up to date and jobs that must run."""
    package = package_digest()
    current: dict[int, Deck] = {}
    jobs = []
    for number, path in selected.items():
        key = build_key(path, package, show_solutions)
        entry = manifest.get(str(number))
        target = outdir / f"{path.stem}.html"
        fresh = entry and entry.get("key") == key and entry.get("file") == target.name and target.is_file()
        if fresh and not force:
            current[number] = Deck(number, entry["title"], target, entry["slides"], False, 0.0)
        else:
            jobs.append(Job(number, path, target, key, show_solutions, timeout))
    return current, jobs


def record(manifest: dict, outdir: Path, built: Built) -> Deck:
    """Enter a built deck in the manifest (dropping its chapter's old file) and write the manifest."""
    job = built.job
    old = manifest.get(str(job.chapter), {}).get("file")
    if old and old != job.target.name:
        (outdir / old).unlink(missing_ok=True)
    manifest[str(job.chapter)] = {
        "key": job.key,
        "file": job.target.name,
        "title": built.title,
        "slides": built.slides,
        "show_solutions": job.show_solutions,
    }
    temporary = outdir / (MANIFEST + ".part")
    document = {"format": FORMAT_VERSION, "decks": manifest}
    temporary.write_text(json.dumps(document, indent=1), encoding="utf-8")
    temporary.replace(outdir / MANIFEST)
    return Deck(job.chapter, built.title, job.target, built.slides, True, built.seconds)


def read_manifest(outdir: Path) -> dict:
    """Read the manifest's ``{chapter: entry}``; empty when there is none or it is unreadable."""
    try:
        manifest = json.loads((outdir / MANIFEST).read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return {}
    return manifest.get("decks", {}) if isinstance(manifest, dict) else {}


def package_digest() -> str:
    """Hash every file of the lecture12 package: widgets, plots, quizzes, this builder, the assets."""
    from importlib.metadata import version

    # the versions, not the modules: importing nbconvert to read its version costs more than the hashing
    digest = hashlib.sha256(f"{FORMAT_VERSION}|{version('nbconvert')}|{version('nbclient')}".encode())
    for path in sorted(PACKAGE.rglob("*")):
        if path.is_file() and "__pycache__" not in path.parts and path.suffix != ".pyc":
            digest.update(str(path.relative_to(PACKAGE)).encode() + b"\0" + path.read_bytes() + b"\0")
    return digest.hexdigest()


def build_key(notebook: Path, package: str, show_solutions: bool) -> str:
    """Hash one chapter's inputs: its notebook, the package, the options."""
    digest = hashlib.sha256(notebook.read_bytes())
    digest.update(f"|{package}|solutions={show_solutions}".encode())
    return digest.hexdigest()


def copy_assets(target: Path) -> None:
    """Copy the vendored assets, rewriting only the files that differ (a rebuild stays cheap)."""
    for source in sorted(ASSETS.rglob("*")):
        if source.is_dir() or "__pycache__" in source.parts:
            continue
        destination = target / source.relative_to(ASSETS)
        data = source.read_bytes()
        if (
            destination.is_file()
            and destination.stat().st_size == len(data)
            and destination.read_bytes() == data
        ):
            continue
        destination.parent.mkdir(parents=True, exist_ok=True)
        destination.write_bytes(data)


def write_index(outdir: Path, manifest: dict) -> None:
    """``OUTDIR/index.html``: a table linking every deck the manifest lists and OUTDIR holds."""
    from jinja2 import Environment, FileSystemLoader

    decks = [
        {"chapter": int(number), **manifest[number]}
        for number in sorted(manifest, key=int)
        if (outdir / manifest[number]["file"]).is_file()
    ]
    environment = Environment(loader=FileSystemLoader(TEMPLATES), autoescape=True, keep_trailing_newline=True)
    page = environment.get_template("index.html.j2").render(decks=decks)
    (outdir / "index.html").write_text(page, encoding="utf-8")
