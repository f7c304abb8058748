"""The ``lecture12`` command: open the course, build slides, write the student edition."""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
from pathlib import Path

from lecture12.chapter import notebook_dir
from lecture12.environment import kernel_environment

__all__ = ["NOTEBOOKS", "build_parser", "kernel_environment", "main"]

NOTEBOOKS = notebook_dir()


def _notebook_dir(path: str | None) -> Path:
    folder = Path(path) if path else NOTEBOOKS
    if not folder.is_dir():
        raise SystemExit(f"lecture12: notebook folder {str(folder)!r} does not exist (pass --notebooks DIR)")
    return folder


def _lab(args: argparse.Namespace) -> int:
    folder = _notebook_dir(args.notebooks)
    command = [sys.executable, "-m", "jupyter", "lab", f"--ServerApp.root_dir={folder}"]
    if args.no_browser:
        command += ["--no-browser", f"--ip={args.ip}"]
    if args.port:
        command.append(f"--port={args.port}")
    if hasattr(os, "geteuid") and os.geteuid() == 0:
        command.append("--allow-root")  # containers and CI boxes run as root; Jupyter refuses otherwise
    first_chapter = sorted(folder.glob("00_*.ipynb"))
    if first_chapter:  # open the course on chapter 0; the file browser lists the rest
        command.append(str(first_chapter[0].resolve()))
    return subprocess.call(command, env=kernel_environment())


def _slides(args: argparse.Namespace) -> int:
    from lecture12 import slides

    try:
        decks = slides.build(
            _notebook_dir(args.notebooks),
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

    written = editions.write_student_edition(_notebook_dir(args.notebooks), Path(args.outdir))
    print(f"wrote {len(written)} student notebooks to {args.outdir}")
    return 0


def _size(text: str) -> int:
    """Parse a byte count such as ``1G``, ``512M`` or ``1073741824``."""
    units = {"K": 1 << 10, "M": 1 << 20, "G": 1 << 30}
    try:
        if text[-1:].upper() in units:
            return int(float(text[:-1]) * units[text[-1].upper()])
        return int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"--memory: expected a size such as 1G or 512M, got {text!r}"
        ) from None


def _grade(args: argparse.Namespace) -> int:
    from lecture12 import grade

    try:
        rows = grade.grade(
            args.submissions,
            args.out,
            notebooks=args.notebooks,
            timeout=args.timeout,
            memory=args.memory,
            jobs=args.jobs,
            log=print,
        )
    except (grade.GradeError, ValueError) as error:
        raise SystemExit(f"lecture12 grade: {error}") from None
    print(f"wrote {Path(args.out) / 'grades.csv'} ({len(rows)} rows)")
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
    parser.add_argument("--notebooks", metavar="DIR", help="the course notebooks (default: the bundled ones)")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")

    lab = sub.add_parser("lab", help="open the course in JupyterLab")
    lab.add_argument("--no-browser", action="store_true", help="do not open a browser (remote/headless)")
    lab.add_argument("--ip", default="127.0.0.1", help="address to listen on with --no-browser")
    lab.add_argument("--port", type=int, help="port for the Jupyter server")
    lab.set_defaults(func=_lab)

    slides = sub.add_parser("slides", help="build a reveal.js deck for each chapter into OUTDIR")
    slides.add_argument("outdir", help="folder for the decks and their index.html")
    slides.add_argument(
        "--chapters", nargs="+", type=int, metavar="N", help="only these chapter numbers (default: all)"
    )
    slides.add_argument("--show-solutions", action="store_true", help="include exercise solutions")
    slides.set_defaults(func=_slides)

    student = sub.add_parser("student", help="write the student edition (solutions removed) into OUTDIR")
    student.add_argument("outdir", help="folder for the student notebooks")
    student.set_defaults(func=_student)

    grade = sub.add_parser("grade", help="grade a class's notebooks into OUTDIR (grades.csv, feedback)")
    grade.add_argument("submissions", help="one folder per student, or an nbgrader submitted/ tree")
    grade.add_argument("--out", required=True, metavar="OUTDIR", help="folder for grades.csv and feedback")
    grade.add_argument("--timeout", type=float, default=10.0, help="seconds per exercise (default 10)")
    grade.add_argument("--memory", type=_size, default=1 << 30, help="memory per exercise (default 1G)")
    grade.add_argument("--jobs", type=int, help="students graded at once (default: the CPUs)")
    grade.set_defaults(func=_grade)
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
