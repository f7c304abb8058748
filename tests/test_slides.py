"""The instructor slide decks: structure, figures, scrubbers, solutions, offline, incremental builds.

Most tests build small synthetic chapters made here with nbformat, so the suite does not depend on chapter
content; one test checks every real chapter's deck, from the session's one build of the course
(``course_decks`` in ``conftest.py``, which the accessibility tests read too).
"""

from __future__ import annotations

import html
import json
import re
import shutil
import time
import types
from html.parser import HTMLParser
from pathlib import Path

import ipywidgets
import nbformat
import pytest
from nbformat.v4 import new_notebook
from support import cell as _cell

from lecture12 import editions, slides
from lecture12.chapter import course_notebooks, read_chapter
from lecture12.slides._deck import prepare
from lecture12.slides._kernel import Executed

pytestmark = pytest.mark.slow  # builds decks (a kernel per deck)

NOTEBOOKS = Path(__file__).resolve().parent.parent / "notebooks"
SECRET = "SECRET_GAIN_417"
NOTE = "SPEAKER_NOTE_MARKER"
DEMO_NOTE = "DEMO_NOTE_MARKER"


# --- synthetic chapters ---------------------------------------------------------------------------


def synthetic_notebook(path: Path, *, title: str = "Synthetic chapter", extra_subslide: bool = False) -> Path:
    """A small chapter: math, a matplotlib figure, notes, a p_gain demo, a fragment, an exercise solution."""
    cells = [
        _cell(
            "md",
            f"# {title}\n\nInline $\\dot x = -k x$, and displayed:\n\n$$x(t) = e^{{-kt}} x(0)$$",
            "slide",
        ),
        _cell("code", "import numpy as np\nimport lecture12 as l12\nfrom lecture12 import widgets", "skip"),
        _cell("md", "## A figure", "subslide"),
        _cell(
            "code",
            "import matplotlib.pyplot as plt\nt = np.linspace(0, 5, 50)\n"
            "fig, ax = plt.subplots(figsize=(6, 3))\nax.plot(t, np.exp(-t))\nplt.show()",
        ),
        _cell("md", f"Say: {NOTE} the error halves every 0.69 s at k = 1.", "notes"),
        _cell("md", "## The demo", "slide"),
        _cell("code", "widgets.p_gain()", tags=["demo"]),
        _cell("md", "Drag the gain: larger k, faster decay.", "fragment"),
        _cell("md", f"Ask: {DEMO_NOTE} what does k = 0.1 look like?", "notes"),
        _cell("md", "## Exercise: double it", "slide", ["exercise"]),
        _cell(
            "code",
            f"def double_it(x):\n    ### BEGIN SOLUTION\n    {SECRET} = 2.0\n    return {SECRET} * x\n"
            "    ### END SOLUTION",
            tags=["solution"],
        ),
        _cell("code", "print('checked:', double_it(2.0))"),
    ]
    if extra_subslide:
        things = "".join(f"\n- Set $k = {k}$ and watch the decay." for k in range(1, 19))
        cells.append(_cell("md", f"## Things to try\n{things}", "subslide"))  # taller than the screen
        cells.append(_cell("md", "Never shown.", "skip"))
    notebook = new_notebook(
        cells=cells,
        metadata={"kernelspec": {"name": "python3", "display_name": "Python 3", "language": "python"}},
    )
    nbformat.write(notebook, path)
    return path


def expected_structure(notebook_path: Path) -> tuple[int, int]:
    """(horizontal slides, all slides) from the cells' slideshow metadata, as reveal.js counts them."""
    notebook = nbformat.read(notebook_path, as_version=4)
    horizontal = leaves = 0
    for cell in notebook.cells:
        kind = cell.metadata.get("slideshow", {}).get("slide_type", "-")
        if kind in ("skip", "notes"):
            continue
        if leaves == 0 or kind == "slide":
            horizontal += 1
            leaves += 1
        elif kind == "subslide":
            leaves += 1
    return horizontal, leaves


# --- reading a deck -------------------------------------------------------------------------------


class _Sections(HTMLParser):
    """Counts reveal.js slides: top-level <section>s, and the <section>s that hold no other section."""

    def __init__(self):
        super().__init__()
        self.stack: list[list[bool]] = []
        self.top = self.leaves = 0
        self.notes: list[str] = []
        self._in_notes = 0

    def handle_starttag(self, tag, attrs):
        if tag == "section":
            if not self.stack:
                self.top += 1
            else:
                self.stack[-1][0] = True
            self.stack.append([False])
        elif tag == "aside" and ("class", "notes") in attrs:
            self._in_notes += 1
            self.notes.append("")

    def handle_endtag(self, tag):
        if tag == "section":
            has_child = self.stack.pop()[0]
            self.leaves += not has_child
        elif tag == "aside" and self._in_notes:
            self._in_notes -= 1

    def handle_data(self, data):
        if self._in_notes:
            self.notes[-1] += data


def read_deck(path: Path) -> tuple[str, _Sections]:
    page = path.read_text(encoding="utf-8")
    parser = _Sections()
    parser.feed(page)
    return page, parser


def scrubbers(page: str) -> list[dict]:
    """The frame data of each scrubber in a deck."""
    blocks = re.findall(
        r"""<div class=["']lecture12-scrubber["'].*?<script type=["']application/json["']>(.*?)</script>""",
        page,
        re.DOTALL,
    )
    return [json.loads(block) for block in blocks]


_ANCHOR = re.compile(r"<a\b[^>]*>", re.IGNORECASE)
_NAMESPACE = re.compile(r"""xmlns(?::\w+)?=["']https?://[^"']+["']""")


def network_urls(page: str) -> list[str]:
    """Every http(s) or protocol-relative URL outside links a person clicks and XML namespace names."""
    stripped = _NAMESPACE.sub("", _ANCHOR.sub("", page))
    return re.findall(r"""(?:https?:)?//[A-Za-z0-9.\-]+\.[A-Za-z]{2,}[^\s"'<>)]*""", stripped)


def local_references(page: str) -> list[str]:
    """Relative src/href targets (the files a deck needs next to it)."""
    refs = re.findall(r"""\b(?:src|href)\s*=\s*["']([^"'#]+)["']""", page)
    return [r for r in refs if not r.startswith(("data:", "http:", "https:", "//", "mailto:", "javascript:"))]


def check_deck(path: Path, notebook: Path, *, demo: bool) -> None:
    """What every deck must satisfy, synthetic or real."""
    assert path.is_file(), path
    page, sections = read_deck(path)
    horizontal, leaves = expected_structure(notebook)
    assert (sections.top, sections.leaves) == (horizontal, leaves), path.name
    assert "data:image/png;base64," in page, f"{path.name}: no embedded figure"
    assert network_urls(page) == [], f"{path.name} refers to the network"
    assert slides.external_resources(page) == []
    for reference in local_references(page):
        assert (path.parent / reference).is_file(), f"{path.name} needs {reference}, which is not in OUTDIR"
    # no live widget is left: the deck needs no ipywidgets JavaScript
    assert "application/vnd.jupyter.widget" not in page and "@jupyter-widgets" not in page
    if demo:
        found = scrubbers(page)
        assert found, f"{path.name}: no scrubber"
        for frames in found:
            assert len(frames["src"]) >= 2 and len(frames["src"]) == len(frames["caption"])
            assert all(src.startswith("data:image/png;base64,") for src in frames["src"])
            assert len(set(frames["src"])) > 1, "every frame is the same picture"


def solution_lines(notebook: Path) -> list[str]:
    """The code between the solution markers, one stripped line each (long enough to be telling)."""
    lines = []
    for cell in nbformat.read(notebook, as_version=4).cells:
        if "solution" in cell.metadata.get("tags", []):
            inside = False
            for line in cell.source.splitlines():
                if line.strip() == slides.SOLUTION_BEGIN:
                    inside = True
                elif line.strip() == slides.SOLUTION_END:
                    inside = False
                elif inside and len(line.strip()) >= 16 and not line.strip().startswith("#"):
                    lines.append(line.strip())
    return lines


class _Text(HTMLParser):
    def __init__(self):
        super().__init__()
        self.parts: list[str] = []
        self._skip = 0

    def handle_starttag(self, tag, attrs):
        self._skip += tag in ("script", "style")

    def handle_endtag(self, tag):
        self._skip -= tag in ("script", "style") and self._skip > 0

    def handle_data(self, data):
        if not self._skip:
            self.parts.append(data)


def visible_code(page: str) -> str:
    """The deck's text with whitespace collapsed (pygments splits code into spans; this joins it back)."""
    parser = _Text()
    parser.feed(page)
    return re.sub(r"\s+", " ", html.unescape("".join(parser.parts)))


# --- the synthetic build --------------------------------------------------------------------------


@pytest.fixture(scope="module")
def synthetic(tmp_path_factory):
    folder = tmp_path_factory.mktemp("notebooks")
    synthetic_notebook(folder / "02_synthetic.ipynb", title="Feedback, synthetic")
    synthetic_notebook(folder / "05_other.ipynb", title="Eigenvalues, synthetic", extra_subslide=True)
    outdir = tmp_path_factory.mktemp("slides")
    started = time.perf_counter()
    decks = slides.build(folder, outdir)
    return types.SimpleNamespace(
        notebooks=folder, outdir=outdir, decks=decks, seconds=time.perf_counter() - started
    )


def test_each_chapter_gets_a_deck_with_the_notebooks_slides(synthetic):
    assert [deck.chapter for deck in synthetic.decks] == [2, 5]
    assert all(deck.built for deck in synthetic.decks)
    for deck in synthetic.decks:
        notebook = synthetic.notebooks / f"{deck.path.stem}.ipynb"
        check_deck(deck.path, notebook, demo=True)
        assert deck.slides == expected_structure(notebook)[1]
    assert [deck.slides for deck in synthetic.decks] == [4, 5]
    assert synthetic.decks[1].title == "Eigenvalues, synthetic"


def test_the_demo_becomes_a_scrubber_over_the_widgets_own_frames(synthetic):
    page, _ = read_deck(synthetic.outdir / "02_synthetic.html")
    (frames,) = scrubbers(page)
    # p_gain's slider runs 0.1..5.0 in steps of 0.1 and opens at k = 0.8: the frames are values it can take
    values = [
        float(re.match(r"gain k = ([0-9.]+)", caption, re.IGNORECASE).group(1))
        for caption in frames["caption"]
    ]
    assert values[0] == pytest.approx(0.1) and values[-1] == pytest.approx(5.0)
    assert all(abs(v * 10 - round(v * 10)) < 1e-9 for v in values)
    assert 0.8 in values and "the error shrinks by e every 1.25 s" in frames["caption"][values.index(0.8)]
    assert frames["start"] == values.index(0.8)  # the scrubber opens on the live widget's frame


def test_figures_are_executed_into_the_deck(synthetic):
    page, _ = read_deck(synthetic.outdir / "02_synthetic.html")
    figures = re.findall(r"<img[^>]*src=\"data:image/png;base64,", page)
    assert figures, "the matplotlib cell's figure is missing"
    assert "checked: 4.0" in page  # the check cell ran, after the (hidden) solution


def test_notes_cells_become_speaker_notes(synthetic):
    _, sections = read_deck(synthetic.outdir / "02_synthetic.html")
    assert any(NOTE in note for note in sections.notes)


def test_solutions_are_hidden_by_default(synthetic):
    page, _ = read_deck(synthetic.outdir / "02_synthetic.html")
    assert SECRET not in page
    assert slides.HIDDEN_SOLUTION in page
    assert "def double_it(x)" in visible_code(page)


def test_show_solutions_includes_them(synthetic, tmp_path):
    decks = slides.build(synthetic.notebooks, tmp_path, chapters=[2], show_solutions=True)
    page, _ = read_deck(decks[0].path)
    assert f"return {SECRET} * x" in visible_code(page)
    assert "(solutions shown)" in (tmp_path / "index.html").read_text()


def test_index_links_every_deck_and_the_folder_is_self_contained(synthetic):
    index = (synthetic.outdir / "index.html").read_text(encoding="utf-8")
    for deck in synthetic.decks:
        assert f"href='{deck.path.name}'" in index and html.escape(deck.title) in index
    assert network_urls(index) == []
    for reference in local_references(index):
        assert (synthetic.outdir / reference).is_file()
    for asset in ("reveal.js/dist/reveal.js", "mathjax/es5/tex-svg-full.js", "README.md"):
        assert (synthetic.outdir / "assets" / asset).is_file()


def test_incremental_rebuild_skips_unchanged_chapters(synthetic, tmp_path):
    notebooks = shutil.copytree(synthetic.notebooks, tmp_path / "notebooks")
    outdir = shutil.copytree(synthetic.outdir, tmp_path / "slides")
    written = {p.name: p.stat().st_mtime_ns for p in outdir.glob("*.html")}

    started = time.perf_counter()
    again = slides.build(notebooks, outdir)
    assert [deck.built for deck in again] == [False, False]
    assert time.perf_counter() - started < 5
    assert {p.name: p.stat().st_mtime_ns for p in outdir.glob("*.html") if p.name != "index.html"} == {
        k: v for k, v in written.items() if k != "index.html"
    }

    notebook = nbformat.read(notebooks / "05_other.ipynb", as_version=4)
    notebook.cells.append(_cell("md", "## One more slide", "slide"))
    nbformat.write(notebook, notebooks / "05_other.ipynb")
    changed = slides.build(notebooks, outdir)
    assert [(deck.chapter, deck.built) for deck in changed] == [(2, False), (5, True)]
    assert changed[1].slides == synthetic.decks[1].slides + 1
    check_deck(changed[1].path, notebooks / "05_other.ipynb", demo=True)


def test_a_failing_chapter_is_reported_by_name_and_the_others_still_build(tmp_path):
    folder = tmp_path / "notebooks"
    folder.mkdir()
    broken = new_notebook(cells=[_cell("md", "# Broken", "slide"), _cell("code", "1 / 0")])
    nbformat.write(broken, folder / "01_broken.ipynb")
    no_widget = new_notebook(
        cells=[_cell("md", "# No widget", "slide"), _cell("code", "1 + 1", tags=["demo"])]
    )
    nbformat.write(no_widget, folder / "03_no_widget.ipynb")
    dies = new_notebook(
        cells=[
            _cell("md", "# Dies", "slide"),
            _cell("code", "import os\nos.write(2, b'KERNEL_LAST_WORDS\\n')\nos._exit(3)"),
        ]
    )
    nbformat.write(dies, folder / "02_dies.ipynb")
    no_value = new_notebook(cells=[_cell("md", "# No value", "slide"), _cell("code", "x = 1", tags=["demo"])])
    nbformat.write(no_value, folder / "05_no_value.ipynb")
    fine = new_notebook(cells=[_cell("md", "# Fine", "slide"), _cell("md", "## Two", "slide")])
    nbformat.write(fine, folder / "04_fine.ipynb")
    with pytest.raises(slides.SlideBuildError) as failure:
        slides.build(folder, tmp_path / "out")
    message = str(failure.value)
    assert "chapter 1 (01_broken.ipynb)" in message and "ZeroDivisionError" in message
    assert "chapter 3 (03_no_widget.ipynb)" in message and "built no lecture12 interactive" in message
    assert "chapter 2 (02_dies.ipynb)" in message and "the kernel said:\nKERNEL_LAST_WORDS" in message
    assert "chapter 5 (05_no_value.ipynb)" in message and "it has no value" in message
    assert "chapter 4" not in message and "without encryption" not in message
    assert (tmp_path / "out" / "04_fine.html").is_file()
    assert "04_fine.html" in (tmp_path / "out" / "index.html").read_text()


# --- pieces, without a kernel ---------------------------------------------------------------------


def test_bad_arguments_are_clear_errors(tmp_path):
    synthetic_notebook(tmp_path / "02_synthetic.ipynb")
    with pytest.raises(ValueError, match="notebook_dir"):
        slides.build(tmp_path / "missing", tmp_path / "out")
    with pytest.raises(TypeError, match="chapters"):
        slides.build(tmp_path, tmp_path / "out", chapters="2")
    with pytest.raises(TypeError, match="chapters"):
        slides.build(tmp_path, tmp_path / "out", chapters=[2.0])
    with pytest.raises(ValueError, match=r"chapters: no notebook for chapter\(s\) \[7\]; available: \[2\]"):
        slides.build(tmp_path, tmp_path / "out", chapters=[7])
    with pytest.raises(TypeError, match="show_solutions"):
        slides.build(tmp_path, tmp_path / "out", show_solutions="yes")
    with pytest.raises(ValueError, match="jobs"):
        slides.build(tmp_path, tmp_path / "out", jobs=0)
    with pytest.raises(ValueError, match="timeout"):
        slides.build(tmp_path, tmp_path / "out", timeout=0)
    with pytest.raises(ValueError, match="outdir: expected a folder"):
        slides.build(tmp_path, tmp_path / "02_synthetic.ipynb")
    empty = tmp_path / "empty"
    empty.mkdir()
    with pytest.raises(ValueError, match="no chapter notebooks"):
        slides.build(empty, tmp_path / "out")


def test_the_scrubber_is_the_demo_cells_own_value(tmp_path):
    """Not the widget built last: the demo cell's value (here the first of two widgets it builds)."""
    notebook = new_notebook(
        cells=[
            _cell("md", "# Two widgets", "slide"),
            _cell("code", "from lecture12 import widgets", "skip"),
            _cell("code", "(widgets.stability_flavours(), widgets.p_gain())[0]", tags=["demo"]),
        ]
    )
    nbformat.write(notebook, tmp_path / "04_two.ipynb")
    page, _, _ = slides.render_deck(tmp_path / "04_two.ipynb", chapter=4)
    (frames,) = scrubbers(page)
    assert len(frames["caption"]) >= 2
    assert not [c for c in frames["caption"] if re.match("gain k", c, re.IGNORECASE)], frames["caption"][:2]


def test_the_builder_reads_no_widget_internals():
    """No global 'latest widget' and no private widget module: the kernel is asked about a cell's value."""
    for path in Path(slides.__file__).parent.glob("*.py"):
        text = path.read_text()
        assert "widgets._" not in text and ".latest" not in text, path.name


def test_a_two_hash_region_is_hidden_alike_in_the_edition_and_the_slides():
    """One marker rule: ``## BEGIN SOLUTION`` is a region for the student edition and the slides alike."""
    source = (
        "def double_it(x):\n    '''Double.'''\n    ## BEGIN SOLUTION\n"
        f"    {SECRET} = 2.0\n    return {SECRET} * x\n    ## END SOLUTION\n    # after\n"
    )
    notebook = new_notebook(
        cells=[_cell("md", "# T", "slide"), _cell("code", source, tags=["solution"])],
        metadata={"kernelspec": {"name": "python3", "display_name": "Python 3", "language": "python"}},
    )
    hints = {"double_it": "twice x"}
    student = editions.strip_solutions(source, hints=hints)
    deck = nbformat.reads(nbformat.writes(notebook), as_version=4)
    prepare(deck, read_chapter(deck, name="02_t.ipynb"), Executed(), show_solutions=False)
    shown = deck.cells[1].source
    assert SECRET in source and SECRET not in student and SECRET not in shown
    assert 'raise NotImplementedError("twice x")' in student and slides.HIDDEN_SOLUTION in shown
    kept = ["def double_it(x):", "    '''Double.'''", "    # after"]
    assert [line for line in student.splitlines() if "NotImplementedError" not in line] == kept
    assert [line for line in shown.splitlines() if slides.HIDDEN_SOLUTION not in line] == kept


def test_unknown_slide_type_is_named(tmp_path):
    notebook = new_notebook(cells=[_cell("md", "# T", "slide"), _cell("md", "x", "sldie")])
    nbformat.write(notebook, tmp_path / "01_typo.ipynb")
    with pytest.raises(ValueError, match=r"01_typo.ipynb, cell 1: slideshow.slide_type 'sldie'"):
        slides.render_deck(tmp_path / "01_typo.ipynb", chapter=1)


def test_hide_solution_keeps_the_signature_and_rejects_broken_markers():
    source = "def f(x):\n    '''Doc.'''\n    ### BEGIN SOLUTION\n    return 2 * x\n    ### END SOLUTION\n"
    hidden = slides.hide_solution(source)
    assert hidden.splitlines() == ["def f(x):", "    '''Doc.'''", f"    ...  # {slides.HIDDEN_SOLUTION}"]
    assert slides.hide_solution("x = 1") == f"# {slides.HIDDEN_SOLUTION}"
    with pytest.raises(ValueError, match="without"):
        slides.hide_solution("### BEGIN SOLUTION\nx = 1")
    with pytest.raises(ValueError, match="not opened"):
        slides.hide_solution("x = 1\n### END SOLUTION")


def test_external_resources_finds_what_a_browser_would_fetch():
    page = (
        '<script src="https://unpkg.com/reveal.js@4.0.2/dist/reveal.js"></script>'
        "<link rel='stylesheet' href='//cdn.example/x.css'>"
        '<style>@import "https://fonts.example/f.css";'
        ".a { background: url(https://img.example/b.png) }</style>"
        '<img srcset="small.png 1x, https://img.example/big.png 2x">'
        "<script type='module'>import mermaid from 'https://cdn.example/mermaid.mjs';</script>"
        '<a href="https://revealjs.com">fine: a link is not fetched</a><img src="data:image/png;base64,AAAA">'
        '<script src="assets/reveal.js/dist/reveal.js"></script>'
    )
    assert slides.external_resources(page) == [
        "https://unpkg.com/reveal.js@4.0.2/dist/reveal.js",
        "//cdn.example/x.css",
        "https://fonts.example/f.css",
        "https://img.example/b.png",
        "https://img.example/big.png",
        "https://cdn.example/mermaid.mjs",
    ]


def _state(widget) -> dict:
    """The widget state nbclient records from the comm messages: model id -> serialized state."""
    managed = ipywidgets.Widget.get_manager_state(drop_defaults=False)["state"]
    return {model_id: entry["state"] for model_id, entry in managed.items()}


def test_a_quiz_widget_is_rendered_statically_and_its_answer_goes_to_the_notes():
    from lecture12 import quiz

    widget = quiz.show(2)
    bank = quiz.load(2)
    notebook = new_notebook(
        cells=[_cell("md", "# Quiz", "slide"), _cell("code", "quiz.show(2)", tags=["quiz"])]
    )
    notebook.cells[1].outputs = [
        nbformat.v4.new_output(
            "display_data",
            data={
                "text/plain": "Quiz(...)",
                "application/vnd.jupyter.widget-view+json": {"model_id": widget.model_id, "version_major": 2},
            },
        )
    ]
    chapter = read_chapter(notebook, name="02_quiz.ipynb")
    prepare(notebook, chapter, Executed({}, _state(widget), {}), show_solutions=False)

    (output,) = notebook.cells[1].outputs
    rendered = output["data"]["text/html"]
    assert set(output["data"]) == {"text/html"}
    assert rendered == quiz.static_html(2)  # every question, lettered as in the notebook's widget
    for question in bank.questions:
        assert html.escape(question.question, quote=False) in rendered
        items = "".join(f"<li>{html.escape(choice, quote=False)}</li>" for choice in question.choices)
        assert f"<ol type='A'>{items}</ol>" in rendered
        assert html.escape(question.feedback[question.answer], quote=False) not in rendered
    assert "Check" not in rendered and "Show answer" not in rendered  # no dead buttons
    assert "<style>" not in rendered
    notes = notebook.cells[2]
    assert notes.metadata["slideshow"]["slide_type"] == "notes"
    assert notes.source == quiz.answer_notes(2)
    widget.close_all()


# --- the real chapters ----------------------------------------------------------------------------


def _real_chapters() -> dict[int, Path]:
    try:
        return course_notebooks(NOTEBOOKS)
    except ValueError:
        return {}


def _has_tag(notebook: Path, tag: str) -> bool:
    return any(tag in c.metadata.get("tags", []) for c in nbformat.read(notebook, as_version=4).cells)


def _check_real(decks, chapters) -> None:
    for deck in decks:
        notebook = chapters[deck.chapter]
        check_deck(deck.path, notebook, demo=_has_tag(notebook, "demo"))
        page, sections = read_deck(deck.path)
        text = visible_code(page)
        for line in solution_lines(notebook):
            assert re.sub(r"\s+", " ", line) not in text, f"{deck.path.name} shows its solution: {line}"
        if _has_tag(notebook, "quiz"):
            assert "lecture12-quiz" in page and re.search(r"""<ol type=["']A["']>""", page)
            assert sections.notes, f"{deck.path.name}: the quiz answer is not in the speaker notes"


@pytest.mark.skipif(not _real_chapters(), reason="no chapter notebooks in notebooks/")
def test_every_real_chapter_builds_and_an_unchanged_build_is_skipped(course_decks):
    chapters = _real_chapters()
    print(f"\nbuilt {len(course_decks.decks)} decks in {course_decks.seconds:.1f} s")
    assert [deck.chapter for deck in course_decks.decks] == sorted(chapters)
    _check_real(course_decks.decks, chapters)
    started = time.perf_counter()
    assert not any(deck.built for deck in slides.build(NOTEBOOKS, course_decks.outdir))
    assert time.perf_counter() - started < 5


def test_the_lecture12_slides_command(synthetic, tmp_path, capsys):
    from lecture12 import cli

    notebooks = shutil.copytree(synthetic.notebooks, tmp_path / "notebooks")
    outdir = shutil.copytree(synthetic.outdir, tmp_path / "slides")
    assert cli.main(["--notebooks", str(notebooks), "slides", str(outdir), "--chapters", "5", "2"]) == 0
    printed = capsys.readouterr().out.splitlines()
    assert printed == [
        "chapter 2: 02_synthetic.html (4 slides) unchanged, skipped",
        "chapter 5: 05_other.html (5 slides) unchanged, skipped",
        f"open {outdir / 'index.html'}",
    ]
    with pytest.raises(SystemExit, match=r"lecture12 slides: chapters: no notebook for chapter\(s\) \[9\]"):
        cli.main(["--notebooks", str(notebooks), "slides", str(outdir), "--chapters", "9"])


def test_the_vendored_assets_are_not_git_ignored():
    """A fresh clone must have every asset a deck loads (``dist/`` is ignored elsewhere in the repo)."""
    import subprocess

    root = Path(slides.__file__).resolve().parents[2]
    if not (root / ".git").exists() or shutil.which("git") is None:
        pytest.skip("not a git checkout")
    assets = [str(p.relative_to(root)) for p in slides.ASSETS.rglob("*") if p.is_file()]
    result = subprocess.run(
        ["git", "check-ignore", "--no-index", *assets], cwd=root, capture_output=True, text=True
    )
    assert result.stdout.split() == [], f"git would leave these out of a commit: {result.stdout}"
