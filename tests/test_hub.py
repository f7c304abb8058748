"""``lecture12 hub``: a real JupyterHub, configurable-http-proxy and two demo students, on 127.0.0.1.

The fast tests check the settings, the generated config and the hand-out (publish + nbgitpuller). The class
tests start ``lecture12 hub --demo 2`` (needs root, to make the students' Unix users, and ``make hub-env``)
and drive it through the proxy: two students log in with Chromium and run chapter 3 of their own copy; one
student's kernel is refused the other's home; a request without a login gets the login page; a wrong password
is refused; Ctrl-C leaves no process behind. The Unix users are removed afterwards.
"""

from __future__ import annotations

import asyncio
import html
import json
import os
import pwd
import re
import socket
import stat
import statistics
import subprocess
import sys
import time
import urllib.error
import urllib.parse
import urllib.request
from pathlib import Path

import pytest
from support import browser, hub_helpers

from lecture12.hub import HubError, course, launch
from lecture12.hub.config import Secrets, render_config

pytestmark = pytest.mark.slow  # real hubs, their students' servers and Chromium

ROOT = Path(__file__).resolve().parents[1]
NOTEBOOKS = ROOT / "notebooks"
IS_ROOT = os.geteuid() == 0


def _settings(tmp_path, **options):
    options.setdefault("notebooks", NOTEBOOKS)
    options.setdefault("state_dir", tmp_path / "state")
    options.setdefault("python", sys.executable)
    return launch.settings_from(**options)


# --- settings, config, hand-out (no hub) -------------------------------------------------------------


def test_more_than_one_student_without_root_is_refused_and_says_why(tmp_path):
    with pytest.raises(HubError, match="not running as root.*own Unix user"):
        _settings(tmp_path, demo=2, is_root=False)
    single = _settings(tmp_path, demo=1, is_root=False)  # one student is fine: nobody to keep apart
    assert single.students == ("student1",) and not single.isolated


def test_options_are_checked_and_named(tmp_path):
    with pytest.raises(HubError, match="--roster FILE or --demo N"):
        _settings(tmp_path, is_root=True)
    roster = tmp_path / "roster.txt"
    roster.write_text("# class of 2026\nl12ada\n\nl12alan  # TA\n")
    settings = _settings(tmp_path, roster=roster, instructor="l12grace", is_root=True)
    assert settings.students == ("l12ada", "l12alan", "l12grace") and settings.demo_password is None
    roster.write_text("ada\nAda Lovelace\n")
    with pytest.raises(HubError, match=r"--roster .*line 2.*'Ada Lovelace'"):
        _settings(tmp_path, roster=roster, is_root=True)
    roster.write_text("ada\nada\n")
    with pytest.raises(HubError, match="listed twice"):
        _settings(tmp_path, roster=roster, is_root=True)
    with pytest.raises(HubError, match="--port"):
        _settings(tmp_path, demo=1, port=70000, is_root=True)
    with pytest.raises(HubError, match="--python"):
        _settings(tmp_path, demo=1, python=tmp_path / "nope", is_root=True)
    with pytest.raises(HubError, match="--proxy"):
        _settings(tmp_path, demo=1, proxy=str(tmp_path / "nope"), is_root=True)
    with pytest.raises(HubError, match="--memory-limit: expected at least 64M, got 1000 bytes"):
        _settings(tmp_path, demo=1, memory_limit=1000, is_root=True)
    with pytest.raises(HubError, match="--cpu-limit: expected 0.01"):
        _settings(tmp_path, demo=1, cpu_limit=0, is_root=True)
    with pytest.raises(HubError, match="--tasks-limit: expected at least 32"):
        _settings(tmp_path, demo=1, tasks_limit=4, is_root=True)


def test_config_names_the_real_engines_and_compiles(tmp_path):
    roster = tmp_path / "roster.txt"
    roster.write_text("l12ada\nl12alan\n")
    settings = _settings(
        tmp_path, roster=roster, instructor="l12grace", cull_idle=600, memory_limit=3 << 30, is_root=True
    )
    text = render_config(settings, Secrets("p" * 64, "h" * 32, "s" * 48), hub_port=8081, proxy_api_port=8001)
    compile(text, "jupyterhub_config.py", "exec")
    for line in [
        "c.JupyterHub.ip = '127.0.0.1'",
        "c.JupyterHub.authenticator_class = 'pam'",
        "c.Authenticator.admin_users = {'l12grace'}",
        "c.JupyterHub.spawner_class = limited_spawner(limits, files=1024, ",
        "c.Spawner.args = ['--KernelManager.transport=ipc']",  # sockets in the private /tmp, no ports
        "'JUPYTER_RUNTIME_DIR': '/tmp/jupyter-runtime'",
        f"limits = Limits(memory={3 << 30}, ",
        f"c.ConfigurableHTTPProxy.command = [{str(settings.proxy_command)!r}]",
        "c.JupyterHub.cleanup_servers = True",
        "c.Spawner.env_keep = ['JUPYTERHUB_SINGLEUSER_APP', 'LANG', 'LC_ALL', 'PATH']",  # no PYTHONPATH
    ]:
        assert line in text
    assert "jupyterhub_idle_culler" in text and "--timeout=600" in text
    with_quiz = render_config(
        settings, Secrets("p" * 64, "h" * 32, None), hub_port=8081, proxy_api_port=8001, quiz_port=8123
    )
    compile(with_quiz, "jupyterhub_config.py", "exec")
    assert "'lecture12.hub.quizservice'" in with_quiz and "'url': 'http://127.0.0.1:8123'" in with_quiz
    assert "'access:services!service=quiz'" in with_quiz.split("c.Spawner.server_token_scopes = ")[1]
    assert "'LECTURE12_QUIZ_URL': 'http://127.0.0.1:8123/services/quiz/'" in with_quiz
    assert "configurable-http-proxy" in str(settings.proxy_command)
    assert str(ROOT / "node_modules") in str(settings.proxy_command)  # the pinned one, not a download


def test_beyond_loopback_the_demo_password_and_plain_http_are_refused(tmp_path):
    roster = tmp_path / "roster.txt"
    roster.write_text("l12ada\n")
    with pytest.raises(HubError, match=r"--demo with --ip 0\.0\.0\.0.*--roster"):
        _settings(tmp_path, demo=2, ip="0.0.0.0", is_root=True)
    with pytest.raises(
        HubError, match=r"--ip 192\.0\.2\.7 reaches beyond.*--ssl-cert FILE and --ssl-key FILE"
    ):
        _settings(tmp_path, roster=roster, ip="192.0.2.7", is_root=True)
    with pytest.raises(HubError, match="--ip \\(every address\\)"):
        _settings(tmp_path, roster=roster, ip="", is_root=True)
    cert, key = tmp_path / "cert.pem", tmp_path / "key.pem"
    cert.write_text("x")
    with pytest.raises(HubError, match="--ssl-cert and --ssl-key: give both"):
        _settings(tmp_path, roster=roster, ip="192.0.2.7", ssl_cert=cert, is_root=True)
    with pytest.raises(HubError, match="--ssl-key: .*key.pem' is not a file"):
        _settings(tmp_path, roster=roster, ip="192.0.2.7", ssl_cert=cert, ssl_key=key, is_root=True)
    key.write_text("x")
    settings = _settings(tmp_path, roster=roster, ip="192.0.2.7", ssl_cert=cert, ssl_key=key, is_root=True)
    assert settings.url == "https://192.0.2.7:8000/"
    text = render_config(settings, Secrets("p" * 64, "h" * 32), hub_port=8081, proxy_api_port=8001)
    assert f"c.JupyterHub.ssl_cert = {str(cert)!r}" in text and f"c.JupyterHub.ssl_key = {str(key)!r}" in text
    assert _settings(tmp_path, demo=1, ip="127.0.0.1", is_root=True).url.startswith("http://127.0.0.1")
    with pytest.raises(HubError, match="--roster: .*needs root"):
        _settings(tmp_path, roster=roster, is_root=False)


@pytest.mark.skipif(not IS_ROOT, reason="the hub checks existing accounts as root")
def test_a_roster_naming_a_system_account_is_refused_and_changes_nothing(tmp_path):
    roster = tmp_path / "roster.txt"
    roster.write_text("l12ada\nbin\n")
    before = os.stat("/usr/bin")
    hub = [sys.executable, "-m", "lecture12.cli", "hub", f"--state={tmp_path / 'state'}"]
    environment = {**os.environ, "PYTHONPATH": str(ROOT)}
    try:
        done = subprocess.run(
            [*hub, f"--roster={roster}", f"--port={launch.free_port()}", f"--home-root={tmp_path / 'homes'}"]
            + [f"--python={sys.executable}"],
            capture_output=True,
            text=True,
            env=environment,
            timeout=60,
        )
    finally:  # whatever a broken hub made, it recorded: remove it
        subprocess.run([*hub, "--remove-users"], env=environment, capture_output=True, timeout=60)
    assert done.returncode != 0
    assert "--roster: 'bin' is already an account on this machine" in done.stderr, done.stderr
    assert "Traceback" not in done.stderr
    after = os.stat("/usr/bin")
    assert (after.st_uid, after.st_gid, after.st_mode) == (before.st_uid, before.st_gid, before.st_mode)
    with pytest.raises(KeyError):
        pwd.getpwnam("l12ada")  # refused before anything was made
    assert not (tmp_path / "homes").exists()


def test_the_default_limits_scale_with_the_class_and_are_in_the_help():
    from lecture12.hub.limits import default_limits

    small, large = default_limits(2), default_limits(40)
    assert large[0] < small[0] and large[0] >= 512 << 20 and small[0] <= 4 << 30
    assert small[1] >= 0.5 and large[2] <= small[2]
    done = subprocess.run(
        [sys.executable, "-m", "lecture12.cli", "hub", "--help"], capture_output=True, text=True, check=True
    )
    for option in ("--memory-limit", "--cpu-limit", "--tasks-limit"):
        assert option in done.stdout
    assert f"{default_limits(10)[0] / 2**30:.1f}G for 10 students" in done.stdout


def test_a_taken_port_gets_a_clear_message(tmp_path):
    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen()
        port = taken.getsockname()[1]
        done = subprocess.run(
            [sys.executable, "-m", "lecture12.cli", "hub", "--demo=1", f"--port={port}"]
            + [f"--state={tmp_path}", f"--python={sys.executable}"],
            capture_output=True,
            text=True,
            env={**os.environ, "PYTHONPATH": str(ROOT)},
            timeout=60,
        )
    assert done.returncode != 0
    assert f"--port: 127.0.0.1:{port} is already in use" in done.stderr


def _edit_markdown(path: Path, old: str, new: str) -> None:
    notebook = json.loads(path.read_text())
    for cell in notebook["cells"]:
        source = "".join(cell["source"])
        if old in source:
            cell["source"] = source.replace(old, new)
            path.write_text(json.dumps(notebook, indent=1))
            return
    raise AssertionError(f"{old!r} not in {path.name}")


def test_an_updated_edition_reaches_students_without_overwriting_their_work(tmp_path):
    """publish -> nbgitpuller clone; the student edits ch. 3; the instructor edits ch. 3 and ch. 4 and
    publishes; the next pull brings ch. 4's change and keeps the student's ch. 3."""
    from nbgitpuller.pull import GitPuller

    notebooks = tmp_path / "notebooks"
    subprocess.run(["cp", "-r", str(NOTEBOOKS), str(notebooks)], check=True)
    repo = tmp_path / "state" / "course.git"
    first = course.publish(notebooks, repo)
    assert first and course.publish(notebooks, repo) is None  # nothing new, no commit
    home = tmp_path / "home" / course.COURSE_FOLDER
    env = {**os.environ, "GIT_CONFIG_SYSTEM": str(repo.parent / "gitconfig")}
    os.environ.update(env)
    for _ in GitPuller(f"file://{repo}", str(home), branch=course.BRANCH, depth=0).pull():
        pass
    assert sorted(p.name for p in home.glob("*.ipynb")) == sorted(p.name for p in notebooks.glob("*.ipynb"))
    mine = home / "03_pid.ipynb"
    text = mine.read_text()
    assert "BEGIN SOLUTION" not in text  # the student edition, not the instructor's
    student_text = text.replace("# PID", "# PID (my notes: kd damps the ringing)", 1)
    assert student_text != text
    mine.write_text(student_text)
    _edit_markdown(notebooks / "04_stability.ipynb", "Lyapunov", "Lyapunov (updated)")
    _edit_markdown(notebooks / "03_pid.ipynb", "# PID", "# PID (instructor's new title)")
    assert course.publish(notebooks, repo, message="Update") not in (None, first)
    for _ in GitPuller(f"file://{repo}", str(home), branch=course.BRANCH, depth=0).pull():
        pass
    assert mine.read_text() == student_text  # the student's work is kept
    assert "Lyapunov (updated)" in (home / "04_stability.ipynb").read_text()  # the update arrived


# --- the class: a real hub with two demo students -------------------------------------------------

needs_class = pytest.mark.skipif(
    not (IS_ROOT and hub_helpers.hub_env_ready()),
    reason="needs root (to make the students' Unix users) and `make hub-env` (the students' venv)",
)


@needs_class
def test_an_idle_server_is_culled():  # runs before the class hub below (same demo names)
    with hub_helpers.Hub(1, cull_idle=10, extra=["--cull-every=5"]) as small:
        small.start_server("student1")
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline:
            if not small.api("users/student1").get("servers"):
                break
            time.sleep(2)
        assert not small.api("users/student1").get("servers"), "the idle server was not culled in 120 s"
        assert "idle-culler" in small.hub_log() and "Culling server" in small.hub_log()


@needs_class
def test_a_roster_logs_in_only_with_each_students_own_secret_over_https():
    """The hub makes the roster's accounts with a first secret each (PAM); its proxy speaks only TLS."""
    names = ["l12ada", "l12alan"]
    with hub_helpers.Hub(roster=names, tls=True) as running:
        listing = running.secrets_file.stat()
        assert (listing.st_uid, stat.S_IMODE(listing.st_mode)) == (0, 0o600)  # for the instructor only
        assert sorted(running.secrets) == names and len(set(running.secrets.values())) == 2
        ada, alan = (running.secrets[name] for name in names)
        with pytest.raises(OSError):  # no plain-text http on the class's port (the TLS end hangs up)
            urllib.request.urlopen(f"http://127.0.0.1:{running.port}/hub/login", timeout=10)

        def refused(name, password):
            _, url, _, status = running.login(name, password, then="/hub/home")
            return status == 403 and "/hub/login" in url

        # a classmate knows the name, not the secret (each refusal costs 3 s: PAM's pam_faildelay)
        for attempt in ("", alan):
            assert refused("l12ada", attempt), attempt
        _, url, _, status = running.login("l12ada", ada, then="/hub/home")  # her own first login
        assert status == 200 and url == f"{running.url}/hub/home"
        for attempt in (alan, ada + "x"):  # and after it, still no way in without her secret
            assert refused("l12ada", attempt), attempt
        assert refused("l12alan", ada)


@pytest.fixture(scope="module")
def hub():
    if IS_ROOT and not hub_helpers.hub_env_ready() and os.environ.get("CI") == "true":
        pytest.fail("`make hub-env` has not been run")
    extra = ["--singleuser-arg=--LabApp.expose_app_in_browser=True"]
    extra += [
        "--memory-limit=1G",
        "--tasks-limit=256",
    ]  # for the noisy neighbour (and the box's default CPUs)
    with hub_helpers.Hub(2, cull_idle=3600, extra=extra) as running:
        yield running


@needs_class
def test_without_a_login_you_get_the_login_page(hub):
    for path in ("/", "/user/student1/lab", "/hub/spawn"):
        with urllib.request.urlopen(hub.url + path, timeout=30) as page:
            assert "/hub/login" in page.geturl(), path
            assert 'name="password"' in page.read().decode()


@needs_class
def test_a_wrong_password_is_refused(hub):
    _, url, html, status = hub.login("student1", hub.password + "x")
    assert status == 403 and "/hub/login" in url and "Invalid username or password" in html
    _, url, html, status = hub.login("intruder", hub.password)  # not a demo student
    assert status == 403 and "/hub/login" in url
    assert "intruder" not in {user["name"] for user in hub.api("users")}  # and no account appeared
    _, url, html, status = hub.login("student2", hub.password)  # the right one gets in
    assert status == 200 and "/hub/login" not in url


def _open_chapter_3(chromium, hub, name: str):
    context = chromium.new_context(viewport={"width": 1280, "height": 1000})
    page = hub_helpers.log_in_through_proxy(context, hub, name)
    hub_helpers.open_course_notebook(page, hub, name, "03_pid.ipynb")
    return context, page


@needs_class
def test_two_students_run_chapter_3_of_their_own_copy_through_the_proxy(hub):
    sync_api = browser.playwright_or_skip()
    artifacts = ROOT / "test-artifacts"
    artifacts.mkdir(exist_ok=True)
    with sync_api.sync_playwright() as p:
        chromium = browser.launch_chromium(p)
        try:
            for name in hub.names:
                context, page = _open_chapter_3(chromium, hub, name)
                try:
                    assert page.url.startswith(f"{hub.url}/user/{name}/")  # through the proxy, as them
                    browser.run_all_cells(page, timeout=300)
                    assert browser.errors_on_page(page) == [] or all(
                        "NotImplementedError" in e or "not implemented yet" in e
                        for e in browser.errors_on_page(page)
                    )  # the student edition's stubs are the only errors allowed
                    output = page.locator(f".jp-OutputArea-output:has({browser.SLIDER_HANDLES})").first
                    output.scroll_into_view_if_needed()
                    browser.install_probe(page, output.element_handle(), "img")
                    kind, act = browser.keyboard_actuator(page, output)
                    assert kind == "slider"
                    result = browser.step_latencies(page, act, 2, timeout=10.0)  # raises if nothing repaints
                    assert len(result["latencies"]) == 2
                    page.screenshot(path=str(artifacts / f"hub-{name}-03_pid.png"))
                finally:
                    context.close()
        finally:
            chromium.close()
    homes = {name: Path(pwd.getpwnam(name).pw_dir) for name in hub.names}
    for name, home in homes.items():  # each ran their own copy, owned by them, private
        info = home.stat()
        assert info.st_uid == pwd.getpwnam(name).pw_uid and stat.S_IMODE(info.st_mode) == 0o700
        assert (home / "lecture12" / "03_pid.ipynb").stat().st_uid == pwd.getpwnam(name).pw_uid


@needs_class
def test_one_students_kernel_cannot_touch_anothers_home(hub):
    hub.start_server("student1")
    hub.start_server("student2")
    other = Path(pwd.getpwnam("student2").pw_dir)
    token = hub.user_token("student1")

    async def attempts():
        kernel = await hub_helpers.Kernel.start(hub, "student1", token)
        try:
            results = {}
            for label, code in {
                "whoami": "import os; print(os.getuid())",
                "list": f"os.listdir({str(other)!r})",
                "read": f"open({str(other / 'lecture12' / '03_pid.ipynb')!r}).read()",
                "write": f"open({str(other / 'planted.txt')!r}, 'w').write('x')",
            }.items():
                results[label] = await kernel.execute(code)
            return results
        finally:
            await kernel.close()

    results = asyncio.run(attempts())
    # the student's server sent on that websocket without Nagle's delay (lecture12.wire reads the option)
    assert re.search(r"lecture12: kernel \S+ websocket TCP_NODELAY=1", hub.hub_log()), hub.hub_log()[-2000:]
    assert results["whoami"]["stdout"].strip() == str(pwd.getpwnam("student1").pw_uid)
    assert (other / "lecture12" / "03_pid.ipynb").exists()  # there on the machine: refused, or hidden
    for label in ("list", "read", "write"):  # (a home under /tmp is outside the student's private /tmp)
        assert results[label]["status"] == "error", label
        assert results[label]["error"].startswith(("PermissionError", "FileNotFoundError")), results[label]
    assert not (other / "planted.txt").exists()


_BUSY = "import time\nend = time.time() + 300\nwhile time.time() < end:\n    pass\n"
NOISE = {
    # a busy loop per core, each in a session of its own with an empty environment: nothing but the
    # student's cgroups still knows they are the student's once the kernel is gone
    "spin": (
        "import os, subprocess, sys\n"
        f"spin = [subprocess.Popen([sys.executable, '-c', {_BUSY!r}, 'lecture12-noisy'], env={{}}, "
        "start_new_session=True, stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, "
        "stderr=subprocess.DEVNULL) for _ in range(os.cpu_count())]\n"
        "print(' '.join(str(p.pid) for p in spin))"
    ),
    # a fork bomb, bounded at 2000 children (each sleeps, then is killed)
    "fork": (
        "import os, time\n"
        "children = []\n"
        "try:\n"
        "    for _ in range(2000):\n"
        "        pid = os.fork()\n"
        "        if pid == 0:\n"
        "            time.sleep(60)\n"
        "            os._exit(0)\n"
        "        children.append(pid)\n"
        "finally:\n"
        "    print(len(children), 'children')\n"
        "    for pid in children:\n"
        "        os.kill(pid, 9)\n"
        "        os.waitpid(pid, 0)\n"
    ),
    # twice the memory limit, written (np.ones touches every page): within the box's RAM, past the limit
    "memory": "import numpy as np\nblock = np.ones((2 << 30) // 8)\nprint(block.nbytes)",
}


async def _run_until_reply_or_death(kernel, code: str, timeout: float = 120.0) -> dict:
    """Run ``code``: ``{'state', 'error', 'stdout'}``, state 'replied', or 'restarting'/'dead' if it died."""
    request = kernel.execute_message(code)
    await kernel.send(request)
    msg_id, stdout, error = request["header"]["msg_id"], [], None
    deadline = time.monotonic() + timeout
    while True:
        message = await kernel.receive(max(1.0, deadline - time.monotonic()))
        kind, content = message["header"]["msg_type"], message["content"]
        if kind == "status" and content["execution_state"] in ("restarting", "dead"):
            return {"state": content["execution_state"], "error": error, "stdout": "".join(stdout)}
        if (message.get("parent_header") or {}).get("msg_id") != msg_id:
            continue
        if kind == "stream":
            stdout.append(content["text"])
        elif kind == "error":
            error = f"{content['ename']}: {content['evalue']}"
        elif kind == "execute_reply":
            return {"state": "replied", "error": error, "stdout": "".join(stdout)}


def _swapped_pages() -> int:
    fields = dict(line.split() for line in Path("/proc/vmstat").read_text().splitlines())
    return int(fields["pswpout"]) + int(fields["pswpin"])


@needs_class
def test_a_noisy_neighbour_cannot_take_the_machine(hub):
    """Student 1 allocates past the limit, spins every core and forks; student 2's slider keeps its pace."""
    hub.start_server("student1")
    hub.start_server("student2")
    tokens = {name: hub.user_token(name) for name in hub.names}
    swap_total = next(
        int(line.split()[1]) for line in Path("/proc/meminfo").read_text().splitlines() if "SwapTotal" in line
    )

    async def scene():
        noisy = await hub_helpers.Kernel.start(hub, "student1", tokens["student1"])
        quiet = await hub_helpers.Kernel.start(hub, "student2", tokens["student2"])
        try:
            # nothing rendered ahead in idle time (it would share the kernel's CPU with the measured round
            # trips, alone and crowded alike, in whatever mix the timing gives)
            await quiet.execute("from lecture12.widgets.live import Interactive\nInteractive.precompute = 0")
            slider, image, state = await hub_helpers.open_demo(quiet)
            # each value new and off the slider's grid: no frame of it is cached, so every round trip, alone
            # or crowded, is a full update and render in the kernel
            low, high = state["min"], state["max"]
            values = [round(low + (high - low) * ((0.5 + i * 0.6180339887) % 1), 9) for i in range(40)]
            await hub_helpers.slider_round_trip(quiet, slider, image, values[0])  # warm
            alone = [await hub_helpers.slider_round_trip(quiet, slider, image, v) for v in values[1:11]]
            swapped = _swapped_pages()
            spin = await noisy.execute(NOISE["spin"])
            spinners = [int(pid) for pid in spin["stdout"].split()]

            async def neighbour():
                fork = await _run_until_reply_or_death(noisy, NOISE["fork"])
                memory = await _run_until_reply_or_death(noisy, NOISE["memory"])
                return fork, memory

            noise = asyncio.ensure_future(neighbour())
            crowded = []
            for value in values[11:]:
                crowded.append(await hub_helpers.slider_round_trip(quiet, slider, image, value))
                if noise.done() and len(crowded) >= 10:
                    break
            fork, memory = await asyncio.wait_for(noise, 180)
            survived = await quiet.execute("print('still here')")
            return alone, crowded, fork, memory, spinners, survived, _swapped_pages() - swapped
        finally:
            await quiet.close()
            await noisy.close()

    alone, crowded, fork, memory, spinners, survived, swapped = asyncio.run(scene())
    quiet_ms, crowded_ms = 1000 * statistics.median(alone), 1000 * statistics.median(crowded)
    print(
        f"slider round trip: {quiet_ms:.0f} ms alone, {crowded_ms:.0f} ms beside the noise; "
        f"SwapTotal {swap_total} kB"
    )
    # the fork bomb is refused in the student's notebook: fork fails once they hold --tasks-limit threads
    assert fork["state"] == "replied" and (fork["error"] or "").startswith("BlockingIOError"), fork
    assert 0 < int(fork["stdout"].split()[0]) < 256, fork
    # past the memory limit the kernel is killed; the server tells the notebook ("Kernel Restarting")
    assert memory["state"] in ("restarting", "dead"), memory
    assert "KernelRestarter: restarting kernel" in hub.hub_log()
    # the other student's kernel lives on, at its own pace
    assert survived["stdout"] == "still here\n"
    assert crowded_ms <= 2 * quiet_ms, (alone, crowded)
    assert swapped == 0  # no page went to swap (SwapTotal is printed: 0 means the box has none)
    owner = pwd.getpwnam("student1").pw_uid
    running = [pid for pid in spinners if Path(f"/proc/{pid}").exists()]
    assert running and all(Path(f"/proc/{pid}").stat().st_uid == owner for pid in running)
    # ...and they outlive the kernel; test_ctrl_c... below checks that they do not outlive the hub


@needs_class
def test_quizzes_are_checked_by_the_hubs_service_and_recorded_under_the_hubs_user_name(hub):
    """The students' bank has no key; the hub's quiz service checks a Check
    from the student's kernel (its server token), keeps every choice's feedback, and records it with the
    hub's user name, first try first; a kernel cannot claim another name, and a token without the scope
    is refused."""
    from lecture12.quizrecords import read_records

    hub.start_server("student1")
    token = hub.user_token("student1")
    bank = json.loads((ROOT / "lecture12" / "quizzes" / "chapter_03.json").read_text())["questions"][0]
    wrong_choice = (bank["answer"] + 1) % 4
    code = (
        "from lecture12 import quiz\n"
        "w = quiz.show(3)\n"
        "v = w.questions[0]\n"
        "print(v.question.answer, v.question.feedback)\n"
        "order = quiz.shuffle_order(3, 1)\n"
        f"v.choices.value = order.index({wrong_choice}); v.check.click(); print(v.feedback.value)\n"
        f"v.choices.value = order.index({bank['answer']}); v.check.click(); print(v.feedback.value)\n"
        "print(w.score.value)\n"
        "import json, os, urllib.request\n"
        "r = urllib.request.Request(os.environ['LECTURE12_QUIZ_URL'] + 'check', method='POST',\n"
        "    data=json.dumps({'chapter': 3, 'question': 1, 'choice': 0, 'student': 'student2'}).encode(),\n"
        "    headers={'Authorization': 'token ' + os.environ['JUPYTERHUB_API_TOKEN']})\n"
        "print(json.load(urllib.request.urlopen(r))['first'])\n"
        "r.headers['Authorization'] = 'token nonsense'\n"
        "try: urllib.request.urlopen(r)\n"
        "except Exception as e: print('refused', getattr(e, 'code', e))\n"
    )

    async def run():
        kernel = await hub_helpers.Kernel.start(hub, "student1", token)
        try:
            return await kernel.execute(code)
        finally:
            await kernel.close()

    result = asyncio.run(run())
    assert result["status"] == "ok", result
    lines = result["stdout"].splitlines()
    assert lines[0] == "None None"  # the students' venv holds no answer and no feedback
    wrong, right = (
        bank["choices"][(bank["answer"] + 1) % 4]["feedback"],
        bank["choices"][bank["answer"]]["feedback"],
    )
    assert "Not quite." in lines[1] and html.escape(wrong, quote=False) in lines[1]
    assert "Right!" in lines[2] and html.escape(right, quote=False) in lines[2]
    assert "first try 0 of" in lines[3]
    assert lines[4] == "True" and lines[5] == "refused 403"
    records = read_records(hub.state / "quiz" / "records.jsonl")
    assert [(r.student, r.chapter, r.question, r.correct, r.first) for r in records] == [
        ("student1", 3, 0, False, True),
        ("student1", 3, 0, True, False),
        ("student1", 3, 1, bank_answer_is(3, 1, 0), True),  # recorded as student1, not the claimed name
    ]


def bank_answer_is(chapter: int, question: int, choice: int) -> bool:
    questions = json.loads((ROOT / "lecture12" / "quizzes" / f"chapter_{chapter:02d}.json").read_text())[
        "questions"
    ]
    return questions[question]["answer"] == choice


#: a hostile student's kernel: every question's ``reveal`` as fast as it can (QUIZ_FLOOD), then, waiting out
#: the rate limit (``Retry-After``), the ones limited again and the page's way (a wrong check, "Show answer",
#: the right check) on the questions ALLOWED (QUIZ_AFTER)
QUIZ_LOOP = """
import json, os, time, urllib.error, urllib.request
HEADERS = {'Authorization': 'token ' + os.environ['JUPYTERHUB_API_TOKEN']}
def post(action, body):
    request = urllib.request.Request(os.environ['LECTURE12_QUIZ_URL'] + action, method='POST',
        data=json.dumps(body).encode(), headers=HEADERS)
    try:
        with urllib.request.urlopen(request, timeout=30) as reply:
            return reply.status, json.load(reply), None
    except urllib.error.HTTPError as error:
        return error.code, json.load(error), error.headers.get('Retry-After')
def patient(action, body):
    while True:
        status, reply, after = post(action, body)
        if status != 429:
            return status, reply
        time.sleep(float(after))
"""
QUIZ_FLOOD = "flood = [[c, q, *post('reveal', {'chapter': c, 'question': q})] for c, q in QUESTIONS]\n"
QUIZ_AFTER = """
again = [[c, q, *patient('reveal', {'chapter': c, 'question': q})] for c, q, s, _, _ in flood if s == 429]
allowed = []
for c, q, wrong, right in ALLOWED:
    allowed.append([patient('check', {'chapter': c, 'question': q, 'choice': wrong}),
                    patient('reveal', {'chapter': c, 'question': q}),
                    patient('check', {'chapter': c, 'question': q, 'choice': right})])
print(json.dumps({'flood': flood, 'again': again, 'allowed': allowed}))
"""


def _quiz_key() -> dict[tuple[int, int], int]:
    """(chapter, question) -> the right choice, from the instructor's bank."""
    key = {}
    for path in sorted((ROOT / "lecture12" / "quizzes").glob("chapter_*.json")):
        for number, question in enumerate(json.loads(path.read_text())["questions"]):
            key[int(path.stem.split("_")[1]), number] = question["answer"]
    return key


def _quiz_post(hub, token: str, action: str, body: dict) -> tuple[int, dict]:
    """A request to the quiz service through the hub's proxy, with ``token``."""
    request = urllib.request.Request(
        f"{hub.url}/services/quiz/{action}",
        data=json.dumps(body).encode(),
        method="POST",
        headers={"Authorization": f"token {token}"},
    )
    try:
        with hub.open(request) as reply:
            return reply.status, json.load(reply)
    except urllib.error.HTTPError as error:
        return error.code, json.load(error)


@pytest.mark.slow
@needs_class
def test_a_kernel_asking_the_real_hubs_quiz_service_for_every_answer_gets_none_and_costs_only_itself(hub):
    """Issue 28 §1 on the real hub: a student's kernel token (its server's ``JUPYTERHUB_API_TOKEN``) calls
    ``reveal`` for all 44 questions, as fast as it can and then waiting out the limit. Each is refused (409)
    unless that student checked it wrong before, the limit bites (429 with Retry-After) while a classmate is
    answered, a reveal after a wrong check is recorded and no later check of it is ``first``, and the
    classmate's records are as they were."""
    from lecture12.quizrecords import read_log

    records = hub.state / "quiz" / "records.jsonl"

    def log():
        checks, reveals, problems = read_log(records) if records.exists() else ([], [], [])
        assert problems == []
        return checks, reveals

    key = _quiz_key()
    assert len(key) == 44
    hub.start_server("student1")
    honest_quiz = hub.api(  # student2's own token, with the scope their server's token has
        "users/student2/tokens",
        method="POST",
        body={"note": "lecture12 tests", "expires_in": 3600, "scopes": ["access:services!service=quiz"]},
    )["token"]
    chosen = [(5, 0), (8, 1)]  # the page's way: check wrong, "Show answer", check right
    checks, reveals = log()
    touched = {(r.student, r.chapter, r.question) for r in checks + reveals}
    assert not touched & {(name, *q) for q in chosen for name in ("student1", "student2")}
    wrong_before = {(r.chapter, r.question) for r in checks if r.student == "student1" and not r.correct}
    shown_before = {(r.chapter, r.question) for r in reveals if r.student == "student1"}
    assert _quiz_post(hub, honest_quiz, "check", {"chapter": 5, "question": 0, "choice": key[5, 0]})[0] == 200
    theirs_before = [r for r in log()[0] if r.student == "student2"]  # the classmate's, with one new right
    assert theirs_before[-1].first and theirs_before[-1].correct and (theirs_before[-1].chapter == 5)
    allowed = [[c, q, (key[c, q] + 1) % 4, key[c, q]] for c, q in chosen]
    setup = QUIZ_LOOP + f"QUESTIONS = {sorted(key)!r}\nALLOWED = {allowed!r}\n"

    async def run():
        kernel = await hub_helpers.Kernel.start(hub, "student1", hub.user_token("student1"))
        try:
            flooded = await kernel.execute(setup + QUIZ_FLOOD + "print(json.dumps(flood))")
            # while student1 is limited, the classmate is answered
            classmate = _quiz_post(hub, honest_quiz, "check", {"chapter": 8, "question": 1, "choice": 0})
            return flooded, classmate, await kernel.execute(QUIZ_AFTER)
        finally:
            await kernel.close()

    flooded, classmate, after = asyncio.run(run())
    assert flooded["status"] == after["status"] == "ok", (flooded, after)
    flood = json.loads(flooded["stdout"])
    result = json.loads(after["stdout"])
    assert [(c, q) for c, q, *_ in flood] == sorted(key)
    limited = [(c, q, reply, retry) for c, q, status, reply, retry in flood if status == 429]
    assert limited, "the rate limit never answered 429"
    for *_, reply, retry in limited:
        assert int(retry) >= 1 and reply["error"].startswith("too many quiz requests")
    assert classmate[0] == 200 and classmate[1]["first"] is True
    final = {(c, q): (status, reply) for c, q, status, reply, *_ in flood if status != 429}
    final.update({(c, q): (status, reply) for c, q, status, reply in result["again"]})
    assert set(final) == set(key)
    for question, (status, reply) in final.items():
        if question in wrong_before:  # "Show answer" is open after a wrong check, as on the page
            assert status == 200 and reply["answer"] == key[question], (question, reply)
        else:
            assert status == 409 and "answer" not in reply and "after a wrong Check" in reply["error"]
    for (*_, right), (first, shown, last) in zip(allowed, result["allowed"], strict=True):
        assert first[0] == 200 and first[1]["correct"] is False and first[1]["first"] is True
        assert shown[0] == 200 and shown[1]["answer"] == right
        assert last[0] == 200 and last[1]["correct"] is True and last[1]["first"] is False
    checks, reveals = log()
    mine = [r for r in checks if r.student == "student1"]
    shown = {(r.chapter, r.question) for r in reveals if r.student == "student1"}
    assert shown == shown_before | wrong_before | set(chosen)
    assert [
        (r.chapter, r.question, r.correct, r.first) for r in mine if (r.chapter, r.question) in chosen
    ] == [(c, q, correct, first) for c, q in chosen for correct, first in ((False, True), (True, False))]
    assert not [
        r for r in mine if r.first and r.correct and (r.chapter, r.question) in wrong_before | set(chosen)
    ]
    # the classmate's records: theirs, as they were, plus their own check made during the flood
    assert not [r for r in reveals if r.student == "student2"]
    theirs_after = [r for r in checks if r.student == "student2"]
    assert theirs_after[: len(theirs_before)] == theirs_before
    assert [(r.chapter, r.question, r.choice, r.first) for r in theirs_after[len(theirs_before) :]] == [
        (8, 1, 0, True)
    ]


@needs_class
def test_no_student_can_read_a_reference_solution_anywhere_the_hub_put_files(hub):
    """As each student's uid, search every file (and git object) that user can read where this
    hub's installation and operation put files: the students' venv and node tools (``make hub-env``), the
    hub's state, the students' homes, /home, /srv, and what the students' servers put in /tmp since the hub
    started (only theirs: other runs on the machine have /tmp files of their own). The clone the hub is
    started from is refused while readable (tests/test_hub_exposure.py)."""
    from support import solution_lines, student_reach

    secrets = solution_lines.secret_lines()
    assert len(secrets) >= 25  # the ten chapters' solutions, not an empty search
    key = solution_lines.quiz_key()  # every choice's feedback says whether it is right
    assert len(key) >= 150
    secrets = {**secrets, **key}
    for name in hub.names:
        hub.start_server(name)
    started = hub.state.stat().st_mtime - 5
    students = {pwd.getpwnam(name).pw_uid for name in hub.names}

    def theirs(path: Path) -> bool:  # another run's file may go while this looks
        try:
            info = path.lstat()
        except FileNotFoundError:
            return False
        return info.st_mtime >= started and info.st_uid in students

    fresh = [p for p in Path("/tmp").iterdir() if theirs(p)]
    roots = [hub_helpers.HUB_HOME, hub.state, hub.homes, Path("/home"), Path("/srv"), *fresh]
    for name in hub.names:
        result = student_reach.search_as(name, roots, secrets)
        assert result["found"] == [], f"{name} can read: {result['found']}"
        assert result["files"] > 10_000 and result["gits"] >= 1, result  # the venv and their course clone
    own = hub.homes / hub.names[0] / course.COURSE_FOLDER / "03_pid.ipynb"
    assert own.exists() and "NotImplementedError" in own.read_text()  # the edition they do have


@needs_class
def test_the_students_venv_holds_the_course_and_not_our_tools():
    """A student's Lab shows the course: no nbgrader (its instructor panel), no test tools,
    and no instructor notebook in the package."""
    probe = (
        "import importlib.util as u, lecture12, pathlib; "
        "print([m for m in ('nbgrader', 'playwright', 'pytest', 'nbval', 'hypothesis') if u.find_spec(m)]); "
        "print(sorted(p.name for p in pathlib.Path(lecture12.__file__).parent.rglob('*.ipynb'))[:2])"
    )
    done = subprocess.run([str(hub_helpers.HUB_PYTHON), "-c", probe], capture_output=True, text=True, cwd="/")
    tools, notebooks = done.stdout.splitlines()
    assert tools == "[]", tools
    assert notebooks == "['00_you_know_the_physics.ipynb', '01_state_space.ipynb']"  # the student edition


@needs_class
def test_ctrl_c_stops_hub_proxy_and_every_server_leaving_nothing(hub):
    hub.start_server("student1")  # at least one student server and kernel to clean up
    token = hub.user_token("student1")
    hub.server_api("student1", "kernels", token, method="POST", body={"name": "python3"})
    uids = {pwd.getpwnam(name).pw_uid for name in hub.names}
    before = hub_helpers.process_tree(hub.process.pid, uids)
    commands = " ".join(before.values())
    for part in (
        "jupyterhub -f",
        "configurable-http-proxy",
        "jupyterhub_idle_culler",
        "jupyterhub.singleuser",
        "ipykernel_launcher",
    ):
        assert part in commands, f"{part} should be running before the stop"
    # the proxy sends student1 to a port below the ephemeral range, where no kernel's ZeroMQ socket can be
    student1 = pwd.getpwnam("student1").pw_uid
    urls = set()
    for pid in before:
        try:
            if Path(f"/proc/{pid}").stat().st_uid != student1:
                continue
            environ = Path(f"/proc/{pid}/environ").read_bytes().split(b"\0")
        except OSError:
            continue
        urls |= {v.split(b"=", 1)[1].decode() for v in environ if v.startswith(b"JUPYTERHUB_SERVICE_URL=")}
    low = int(Path("/proc/sys/net/ipv4/ip_local_port_range").read_text().split()[0])
    assert urls and all(urllib.parse.urlsplit(url).port < low for url in urls), (urls, low)
    noisy = [pid for pid, command in before.items() if "lecture12-noisy" in command]  # from the test above
    groups = [
        *Path("/sys/fs/cgroup").glob(f"*/lecture12-hub-{hub.port}/student1"),  # v1: one per controller
        *Path("/sys/fs/cgroup").glob(f"lecture12-hub-{hub.port}/student1"),  # v2
    ]
    assert groups, "student1's server should run in cgroups of its own"
    # the class's parent group weighs as its two students, not as one process against the hub and proxy
    weights = {group.parent / "cpu.shares": 2 * 1024 for group in groups} | {
        group.parent / "cpu.weight": 2 * 100 for group in groups
    }
    found = {path: int(path.read_text()) for path in weights if path.exists()}
    assert found and all(found[path] == weights[path] for path in found), found
    # ... and the proxy, through which every message of the class goes, weighs as the class too
    proxy = next(pid for pid, command in before.items() if "configurable-http-proxy" in command)
    version, service = hub_helpers.cpu_cgroup(proxy)
    assert service.name == f"lecture12-hub-{hub.port}-service", service
    weight = service / "cpu.shares" if version == 1 else service / "cpu.weight"
    assert int(weight.read_text()) == (2 * 1024 if version == 1 else 2 * 100), weight
    status = hub.stop()
    assert status == 0, hub.stderr_path.read_text()
    if noisy:  # no marker in their environment, not in the server's session: only their cgroups hold them
        assert "processes left in the students' cgroups" in hub.stdout_path.read_text()
    assert "outlived the hub" not in hub.stderr_path.read_text()  # JupyterHub stopped them itself
    assert hub_helpers.still_running(before, uids) == []
    assert not any(group.parent.exists() for group in groups)  # the hub removed the students' cgroups
    assert not service.exists()  # and its own
    with pytest.raises(urllib.error.URLError):
        urllib.request.urlopen(hub.url, timeout=5)
