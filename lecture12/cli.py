"""The ``lecture12`` command: open the course, build slides, write the student edition."""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

from lecture12 import _help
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


def _hub(args: argparse.Namespace) -> int:
    from lecture12.hub import accounts, course, launch

    try:
        if args.remove_users or args.publish:
            state = Path(args.state) if args.state else launch.default_state()
            if args.publish:
                commit = course.publish(_notebook_dir(args.notebooks, "lecture12 hub"), state / "course.git")
                print(f"published {commit}" if commit else "the student edition is unchanged")
                print(
                    "students get it when their server next starts (or when they follow the nbgitpuller link)"
                )
            if args.remove_users:
                print(
                    f"removed Unix users: {', '.join(accounts.remove_created_users(state / 'hub')) or 'none'}"
                )
            return 0
        settings = launch.settings_from(
            notebooks=_notebook_dir(args.notebooks, "lecture12 hub"),
            ip=args.ip,
            port=args.port,
            roster=Path(args.roster) if args.roster else None,
            instructor=args.instructor,
            demo=args.demo,
            state_dir=Path(args.state) if args.state else None,
            home_root=Path(args.home_root),
            python=args.python,
            proxy=args.proxy,
            cull_idle=args.cull_idle,
            cull_every=args.cull_every,
            api_token_file=args.api_token_file,
            singleuser_args=args.singleuser_arg,
            ssl_cert=args.ssl_cert,
            ssl_key=args.ssl_key,
            memory_limit=args.memory_limit,
            cpu_limit=args.cpu_limit,
            tasks_limit=args.tasks_limit,
        )
        return launch.run_hub(settings)
    except launch.HubError as error:
        raise SystemExit(f"lecture12 hub: {error}") from None


def _limit_defaults() -> tuple[str, str, str]:
    """Say the hub's default limits on this box for ``--help``: for a class of 10, and of 40."""
    try:
        from lecture12.hub.limits import default_limits

        ten, forty = default_limits(10), default_limits(40)
    except OSError:
        return ("unknown here",) * 3
    return (
        f"here: {ten[0] / 2**30:.1f}G for 10 students, {forty[0] / 2**30:.1f}G for 40",
        f"here: {ten[1]:g}",
        f"here: {ten[2]} for 10, {forty[2]} for 40",
    )


def _size(text: str) -> int:
    """Parse a byte count such as ``1G``, ``512M`` or ``1073741824``."""
    units = {"K": 1 << 10, "M": 1 << 20, "G": 1 << 30}
    try:
        if text[-1:].upper() in units:
            return int(float(text[:-1]) * units[text[-1].upper()])
        return int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a size such as 1G or 512M, got {text!r}") from None


def _log_line(text: str) -> None:
    """Print a line of the run's log at once, whatever the terminal (the grader escaped the text already).

    The seed comes first, so it is on screen whatever happens next; a terminal that cannot show a
    character gets its escape, and a closed pipe or a full disk behind stdout stops only the printing,
    never the grading or the reports.
    """
    try:
        try:
            print(text, flush=True)
        except UnicodeEncodeError:
            encoding = sys.stdout.encoding or "ascii"
            print(text.encode(encoding, "backslashreplace").decode(encoding), flush=True)
    except OSError:  # a closed pipe (BrokenPipeError) or a full disk
        pass


def _grade(args: argparse.Namespace) -> int:
    from lecture12 import grade
    from lecture12.untrusted import printable

    try:
        rows = grade.grade(
            args.submissions,
            args.out,
            notebooks=_notebook_dir(args.notebooks, "lecture12 grade"),
            cpu=args.cpu,
            wall=args.wall,
            memory=args.memory,
            processes=args.processes,
            jobs=args.jobs,
            seed=args.seed,
            sandbox=not args.no_sandbox,
            layout=args.layout,
            allow_shared_out=args.allow_shared_out,
            trusted_cpu=args.trusted_cpu,
            log=_log_line,
        )
    except (grade.GradeError, ValueError) as error:
        raise SystemExit(f"lecture12 grade: {printable(error, 2000)}") from None
    except OSError as error:  # the gradebook could not be written (the seed is in the log already)
        raise SystemExit(f"lecture12 grade: cannot write OUTDIR: {printable(error, 2000)}") from None
    _log_line(f"wrote {printable(Path(args.out) / 'grades.csv')} ({len(rows)} rows)")
    return 0


def _collect(args: argparse.Namespace) -> int:
    from lecture12.hub import collect, launch

    try:
        deadline = collect.parse_time(args.deadline, "--deadline") if args.deadline else None
        late_until = collect.parse_time(args.late_until, "--late-until") if args.late_until else None
        if args.student:
            students = [collect.Student.of(name) for name in args.student]
        else:
            state = Path(args.state) if args.state else launch.default_state()
            students = collect.class_students(state / "hub")
            if not students:
                raise collect.CollectError(
                    f"--state {state}: the hub has created no students (or pass --student)"
                )
        manifest = collect.collect(
            args.out, students, deadline=deadline, late_until=late_until, cap=args.cap, log=print
        )
    except collect.CollectError as error:
        raise SystemExit(f"lecture12 collect: {error}") from None
    from lecture12.untrusted import printable

    print(
        f"wrote {printable(Path(args.out) / 'manifest.json')}; "
        f"grade with: lecture12 grade {printable(Path(args.out) / collect.GRADED)} --out GRADED_OUT"
    )
    return 0 if manifest else 1


def _return(args: argparse.Namespace) -> int:
    from lecture12.hub import handback, launch
    from lecture12.report import ReportError
    from lecture12.untrusted import printable

    if os.geteuid() != 0:
        raise SystemExit("lecture12 return: must run as root (it writes as each student)")
    if not args.timeout > 0:
        raise SystemExit(
            f"lecture12 return: --timeout must be a positive number of seconds, got {args.timeout}"
        )
    try:
        problems = handback.return_feedback(
            args.graded_out,
            state=Path(args.state) if args.state else launch.default_state(),
            collection=args.collection,
            timeout=args.timeout,
            log=print,
        )
    except (ReportError, OSError, ValueError) as error:
        raise SystemExit(f"lecture12 return: {printable(error)}") from None
    missed = [name for name, said in problems.items() if said]
    if missed:
        print(f"lecture12 return: {len(missed)} of {len(problems)} students did not get all their feedback")
    return 1 if missed else 0


def _report(args: argparse.Namespace) -> int:
    from lecture12 import report, untrusted

    umask = os.umask(0o077)  # the page and the exports hold every student's grades: the instructor's alone
    try:
        page = report.build_report(
            args.graded_out,
            out=args.out,
            collection=args.collection,
            quiz_records=args.quiz_records,
            allow_shared_out=args.allow_shared_out,
            log=print,
        )
    except report.ReportError as error:
        raise SystemExit(f"lecture12 report: {untrusted.printable(error, 2000)}") from None
    finally:
        os.umask(umask)
    print(f"wrote {untrusted.printable(page)} (and canvas.csv, moodle.csv beside it)")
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

    hub = sub.add_parser(
        "hub",
        help="serve the course to a class with JupyterHub (each student their own Unix user; needs root)",
        description=(
            "Start a JupyterHub for a class on this machine, through configurable-http-proxy. Each student "
            "gets their own copy of the student edition on first login (nbgitpuller), runs as their own Unix "
            "user with a private home, and idle servers are culled. Ctrl-C stops everything."
        ),
    )
    who = hub.add_mutually_exclusive_group()
    who.add_argument(
        "--roster",
        metavar="FILE",
        help="one user name a line; the hub makes each an account with a first secret, listed for you in a "
        "file only root can read",
    )
    who.add_argument(
        "--demo",
        type=int,
        metavar="N",
        help="make student1..N with one random password, printed once (loopback --ip only)",
    )
    hub.add_argument("--instructor", metavar="NAME", help="an admin user (the JupyterHub admin panel)")
    hub.add_argument(
        "--ip",
        default="127.0.0.1",
        help="address the class connects to (default: %(default)s); any other needs --ssl-cert/--ssl-key",
    )
    hub.add_argument("--ssl-cert", metavar="FILE", help="TLS certificate (PEM) for JupyterHub's https")
    hub.add_argument("--ssl-key", metavar="FILE", help="the certificate's private key (PEM)")
    memory, cpus, tasks = _limit_defaults()
    hub.add_argument(
        "--memory-limit",
        type=_size,
        metavar="SIZE",
        help="RAM for all of one student's processes (no swap); default: 9/10 of this box's RAM shared by "
        f"the class, 512M..4G ({memory})",
    )
    hub.add_argument(
        "--cpu-limit",
        type=float,
        metavar="CORES",
        help=f"cores' worth of CPU per student, weighed equally; default: a quarter of the cores, "
        f">= 0.5 ({cpus})",
    )
    hub.add_argument(
        "--tasks-limit",
        type=int,
        metavar="N",
        help=f"threads and processes per student; default: threads-max/(4 x class), 128..512 ({tasks})",
    )
    hub.add_argument(
        "--port", type=int, default=8000, help="port the class connects to (default: %(default)s)"
    )
    hub.add_argument(
        "--cull-idle",
        type=int,
        default=3600,
        metavar="SECONDS",
        help="stop a server idle this long; 0 never (default: %(default)s)",
    )
    hub.add_argument(
        "--cull-every",
        type=int,
        default=300,
        metavar="SECONDS",
        help="how often the culler looks (default: %(default)s)",
    )
    hub.add_argument("--state", metavar="DIR", help="the hub's database, config and course repository")
    hub.add_argument("--home-root", default="/home", metavar="DIR", help="where student homes are made")
    hub.add_argument(
        "--python", metavar="PATH", help="the students' interpreter (default: the `make hub-env` venv)"
    )
    hub.add_argument("--proxy", metavar="PATH", help="configurable-http-proxy (default: ./node_modules)")
    hub.add_argument(
        "--api-token-file", metavar="FILE", help="register an API token for scripts (tests, benchmarks)"
    )
    hub.add_argument(
        "--singleuser-arg",
        action="append",
        default=[],
        metavar="OPTION",
        help="an extra option for every student's server (repeatable), e.g. --ServerApp.terminals_enabled=0",
    )
    hub.add_argument(
        "--publish",
        action="store_true",
        help="publish the current student edition to a running hub's course repository and exit",
    )
    hub.add_argument(
        "--remove-users", action="store_true", help="delete the Unix users the hub created, and exit"
    )
    hub.set_defaults(func=_hub)
    grade = sub.add_parser("grade", help="grade a class's notebooks into OUTDIR (grades.csv, feedback)")
    grade.add_argument("submissions", help="one folder per student, or an nbgrader submitted/ tree")
    grade.add_argument("--out", required=True, metavar="OUTDIR", help="folder for grades.csv and feedback")
    grade.add_argument(
        "--cpu",
        "--timeout",
        type=int,
        default=10,
        help="CPU seconds per exercise (default 10; load-independent)",
    )
    grade.add_argument(
        "--wall",
        type=float,
        default=60.0,
        help="wall-clock cap per exercise, against sleeping (default 60 s)",
    )
    grade.add_argument("--memory", type=_size, default=1 << 30, help="memory per exercise (default 1G)")
    grade.add_argument(
        "--processes", type=int, default=64, help="processes and threads per exercise (default 64)"
    )
    grade.add_argument("--jobs", type=int, help="sandboxes run at once (default: the CPUs)")
    grade.add_argument(
        "--seed", type=int, help="seed of the hidden cases (default: random, printed only in the run's log)"
    )
    grade.add_argument(
        "--no-sandbox",
        action="store_true",
        help="run student code WITHOUT isolation (bubblewrap); only for code you trust; warns every run",
    )
    grade.add_argument(
        "--layout",
        choices=("auto", "folders", "nbgrader"),
        default="auto",
        help="SUBMISSIONS is one folder per student (folders), or an nbgrader course or its submitted/ "
        "(nbgrader); default auto: nbgrader's only when SUBMISSIONS is named submitted, or holds submitted/ "
        "and no student folder with course notebooks",
    )
    grade.add_argument(
        "--trusted-cpu",
        type=float,
        default=20.0,
        metavar="SECONDS",
        help="CPU seconds the grader itself may spend on one student's chapter (reading it, checking it); "
        "past them that chapter is an error with the reason (default 20)",
    )
    grade.add_argument(
        "--allow-shared-out",
        action="store_true",
        help="write into an existing OUTDIR that others can read (refused by default; a new one is 0700)",
    )
    grade.set_defaults(func=_grade)

    collect = sub.add_parser(
        "collect",
        help="collect every student's ~/lecture12 at a deadline into OUT (instructor-only) for grading",
        description=(
            "Wait for the deadline by this machine's clock, then copy each student's course folder into OUT "
            "(mode 0700) with a manifest (sha256, size, the time the hub took each file). Links, devices "
            "and files the student does not own are refused, and listed. With --late-until, a second "
            "snapshot then; a student whose notebooks changed is graded from it and reported late."
        ),
    )
    collect.add_argument("out", metavar="OUT", help="a new or empty folder")
    collect.add_argument("--deadline", metavar="ISO", help="e.g. 2026-12-17T14:00Z (default: now)")
    collect.add_argument("--late-until", metavar="ISO", help="take a late snapshot then (late work allowed)")
    collect.add_argument("--state", metavar="DIR", help="the hub's state folder (its students)")
    collect.add_argument(
        "--student",
        action="append",
        metavar="USER",
        help="collect this Unix user (repeatable; default: the hub's)",
    )
    collect.add_argument(
        "--cap", type=_size, default=50 << 20, help="bytes copied per student at most (default 50M)"
    )
    collect.set_defaults(func=_collect)

    give = sub.add_parser(
        "return",
        help="write each student's feedback into ~/lecture12/feedback/ as that student (mode 0600)",
    )
    give.add_argument("graded_out", metavar="GRADED_OUT", help="the folder `lecture12 grade --out` wrote")
    give.add_argument("--collection", metavar="DIR", help="the folder `lecture12 collect` wrote (late work)")
    give.add_argument(
        "--state", metavar="DIR", help="the hub's state folder: only the students it made are written to"
    )
    give.add_argument(
        "--timeout",
        type=float,
        default=10.0,
        metavar="SECONDS",
        help="how long one student's writer may take before it is killed (default 10)",
    )
    give.set_defaults(func=_return)

    report = sub.add_parser(
        "report",
        help="the class report of a graded class (report.html) and its Canvas and Moodle exports",
    )
    report.add_argument("graded_out", metavar="GRADED_OUT", help="the folder `lecture12 grade --out` wrote")
    report.add_argument(
        "--out", metavar="DIR", help="where report.html and the exports go (default GRADED_OUT)"
    )
    report.add_argument(
        "--collection",
        metavar="DIR",
        help="the folder `lecture12 collect` wrote: late work, and each student's quiz-records.jsonl",
    )
    report.add_argument(
        "--quiz-records",
        action="append",
        default=[],
        metavar="FILE",
        help="the hub's own quiz records, JSON Lines (repeatable); a bad line is skipped and listed",
    )
    report.add_argument(
        "--allow-shared-out",
        action="store_true",
        help="write into an existing folder that others can read or another user owns (refused by default: "
        "the report holds every student's grades)",
    )
    report.set_defaults(func=_report)
    _help.describe_grade(sub.choices["grade"])
    for name in ("lab", "slides", "student", "grade", "hub"):  # also accepted after the command's name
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
