"""Grade a synthetic class with `lecture12 grade`, and a subset of it with nbgrader, in the same run.

The class: STUDENTS students x every chapter, built from the student edition with the grading bank's
submissions (tests/support/grade_bank.py) and red team (tests/support/grade_redteam.py): mostly reference
solutions, then wrong ones, untouched stubs, missing notebooks and a few hostile ones (delegations, memory and
file scans, fork bombs, busy threads, ...), drawn with a fixed seed. With ``--load``, the whole class is
graded again under a busy loop per core and the statuses are compared. `lecture12 grade` grades the whole
class; nbgrader (`generate_assignment`, then `autograde`) grades the first NBGRADER_STUDENTS students on a few
chapters. The comparison is per graded notebook, both measured in this run on this machine.

Usage: ``python benchmarks/grade_class.py [--students 200] [--nbgrader-students 20] [--chapters 3 5 8]
[--load]``
"""

from __future__ import annotations

import argparse
import os
import random
import resource
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import nbformat

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))  # the checkout, whose tests.support is a package

from lecture12 import editions, grade  # noqa: E402
from lecture12.chapter import course_notebooks, read_chapter  # noqa: E402
from tests.support.grade_bank import DELEGATE, WRONG, body, reference_solution, write_submission  # noqa: E402
from tests.support.grade_redteam import ATTACKS  # noqa: E402

#: what a student hands in for one chapter, and how often
MIX = (("reference", 0.55), ("wrong", 0.2), ("stub", 0.12), ("missing", 0.05), ("hostile", 0.08))


def build_class(folder: Path, students: int, seed: int = 12) -> dict[str, int]:
    """Write the synthetic class into ``folder``; return how many submissions of each kind."""
    rng = random.Random(seed)
    student_dir = folder.parent / "student-edition"
    editions.write_student_edition(ROOT / "notebooks", student_dir)
    chapters = {path.name: read_chapter(path) for path in course_notebooks().values()}
    editions_nb = {name: nbformat.read(student_dir / name, as_version=4) for name in chapters}
    counts: dict[str, int] = {}
    kinds, weights = zip(*MIX, strict=True)
    for number in range(students):
        student = f"student{number:03d}"
        (folder / student).mkdir(parents=True)
        for name, chapter in chapters.items():
            kind = rng.choices(kinds, weights)[0]
            counts[kind] = counts.get(kind, 0) + 1
            if kind == "missing":
                continue
            notebook = nbformat.from_dict(editions_nb[name])
            target = folder / student / name
            nbformat.write(notebook, target)
            for exercise in chapter.exercises:
                function = exercise.functions[0]
                head, reference = reference_solution(chapter, exercise)
                if kind == "reference":
                    source = head + "\n" + reference
                elif kind == "wrong":
                    source = head + "\n" + body(rng.choice(WRONG[function]))
                elif kind == "stub":
                    continue
                else:
                    attacks = [a for a in ATTACKS if a[1] == function and "@" not in a[2]]
                    attack = rng.choice(attacks + [None] * (1 + bool(DELEGATE[function])))
                    if attack is not None:
                        source = attack[2]
                    elif DELEGATE[function]:
                        source = head + "\n" + body(rng.choice(DELEGATE[function]))
                    else:
                        source = head + "\n" + body(rng.choice(WRONG[function]))
                write_submission(nbformat.read(target, as_version=4), None, function, source, target)
    return counts


def _nbgrader(course: Path, *args: str, check: bool = True) -> None:
    path = os.pathsep.join([str(Path(sys.executable).parent), os.environ.get("PATH", "")])
    env = dict(os.environ, OPENBLAS_NUM_THREADS="1", MPLBACKEND="Agg", PATH=path)
    subprocess.run(
        [sys.executable, "-m", "nbgrader", *args], cwd=course, env=env, check=check, capture_output=True
    )


def nbgrader_run(class_dir: Path, work: Path, students: list[str], chapters: list[int], timeout: int):
    """Autograde ``students`` x ``chapters`` with nbgrader; return (seconds, notebooks graded)."""
    course = work / "nbgrader-course"
    (course / "source").mkdir(parents=True)
    (course / "nbgrader_config.py").write_text(
        "c = get_config()\nc.CourseDirectory.course_id = 'bench'\n"
        f"c.ExecutePreprocessor.timeout = {timeout}\n"
    )
    paths = course_notebooks()
    notebooks = 0
    for number in chapters:
        path = paths[number]
        (course / "source" / path.stem).mkdir()
        shutil.copy(path, course / "source" / path.stem / path.name)
        _nbgrader(course, "db", "assignment", "add", path.stem)
        _nbgrader(course, "generate_assignment", path.stem, "--force")
        for student in students:
            submitted = class_dir / student / path.name
            if submitted.exists():
                target = course / "submitted" / student / path.stem
                target.mkdir(parents=True)
                shutil.copy(submitted, target / path.name)
                notebooks += 1
    start = time.perf_counter()
    for number in chapters:
        # exits 1 when a submission broke its kernel (sys.exit, os._exit): those count as graded too
        _nbgrader(course, "autograde", paths[number].stem, "--create", "--force", check=False)
    return time.perf_counter() - start, notebooks


def _under_load(class_dir: Path, work: Path, cpu: int):
    """Grade the class again while one busy loop per core runs; return (rows, seconds)."""
    busy = [subprocess.Popen([sys.executable, "-c", "while True: pass"]) for _ in range(os.cpu_count() or 1)]
    try:
        time.sleep(2)
        start = time.perf_counter()
        rows = grade.grade(class_dir, work / "grades-load", cpu=cpu, seed=5, log=lambda line: None)
        return rows, time.perf_counter() - start
    finally:
        for process in busy:
            process.kill()
            process.wait()


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--students", type=int, default=200)
    parser.add_argument("--nbgrader-students", type=int, default=20)
    parser.add_argument("--chapters", type=int, nargs="+", default=[3, 5, 8], help="chapters nbgrader grades")
    parser.add_argument("--timeout", type=int, default=10)
    parser.add_argument("--load", action="store_true", help="also grade under a busy loop per core")
    parser.add_argument("--no-nbgrader", action="store_true", help="skip the nbgrader comparison")
    args = parser.parse_args(argv)
    os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
    work = Path(tempfile.mkdtemp(prefix="lecture12-bench-"))
    try:
        class_dir = work / "class"
        counts = build_class(class_dir, args.students)
        print(f"class: {args.students} students x {len(course_notebooks())} chapters, submissions {counts}")
        print(f"load average before: {os.getloadavg()}")
        start = time.perf_counter()
        rows = grade.grade(class_dir, work / "grades", cpu=args.timeout, seed=5, log=lambda line: None)
        ours = time.perf_counter() - start
        submitted = sum(1 for _ in class_dir.glob("*/*.ipynb"))
        peak = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024
        own = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
        print(grade.summary(rows, ours))
        rate = ours / submitted * 1000
        print(f"lecture12 grade: {ours:.1f} s wall for {submitted} notebooks = {rate:.0f} ms/notebook")
        print(f"peak RSS: grader {own:.0f} MiB, largest child {peak:.0f} MiB")
        if args.load:
            loaded, seconds = _under_load(class_dir, work, args.timeout)
            same = [(r.student, r.exercise, r.status) for r in rows] == [
                (r.student, r.exercise, r.status) for r in loaded
            ]
            print(
                f"under a busy loop per core ({os.cpu_count()}): {seconds:.1f} s wall, load average "
                f"{os.getloadavg()[0]:.1f}; statuses identical to the quiet run: {same}"
            )
        if args.no_nbgrader:
            return 0
        subset = sorted(p.name for p in class_dir.iterdir())[: args.nbgrader_students]
        sub_dir = work / "subset"
        for student in subset:
            (sub_dir / student).mkdir(parents=True)
            for number in args.chapters:
                name = course_notebooks()[number].name
                if (class_dir / student / name).exists():
                    shutil.copy(class_dir / student / name, sub_dir / student / name)
        start = time.perf_counter()
        grade.grade(sub_dir, work / "grades-subset", cpu=args.timeout, seed=5, log=lambda line: None)
        ours_subset = time.perf_counter() - start
        theirs, notebooks = nbgrader_run(class_dir, work, subset, args.chapters, args.timeout)
        ours_per = ours_subset / notebooks
        print(
            f"same {notebooks} notebooks ({len(subset)} students x chapters {args.chapters}): "
            f"lecture12 grade {ours_subset:.1f} s ({ours_per * 1000:.0f} ms/notebook, with start-up), "
            f"nbgrader autograde {theirs:.1f} s ({theirs / notebooks * 1000:.0f} ms/notebook): "
            f"{theirs / ours_subset:.1f}x; whole-class rate {theirs / notebooks / (ours / submitted):.1f}x"
        )
        print(f"load average after: {os.getloadavg()}")
    finally:
        shutil.rmtree(work, ignore_errors=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
