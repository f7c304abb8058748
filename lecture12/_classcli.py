"""The ``lecture12`` commands of a class: ``hub``, ``grade``, ``collect``, ``return``, ``report``, ``review``.

Each handler takes the parsed arguments and returns the exit code; a problem the instructor can fix ends
the command with a one-line message (``SystemExit``), never a traceback. Their parsers are in
:mod:`lecture12._classargs`, which also gives each handler ``args.notebook_folder``: how the command finds
the instructor notebooks (:mod:`lecture12.cli`'s rule).
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

__all__ = [
    "collect",
    "grade",
    "hub",
    "limit_defaults",
    "report",
    "return_feedback",
    "review",
    "size",
]


def hub(args: argparse.Namespace) -> int:
    from lecture12.hub import accounts, course, launch

    try:
        if args.remove_users or args.publish:
            state = Path(args.state) if args.state else launch.default_state()
            if args.publish:
                commit = course.publish(
                    args.notebook_folder(args.notebooks, "lecture12 hub"), state / "course.git"
                )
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
            notebooks=args.notebook_folder(args.notebooks, "lecture12 hub"),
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
            disk_limit=args.disk_limit,
            files_limit=args.files_limit,
        )
        return launch.run_hub(settings)
    except launch.HubError as error:
        raise SystemExit(f"lecture12 hub: {error}") from None


def limit_defaults() -> tuple[str, str, str]:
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


def size(text: str) -> int:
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


def grade(args: argparse.Namespace) -> int:
    from lecture12 import grade
    from lecture12.untrusted import printable

    try:
        rows = grade.grade(
            args.submissions,
            args.out,
            notebooks=args.notebook_folder(args.notebooks, "lecture12 grade"),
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


def collect(args: argparse.Namespace) -> int:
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


def return_feedback(args: argparse.Namespace) -> int:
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


def report(args: argparse.Namespace) -> int:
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


def review(args: argparse.Namespace) -> int:
    from lecture12 import review
    from lecture12.untrusted import printable

    notebooks = None
    if args.submissions:
        notebooks = args.notebook_folder(args.notebooks, "lecture12 review")
    try:
        review.serve(
            args.graded,
            submissions=args.submissions,
            notebooks=notebooks,
            layout=args.layout,
            port=args.port,
            log=_log_line,
        )
    except review.ReviewError as error:
        raise SystemExit(f"lecture12 review: {printable(error, 2000)}") from None
    except OSError as error:  # the port is taken, or the gradebook could not be written
        raise SystemExit(f"lecture12 review: {printable(error, 2000)}") from None
    return 0
