"""The parsers of the class's commands (``hub``, ``grade``, ``collect``, ``return``, ``report``, ``review``).

Their handlers are in :mod:`lecture12._classcli`; :mod:`lecture12.cli` adds these to the ``lecture12``
command.
"""

from __future__ import annotations

from lecture12 import _classcli, _help
from lecture12._classcli import limit_defaults, size

#: how a submissions folder may be laid out, for grade and review (lecture12.grade.inputs checks the same
#: names; not imported from there, so that `lecture12 --help` does not load the grader)
LAYOUTS = ("auto", "folders", "nbgrader")

__all__ = ["add_commands"]


def add_commands(sub, *, notebook_folder) -> None:
    """Add the class's commands to ``sub`` (the ``lecture12`` command's subparsers).

    ``notebook_folder(path, command)`` finds the instructor notebooks; each handler gets it as
    ``args.notebook_folder``.
    """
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
    memory, cpus, tasks = limit_defaults()
    hub.add_argument(
        "--memory-limit",
        type=size,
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
        "--disk-limit",
        type=size,
        metavar="SIZE",
        help="disk for one student's home: a user quota where --home-root's file system keeps them, else an "
        "ext4 file system of its own per home; default: half the free space shared by the class, 256M..2G",
    )
    hub.add_argument(
        "--files-limit",
        type=int,
        default=1024,
        metavar="N",
        help="open files per process of a student (RLIMIT_NOFILE) (default: %(default)s)",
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
    hub.set_defaults(func=_classcli.hub, notebook_folder=notebook_folder)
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
    grade.add_argument("--memory", type=size, default=1 << 30, help="memory per exercise (default 1G)")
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
        choices=LAYOUTS,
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
    grade.set_defaults(func=_classcli.grade, notebook_folder=notebook_folder)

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
        "--cap", type=size, default=50 << 20, help="bytes copied per student at most (default 50M)"
    )
    collect.set_defaults(func=_classcli.collect, notebook_folder=notebook_folder)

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
    give.set_defaults(func=_classcli.return_feedback, notebook_folder=notebook_folder)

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
    report.set_defaults(func=_classcli.report, notebook_folder=notebook_folder)

    review = sub.add_parser("review", **_help.REVIEW)
    review.add_argument("graded", metavar="GRADED", help="the folder `lecture12 grade --out` wrote")
    review.add_argument(
        "--submissions",
        metavar="DIR",
        help="what was graded (as given to `lecture12 grade`), to show each exercise's code",
    )
    review.add_argument(
        "--layout",
        choices=LAYOUTS,
        default="auto",
        help="how --submissions is laid out, as for `lecture12 grade` (default auto)",
    )
    review.add_argument("--port", type=int, default=0, help="port on 127.0.0.1 (default: a free one)")
    review.set_defaults(func=_classcli.review, notebook_folder=notebook_folder)
