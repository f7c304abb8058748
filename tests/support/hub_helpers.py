"""Drive a real ``lecture12 hub``: start it on a free port, log in over HTTP, run code in a student's kernel.

Shared by ``tests/test_hub.py`` and ``benchmarks/class_load.py``. Nothing here is a test.

- :class:`Hub` runs ``lecture12 hub --demo N`` (the CLI, so its checks and shutdown are what is exercised)
  with a scripts token (``--api-token-file``), reads the printed password, and on exit sends SIGINT the way
  Ctrl-C does, then removes the Unix users the hub created. ``Hub(roster=[...])`` runs it with a roster
  instead (PAM, a first secret per student, read from the hub's secrets file into ``Hub.secrets``), and
  ``Hub(tls=True)`` with a self-signed certificate for 127.0.0.1 (``--ssl-cert``/``--ssl-key``).
- :meth:`Hub.api` calls the hub's REST API with that token; :meth:`Hub.start_server` and
  :meth:`Hub.user_token` start a student's server and mint a token that can reach it.
- :class:`Kernel` is a kernel in a student's server, driven over its websocket with the protocol JupyterLab 4
  speaks (``v1.kernel.websocket.jupyter.org``: binary frames, the server passes the kernel's message parts
  through without re-encoding them), or the legacy JSON one: ``execute`` runs code, ``comm_update`` moves a
  widget. When the server closes the websocket, it reconnects as JupyterLab's KernelConnection does: the
  same session, up to 7 tries, the n-th after a random wait of 0 to 2^n - 1 seconds.
"""

from __future__ import annotations

import asyncio
import http.cookiejar
import json
import os
import pwd
import re
import secrets
import shutil
import signal
import ssl
import struct
import subprocess
import sys
import tempfile
import time
import urllib.error
import urllib.parse
import urllib.request
import uuid
from pathlib import Path

from . import free_port, page_model

ROOT = Path(__file__).resolve().parents[2]
HUB_HOME = Path(os.environ.get("LECTURE12_HUB_HOME", "/opt/lecture12-hub"))
HUB_PYTHON = HUB_HOME / "venv" / "bin" / "python"


def hub_env_ready() -> bool:
    return HUB_PYTHON.exists() and (HUB_HOME / ".installed").exists()


class Hub:
    """``lecture12 hub --demo N`` on 127.0.0.1 and a free port; use as a context manager."""

    def __init__(
        self,
        students: int = 2,
        *,
        cull_idle: int = 0,
        startup_timeout: float = 120.0,
        extra=(),
        roster=None,
        tls: bool = False,
    ):
        self.students = students
        self.roster = list(roster) if roster else None
        self.tls = tls
        self.context: ssl.SSLContext | None = None
        self.secrets: dict[str, str] = {}
        self.port = free_port()
        self.cull_idle = cull_idle
        self.startup_timeout = startup_timeout
        self.extra = list(extra)
        self.token = secrets.token_hex(24)
        self.password: str | None = None
        self.process: subprocess.Popen | None = None
        self.names = self.roster or [f"student{i}" for i in range(1, students + 1)]

    @property
    def url(self) -> str:
        return f"{'https' if self.tls else 'http'}://127.0.0.1:{self.port}"

    def open(self, request, *, timeout: float = 30, opener=None):
        """``urlopen`` (or ``opener.open``) that trusts this hub's own certificate."""
        if opener is not None:
            return opener.open(request, timeout=timeout)
        return urllib.request.urlopen(request, timeout=timeout, context=self.context)

    def opener(self, *handlers):
        """A urllib opener with ``handlers`` that trusts this hub's own certificate."""
        return urllib.request.build_opener(urllib.request.HTTPSHandler(context=self.context), *handlers)

    def __enter__(self) -> Hub:
        for name in self.names:  # never take over an account this hub did not make
            try:
                pwd.getpwnam(name)
            except KeyError:
                continue
            raise RuntimeError(f"a Unix user {name!r} already exists; remove it (userdel -r {name}) first")
        self._tmp = tempfile.TemporaryDirectory(prefix="lecture12-hub-")
        tmp = Path(self._tmp.name)
        tmp.chmod(0o755)
        self.state = tmp / "state"
        self.homes = tmp / "homes"
        self.homes.mkdir(mode=0o755)
        token_file = tmp / "token"
        token_file.write_text(self.token)
        token_file.chmod(0o600)
        # the instructor notebooks in a folder only root can read: the hub refuses a readable clone
        self.notebooks = tmp / "instructor" / "notebooks"
        shutil.copytree(ROOT / "notebooks", self.notebooks)
        (tmp / "instructor").chmod(0o700)
        self.stdout_path = tmp / "stdout.txt"
        self.stderr_path = tmp / "stderr.txt"
        who = [f"--demo={self.students}"]
        if self.roster:
            roster = tmp / "roster.txt"
            roster.write_text("".join(name + "\n" for name in self.roster))
            who = [f"--roster={roster}"]
        if self.tls:  # a self-signed certificate for 127.0.0.1, trusted by this client only
            cert, key = tmp / "cert.pem", tmp / "key.pem"
            subprocess.run(
                ["openssl", "req", "-x509", "-newkey", "rsa:2048", "-nodes", "-days", "1"]
                + ["-subj", "/CN=127.0.0.1", "-addext", "subjectAltName=IP:127.0.0.1"]
                + ["-keyout", str(key), "-out", str(cert)],
                check=True,
                capture_output=True,
            )
            key.chmod(0o600)
            who += [f"--ssl-cert={cert}", f"--ssl-key={key}"]
            self.context = ssl.create_default_context(cafile=str(cert))
        command = [
            sys.executable,
            "-m",
            "lecture12.cli",
            f"--notebooks={self.notebooks}",
            "hub",
            *who,
            f"--port={self.port}",
            f"--state={self.state}",
            f"--home-root={self.homes}",
            f"--python={HUB_PYTHON}",
            f"--api-token-file={token_file}",
            f"--cull-idle={self.cull_idle}",
            *self.extra,
        ]
        self.process = subprocess.Popen(
            command,
            stdout=open(self.stdout_path, "w"),  # noqa: SIM115 - the child owns it
            stderr=open(self.stderr_path, "w"),  # noqa: SIM115
            cwd=tmp,
            env={**os.environ, "PYTHONPATH": str(ROOT)},
        )
        deadline = time.monotonic() + self.startup_timeout
        while time.monotonic() < deadline:
            text = self.stdout_path.read_text()
            match = re.search(r"^password for student\S*.*: (\S+)$", text, re.M)
            if match:
                self.password = match[1]
                return self
            match = re.search(r"^first secrets to hand out.*: (\S+)$", text, re.M)
            if match and "the class logs in at" in text:
                self.secrets_file = Path(match[1])
                lines = self.secrets_file.read_text().splitlines()
                self.secrets = dict(line.split("\t", 1) for line in lines)
                return self
            if self.process.poll() is not None:
                raise RuntimeError(f"lecture12 hub exited early:\n{text}\n{self.stderr_path.read_text()}")
            time.sleep(0.3)
        self.stop()
        raise RuntimeError("lecture12 hub did not start in time")

    def hub_log(self) -> str:
        path = self.state / "hub" / "jupyterhub.log"
        return path.read_text() if path.exists() else ""

    def stop(self, timeout: float = 90.0) -> int:
        """Ctrl-C: SIGINT to the CLI, then wait for it; returns its exit status."""
        if self.process is None or self.process.poll() is not None:
            return self.process.returncode if self.process else 0
        self.process.send_signal(signal.SIGINT)
        try:
            return self.process.wait(timeout)
        except subprocess.TimeoutExpired:
            self.process.kill()
            return self.process.wait()

    def __exit__(self, *exc) -> None:
        self.stop()
        subprocess.run(
            [sys.executable, "-m", "lecture12.cli", "hub", "--remove-users", f"--state={self.state}"],
            env={**os.environ, "PYTHONPATH": str(ROOT)},
            capture_output=True,
        )
        self._tmp.cleanup()

    # --- the REST API, as the scripts service ------------------------------------------------------

    def _json_request(self, url: str, token: str, method: str, body, timeout: float):
        data = json.dumps(body).encode() if body is not None else None
        request = urllib.request.Request(
            url,
            data=data,
            method=method,
            headers={"Authorization": f"token {token}", "Content-Type": "application/json"},
        )
        with self.open(request, timeout=timeout) as response:
            text = response.read()
        return json.loads(text) if text else None

    def api(self, path: str, method: str = "GET", body=None, *, token: str | None = None, timeout=30):
        return self._json_request(f"{self.url}/hub/api/{path}", token or self.token, method, body, timeout)

    def start_server(self, name: str, timeout: float = 240.0) -> float:
        """Start ``name``'s server through the API and wait until it is ready; returns the seconds it took."""
        started = time.monotonic()
        try:
            self.api(f"users/{name}/server", method="POST", body={})
        except urllib.error.HTTPError as error:
            if error.code != 400:  # 400: already running
                raise
        while time.monotonic() - started < timeout:
            model = self.api(f"users/{name}")
            server = model.get("servers", {}).get("")
            if server and server.get("ready"):
                return time.monotonic() - started
            time.sleep(0.25)
        raise TimeoutError(f"{name}'s server did not start in {timeout} s")

    def user_token(self, name: str) -> str:
        """A token owned by ``name`` that reaches their own server."""
        reply = self.api(
            f"users/{name}/tokens",
            method="POST",
            body={"note": "lecture12 tests", "expires_in": 3600, "scopes": [f"access:servers!user={name}"]},
        )
        return reply["token"]

    def server_api(self, name: str, path: str, token: str, method: str = "GET", body=None):
        return self._json_request(f"{self.url}/user/{name}/api/{path}", token, method, body, 60)

    # --- a browser-free login --------------------------------------------------------------------

    def login(self, name: str, password: str, *, then: str | None = None):
        """Log in through the proxy's login form; returns ``(opener, final_url, html, status)``.

        The opener keeps the cookies. A refused login is a 403 with the login page again. ``then`` is where
        a login goes next (``/hub/home``: no server is spawned); by default, the student's server.
        """
        jar = http.cookiejar.CookieJar()
        opener = self.opener(urllib.request.HTTPCookieProcessor(jar))
        with opener.open(f"{self.url}/hub/login", timeout=30) as page:
            html = page.read().decode()
        xsrf = re.search(r'name="_xsrf"[^>]*value="([^"]+)"', html)
        form = {"username": name, "password": password, **({"_xsrf": xsrf[1]} if xsrf else {})}
        data = urllib.parse.urlencode(form).encode()
        query = "?" + urllib.parse.urlencode({"next": then}) if then else ""
        try:
            with opener.open(f"{self.url}/hub/login{query}", data=data, timeout=60) as page:
                return opener, page.geturl(), page.read().decode(errors="replace"), page.status
        except urllib.error.HTTPError as error:
            return opener, error.geturl(), error.read().decode(errors="replace"), error.code


def cpu_cgroup(pid: int | str = "self") -> tuple[int, Path] | None:
    """The cgroup version and the folder of process ``pid``'s CPU group (``cpu.shares`` or ``cpu.weight``).

    Read off ``/proc/<pid>/cgroup``: v2's one line ``0::/path``, or v1's line whose controllers name
    ``cpu``. None when the machine has no cgroups to read.
    """
    root = Path("/sys/fs/cgroup")
    entries = [line.split(":", 2) for line in Path(f"/proc/{pid}/cgroup").read_text().splitlines()]
    v1 = [path for _, controllers, path in entries if "cpu" in controllers.split(",")]
    if v1 and (root / "cpu").is_dir():
        return 1, root / "cpu" / v1[0].lstrip("/")
    v2 = [path for number, _, path in entries if number == "0"]
    if v2 and (root / "cgroup.controllers").exists():
        return 2, root / v2[0].lstrip("/")
    return None


def _processes() -> dict[int, tuple[int, int, str]]:
    """Every live process: pid -> (parent pid, uid, command line).

    Zombies (state Z) are left out: they have exited, and only their exit status waits for a reaper.
    """
    table = {}
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            fields = (entry / "stat").read_text().rsplit(")", 1)[1].split()
            if fields[0] == "Z":
                continue
            cmdline = (entry / "cmdline").read_bytes().replace(b"\0", b" ").decode(errors="replace").strip()
            table[int(entry.name)] = (int(fields[1]), entry.stat().st_uid, cmdline)
        except (OSError, IndexError, ValueError):
            continue
    return table


def process_tree(root: int, uids=()) -> dict[int, str]:
    """``root`` and all its descendants, plus every process owned by one of ``uids``: pid -> command line."""
    table = _processes()
    found = {root} if root in table else set()
    grew = True
    while grew:
        grew = False
        for pid, (parent, _, _) in table.items():
            if parent in found and pid not in found:
                found.add(pid)
                grew = True
    found |= {pid for pid, (_, uid, _) in table.items() if uid in uids}
    return {pid: table[pid][2] for pid in found}


def still_running(processes: dict[int, str], uids=()) -> list[str]:
    """Those of ``processes`` that still run (same pid and command line), and any process of ``uids``."""
    table = _processes()
    left = [f"{pid} {cmd[:160]}" for pid, cmd in processes.items() if pid in table and table[pid][2] == cmd]
    left += [f"{pid} uid={uid} {cmd[:160]}" for pid, (_, uid, cmd) in table.items() if uid in uids]
    return sorted(set(left))


V1 = "v1.kernel.websocket.jupyter.org"  # what JupyterLab 4 asks for


class Kernel:
    """A kernel in a student's server, over its websocket (tornado's client; no extra package)."""

    def __init__(self, hub: Hub, name: str, token: str, kernel_id: str, *, protocol: str = V1):
        if protocol not in (V1, "legacy"):
            raise ValueError(f"protocol: expected {V1!r} or 'legacy', got {protocol!r}")
        self.hub, self.name, self.token, self.kernel_id = hub, name, token, kernel_id
        self.protocol = protocol
        self.session = uuid.uuid4().hex
        self.comms: dict[str, dict] = {}  # comm_id -> state from comm_open
        self.listeners: list = []
        self.ws = None
        self.reconnects = 0  # websockets the server closed and this client opened again

    @classmethod
    async def start(
        cls, hub: Hub, name: str, token: str, *, cwd: str = "lecture12", protocol: str = V1
    ) -> Kernel:
        # a server the hub has just called ready may not be routed by the proxy yet, and its address then
        # answers 404 for a moment: try again, as JupyterLab's kernel manager does, for up to 30 s
        retries, deadline = 0, time.monotonic() + 30.0
        while True:
            try:
                model = await asyncio.to_thread(
                    hub.server_api,
                    name,
                    "kernels",
                    token,
                    method="POST",
                    body={"name": "python3", "path": cwd},
                )
                break
            except urllib.error.HTTPError as error:
                if error.code != 404 or time.monotonic() > deadline:
                    raise
                retries += 1
                await asyncio.sleep(0.5)
        kernel = cls(hub, name, token, model["id"], protocol=protocol)
        kernel.retries = retries
        await kernel.connect()
        return kernel

    async def connect(self) -> None:
        from tornado.httpclient import HTTPRequest
        from tornado.websocket import websocket_connect

        url = (
            f"{'wss' if self.hub.tls else 'ws'}://127.0.0.1:{self.hub.port}/user/{self.name}/api/kernels/{self.kernel_id}/channels"
            f"?session_id={self.session}"
        )
        request = HTTPRequest(
            url,
            headers={"Authorization": f"token {self.token}"},
            request_timeout=120,
            ssl_options=self.hub.context,
        )
        subprotocols = [V1] if self.protocol == V1 else None
        self.ws = await websocket_connect(request, max_message_size=64 * 2**20, subprotocols=subprotocols)
        if self.protocol == V1 and self.ws.selected_subprotocol != V1:
            raise ConnectionError(
                f"{self.name}'s server did not accept {V1} (got {self.ws.selected_subprotocol!r})"
            )

    async def send(self, message: dict) -> None:
        """Send one message in the connection's protocol (after a reconnect, if the server closed it)."""
        from tornado.websocket import WebSocketClosedError

        try:
            await self._send(message)
        except WebSocketClosedError:
            await self.reconnect()
            await self._send(message)

    async def _send(self, message: dict) -> None:
        if self.protocol != V1:
            await self.ws.write_message(json.dumps(message))
            return
        # v1: n (uint64 LE), n offsets (uint64 LE), the channel, then header, parent, metadata, content
        parts = [message["channel"].encode()] + [
            json.dumps(message[key]).encode() for key in ("header", "parent_header", "metadata", "content")
        ]
        offsets = [8 * (1 + len(parts) + 1)]
        for part in parts:
            offsets.append(offsets[-1] + len(part))
        head = struct.pack(f"<{len(offsets) + 1}Q", len(offsets), *offsets)
        await self.ws.write_message(head + b"".join(parts), binary=True)

    def _message(self, msg_type: str, content: dict, channel: str = "shell") -> dict:
        return {
            "header": {
                "msg_id": uuid.uuid4().hex,
                "username": self.name,
                "session": self.session,
                "msg_type": msg_type,
                "version": "5.3",
                "date": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
            },
            "parent_header": {},
            "metadata": {},
            "content": content,
            "channel": channel,
            "buffers": [],
        }

    def _decode(self, frame) -> dict:
        if isinstance(frame, str):
            return json.loads(frame)
        if self.protocol == V1:
            return page_model.decode_v1(frame)
        # Jupyter's binary websocket frame: n, n offsets (uint32, big-endian), the JSON message, buffers
        count = struct.unpack("!I", frame[:4])[0]
        offsets = struct.unpack(f"!{count}I", frame[4 : 4 + 4 * count])
        message = json.loads(frame[offsets[0] : offsets[1]].decode())
        message["buffers"] = [
            frame[offsets[i] : offsets[i + 1] if i + 1 < count else None] for i in range(1, count)
        ]
        return message

    async def reconnect(self, limit: int = 7) -> None:
        """Open the websocket again after the server closed it, as JupyterLab does (same session)."""
        import asyncio
        import random

        from tornado.httpclient import HTTPClientError

        for attempt in range(limit):
            await asyncio.sleep(random.uniform(0, 2**attempt - 1))
            try:
                await self.connect()
            except (OSError, HTTPClientError) as error:  # the server not taking it yet: try again
                last = error
                continue
            self.reconnects += 1
            return
        raise ConnectionError(f"{self.name}'s kernel websocket closed; {limit} reconnects failed: {last}")

    async def receive(self, timeout: float = 60.0) -> dict:
        import asyncio

        deadline = time.monotonic() + timeout
        while True:
            frame = await asyncio.wait_for(self.ws.read_message(), max(0.1, deadline - time.monotonic()))
            if frame is not None:
                break
            await self.reconnect()  # the server closed it: what JupyterLab does
        message = self._decode(frame)
        if message.get("msg_type") == "comm_open" or message["header"]["msg_type"] == "comm_open":
            content = message["content"]
            self.comms[content["comm_id"]] = dict(content.get("data", {}).get("state", {}))
        for listener in self.listeners:
            listener(message)
        return message

    def execute_message(self, code: str) -> dict:
        """The ``execute_request`` for ``code`` (its ``header.msg_id`` is known before it is sent)."""
        return self._message("execute_request", {"code": code, "silent": False, "store_history": True})

    async def execute(self, code: str, timeout: float = 300.0) -> dict:
        """Run ``code``; returns ``{'status', 'stdout', 'error'}`` once the kernel is idle again."""
        request = self.execute_message(code)
        await self.send(request)
        msg_id = request["header"]["msg_id"]
        stdout, error, status, idle = [], None, None, False
        deadline = time.monotonic() + timeout
        while not (idle and status):
            message = await self.receive(max(1.0, deadline - time.monotonic()))
            if message.get("parent_header", {}).get("msg_id") != msg_id:
                continue
            kind, content = message["header"]["msg_type"], message["content"]
            if kind == "stream":
                stdout.append(content["text"])
            elif kind == "error":
                error = f"{content['ename']}: {content['evalue']}"
            elif kind == "execute_reply":
                status = content["status"]
            elif kind == "status" and content["execution_state"] == "idle":
                idle = True
        return {"status": status, "stdout": "".join(stdout), "error": error}

    def update_message(self, comm_id: str, state: dict) -> dict:
        """The ``comm_msg`` a widget front end sends to set ``state`` (its ``header.msg_id`` is known now)."""
        content = {"comm_id": comm_id, "data": {"method": "update", "state": state, "buffer_paths": []}}
        return self._message("comm_msg", content)

    async def comm_update(self, comm_id: str, state: dict) -> None:
        """Set widget state from the "browser" side, as a slider drag does."""
        await self.send(self.update_message(comm_id, state))

    async def close(self) -> None:
        if self.ws is not None:
            self.ws.close()
        try:
            self.hub.server_api(self.name, f"kernels/{self.kernel_id}", self.token, method="DELETE")
        except OSError:
            pass


async def open_demo(kernel: Kernel, factory: str = "pid_cart") -> tuple[str, str, dict]:
    """Show chapter 3's demo (``lecture12.widgets.<factory>()``) in ``kernel``: ``(slider, image, state)``.

    The slider is the labelled slider (an anywidget with min/max/step/value), the image lecture12's
    FigureView (an anywidget whose ``value`` names the frame shown); ``state`` is the slider's first state.
    """
    before = set(kernel.comms)
    code = f"from IPython.display import display\nfrom lecture12 import widgets\ndisplay(widgets.{factory}())"
    reply = await kernel.execute(code)
    if reply["status"] != "ok":
        raise RuntimeError(f"{kernel.name}: the demo did not open: {reply}")
    new = {cid: state for cid, state in kernel.comms.items() if cid not in before}
    sliders = [c for c, s in new.items() if {"min", "max", "step", "value"} <= s.keys()]
    images = [c for c, s in new.items() if {"value", "alt", "status"} <= s.keys()]
    if not (sliders and images):
        raise RuntimeError(f"{kernel.name}: no slider and image among {sorted(new)}")
    return sliders[0], images[0], new[sliders[0]]


async def slider_round_trip(kernel: Kernel, slider: str, image: str, value, timeout: float = 60.0) -> float:
    """Move ``slider`` to ``value`` as a drag does; seconds until the image that answers it arrives."""
    message = kernel.update_message(slider, {"value": value})
    started = time.monotonic()
    await kernel.send(message)
    deadline = started + timeout
    while True:
        reply = await kernel.receive(max(0.1, deadline - time.monotonic()))
        content = reply["content"]
        if (
            reply["header"]["msg_type"] == "comm_msg"
            and content.get("comm_id") == image
            and "value" in content.get("data", {}).get("state", {})
            and (reply.get("parent_header") or {}).get("msg_id") == message["header"]["msg_id"]
        ):
            return time.monotonic() - started


def log_in_through_proxy(context, hub, name: str, *, timeout: float = 240_000):
    """Log ``name`` in through ``hub``'s proxy in a new page of the browser ``context``; the page, in Lab."""
    page = context.new_page()
    page.goto(f"{hub.url}/hub/login", wait_until="domcontentloaded")
    page.fill("#username_input", name)
    page.fill("#password_input", hub.password)
    page.click("#login_submit")
    page.wait_for_url(f"**/user/{name}/lab**", timeout=timeout)
    return page


def open_course_notebook(page, hub, name: str, notebook: str, *, timeout: float = 240) -> None:
    """Open ``~/lecture12/<notebook>`` of ``name``'s server in ``page`` (logged in through the proxy)."""
    from . import browser

    class Through:  # browser.open_notebook asks its server for a notebook's URL
        @staticmethod
        def url(notebook):
            return f"{hub.url}/user/{name}/lab/tree/lecture12/{notebook}"

    browser.open_notebook(page, Through, notebook, timeout=timeout)
