"""The class loop, timed: collect, grade, return and report for a synthetic class of real Unix users, and
nbgrader's exchange (``submit``, then the instructor's ``collect`` + ``autograde`` + ``generate_feedback``)
on the first students of the same class, in the same run. Needs root (it makes and removes the users; run it
under the hub lock: ``flock /tmp/l12-hub.lock python benchmarks/class_loop.py``).

The class is ``benchmarks/grade_class.py``'s (the grading bank's mix, seed 12), one course folder per user,
with a quiz-records file each. Every step of ours runs as the ``lecture12`` command in a child process, and
its peak memory is that child's (and its descendants') maximum RSS from ``wait4``. nbgrader's steps run the
same way, one command per chapter. Its ``submit`` is the students' side and is not counted.

With ``--hostile F`` (e.g. 0.05), the loop runs first on the honest class; then every
``round(1 / F)``-th student plants every trick of :func:`plant_hostile` in their course folder (20,000 empty
folders and 30,000 empty files, a chain of 1,100 nested folders and one of 25 folders with 200-character
names, links to ``/etc/shadow`` and to a classmate's home, a FIFO for a notebook, 2 MB of bad quiz-record
lines, and a FIFO for a feedback file that ``return`` would write). collect, return and report run
``--repeat`` times on each side, and each step's median CPU ratio (hostile / honest) is printed. ``grade``
runs once, on the honest class (both sides' ``return`` and ``report`` use that grading): what the tricks
cost the grader is measured by grade_class.py. ``--nbgrader-students 0`` leaves nbgrader out.

Usage: ``python benchmarks/class_loop.py [--students 200] [--nbgrader-students 20] [--chapters 3]
[--hostile 0.05] [--repeat 3]``
"""

from __future__ import annotations

import argparse
import json
import os
import random
import secrets
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))  # the checkout: benchmarks and tests.support as packages

from benchmarks.grade_class import build_class  # noqa: E402
from lecture12.chapter import course_notebooks  # noqa: E402
from lecture12.hub import accounts  # noqa: E402
from lecture12.hub.course import COURSE_FOLDER  # noqa: E402

LECTURE12 = [sys.executable, "-m", "lecture12.cli"]
ENV = dict(os.environ, OPENBLAS_NUM_THREADS="1", MPLBACKEND="Agg")


#: runs the command under a small interpreter and reports the largest process's peak RSS and the CPU time of
#: it and its descendants (measured from the benchmark process itself, a fork would inherit its 170 MiB)
_WRAP = """import json, resource, subprocess, sys
done = subprocess.run(sys.argv[2:], stdout=subprocess.DEVNULL)
usage = resource.getrusage(resource.RUSAGE_CHILDREN)
with open(sys.argv[1], "w") as out:
    json.dump([usage.ru_maxrss, usage.ru_utime + usage.ru_stime, done.returncode], out)
"""


def timed(command: list[str], *, cwd=None, env=None) -> tuple[float, float, int, float]:
    """Run ``command``; return (wall seconds, peak RSS in MiB of its largest process, exit status, CPU
    seconds of it and its descendants)."""
    with tempfile.NamedTemporaryFile(suffix=".json") as report:
        start = time.perf_counter()
        done = subprocess.run(
            ["/usr/bin/python3", "-c", _WRAP, report.name, *command],
            cwd=cwd,
            env=env or ENV,
            stderr=subprocess.PIPE,
            text=True,
        )
        seconds = time.perf_counter() - start
        maxrss, cpu, status = json.loads(Path(report.name).read_text())
    if status not in (0, 1) or done.returncode:
        print(f"  {' '.join(command[:4])}... exited {status}: {done.stderr[-400:]}")
    return seconds, maxrss / 1024, status, cpu


def quiz_lines(student: str, rng: random.Random) -> str:
    lines = []
    for chapter in range(10):
        questions = json.loads((ROOT / "lecture12" / "quizzes" / f"chapter_{chapter:02d}.json").read_text())
        for index, question in enumerate(questions["questions"]):
            choice = rng.choice([question["answer"]] * 2 + [0, 1, 2, 3])
            lines.append(
                json.dumps(
                    dict(
                        student=student,
                        chapter=chapter,
                        question=index,
                        choice=choice,
                        correct=choice == question["answer"],
                        first=True,
                        time="2026-12-17T10:00:00Z",
                    )
                )
            )
    return "\n".join(lines) + "\n"


def _chain(folder: int, name: str, depth: int, leaf: str) -> None:
    """Make ``depth`` nested folders ``name`` below the open ``folder`` (by descriptors: past PATH_MAX)."""
    fd = os.dup(folder)
    try:
        for _ in range(depth):
            os.mkdir(name, dir_fd=fd)
            below = os.open(name, os.O_RDONLY | os.O_DIRECTORY, dir_fd=fd)
            os.close(fd)
            fd = below
        os.close(os.open(leaf, os.O_CREAT | os.O_WRONLY, 0o644, dir_fd=fd))
    finally:
        os.close(fd)


def plant_hostile(course: Path, neighbour: Path) -> None:
    """Every trick of tests/test_loop_hostile.py's attackers at once, in one course folder (run as its
    student)."""
    for number in range(20_000):
        (course / f"f{number:05d}").mkdir()
    for number in range(30_000):
        (course / f"n{number:05d}").touch()
    folder = os.open(course, os.O_RDONLY | os.O_DIRECTORY)
    try:
        _chain(folder, "d", 1100, "x.ipynb")
        _chain(folder, "c" * 200, 25, "deep.ipynb")
    finally:
        os.close(folder)
    os.symlink("/etc/shadow", course / "shadow.ipynb")
    os.symlink(neighbour, course / "neighbour")
    (course / "04_stability.ipynb").unlink(missing_ok=True)
    os.mkfifo(course / "04_stability.ipynb")
    (course / "quiz-records.jsonl").write_bytes(b'\x1b[2J{"student": "\x1b]52;c;eA==\x07"}\n' * 60_000)
    (course / "feedback").mkdir(exist_ok=True)  # the honest run's `return` may have made it
    (course / "feedback" / "03_pid.md").unlink(missing_ok=True)
    os.mkfifo(course / "feedback" / "03_pid.md")


def _plant_as(entry, course: Path, neighbour: Path) -> None:
    """Run :func:`plant_hostile` in a child that has become the student, so everything planted is theirs."""
    pid = os.fork()
    if pid == 0:
        code = 1
        try:
            os.setgroups([])
            os.setgid(entry.pw_gid)
            os.setuid(entry.pw_uid)
            plant_hostile(course, neighbour)
            code = 0
        finally:
            os._exit(code)
    _, status = os.waitpid(pid, 0)
    if status:
        raise RuntimeError(f"planting the tricks of {entry.pw_name} failed (wait status {status})")


def make_users(class_dir: Path, base: Path, count: int) -> list:
    """One Unix user per synthetic student, their notebooks in ~/lecture12 (owned by them)."""
    tag = secrets.token_hex(2)
    rng = random.Random(3)
    users = []
    for number, folder in enumerate(sorted(class_dir.iterdir())[:count]):
        entry, _ = accounts.ensure_user(
            f"l12b{tag}-{number:03d}", home_root=base / "home", state_dir=base / "state" / "hub"
        )
        course = Path(entry.pw_dir) / COURSE_FOLDER
        shutil.copytree(folder, course)
        (course / "quiz-records.jsonl").write_text(quiz_lines(entry.pw_name, rng))
        for path in [course, *course.rglob("*")]:
            os.chown(path, entry.pw_uid, entry.pw_gid)
        users.append((folder.name, entry))
    return users


def plant_class(users, hostile: float, base: Path) -> int:
    """Every ``round(1 / hostile)``-th student plants :func:`plant_hostile`; return how many did."""
    every = round(1 / hostile)
    for number, (_, entry) in enumerate(users):
        if number % every == every - 1:
            neighbour = Path(users[number - 1][1].pw_dir) if number else base
            _plant_as(entry, Path(entry.pw_dir) / COURSE_FOLDER, neighbour)
    return len(users) // every


def nbgrader_loop(work: Path, users, chapters: list[int], timeout: int) -> dict:
    """nbgrader's exchange for ``users`` x ``chapters``; the instructor's steps timed."""
    course = work / "nbgrader-course"
    exchange = work / "exchange"
    exchange.mkdir(mode=0o777)
    exchange.chmod(0o777)
    config = (
        "c = get_config()\nc.CourseDirectory.course_id = 'bench'\n"
        f"c.Exchange.root = {str(exchange)!r}\nc.ExecutePreprocessor.timeout = {timeout}\n"
    )
    (course / "source").mkdir(parents=True)
    (course / "nbgrader_config.py").write_text(config)
    nbgrader = [sys.executable, "-m", "nbgrader"]
    path = os.pathsep.join([str(Path(sys.executable).parent), os.environ.get("PATH", "")])
    env = dict(ENV, PATH=path)
    paths = course_notebooks()
    notebooks = 0
    for number in chapters:
        source = paths[number]
        (course / "source" / source.stem).mkdir()
        shutil.copy(source, course / "source" / source.stem / source.name)
        subprocess.run([*nbgrader, "db", "assignment", "add", source.stem], cwd=course, env=env, check=True)
        subprocess.run(
            [*nbgrader, "generate_assignment", source.stem, "--force"], cwd=course, env=env, check=True
        )
        subprocess.run(
            [*nbgrader, "release_assignment", source.stem, "--force"], cwd=course, env=env, check=True
        )
        for name, entry in users:
            submitted = Path(entry.pw_dir) / COURSE_FOLDER / source.name
            if not submitted.is_file():  # missing, or a hostile student's FIFO
                continue
            home = work / "nbgrader-students" / name
            (home / source.stem).mkdir(parents=True, exist_ok=True)
            (home / "nbgrader_config.py").write_text(config)
            shutil.copy(submitted, home / source.stem / source.name)
            subprocess.run(
                [*nbgrader, "submit", source.stem, "--course", "bench", f"--student={name}"],
                cwd=home,
                env=dict(env, USER=name, LOGNAME=name),
                check=True,
                capture_output=True,
            )
            notebooks += 1
    steps = {}
    # --create: the students are not in nbgrader's database yet (autograde skips them without it)
    for step, extra in (
        ("collect", []),
        ("autograde", ["--create", "--force"]),
        ("generate_feedback", ["--force"]),
    ):
        seconds, peak, cpu = 0.0, 0.0, 0.0
        for number in chapters:
            took, rss, _, used = timed([*nbgrader, step, paths[number].stem, *extra], cwd=course, env=env)
            seconds, peak, cpu = seconds + took, max(peak, rss), cpu + used
        steps[step] = (seconds, peak, 0, cpu)
    graded = len(list((course / "autograded").glob("*/*/*.ipynb")))
    feedback = len(list((course / "feedback").glob("*/*/*.html")))
    print(f"  nbgrader: {notebooks} submitted, {graded} autograded, {feedback} feedback files")
    return {"steps": steps, "notebooks": notebooks}


def our_loop(work: Path, users, label: str, graded: Path | None = None) -> dict:
    """collect, grade, return and report; with ``graded``, that grading is used (grade is not run)."""
    out = work / f"collected-{label}"
    students = [arg for _, entry in users for arg in ("--student", entry.pw_name)]
    steps = {}
    steps["collect"] = timed([*LECTURE12, "collect", str(out), *students])
    if graded is None:
        graded = work / f"graded-{label}"
        steps["grade"] = timed([*LECTURE12, "grade", str(out / "submissions"), "--out", str(graded)])
    steps["return"] = timed(
        [*LECTURE12, "return", str(graded), "--collection", str(out), "--state", str(work / "state")]
    )
    steps["report"] = timed([*LECTURE12, "report", str(graded), "--collection", str(out)])
    notebooks = sum(1 for _ in (out / "submissions").glob("*/*.ipynb"))
    return {"steps": steps, "notebooks": notebooks, "graded": graded}


def print_steps(title: str, run: dict) -> None:
    print(title)
    for step, (seconds, peak, status, cpu) in run["steps"].items():
        print(f"  {step:18s} {seconds:7.1f} s wall {cpu:6.1f} s CPU peak RSS {peak:4.0f} MiB exit {status}")


def hostile_run(work: Path, users, hostile: float, graded: Path, repeat: int) -> None:
    """collect, return and report ``repeat`` times on the honest class, then as many times after the
    tricks are planted (the grading reused); print each step's median CPU and the ratio."""
    runs = {"honest": [], "hostile": []}
    for kind in runs:
        if kind == "hostile":
            planted = plant_class(users, hostile, work)
            print(f"{planted} students planted their tricks")
        print(f"load average before the {kind} runs: {os.getloadavg()}")
        for number in range(repeat):
            runs[kind].append(our_loop(work, users, f"{kind}-{number}", graded=graded))
            print_steps(f"{kind} run {number + 1} of {repeat} (grading reused):", runs[kind][-1])
    print(f"load average after: {os.getloadavg()}")
    for step in ("collect", "return", "report"):
        honest, attacked = (statistics.median(run["steps"][step][3] for run in runs[kind]) for kind in runs)
        ratio = attacked / honest
        print(f"  {step:8s} median CPU hostile / honest: {attacked:.2f} / {honest:.2f} s = {ratio:.3f}")


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--students", type=int, default=200)
    parser.add_argument("--nbgrader-students", type=int, default=20)
    parser.add_argument("--chapters", type=int, nargs="+", default=[3], help="chapters nbgrader grades")
    parser.add_argument("--timeout", type=int, default=10)
    parser.add_argument("--hostile", type=float, default=0.0, help="fraction of the class planting tricks")
    parser.add_argument("--repeat", type=int, default=3, help="runs of each side of the hostile comparison")
    args = parser.parse_args(argv)
    if not 0 <= args.hostile <= 1:
        parser.error(f"--hostile must be a fraction from 0 to 1, got {args.hostile}")
    if args.repeat < 1:
        parser.error(f"--repeat must be at least 1, got {args.repeat}")
    if os.geteuid() != 0:
        raise SystemExit("class_loop.py: run as root (it makes Unix users)")
    work = Path(tempfile.mkdtemp(prefix="lecture12-loop-"))
    work.chmod(0o755)
    try:
        build_class(work / "class", args.students)
        (work / "state" / "hub").mkdir(mode=0o700, parents=True)
        start = time.perf_counter()
        users = make_users(work / "class", work, args.students)
        print(f"{len(users)} Unix users with their course folders in {time.perf_counter() - start:.1f} s")
        print(f"load average before: {os.getloadavg()}")
        whole = our_loop(work, users, "class")
        title = f"lecture12, {len(users)} students x 10 chapters ({whole['notebooks']} notebooks):"
        print_steps(title, whole)
        if args.hostile:
            hostile_run(work, users, args.hostile, whole["graded"], args.repeat)
        subset = users[: args.nbgrader_students]
        if not subset:
            return 0
        theirs = nbgrader_loop(work, subset, args.chapters, args.timeout)
        ours = whole if len(subset) == len(users) else our_loop(work, subset, "subset")
        print(
            f"same {len(subset)} students: nbgrader on chapters {args.chapters} "
            f"({theirs['notebooks']} notebooks)"
        )
        for step, (seconds, peak, _, cpu) in theirs["steps"].items():
            print(f"  nbgrader {step:18s} {seconds:7.1f} s wall {cpu:7.1f} s CPU  peak RSS {peak:6.0f} MiB")
        print(f"  lecture12 on those students, all 10 chapters ({ours['notebooks']} notebooks):")
        for step, (seconds, peak, _, cpu) in ours["steps"].items():
            print(f"  lecture12 {step:17s} {seconds:7.1f} s wall {cpu:7.1f} s CPU  peak RSS {peak:6.0f} MiB")
        ours_total = sum(ours["steps"][step][0] for step in ("collect", "grade", "return"))
        theirs_total = sum(step[0] for step in theirs["steps"].values())
        print(
            f"  per notebook, collect+grade+return: "
            f"lecture12 {ours_total / ours['notebooks'] * 1000:.0f} ms, nbgrader collect+autograde+"
            f"generate_feedback {theirs_total / theirs['notebooks'] * 1000:.0f} ms: "
            f"{theirs_total / theirs['notebooks'] / (ours_total / ours['notebooks']):.1f}x"
        )
        print(f"load average after: {os.getloadavg()}")
    finally:
        removed = accounts.remove_created_users(work / "state" / "hub")
        shutil.rmtree(work, ignore_errors=True)
        print(f"removed {len(removed)} users")
    return 0


if __name__ == "__main__":
    sys.exit(main())
