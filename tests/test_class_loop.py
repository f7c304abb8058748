"""The class loop end to end on the real hub: hand out, solve, collect at a deadline, grade, return, report.

One ``lecture12 hub --demo 3`` (needs root and ``make hub-env``), one grading run in the sandbox, one
Chromium. The hub hands chapter 3 out to each student's ``~/lecture12`` when their server starts. Through
the Jupyter contents API, student1 writes the reference solution of ``pid_loop`` (read from the instructor
notebook) and student2 a wrong one (the integral updated before the control is computed). student3 writes
the reference solution only after the deadline, through their own kernel, and sets the file's mtime back
with ``os.utime``. ``lecture12 collect`` takes the on-time snapshot at the deadline by the hub's clock and a
late one after it; ``lecture12 grade`` grades ``OUT/submissions`` with bubblewrap; ``lecture12 return``
writes the feedback into each student's course folder; ``lecture12 report`` makes the class report.

What a user sees is checked: grades.csv's rows for the three, the on-time snapshot without the backdated
change, student1 reading their feedback in JupyterLab through the proxy, student2's kernel refused it, and
every number on the report as Chromium shows it, against grades.csv (tests/test_report.py's checks).
"""

from __future__ import annotations

import asyncio
import csv
import json
import os
import pwd
import shutil
import stat
import subprocess
import sys
from datetime import datetime, timedelta, timezone
from pathlib import Path

import pytest
import test_report
from bs4 import BeautifulSoup
from support import browser, hub_helpers

from lecture12.chapter import read_chapter

ROOT = Path(__file__).resolve().parents[1]
NOTEBOOK = "03_pid.ipynb"
CORRECT, WRONG, LATE = "student1", "student2", "student3"

pytestmark = [
    pytest.mark.skipif(
        not (os.geteuid() == 0 and hub_helpers.hub_env_ready() and shutil.which("bwrap")),
        reason="needs root (the students' Unix users), `make hub-env` and bubblewrap (the grader's sandbox)",
    ),
    pytest.mark.slow,  # the whole class loop on a real hub
]


def reference_solution() -> str:
    """The instructor notebook's ``pid_loop`` cell, markers and all (as a student would write it)."""
    chapter = read_chapter(ROOT / "notebooks" / NOTEBOOK)
    (exercise,) = [e for e in chapter.exercises if "pid_loop" in e.functions]
    (cell,) = exercise.solution_cells
    return cell.source


def wrong_solution() -> str:
    """The reference with the integral updated before the control is computed (the loop lags a step)."""
    lines = reference_solution().splitlines()
    u = next(i for i, line in enumerate(lines) if line.strip().startswith("u = "))
    update = next(i for i, line in enumerate(lines) if line.strip().startswith("integral += "))
    assert update == u + 1
    lines[u], lines[update] = lines[update], lines[u]
    return "\n".join(lines)


def with_solution(notebook: dict, source: str) -> dict:
    """``notebook`` with the source of its ``pid_loop`` solution cell replaced."""
    cells = [c for c in notebook["cells"] if c["metadata"].get("nbgrader", {}).get("grade_id") == "pid_loop"]
    assert len(cells) == 1, "the handed-out chapter 3 should have one pid_loop cell"
    cells[0]["source"] = source
    return notebook


def solve_through_contents_api(hub, name: str, token: str, source: str) -> None:
    path = f"contents/lecture12/{NOTEBOOK}"
    model = hub.server_api(name, f"{path}?content=1", token)
    notebook = with_solution(model["content"], source)
    hub.server_api(name, path, token, "PUT", {"type": "notebook", "format": "json", "content": notebook})
    assert source in sources(hub.server_api(name, f"{path}?content=1", token)["content"])


def sources(notebook: dict) -> list[str]:
    """Each cell's source as one string (nbformat allows a list of lines on disk)."""
    return ["".join(cell["source"]) for cell in notebook["cells"]]


# run in the late student's kernel after the deadline: the reference solution in, the mtime set back
BACKDATE = """
import json, os
path = {path!r}
before = os.stat(path)
with open(path) as handle:
    notebook = json.load(handle)
for cell in notebook["cells"]:
    if cell["metadata"].get("nbgrader", {{}}).get("grade_id") == "pid_loop":
        cell["source"] = {source!r}
with open(path, "w") as handle:
    json.dump(notebook, handle)
os.utime(path, ns=(before.st_atime_ns, before.st_mtime_ns))
print(os.stat(path).st_mtime_ns == before.st_mtime_ns)
"""


def cli(*args, timeout=300) -> subprocess.CompletedProcess:
    done = subprocess.run(
        [sys.executable, "-m", "lecture12.cli", *args],
        capture_output=True,
        text=True,
        timeout=timeout,
        env={**os.environ, "PYTHONPATH": str(ROOT)},
    )
    assert done.returncode == 0, f"lecture12 {args[0]}: {done.stdout[-3000:]}\n{done.stderr[-3000:]}"
    return done


def iso(moment: datetime) -> str:
    return moment.astimezone(timezone.utc).isoformat().replace("+00:00", "Z")


def read_feedback_in_lab(chromium, hub, name: str) -> str:
    """Log in as ``name`` through the proxy, open ~/lecture12/feedback/03_pid.md rendered; its text."""
    context = chromium.new_context(viewport={"width": 1280, "height": 1000})
    try:
        page = hub_helpers.log_in_through_proxy(context, hub, name, timeout=120_000)
        page.wait_for_function("() => window.jupyterapp && window.jupyterapp.commands", timeout=120_000)
        page.evaluate(  # Open With > Markdown Preview
            """path => window.jupyterapp.started.then(() => window.jupyterapp.commands.execute(
                'docmanager:open', {path, factory: 'Markdown Preview'}))""",
            "lecture12/feedback/03_pid.md",
        )
        rendered = page.locator(".jp-RenderedMarkdown", has_text="Feedback: 03_pid.ipynb").first
        rendered.wait_for(timeout=60_000)
        assert page.url.startswith(f"{hub.url}/user/{name}/")  # through the proxy, as them
        artifacts = ROOT / "test-artifacts"
        artifacts.mkdir(exist_ok=True)
        page.screenshot(path=str(artifacts / f"class-loop-{name}-feedback.png"))
        return rendered.inner_text()
    finally:
        context.close()


def test_hand_out_solve_collect_grade_return_and_report_on_the_real_hub(tmp_path):
    extra = ["--singleuser-arg=--LabApp.expose_app_in_browser=True"]
    with hub_helpers.Hub(3, cull_idle=3600, extra=extra) as hub:
        for name in hub.names:
            hub.start_server(name)  # the hub hands the course out as the server starts
        tokens = {name: hub.user_token(name) for name in hub.names}
        homes = {name: Path(pwd.getpwnam(name).pw_dir) for name in hub.names}
        uids = {pwd.getpwnam(name).pw_uid for name in hub.names}
        for name in hub.names:
            assert (homes[name] / "lecture12" / NOTEBOOK).stat().st_uid == pwd.getpwnam(name).pw_uid

        solve_through_contents_api(hub, CORRECT, tokens[CORRECT], reference_solution())
        solve_through_contents_api(hub, WRONG, tokens[WRONG], wrong_solution())
        late_path = homes[LATE] / "lecture12" / NOTEBOOK
        handed_out = late_path.read_bytes()

        collection, graded = tmp_path / "collected", tmp_path / "graded"
        now = datetime.now(timezone.utc)
        deadline, late_until = now + timedelta(seconds=4), now + timedelta(seconds=12)

        async def late_work():
            kernel = await hub_helpers.Kernel.start(hub, LATE, tokens[LATE])
            try:
                while datetime.now(timezone.utc) < deadline + timedelta(seconds=1):
                    await asyncio.sleep(0.1)  # the collection takes the on-time snapshot at the deadline
                code = BACKDATE.format(path=str(late_path), source=reference_solution())
                return await kernel.execute(code)
            finally:
                await kernel.close()

        collecting = subprocess.Popen(
            [sys.executable, "-m", "lecture12.cli", "collect", str(collection)]
            + [f"--deadline={iso(deadline)}", f"--late-until={iso(late_until)}", f"--state={hub.state}"],
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
            text=True,
            env={**os.environ, "PYTHONPATH": str(ROOT)},
        )
        try:
            reply = asyncio.run(late_work())
            assert reply["status"] == "ok" and reply["stdout"].strip() == "True", reply  # mtime set back
            assert datetime.now(timezone.utc) < late_until, "the late edit should land before --late-until"
            output, _ = collecting.communicate(timeout=120)
        finally:
            if collecting.poll() is None:
                collecting.kill()
                collecting.wait()
        assert collecting.returncode == 0, output

        # the on-time snapshot is what the late student had at the deadline, not the backdated change
        manifest = json.loads((collection / "manifest.json").read_text())
        assert (collection / "on-time" / LATE / NOTEBOOK).read_bytes() == handed_out
        assert reference_solution() in sources(
            json.loads((collection / "late" / LATE / NOTEBOOK).read_text())
        )
        assert reference_solution() not in sources(json.loads(handed_out))
        assert {name: entry["late"] for name, entry in manifest["students"].items()} == {
            CORRECT: [],
            WRONG: [],
            LATE: [NOTEBOOK],
        }

        cli("grade", str(collection / "submissions"), "--out", str(graded), "--seed=20", timeout=600)
        cli("return", str(graded), f"--collection={collection}", f"--state={hub.state}")
        cli("report", str(graded), f"--collection={collection}")

        with open(graded / "grades.csv", newline="", encoding="utf-8") as handle:
            rows = {(r["student"], r["notebook"], r["exercise"]): r for r in csv.DictReader(handle)}
        correct, wrong, late = (rows[name, NOTEBOOK, "pid_loop"] for name in (CORRECT, WRONG, LATE))
        assert correct["status"] == "passed" and float(correct["score"]) == float(correct["max_score"]) > 0
        assert wrong["status"] == "failed" and float(wrong["score"]) == 0
        assert "integral before computing u" in wrong["feedback"], wrong["feedback"]
        assert late["status"] == "passed"  # graded from the late snapshot

        feedback = homes[CORRECT] / "lecture12" / "feedback" / "03_pid.md"
        info = feedback.stat()
        assert info.st_uid == pwd.getpwnam(CORRECT).pw_uid and stat.S_IMODE(info.st_mode) == 0o600

        sync_api = browser.playwright_or_skip()
        with sync_api.sync_playwright() as playwright:
            chromium = browser.launch_chromium(playwright)
            try:
                text = read_feedback_in_lab(chromium, hub, CORRECT)
                page = chromium.new_page(viewport={"width": 1100, "height": 900})
                page.goto((graded / "report.html").as_uri())
                soup = BeautifulSoup(page.content(), "html.parser")
                page.close()
            finally:
                chromium.close()
        assert "pid_loop: passed" in text and "right answer on every case" in text, text
        assert "check_pid_loop: passed" in text and "match the discrete PID loop" in text, text  # the checker
        assert "The grader's cases: all passed" in text, text
        assert "collected at the deadline" in text, text

        late_by_student = {n: e["late"] for n, e in manifest["students"].items() if e["late"]}
        page_of = {"dir": graded, "soup": soup, "late": late_by_student}
        test_report.check_score_and_status_numbers(page_of)
        test_report.check_messages_and_absent_students(page_of)
        status_rows = test_report.table(soup, "status-table")
        (pid_row,) = [row for row in status_rows if row[0] == f"{NOTEBOOK}: pid_loop"]
        counts = dict(zip(status_rows[0][1:], pid_row[1:], strict=True))
        assert (counts["passed"], counts["failed"], counts["late"]) == ("2", "1", "1")

        async def read_anothers_feedback():
            kernel = await hub_helpers.Kernel.start(hub, WRONG, tokens[WRONG])
            try:
                return await kernel.execute(f"open({str(feedback)!r}).read()")
            finally:
                await kernel.close()

        reply = asyncio.run(read_anothers_feedback())
        assert feedback.exists()  # there on the machine: refused, or hidden by the student's private /tmp
        assert reply["status"] == "error", reply
        assert reply["error"].startswith(("PermissionError", "FileNotFoundError")), reply

        before = hub_helpers.process_tree(hub.process.pid, uids)
        assert hub.stop() == 0, hub.stderr_path.read_text()[-3000:]
    assert hub_helpers.still_running(before, uids) == []
    for name in (CORRECT, WRONG, LATE):
        with pytest.raises(KeyError):
            pwd.getpwnam(name)  # the hub's users are gone
