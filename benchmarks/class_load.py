"""A class on one box: N simulated students on a real ``lecture12 hub``, no browser per student.

Each simulated student logs in through the proxy's login form (which spawns their server), gets a kernel in
their own copy of a chapter (the student edition, pulled by nbgitpuller), runs every code cell of it over the
kernel websocket, then drags the chapter's demo slider the way a hand does: a step every 50 ms for 2 s, then
3 s of thought, for 60 s, the first burst at a random point of that 5 s cycle (seeded; ``--lockstep`` starts
every student's bursts at once). The client is what JupyterLab 4 is on the wire: the kernel websocket's
``v1.kernel.websocket.jupyter.org`` protocol, and ipywidgets' message throttle (at most one ``update`` of a
model in flight until the kernel's idle for it; steps made meanwhile wait in a buffer, latest value wins).
The round trip of a step ends when the widget's new image (``FigureView.value``, the key of the frame shown;
a new frame's PNG comes just before it as a binary custom message) arrives for a message that carried that
step or a later one.

Measured, for N = 1, 5, 10, 20, 40 students at once (one hub, the same run):

- slider change -> new image, p50 and p95 over every step of every student, and the ratio to N = 1;
- login -> running kernel (kernel answered its first execute), median and max;
- CPU per student (% of one core, student's processes over the drag phase) and memory per student: RSS and
  PSS (shared pages split between the processes that share them) of all the student's processes
  (single-user server + kernel), median over students, sampled at the end of the drag phase.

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
import json
import os
import pwd
import random
import statistics
import sys
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))

import hub_helpers  # noqa: E402

CHAPTER = "03_pid.ipynb"
PAGE = os.sysconf("SC_PAGE_SIZE")
TICK = os.sysconf("SC_CLK_TCK")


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


def memory_mib(uid: int) -> tuple[float, float]:
    """RSS and PSS of all of ``uid``'s processes, MiB."""
    rss = pss = 0
    for pid in user_processes(uid):
        try:
            for line in Path(f"/proc/{pid}/smaps_rollup").read_text().splitlines():
                if line.startswith("Rss:"):
                    rss += int(line.split()[1])
                elif line.startswith("Pss:"):
                    pss += int(line.split()[1])
        except OSError:
            pass
    return rss / 1024, pss / 1024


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
        self.latencies: list[float] = []
        self.kernel = None

    async def login_to_kernel(self, cells: list[str]) -> float:
        started = time.monotonic()
        await asyncio.to_thread(self.hub.login, self.name, self.hub.password)  # the form; it spawns
        await asyncio.to_thread(self.hub.start_server, self.name)
        self.token = await asyncio.to_thread(self.hub.user_token, self.name)
        self.kernel = await hub_helpers.Kernel.start(self.hub, self.name, self.token)
        reply = await self.kernel.execute("1")
        assert reply["status"] == "ok", reply
        self.login_seconds = time.monotonic() - started
        self.cells = cells
        return self.login_seconds

    async def run_chapter(self) -> None:
        started = time.monotonic()
        self.slider = self.image = None
        for source in self.cells:
            before = set(self.kernel.comms)
            await self.kernel.execute(source)  # stubs of the exercises raise; a student's Run All goes on
            if self.slider is None and "widgets." in source:
                new = {cid: s for cid, s in self.kernel.comms.items() if cid not in before}
                # the demo's slider: the labelled slider (an anywidget with min/max/step), or ipywidgets'
                sliders = [
                    c
                    for c, s in new.items()
                    if s.get("_model_name") in ("FloatSliderModel", "IntSliderModel")
                    or (s.get("_model_name") == "AnyModel" and {"min", "max", "step", "value"} <= s.keys())
                ]
                # the figure: lecture12's FigureView, an anywidget whose `value` names the frame shown (empty
                # when the comm opens: the first comes in an update) beside its `alt` and `status`
                images = [
                    c
                    for c, s in new.items()
                    if s.get("_model_name") == "ImageModel"
                    or (s.get("_model_name") == "AnyModel" and {"value", "alt", "status"} <= s.keys())
                ]
                if sliders and images:
                    self.slider, self.image = sliders[0], images[0]
                    state = new[self.slider]
                    self.range = (state["min"], state["max"], state["step"], state["value"])
        self.chapter_seconds = time.monotonic() - started
        if self.slider is None:
            raise RuntimeError(f"{self.name}: no demo slider and image in {CHAPTER}")

    async def drag(
        self, duration: float, step: float, burst: float, think: float, offset: float = 0.0
    ) -> None:
        """Drag the slider by hand for ``duration`` s, first burst ``offset`` s in, as the front end sends it.

        ipywidgets' front end keeps at most one ``update`` of a model in flight: a change made while one is
        pending (until the kernel's ``status: idle`` for it) waits in a buffer, a later change replacing it
        (latest value wins), and goes out on that idle. The hand does not wait: every step it makes counts,
        sent or buffered, and its round trip ends when an image answers a message that carried it or a
        later step (the image's parent is the ``comm_msg`` whose refresh drew it).
        """
        low, high, increment, value = self.range
        hand: list[tuple[int, float]] = []  # (step number, time) of steps made and not yet answered
        carried: dict[str, int] = {}  # msg_id of a sent update -> the last step it carried
        in_flight = 0  # updates sent and not yet answered by their idle (ipywidgets' _pending_msgs)
        buffered: float | None = None  # the value waiting for that idle (ipywidgets' _msg_buffer)
        steps = 0
        sends: list = []

        def send(value_to_send: float) -> None:
            nonlocal in_flight
            in_flight += 1
            sends.append(asyncio.ensure_future(self._send_update(value_to_send, steps, carried)))

        def listen(message):
            nonlocal in_flight, buffered
            kind = message["header"]["msg_type"]
            parent = (message.get("parent_header") or {}).get("msg_id")
            if kind == "status" and message["content"]["execution_state"] == "idle" and parent in carried:
                in_flight = max(0, in_flight - 1)
                if buffered is not None and in_flight < 1:
                    value_to_send, buffered = buffered, None
                    send(value_to_send)
            elif (
                kind == "comm_msg"
                and message["content"]["comm_id"] == self.image
                and message["content"]["data"].get("method") == "update"
                and "value" in message["content"]["data"].get("state", {})
                and parent in carried
            ):
                now = time.monotonic()
                answered = carried[parent]
                while hand and hand[0][0] <= answered:
                    self.latencies.append(1000 * (now - hand.pop(0)[1]))

        self.kernel.listeners.append(listen)
        reader = asyncio.create_task(self._read_forever())
        direction = 1
        end = time.monotonic() + duration
        await asyncio.sleep(min(offset, duration))
        try:
            while time.monotonic() < end:
                burst_end = min(end, time.monotonic() + burst)
                while time.monotonic() < burst_end:
                    if not low <= value + direction * increment <= high:
                        direction = -direction
                    value = round(value + direction * increment, 10)
                    steps += 1
                    hand.append((steps, time.monotonic()))
                    if in_flight >= 1:
                        buffered = value
                    else:
                        send(value)
                    await asyncio.sleep(step)
                await asyncio.sleep(min(think, max(0.0, end - time.monotonic())))
            await asyncio.sleep(2.0)  # let the last burst's image arrive
        finally:
            reader.cancel()
            self.kernel.listeners.remove(listen)
            await asyncio.gather(*sends, return_exceptions=True)
        self.unanswered = len(hand)

    async def _send_update(self, value: float, step: int, carried: dict) -> None:
        message = self.kernel.update_message(self.slider, {"value": value})
        carried[message["header"]["msg_id"]] = step  # before it leaves: its idle may come back at once
        await self.kernel.send(message)

    async def _read_forever(self):
        while True:
            try:
                await self.kernel.receive(timeout=3600)
            except asyncio.CancelledError:
                raise
            except Exception:  # noqa: BLE001 - a closed socket ends the reader
                return


async def one_level(hub, count: int, cells: list[str], args) -> dict:
    students = [Student(hub, f"student{i}") for i in range(1, count + 1)]
    asyncio.get_running_loop().set_default_executor(ThreadPoolExecutor(max_workers=count + 4))
    logins = await asyncio.gather(*(s.login_to_kernel(cells) for s in students))
    await asyncio.gather(*(s.run_chapter() for s in students))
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
        "chapter_s_median": statistics.median(s.chapter_seconds for s in students),
        "cpu_percent_per_student": statistics.median(cpu),
        "rss_mib_per_student": statistics.median(m[0] for m in memory),
        "pss_mib_per_student": statistics.median(m[1] for m in memory),
        "unanswered": sum(s.unanswered for s in students),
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
    if args.storm:
        return main_storm(args)
    edition = Path(hub_helpers.ROOT / "notebooks" / CHAPTER)
    from lecture12 import editions

    cells = FLOOR_CELLS if args.floor else code_cells_from(editions, edition)
    results = []
    with hub_helpers.Hub(max(args.students), cull_idle=0, startup_timeout=300) as hub:
        for count in args.students:
            print(f"# {count} students ...", file=sys.stderr, flush=True)
            result = asyncio.run(one_level(hub, count, cells, args))
            results.append(result)
            print(json.dumps(result), file=sys.stderr, flush=True)
    reference = results[0]
    print(
        "| students | steps | p50 ms | p95 ms | p50 / N=1 | p95 / N=1 | login -> kernel s (median, max) "
        "| CPU % of a core / student | CPU ms / step: kernel, server, hub+proxy, client | box CPU % "
        "| RSS MiB / student | PSS MiB / student | load avg (1 min) |"
    )
    print("| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |")
    for r in results:
        per_step = r["cpu_ms_per_step"]
        print(
            f"| {r['students']} | {r['steps']} | {r['p50_ms']:.0f} | {r['p95_ms']:.0f} "
            f"| {r['p50_ms'] / reference['p50_ms']:.1f}x | {r['p95_ms'] / reference['p95_ms']:.1f}x "
            f"| {r['login_to_kernel_s_median']:.1f}, {r['login_to_kernel_s_max']:.1f} "
            f"| {r['cpu_percent_per_student']:.0f} "
            f"| {', '.join(f'{per_step[kind]:.1f}' for kind in ('kernel', 'server', 'hub', 'client'))} "
            f"| {r['box_cpu_percent']:.0f} | {r['rss_mib_per_student']:.0f} "
            f"| {r['pss_mib_per_student']:.0f} | {r['load_average'][0]:.1f} |"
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
