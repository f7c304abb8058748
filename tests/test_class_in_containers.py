"""A class in containers: a real JupyterHub on 127.0.0.1 whose spawner starts each student in the students'
image, with the chart's wiring (``deploy/podman_hub.py`` reads ``deploy/values.yaml``).

The images are those ``tests/test_images.py`` builds in this session (its background build, no second one):
DockerSpawner (in the hub's environment, ``make hub-env``) talks to ``podman system service`` on a socket of
this run, over that build's store; each student's server is a container of the students' image on a podman
network of this run, with a volume of their own as home; the quiz service is a container of the hub image,
started by the hub with the chart's command. Two students log in through the proxy in Chromium and run
chapter 3, moving a slider until the figure repaints; the image's start command has pulled the edition into
each one's volume; each answers a quiz through the service; neither reaches the other's volume, server or
any answer. A student's start and memory are measured against one on ``lecture12 hub``
(benchmarks/RESULTS.md, "A class in containers"). Every container, volume, network, socket and process of
the run is removed afterwards. Skips where podman is missing (fails under ``CI=true``), as the image tests.
"""

from __future__ import annotations

import asyncio
import json
import os
import shutil
import signal
import subprocess
import tempfile
import time
from pathlib import Path

import pytest
import test_images
from support import browser, hub_helpers

from lecture12.quizrecords import read_records

pytestmark = pytest.mark.slow

ROOT = Path(__file__).resolve().parents[1]
PROXY = hub_helpers.HUB_HOME / "node_modules" / ".bin" / "configurable-http-proxy"
#: what runc may set here (podman's defaults are above this machine's hard limits), as deploy/podman_hub.py
LIMITS = ["--ulimit=nofile=1024:1024", "--ulimit=nproc=4096:4096"]
#: conftest.py starts the session's image build when this module is collected, as for test_images
start = test_images.start


def _podman(podman: list[str], *args: str, check: bool = True, timeout: float = 120) -> str:
    done = subprocess.run([*podman, *args], capture_output=True, text=True, timeout=timeout)
    if check and done.returncode:
        raise RuntimeError(f"podman {' '.join(args[:3])} exited {done.returncode}: {done.stderr[-2000:]}")
    return done.stdout


class ContainerHub(hub_helpers.Hub):
    """JupyterHub with DockerSpawner against podman, configured by ``deploy/podman_hub.py``."""

    def __init__(self, prepared: test_images.Prepared):
        super().__init__(2)
        self.prepared = prepared

    def __enter__(self) -> ContainerHub:
        self.tmp = Path(tempfile.mkdtemp(prefix="lecture12-containers-"))
        self.podman = [*self.prepared.podman, f"--network-config-dir={self.tmp / 'networks'}"]
        self.network = f"lecture12-class-{os.getpid()}"
        self.service = self.process = None
        try:
            self._start()
        except BaseException:
            self.__exit__()
            raise
        return self

    def _start(self) -> None:
        singleuser, hub = self.prepared.built["singleuser"], self.prepared.built["hub"]
        _podman(self.podman, "network", "create", self.network)  # a free subnet and bridge name, podman picks
        # the bridge is made when a first container joins it: the hub's API listens on its gateway
        _podman(self.podman, "run", "--rm", *LIMITS, f"--network={self.network}", singleuser, "true")
        (subnet,) = json.loads(_podman(self.podman, "network", "inspect", self.network))[0]["subnets"]
        gateway = subnet["gateway"]
        quiz_ip = gateway.rsplit(".", 1)[0] + ".250"
        self.state = self.tmp / "state"
        self.state.mkdir(mode=0o700)
        os.chown(self.state, 1000, 100)  # the hub image's user, who runs the quiz service
        socket_path = self.tmp / "podman.sock"
        self.log = open(self.tmp / "podman-service.log", "w")  # noqa: SIM115 - closed in __exit__
        self.service = subprocess.Popen(
            [*self.podman, "system", "service", "--time=0", f"unix://{socket_path}"],
            stdout=self.log,
            stderr=subprocess.STDOUT,
            stdin=subprocess.DEVNULL,
        )
        self.password = "students-" + self.token[:12]
        options = {
            "podman": self.podman,
            "singleuser_image": singleuser,
            "hub_image": hub,
            "network": self.network,
            "gateway": gateway,
            "quiz_ip": quiz_ip,
            "state": str(self.state),
            "port": self.port,
            "hub_port": hub_helpers.free_port(),
            "proxy_api_port": hub_helpers.free_port(),
            "password": self.password,
            "scripts_token": self.token,
            "proxy": str(PROXY),
            "args": ["--LabApp.expose_app_in_browser=True"],
        }
        config = self.tmp / "jupyterhub_config.py"
        config.write_text(
            f"import sys\nsys.path.insert(0, {str(ROOT / 'deploy')!r})\nimport podman_hub\n"
            f"podman_hub.configure(get_config(), **{options!r})\n"
        )
        deadline = time.monotonic() + 60
        while not socket_path.exists():
            if self.service.poll() is not None or time.monotonic() > deadline:
                raise RuntimeError(f"podman system service did not start: {self.service.returncode}")
            time.sleep(0.1)
        self.stdout_path = self.tmp / "jupyterhub.log"
        self.process = subprocess.Popen(
            [str(hub_helpers.HUB_PYTHON), "-m", "jupyterhub", "-f", str(config)],
            stdout=open(self.stdout_path, "w"),  # noqa: SIM115 - the child owns it
            stderr=subprocess.STDOUT,
            stdin=subprocess.DEVNULL,
            cwd=self.state,
            env={**os.environ, "DOCKER_HOST": f"unix://{socket_path}", "PYTHONPATH": ""},
        )
        deadline = time.monotonic() + self.startup_timeout
        while True:
            try:
                self.api("info")
                break
            except OSError:
                if self.process.poll() is not None or time.monotonic() > deadline:
                    raise RuntimeError(f"the hub did not start:\n{self.hub_log()[-4000:]}") from None
                time.sleep(0.3)
        self.api("users", method="POST", body={"usernames": self.names})

    def hub_log(self) -> str:
        return self.stdout_path.read_text() if self.process else ""

    def container(self, name: str) -> dict:
        """``podman inspect`` of ``name``'s running server."""
        return json.loads(_podman(self.podman, "inspect", f"jupyter-{name}"))[0]

    def processes(self, name: str) -> list[int]:
        """The processes of ``name``'s container: its init (tini) and all that descend from it."""
        return list(hub_helpers.process_tree(self.container(name)["State"]["Pid"]))

    def volume(self, name: str) -> Path:
        """Where ``name``'s volume is on this machine."""
        (volume,) = json.loads(_podman(self.podman, "volume", "inspect", f"lecture12-home-{name}"))
        return Path(volume["Mountpoint"])

    def __exit__(self, *exc) -> None:
        self.stop()  # SIGINT: the hub stops every server (DockerSpawner removes them) and the quiz service
        proxy = self.tmp / "state" / "proxy.pid"  # left running by a hub that died
        if proxy.exists() and f"--port {self.port} " in _cmdline(int(proxy.read_text())):
            os.kill(int(proxy.read_text()), signal.SIGTERM)
        for name in ("lecture12-quiz", *(f"jupyter-{name}" for name in self.names)):
            _podman(self.podman, "rm", "--force", "--time=5", name, check=False)
        volumes = _podman(self.podman, "volume", "ls", "--quiet", check=False).split()
        for volume in volumes:  # the students' homes (deploy/podman_hub.py names them)
            if volume.startswith("lecture12-home-"):
                _podman(self.podman, "volume", "rm", "--force", volume, check=False)
        _podman(self.podman, "network", "rm", "--force", self.network, check=False)
        if self.service is not None:
            self.service.send_signal(signal.SIGTERM)
            try:
                self.service.wait(30)
            except subprocess.TimeoutExpired:
                self.service.kill()
                self.service.wait()
            self.log.close()
        shutil.rmtree(self.tmp, ignore_errors=True)


def _cmdline(pid: int) -> str:
    try:
        return Path(f"/proc/{pid}/cmdline").read_bytes().replace(b"\0", b" ").decode()
    except OSError:
        return ""


def _needs_hub_env() -> None:
    """The hub's environment with DockerSpawner (``make hub-env``); skip without it, fail under CI."""
    done = subprocess.run([str(hub_helpers.HUB_PYTHON), "-c", "import dockerspawner"], capture_output=True)
    if not (hub_helpers.hub_env_ready() and PROXY.exists() and done.returncode == 0):
        message = f"{hub_helpers.HUB_HOME} lacks DockerSpawner or the proxy: run `make hub-env`"
        if os.environ.get("CI") == "true":
            pytest.fail(message)
        pytest.skip(message)


@pytest.fixture(scope="module")
def hub():
    prepared = test_images.start().wait()  # the session's images (a skip where podman is missing)
    _needs_hub_env()
    with ContainerHub(prepared) as running:
        yield running


def owner(pid: int) -> int | None:
    try:
        return Path(f"/proc/{pid}").stat().st_uid
    except OSError:
        return None


def pss_mib(pids) -> float:
    """The proportional set size of ``pids`` together, in MiB (each page shared by n counts 1/n)."""
    total = 0
    for pid in pids:
        try:
            lines = Path(f"/proc/{pid}/smaps_rollup").read_text().splitlines()
        except OSError:
            continue
        total += sum(int(line.split()[1]) for line in lines if line.startswith("Pss:"))
    return total / 1024


def measure(hub, name: str, pids) -> dict:
    """``name``'s first start and chapter 3's demo on ``hub`` (a :class:`hub_helpers.Hub`), measured the
    same way on both kinds of hub (``benchmarks/class_in_containers.py``): ``start``, seconds from the
    API's start to a ready server (the first start clones the edition); ``demo``, seconds to a kernel
    showing chapter 3's demo; ``pss``, the proportional set size (MiB) of ``pids()``, the student's
    processes, with the demo open."""
    start = hub.start_server(name)

    async def demo():
        started = time.monotonic()
        kernel = await hub_helpers.Kernel.start(hub, name, hub.user_token(name))
        try:
            await hub_helpers.open_demo(kernel)
            return time.monotonic() - started, pss_mib(pids())
        finally:
            await kernel.close()

    seconds, memory = asyncio.run(demo())
    return {"start": start, "demo": seconds, "pss": memory}


def test_each_student_starts_in_the_image_with_the_charts_wiring_and_their_own_volume(hub):
    for name in hub.names:
        numbers = measure(hub, name, lambda name=name: hub.processes(name))
        print(f"\n{name} in a container: " + ", ".join(f"{k} {v:.1f}" for k, v in numbers.items()))
        container = hub.container(name)
        config = container["Config"]
        assert container["ImageName"] == hub.prepared.built["singleuser"]
        assert config["Cmd"][:3] == ["python", "-m", "lecture12.hub.course"]  # singleuser.cmd
        assert config["User"] in ("1000", "jovyan", "")  # the image's USER, as in a pod
        environment = dict(item.split("=", 1) for item in config["Env"])
        assert environment["LECTURE12_QUIZ_URL"] == "http://hub:10101/services/quiz/"
        mounts = [(m["Name"], m["Destination"]) for m in container["Mounts"]]
        assert mounts == [(f"lecture12-home-{name}", "/home/jovyan")], mounts
        course = hub.volume(name) / "lecture12"  # the image's start command pulled the edition here
        notebooks = sorted(p.name for p in course.glob("*.ipynb"))
        assert notebooks == sorted(p.name for p in (ROOT / "notebooks").glob("*.ipynb"))
        assert (course / "03_pid.ipynb").stat().st_uid == 1000


def test_two_students_log_in_through_the_proxy_and_move_chapter_3s_sliders(hub):
    sync_api = browser.playwright_or_skip()
    with sync_api.sync_playwright() as p:
        chromium = browser.launch_chromium(p)
        try:
            for name in hub.names:
                context = chromium.new_context(viewport={"width": 1280, "height": 1000})
                try:
                    page = hub_helpers.log_in_through_proxy(context, hub, name)
                    hub_helpers.open_course_notebook(page, hub, name, "03_pid.ipynb")
                    browser.run_all_cells(page, timeout=300)
                    errors = browser.errors_on_page(page)
                    assert all("not implemented yet" in e or "NotImplementedError" in e for e in errors)
                    output = page.locator(f".jp-OutputArea-output:has({browser.SLIDER_HANDLES})").first
                    output.scroll_into_view_if_needed()
                    browser.install_probe(page, output.element_handle(), "img")
                    kind, act = browser.keyboard_actuator(page, output)
                    assert kind == "slider"
                    result = browser.step_latencies(page, act, 2, timeout=10.0)  # raises if nothing repaints
                    assert len(result["latencies"]) == 2
                finally:
                    context.close()
        finally:
            chromium.close()


QUIZ = """
import json, os, urllib.error, urllib.request
from lecture12 import quiz
w = quiz.show(3)
v = w.questions[0]
order = quiz.shuffle_order(3, 1)
v.choices.value = order.index({choice}); v.check.click()
def post(url, body, token=os.environ['JUPYTERHUB_API_TOKEN']):
    request = urllib.request.Request(url, method='POST', data=json.dumps(body).encode(),
                                     headers={{'Authorization': 'token ' + token}})
    try:
        return json.load(urllib.request.urlopen(request, timeout=30))
    except urllib.error.HTTPError as error:
        return error.code
def get(url, token=os.environ['JUPYTERHUB_API_TOKEN']):
    request = urllib.request.Request(url, headers={{'Authorization': 'token ' + token}})
    try:
        return urllib.request.urlopen(request, timeout=30).status
    except urllib.error.HTTPError as error:
        return error.code
    except OSError as error:
        return type(error).__name__
open(os.path.expanduser('~/mine-{name}.txt'), 'w').write('{name}')
found = []
for d, ds, fs in os.walk('/'):
    ds[:] = [x for x in ds if os.path.join(d, x) not in ('/proc', '/sys', '/dev')]
    found += [os.path.join(d, f) for f in fs if f.startswith('mine-')]
print(json.dumps({{
    'answer': [v.question.answer, v.question.feedback],
    'feedback': v.feedback.value,
    'reveal': post(os.environ['LECTURE12_QUIZ_URL'] + 'reveal', {{'chapter': 3, 'question': 2}}),
    'found': sorted(found),
    'homes': os.listdir('/home'),
    'hub_state': os.path.exists('/srv/jupyterhub'),
    'other_server': get('{other_url}'),
}}))
"""


def test_each_answers_a_quiz_through_the_service_and_reaches_nothing_of_the_other(hub):
    bank = json.loads((ROOT / "lecture12" / "quizzes" / "chapter_03.json").read_text())["questions"][0]
    choices = {hub.names[0]: bank["answer"], hub.names[1]: (bank["answer"] + 1) % 4}
    seen = {}
    for name in hub.names:
        hub.start_server(name)
    for name, other in zip(hub.names, reversed(hub.names), strict=True):
        address = hub.container(other)["NetworkSettings"]["Networks"][hub.network]["IPAddress"]
        code = QUIZ.format(
            choice=choices[name], name=name, other_url=f"http://{address}:8888/user/{other}/api/contents/"
        )

        async def run(name=name, code=code):
            kernel = await hub_helpers.Kernel.start(hub, name, hub.user_token(name))
            try:
                return await kernel.execute(code)
            finally:
                await kernel.close()

        result = asyncio.run(run())
        assert result["status"] == "ok", result
        seen[name] = json.loads(result["stdout"].splitlines()[-1])
    first, second = hub.names
    assert seen[first]["answer"] == seen[second]["answer"] == [None, None]  # the image's bank: no key
    assert "Right!" in seen[first]["feedback"] and "Not quite." in seen[second]["feedback"]
    for name in hub.names:
        assert seen[name]["reveal"] == 409  # no answer before a wrong try of that question
        assert seen[name]["found"] == [f"/home/jovyan/mine-{name}.txt"]  # their own file, not the other's
        assert seen[name]["homes"] == ["jovyan"] and seen[name]["hub_state"] is False
        assert seen[name]["other_server"] == 403  # the other's server refuses their token
    records = read_records(hub.state / "quiz" / "records.jsonl")  # written by the hub image's service
    assert [(r.student, r.chapter, r.question, r.correct) for r in records] == [
        (first, 3, 0, True),
        (second, 3, 0, False),
    ]
