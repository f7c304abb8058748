"""The ``lecture12`` command: open the course, build slides, write the student edition."""

from __future__ import annotations

import argparse
from pathlib import Path

from lecture12 import _classargs, _help
from lecture12.chapter import notebook_dir, student_edition_dir
from lecture12.environment import kernel_environment

__all__ = ["LAB_NOTEBOOKS", "NOTEBOOKS", "build_parser", "kernel_environment", "main"]

#: the instructor notebooks, with solutions: a checkout's ``notebooks/`` (never installed with the package)
NOTEBOOKS = notebook_dir()
#: what ``lecture12 lab`` opens: the student edition a wheel ships, else (a checkout) the instructor notebooks
LAB_NOTEBOOKS = student_edition_dir() or NOTEBOOKS


def _notebook_dir(path: str | None, command: str = "lecture12") -> Path:
    """Find the instructor notebooks: ``--notebooks DIR``, else the checkout's; exit clearly if missing."""
    if path:
        folder = Path(path)
        if not folder.is_dir():
            raise SystemExit(f"{command}: --notebooks: folder {str(folder)!r} does not exist")
        return folder
    if not NOTEBOOKS.is_dir():
        raise SystemExit(
            f"{command}: needs the instructor notebooks (with solutions), which are not installed with the "
            f"package (students get only the student edition). Expected a checkout of the repository with "
            f"them at {str(NOTEBOOKS)!r}; run from a clone, or pass --notebooks DIR (before the command)."
        )
    return NOTEBOOKS


def _lab(args: argparse.Namespace) -> int:
    from lecture12 import lab

    edition = student_edition_dir()
    try:
        if args.notebooks:  # a folder of the user's own, opened as it is
            folder = _notebook_dir(args.notebooks, "lecture12 lab")
        elif edition is not None or args.dir:  # the student's own copy, kept up to date
            if edition is not None:
                write = lab.copy_notebooks(edition)
            else:  # a checkout: the student edition of its notebooks
                from lecture12 import editions

                source = _notebook_dir(None, "lecture12 lab")
                write = lambda work: editions.write_student_edition(source, work)  # noqa: E731
            folder = Path(args.dir or lab.DEFAULT_FOLDER).expanduser().absolute()
            print(f"lecture12 lab: {lab.sync(write, folder)}", flush=True)
        else:  # a checkout, for its instructors and developers: the notebooks themselves
            folder = _notebook_dir(None, "lecture12 lab")
    except lab.LabError as error:
        raise SystemExit(f"lecture12 lab: {error}") from None
    command = lab.jupyter_command(folder, no_browser=args.no_browser, ip=args.ip, port=args.port)
    chapter = next((Path(part).name for part in command[-1:] if part.endswith(".ipynb")), None)
    return lab.run(command, chapter=chapter)


def _slides(args: argparse.Namespace) -> int:
    from lecture12 import slides

    try:
        decks = slides.build(
            _notebook_dir(args.notebooks, "lecture12 slides"),
            Path(args.outdir),
            chapters=args.chapters,
            show_solutions=args.show_solutions,
        )
    except (slides.SlideBuildError, ValueError) as error:
        raise SystemExit(f"lecture12 slides: {error}") from None
    for deck in decks:
        print(deck)
    print(f"open {Path(args.outdir) / 'index.html'}")
    return 0


def _student(args: argparse.Namespace) -> int:
    from lecture12 import editions

    written = editions.write_student_edition(
        _notebook_dir(args.notebooks, "lecture12 student"), Path(args.outdir)
    )
    print(f"wrote {len(written)} student notebooks to {args.outdir}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    """Build the ``lecture12`` argument parser, one subcommand per job."""
    parser = argparse.ArgumentParser(
        prog="lecture12",
        description=(
            "Model-Based Control Basics (CMU 16-831, Lecture 12) as an interactive course. "
            "Open it in JupyterLab, build the instructor slide decks, or write the student edition."
        ),
    )
    parser.add_argument(
        "--notebooks",
        metavar="DIR",
        help=(
            "the instructor notebooks (default: the checkout's notebooks/); for `lab`, the notebooks to open "
            "(default: the student edition the package ships, or a checkout's notebooks/)"
        ),
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")

    lab = sub.add_parser("lab", **_help.LAB)
    lab.add_argument(
        "--dir",
        metavar="DIR",
        help="your folder for the course (default: ~/lecture12); made on the first run, updated after",
    )
    lab.add_argument("--no-browser", action="store_true", help="do not open a browser (remote/headless)")
    lab.add_argument("--ip", default="127.0.0.1", help="address to listen on with --no-browser")
    lab.add_argument("--port", type=int, help="port for the Jupyter server")
    lab.set_defaults(func=_lab)

    slides = sub.add_parser("slides", **_help.SLIDES)
    slides.add_argument("outdir", help="folder for the decks and their index.html")
    slides.add_argument(
        "--chapters", nargs="+", type=int, metavar="N", help="only these chapter numbers (default: all)"
    )
    slides.add_argument("--show-solutions", action="store_true", help="include exercise solutions")
    slides.set_defaults(func=_slides)

    student = sub.add_parser("student", **_help.STUDENT)
    student.add_argument("outdir", help="folder for the student notebooks")
    student.set_defaults(func=_student)

    _classargs.add_commands(sub, notebook_folder=_notebook_dir)
    _help.describe_grade(sub.choices["grade"])
    # also accepted after the command's name
    for name in ("lab", "slides", "student", "grade", "hub", "review"):
        sub.choices[name].add_argument(
            "--notebooks", metavar="DIR", default=argparse.SUPPRESS, help="as --notebooks before the command"
        )
    return parser


def main(argv: list[str] | None = None) -> int:
    """Run the ``lecture12`` command with ``argv`` (default: sys.argv); return its exit code."""
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.command is None:
        parser.print_help()
        return 0
    return args.func(args)


if __name__ == "__main__":
    raise SystemExit(main())
