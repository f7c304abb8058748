"""A class on one box: N simulated students on a real ``lecture12 hub``, no browser per student.

Each simulated student logs in through the proxy's login form (which spawns their server), gets a kernel in
their own copy of a chapter (the student edition, pulled by nbgitpuller), runs every code cell of it over the
kernel websocket, then drags the chapter's demo slider the way a hand does: a step every 50 ms for 2 s (then
the release), then 3 s of thought, for 60 s, the first burst at a random point of that 5 s cycle (seeded;
``--lockstep`` starts every student's bursts at once). The client is what JupyterLab 4 and the course's page
are on the wire: the kernel websocket's ``v1.kernel.websocket.jupyter.org`` protocol, and the page of
``tests/support/page_model.py`` (``web/figure.js``, ``web/slider.js`` and ipywidgets' throttle): it keeps the
frames the kernel sends (the chapter's, what is rendered ahead once the figure opened, and the drag's),
paints a step whose frame it holds by itself, holds that step's message back during the drag (one in
250 ms at most, the release at once), and sends any other step at once, one ``update`` in flight at most.
A step's time to pixels is the client's own work when the page painted it, else the time until the page
next paints (the frame of the latest step arrives, or a later step is painted from the page).

Measured, for N = 1, 5, 10, 20, 40 students at once (one hub, the same run):

- slider step -> pixels, p50 and p95 over every step of every student, and the ratio to N = 1; the share
  of steps painted by the page, and the time of the others (a kernel round trip), p50 and p95;
- ``update`` messages per step;
- login -> running kernel (kernel answered its first execute), median and max;
- CPU per student (% of one core, student's processes over the drag phase) and memory per student: RSS and
  PSS (shared pages split between the processes that share them) of all the student's processes
  (single-user server + kernel) and of the kernel alone, median over students, sampled at the end of the
  drag phase, and the PNG bytes the page holds.

``--storm 1 40`` measures the login storm instead: each level's students log in at once (their servers
stopped first), and the time from the login form to a kernel that answered its first execute is reported at
p50 and p95, with the websockets the server closed and the client reopened (as JupyterLab does).

Needs root and ``make hub-env``. Prints a Markdown table; ``--json FILE`` writes the raw numbers.
Run: ``.venv/bin/python benchmarks/class_load.py [--students 1 5 10 20 40] [--duration 60]``, or
``.venv/bin/python benchmarks/class_load.py --storm 1 40``.
"""

from __future__ import annotations

import argparse
import asyncio
import contextlib
import json
import math
import os
import pwd
import random
import signal
import statistics
import sys
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # the checkout, whose tests.support is a package

from tests.support import hub_helpers, page_model  # noqa: E402

CHAPTER = "03_pid.ipynb"
PAGE = os.sysconf("SC_PAGE_SIZE")
TICK = os.sysconf("SC_CLK_TCK")


@contextlib.contextmanager
def pages_weigh_as(students: int):
    """Run this process (the simulated pages) in a CPU cgroup that weighs as ``students`` processes.

    The hub's class group weighs as its students (``lecture12.hub.limits``: ``cpu.shares`` 1024 N,
    ``cpu.weight`` 100 N) against one process in the root group. In the root group this process, N
    students' pages, weighed as one: with the box busy the scheduler let it fall behind the hand it
    simulates. In a class each page runs on a machine of its own. The group is removed on the way out.
    """
    from lecture12.hub.limits import class_weight

    found = hub_helpers.cpu_cgroup()
    if found is None:
        yield
        return
    version, previous = found
    weight_file, weight = class_weight(version, students)
    hierarchy = Path("/sys/fs/cgroup/cpu") if version == 1 else Path("/sys/fs/cgroup")
    folder = hierarchy / "lecture12-bench-pages"
    folder.mkdir(exist_ok=True)
    try:
        (folder / weight_file).write_text(f"{weight}\n")
        (folder / "cgroup.procs").write_text(f"{os.getpid()}\n")
        yield
    finally:
        (previous / "cgroup.procs").write_text(f"{os.getpid()}\n")
        folder.rmdir()


def percentile(values, q):
    ordered = sorted(values)
    if not ordered:
        return float("nan")
    index = min(len(ordered) - 1, max(0, round(q / 100 * (len(ordered) - 1))))
    return ordered[index]


def user_processes(uid: int) -> list[int]:
    pids = []
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                if entry.stat().st_uid == uid:
                    pids.append(int(entry.name))
            except OSError:
                pass
    return pids


def memory_mib(uid: int) -> tuple[float, float, float]:
    """RSS and PSS of all of ``uid``'s processes, and the PSS of their kernels alone, MiB."""
    rss = pss = kernel_pss = 0
    for pid in user_processes(uid):
        try:
            kernel = b"ipykernel" in Path(f"/proc/{pid}/cmdline").read_bytes()
            for line in Path(f"/proc/{pid}/smaps_rollup").read_text().splitlines():
                if line.startswith("Rss:"):
                    rss += int(line.split()[1])
                elif line.startswith("Pss:"):
                    pss += int(line.split()[1])
                    kernel_pss += int(line.split()[1]) if kernel else 0
        except OSError:
            pass
    return rss / 1024, pss / 1024, kernel_pss / 1024


def cpu_snapshot(hub_pid: int, uids) -> tuple[dict[int, float], dict[str, float]]:
    """CPU seconds so far, from one pass over ``/proc``: per student, and by kind of process.

    Per student (by uid): every process of theirs, with the time of children they reaped. By kind: the
    students' kernels and servers, and the hub with its proxy (its own process tree), each without.
    """
    per_uid = dict.fromkeys(uids, 0.0)
    kinds = {"kernel": 0.0, "server": 0.0, "hub": 0.0}
    for pid, command in hub_helpers.process_tree(hub_pid, uids).items():
        try:
            fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
            owner = Path(f"/proc/{pid}").stat().st_uid
        except (OSError, IndexError):
            continue
        own = (int(fields[11]) + int(fields[12])) / TICK
        if owner in per_uid:
            per_uid[owner] += own + (int(fields[13]) + int(fields[14])) / TICK
            kinds["kernel" if "ipykernel" in command else "server"] += own
        else:
            kinds["hub"] += own  # JupyterHub, configurable-http-proxy, the idle culler, the launcher
    return per_uid, kinds


class Student:
    def __init__(self, hub, name: str):
        self.hub, self.name = hub, name
        self.latencies: list[float] = []  # every step, ms to pixels
        self.remote: list[float] = []  # the steps the page could not paint by itself
        self.kernel = None
        self.held: dict[
            str, dict[str, int]
        ] = {}  # figure comm -> the frames the kernel sent it, key -> bytes

    async def login_to_kernel(self, cells: list[str]) -> float:
        started = time.monotonic()
        await asyncio.to_thread(self.hub.login, self.name, self.hub.password)  # the form; it spawns
        await asyncio.to_thread(self.hub.start_server, self.name)
        self.token = await asyncio.to_thread(self.hub.user_token, self.name)
        self.kernel = await hub_helpers.Kernel.start(self.hub, self.name, self.token)
        # in a login storm the server may close a new kernel websocket (no kernel_info reply within its
        # timeout) and a request sent on it is lost: the student runs the cell again, as here
        self.login_retries = 0
        while True:
            try:
                reply = await self.kernel.execute("1", timeout=90.0)
                break
            except TimeoutError:
                self.login_retries += 1
                if self.login_retries == 3:
                    raise
        assert reply["status"] == "ok", reply
        self.login_seconds = time.monotonic() - started
        self.cells = cells
        return self.login_seconds

    def _keep_frames(self, message) -> None:
        """The page keeps every frame the kernel sends a figure (figure.js ``onMessage``)."""
        frame = _frame_of(message)
        if frame is not None:
            comm, key, size = frame
            held = self.held.setdefault(comm, {})
            held.pop(key, None)
            held[key] = size

    async def run_chapter(self) -> None:
        started = time.monotonic()
        self.slider = self.image = None
        self.kernel.listeners.append(self._keep_frames)
        for source in self.cells:
            before = set(self.kernel.comms)
            await self.kernel.execute(source)  # stubs of the exercises raise; a student's Run All goes on
            if self.slider is None and "widgets." in source:
                new = {cid: s for cid, s in self.kernel.comms.items() if cid not in before}
                # the figure: lecture12's FigureView, an anywidget whose `value` names the frame shown and
                # whose `controls` (with their `kinds`) key the frames it keeps; the demo's slider is its
                # first slider, or ipywidgets' (the --floor cell has a FigureView with no controls)
                images = [c for c, s in new.items() if {"value", "alt", "status", "kinds"} <= s.keys()]
                sliders = [
                    c
                    for c, s in new.items()
                    if s.get("_model_name") in ("FloatSliderModel", "IntSliderModel")
                    or (s.get("_model_name") == "AnyModel" and {"min", "max", "step", "value"} <= s.keys())
                ]
                if images and sliders:
                    self.image = images[0]
                    figure = new[self.image]
                    ids = [str(ref).removeprefix("IPY_MODEL_") for ref in figure.get("controls", [])]
                    ranges = [c for c, k in zip(ids, figure.get("kinds", []), strict=False) if k == "range"]
                    self.slider = ranges[0] if ranges else sliders[0]
                    self.controls = ids if ranges else [self.slider]
                    self.kinds = figure["kinds"] if ranges else ["off-grid"]  # no kinds: no key, no frames
                    self.budget = figure.get("budget", page_model.BUDGET)
                    # figure.js render(): the view opened, the kernel renders ahead in its idle time
                    await self.kernel.send(_custom(self.kernel, self.image, {"opened": True}))
        await self._drain(quiet=1.0)  # what the kernel renders ahead for the page that opened
        self.kernel.listeners.remove(self._keep_frames)
        self.chapter_seconds = time.monotonic() - started
        if self.slider is None:
            raise RuntimeError(f"{self.name}: no demo slider and image in {CHAPTER}")

    async def _drain(self, quiet: float) -> None:
        """Read what the kernel sends until it has sent nothing for ``quiet`` seconds."""
        while True:
            try:
                await self.kernel.receive(timeout=quiet)
            except TimeoutError:
                return

    async def drag(
        self, duration: float, step: float, burst: float, think: float, offset: float = 0.0
    ) -> None:
        """Drag the slider by hand for ``duration`` s, first burst ``offset`` s in, as the page does.

        The page is ``tests/support/page_model.py``'s :class:`~page_model.Page`: it keeps the frames the
        kernel sends (those of the chapter's run first), paints a step whose frame it holds by itself (its
        time to pixels is the client's own work), holds such a step's message back during the drag (at most
        one in 250 ms, the end of a burst at once: the mouse's release), sends any other at once, and keeps at
        most one ``update`` in flight (ipywidgets). The hand does not wait: every step counts, and a step the
        page could not paint ends when the page next paints (the frame of the latest step, or a later held
        one).
        """
        loop = asyncio.get_running_loop()
        # the steps of the pattern, on time: what a hand makes whatever the computer does
        self.planned, start = 0, min(offset, duration)
        while start < duration:
            self.planned += math.ceil((min(duration, start + burst) - start) / step - 1e-9)
            start += burst + think
        low, high, increment, value = (
            self.kernel.comms[self.slider][k] for k in ("min", "max", "step", "value")
        )
        hand: list[float] = []  # times of steps made and not painted yet
        sends: list = []
        timer = None

        def send(value_to_send: float) -> str:
            message = self.kernel.update_message(self.slider, {"value": value_to_send})
            sends.append(asyncio.ensure_future(self.kernel.send(message)))
            return message["header"]["msg_id"]

        def ask(key: str) -> None:
            sends.append(
                asyncio.ensure_future(self.kernel.send(_custom(self.kernel, self.image, {"want": key})))
            )

        controls = [self.kernel.comms[c] for c in self.controls]
        page = page_model.Page(
            controls,
            self.kinds,
            self.controls.index(self.slider),
            send,
            ask=ask,
            frames=page_model.Frames(self.budget, self.held.get(self.image)),
        )

        def painted() -> None:
            now = loop.time()
            while hand:
                elapsed = 1000 * (now - hand.pop(0))
                self.latencies.append(elapsed)
                self.remote.append(elapsed)

        def tick() -> None:
            nonlocal timer
            timer = None
            page.tick(loop.time())
            arm()

        def arm() -> None:
            nonlocal timer
            if page.deadline is not None and timer is None:
                timer = loop.call_at(page.deadline, tick)

        def listen(message):
            kind = message["header"]["msg_type"]
            parent = (message.get("parent_header") or {}).get("msg_id")
            if kind == "status" and message["content"]["execution_state"] == "idle":
                page.idle(parent)
            elif kind == "comm_msg" and message["content"]["comm_id"] == self.image:
                frame = _frame_of(message)
                data = message["content"]["data"]
                if frame is not None and page.frame(frame[1], frame[2]):
                    painted()
                elif data.get("method") == "update" and "value" in data.get("state", {}):
                    page.kernel_shows(data["state"]["value"])
            arm()

        self.kernel.listeners.append(listen)
        reader = asyncio.create_task(self._read_forever())
        direction = 1
        end = loop.time() + duration
        await asyncio.sleep(min(offset, duration))
        try:
            while loop.time() < end:
                burst_end = min(end, loop.time() + burst)
                while loop.time() < burst_end:
                    if not low <= value + direction * increment <= high:
                        direction = -direction
                    value = round(value + direction * increment, 10)
                    moved = loop.time()
                    if page.move(moved, value):  # painted by the page: the client's own time
                        painted()  # (the steps still waiting for the kernel end here too)
                        self.latencies.append(1000 * (loop.time() - moved))
                    else:
                        hand.append(moved)
                    arm()
                    await asyncio.sleep(step)
                page.move(loop.time(), value, final=True)  # the release: the value goes exactly
                arm()
                await asyncio.sleep(min(think, max(0.0, end - loop.time())))
            await asyncio.sleep(2.0)  # let the last burst's frames arrive
        finally:
            reader.cancel()
            if timer is not None:
                timer.cancel()
            self.kernel.listeners.remove(listen)
            await asyncio.gather(*sends, return_exceptions=True)
        self.unanswered = len(hand)
        self.updates, self.painted = page.updates, page.painted
        self.page_frames, self.page_bytes = len(page.frames), page.frames.bytes

    async def _read_forever(self):
        while True:
            try:
                await self.kernel.receive(timeout=3600)
            except asyncio.CancelledError:
                raise
            except Exception:  # noqa: BLE001 - a closed socket ends the reader
                return


def _custom(kernel, comm: str, content: dict) -> dict:
    """The ``comm_msg`` of a widget front end's custom message (anywidget's ``model.send``)."""
    message = kernel.update_message(comm, {})
    message["content"]["data"] = {"method": "custom", "content": content}
    return message


def _frame_of(message) -> tuple[str, str, int] | None:
    """``(comm, key, bytes)`` of a frame the kernel sent a figure (a custom message, the PNG), else None."""
    if message["header"]["msg_type"] != "comm_msg" or not message.get("buffers"):
        return None
    data = message["content"].get("data") or {}
    content = data.get("content") or {}
    if data.get("method") != "custom" or "frame" not in content:
        return None
    return message["content"]["comm_id"], content["frame"], sum(len(b) for b in message["buffers"])


async def one_level(hub, count: int, cells: list[str], args) -> dict:
    students = [Student(hub, f"student{i}") for i in range(1, count + 1)]
    asyncio.get_running_loop().set_default_executor(ThreadPoolExecutor(max_workers=count + 4))
    # all at once (a class arriving), or --login-wave students at a time (a class larger than the storm the
    # box takes: `--storm` measures that); the drag below starts with everyone in
    logins: list[float] = []
    wave = args.login_wave or count
    for first in range(0, count, wave):
        group = students[first : first + wave]
        logins += await asyncio.gather(*(s.login_to_kernel(cells) for s in group))
        await asyncio.gather(*(s.run_chapter() for s in group))
    # the drag starts when every kernel has drawn what it renders ahead for the page that opened
    await asyncio.gather(*(s._drain(quiet=2.0) for s in students))
    uids = [pwd.getpwnam(s.name).pw_uid for s in students]
    (cpu_before, kinds_before), client_before = cpu_snapshot(hub.process.pid, uids), time.process_time()
    drag_started = time.monotonic()
    # a class does not drag in lockstep: each student's first burst starts at a random point of one
    # burst + think cycle (seeded, so every run and every level uses the same phases); --lockstep starts all
    # bursts at once, the worst case
    phases = random.Random(args.seed)
    cycle = args.burst + args.think
    offsets = [0.0 if args.lockstep else phases.uniform(0, cycle) for _ in students]
    await asyncio.gather(
        *(
            s.drag(args.duration, args.step, args.burst, args.think, o)
            for s, o in zip(students, offsets, strict=True)
        )
    )
    elapsed = time.monotonic() - drag_started
    (cpu_after, kinds_after), client_after = cpu_snapshot(hub.process.pid, uids), time.process_time()
    memory = [memory_mib(uid) for uid in uids]
    cpu = [100 * (cpu_after[uid] - cpu_before[uid]) / elapsed for uid in uids]
    latencies = [ms for s in students for ms in s.latencies]
    for student in students:
        await student.kernel.close()
    return {
        "students": count,
        "steps": len(latencies),
        "p50_ms": percentile(latencies, 50),
        "p95_ms": percentile(latencies, 95),
        "login_to_kernel_s_median": statistics.median(logins),
        "login_to_kernel_s_max": max(logins),
        "login_retries": sum(s.login_retries for s in students),
        "chapter_s_median": statistics.median(s.chapter_seconds for s in students),
        "cpu_percent_per_student": statistics.median(cpu),
        "rss_mib_per_student": statistics.median(m[0] for m in memory),
        "pss_mib_per_student": statistics.median(m[1] for m in memory),
        "kernel_pss_mib_per_student": statistics.median(m[2] for m in memory),
        # what the page did: steps it painted itself, the kernel's round trips for the rest, the messages
        "painted_on_page": sum(s.painted for s in students) / max(1, len(latencies)),
        "remote_steps": sum(len(s.remote) for s in students),
        "remote_p50_ms": percentile([ms for s in students for ms in s.remote], 50),
        "remote_p95_ms": percentile([ms for s in students for ms in s.remote], 95),
        "updates_per_step": sum(s.updates for s in students) / max(1, len(latencies)),
        "page_kib_median": statistics.median(s.page_bytes for s in students) / 1024,
        "unanswered": sum(s.unanswered for s in students),
        # the steps the simulated hands made, of the pattern's (a hand that fell behind makes fewer)
        "pattern_share": len(latencies) / max(1, sum(s.planned for s in students)),
        # CPU per answered slider step, by kind of process (ms): where a step's work goes on this box
        "cpu_ms_per_step": {
            **{k: 1000 * (kinds_after[k] - kinds_before[k]) / max(1, len(latencies)) for k in kinds_after},
            "client": 1000 * (client_after - client_before) / max(1, len(latencies)),
        },
        "box_cpu_percent": 100
        * (sum(kinds_after.values()) - sum(kinds_before.values()) + client_after - client_before)
        / elapsed,
        "load_average": os.getloadavg(),
    }


async def storm(hub, count: int) -> dict:
    """``count`` students log in at once from stopped servers; login -> running kernel at p50 and p95."""
    students = [Student(hub, f"student{i}") for i in range(1, count + 1)]
    # each login blocks a thread (urllib) until its server is up: one thread per student, or asyncio's
    # default pool (min(32, CPUs + 4) threads) lets only a few log in at once
    asyncio.get_running_loop().set_default_executor(ThreadPoolExecutor(max_workers=count + 4))
    for student in students:  # every server stopped: each login spawns one
        try:
            hub.api(f"users/{student.name}/server", method="DELETE")
        except OSError:
            pass

    def running(name: str) -> bool:
        try:
            return bool(hub.api(f"users/{name}").get("servers"))
        except OSError:  # not a hub user yet
            return False

    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and any(running(s.name) for s in students):
        await asyncio.sleep(1)
    started = time.monotonic()
    logins = await asyncio.gather(*(s.login_to_kernel([]) for s in students), return_exceptions=True)
    wall = time.monotonic() - started
    failed = [repr(r) for r in logins if isinstance(r, BaseException)]
    seconds = [r for r in logins if not isinstance(r, BaseException)]
    reconnects = sum(s.kernel.reconnects for s in students if s.kernel is not None)
    for student in students:
        if student.kernel is not None:
            await student.kernel.close()
    return {
        "students": count,
        "login_to_kernel_s_p50": percentile(seconds, 50),
        "login_to_kernel_s_p95": percentile(seconds, 95),
        "login_to_kernel_s_max": max(seconds, default=float("nan")),
        "wall_s": wall,
        "failed": failed,
        "reconnects": reconnects,
        "load_average": os.getloadavg(),
    }


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--students", type=int, nargs="+", default=[1, 5, 10, 20, 40])
    parser.add_argument("--duration", type=float, default=60.0, help="seconds of dragging per level")
    parser.add_argument("--step", type=float, default=0.05, help="seconds between slider steps in a burst")
    parser.add_argument("--burst", type=float, default=2.0)
    parser.add_argument("--think", type=float, default=3.0)
    parser.add_argument(
        "--login-wave",
        type=int,
        metavar="N",
        help="log students in (and run their chapter) N at a time, not all at once",
    )
    parser.add_argument("--seed", type=int, default=12, help="seed of the students' burst phases")
    parser.add_argument(
        "--lockstep", action="store_true", help="every student's bursts start at the same time"
    )
    parser.add_argument(
        "--floor",
        action="store_true",
        help="instead of the chapter, a slider whose every change answers with one of two fixed images: the "
        "same messages per step with no simulation or drawing (the floor of the server, kernel and proxy)",
    )
    parser.add_argument(
        "--storm", type=int, nargs="+", metavar="N", help="measure only logins: N students at once, per level"
    )
    parser.add_argument("--json", metavar="FILE")
    args = parser.parse_args(argv)
    if os.geteuid() != 0 or not hub_helpers.hub_env_ready():
        raise SystemExit("class_load: needs root and `make hub-env` (students are Unix users of their own)")
    # stopped from outside (kill, timeout: SIGTERM), the run still stops its hub and removes its students
    # and cgroups on the way out, as it does on Ctrl-C
    signal.signal(signal.SIGTERM, lambda *_: sys.exit(128 + signal.SIGTERM))
    if args.storm:
        return main_storm(args)
    edition = Path(hub_helpers.ROOT / "notebooks" / CHAPTER)
    from lecture12 import editions

    cells = FLOOR_CELLS if args.floor else code_cells_from(editions, edition)
    results = []
    with hub_helpers.Hub(max(args.students), cull_idle=0, startup_timeout=300) as hub:
        for count in args.students:
            print(f"# {count} students ...", file=sys.stderr, flush=True)
            try:
                with pages_weigh_as(count):
                    result = asyncio.run(one_level(hub, count, cells, args))
            except Exception:
                print(f"# {count} students failed; the end of JupyterHub's log:", file=sys.stderr)
                print(hub.hub_log()[-6000:], file=sys.stderr)
                raise
            results.append(result)
            print(json.dumps(result), file=sys.stderr, flush=True)
    reference = results[0]
    print(
        "| students | steps | p50 ms | p95 ms | p50 / N=1 | p95 / N=1 | painted by the page "
        "| kernel steps: p50, p95 ms | updates / step | login -> kernel s (median, max) "
        "| CPU % of a core / student "
        "| CPU ms / step: kernel, server, hub+proxy, client | box CPU % | PSS MiB / student: all, kernel "
        "| page KiB | steps made of the pattern's | load avg (1 min) |"
    )
    print("| --- " * 17 + "|")
    for r in results:
        per_step = r["cpu_ms_per_step"]
        print(
            f"| {r['students']} | {r['steps']} | {r['p50_ms']:.2f} | {r['p95_ms']:.1f} "
            f"| {r['p50_ms'] / reference['p50_ms']:.1f}x | {r['p95_ms'] / reference['p95_ms']:.1f}x "
            f"| {100 * r['painted_on_page']:.1f}% | {r['remote_p50_ms']:.0f}, {r['remote_p95_ms']:.0f} "
            f"| {r['updates_per_step']:.2f} "
            f"| {r['login_to_kernel_s_median']:.1f}, {r['login_to_kernel_s_max']:.1f} "
            f"| {r['cpu_percent_per_student']:.1f} "
            f"| {', '.join(f'{per_step[kind]:.2f}' for kind in ('kernel', 'server', 'hub', 'client'))} "
            f"| {r['box_cpu_percent']:.0f} "
            f"| {r['pss_mib_per_student']:.0f}, {r['kernel_pss_mib_per_student']:.0f} "
            f"| {r['page_kib_median']:.0f} | {100 * r['pattern_share']:.0f}% | {r['load_average'][0]:.1f} |"
        )
    if args.json:
        Path(args.json).write_text(json.dumps(results, indent=1))
    return 0


def main_storm(args) -> int:
    results = []
    with hub_helpers.Hub(max(args.storm), cull_idle=0, startup_timeout=300) as hub:
        for count in args.storm:
            print(f"# login storm: {count} students ...", file=sys.stderr, flush=True)
            result = asyncio.run(storm(hub, count))
            results.append(result)
            print(json.dumps(result), file=sys.stderr, flush=True)
    print(
        "| students at once | login -> kernel s p50 | p95 | max | all in (s) | failed | reconnects "
        "| load avg |"
    )
    print("| --- | --- | --- | --- | --- | --- | --- | --- |")
    for r in results:
        print(
            f"| {r['students']} | {r['login_to_kernel_s_p50']:.1f} | {r['login_to_kernel_s_p95']:.1f} "
            f"| {r['login_to_kernel_s_max']:.1f} | {r['wall_s']:.1f} | {len(r['failed'])} "
            f"| {r['reconnects']} | {r['load_average'][0]:.1f} |"
        )
    if args.json:
        Path(args.json).write_text(json.dumps(results, indent=1))
    return 0


#: ``--floor``: the demo's controls and FigureView, each change answered at once with one of two real frames
#: of the chapter's demo (the same size on the wire: the PNG as a binary message, then the key), drawn
#: before the drag; no live view, no scene
FLOOR_CELLS = [
    """
from lecture12 import widgets
from lecture12.widgets.binding import control_for
from lecture12.widgets.figure import FigureView
from lecture12.widgets.params import slider

demo = widgets.pid_cart()
frames = []
for kp in (2.0, 2.1):
    demo.controls["kp"].value = kp
    frames.append((demo.image.value, demo.png, demo.image.alt, demo.image.status))
control = control_for(slider("Kp (stiffness)", 2.0, 0.5, 6.0, 0.1))
figure = FigureView()
figure.value, _, figure.alt, figure.status = frames[0]


def answer(change):
    key, png, alt, status = frames[round(change["new"] * 10) % 2]
    figure.send({"frame": key, "alt": alt, "status": status}, buffers=[png])  # as a new frame goes
    with figure.hold_sync():
        figure.value, figure.alt, figure.status = key, alt, status


control.observe(answer, names="value")
widgets_shown = (control, figure)
widgets_shown
"""
]


def code_cells_from(editions, path: Path) -> list[str]:
    """The code cells of the chapter's student edition (what each student's copy holds)."""
    import nbformat

    notebook = editions.student_notebook(nbformat.read(path, as_version=4), name=path.name)
    return [cell.source for cell in notebook.cells if cell.cell_type == "code"]


if __name__ == "__main__":
    raise SystemExit(main())
