"""The review server: the standard library's ``ThreadingHTTPServer`` on 127.0.0.1, behind a random token.

As Jupyter does, the address carries a random token (``secrets.token_urlsafe``), printed once; a request
without it, or with another, is refused (403) before anything is read. Changes are ``POST /save`` only,
with the token in the form's body (a cross-site form cannot know it) and an ``Origin`` that must be this
server's own (a browser always sends it on a POST); the ``Host`` must be this server's address too (no
DNS rebinding). A body is read only with a ``Content-Length`` of at most :data:`BODY_LIMIT` bytes and
the form type; the request line and headers are bounded by :mod:`http.server` itself (64 KiB, 100
headers), and a client that stalls is dropped after :data:`SOCKET_SECONDS`. Responses forbid scripts,
framing, caching and referrers to other sites (a same-origin policy: with none at all, a browser sends
``Origin: null``); the log never shows the token.
"""

from __future__ import annotations

import secrets
import sys
import threading
from http import HTTPStatus
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from urllib.parse import parse_qs, urlencode, urlsplit

from lecture12.review._book import ReviewError
from lecture12.review._page import error_page, review_page

__all__ = ["BODY_LIMIT", "SOCKET_SECONDS", "ReviewServer"]

#: bytes of a form's body at most (a comment of 4000 characters, each up to 4 bytes, URL-encoded, fits)
BODY_LIMIT = 64 << 10
#: seconds a connection may stall before it is closed
SOCKET_SECONDS = 30
_FIELDS = ("token", "student", "notebook", "exercise", "score", "comment")


class _Handler(BaseHTTPRequestHandler):
    server_version = "lecture12-review"
    sys_version = ""
    timeout = SOCKET_SECONDS

    def log_message(self, format, *args):  # noqa: A002 - the base class's name
        """Log method, path (never the query, which holds the token) and status to stderr."""
        path = urlsplit(getattr(self, "path", "") or "").path[:100]
        sys.stderr.write(f"lecture12 review: {self.command} {path!r} {args[1] if len(args) > 1 else ''}\n")

    def _send(self, status: HTTPStatus, body: str, nonce: str, *, location: str | None = None) -> None:
        data = body.encode("utf-8", "backslashreplace")
        self.send_response(status)
        self.send_header("Content-Type", "text/html; charset=utf-8")
        self.send_header("Content-Length", str(len(data)))
        self.send_header(
            "Content-Security-Policy",
            f"default-src 'none'; style-src 'nonce-{nonce}'; form-action 'self'; "
            "frame-ancestors 'none'; base-uri 'none'",
        )
        self.send_header("X-Content-Type-Options", "nosniff")
        self.send_header("X-Frame-Options", "DENY")
        self.send_header("Referrer-Policy", "same-origin")
        self.send_header("Cache-Control", "no-store")
        if location is not None:
            self.send_header("Location", location)
        self.end_headers()
        self.wfile.write(data)

    def _refuse(self, status: HTTPStatus, message: str) -> None:
        nonce = secrets.token_urlsafe(16)
        self._send(status, error_page(f"{status.value} {status.phrase}", message, nonce=nonce), nonce)

    def _host_ok(self) -> bool:
        return self.headers.get("Host", "") in self.server.hosts

    def _token_ok(self, given) -> bool:
        return isinstance(given, str) and secrets.compare_digest(given.encode(), self.server.token.encode())

    def do_GET(self):  # noqa: N802 - http.server's name
        url = urlsplit(self.path)
        try:
            query = parse_qs(url.query, max_num_fields=10)
        except ValueError:
            return self._refuse(HTTPStatus.BAD_REQUEST, "too many fields in the address")
        if not self._host_ok():
            return self._refuse(HTTPStatus.FORBIDDEN, "this server answers only at its own address")
        if not self._token_ok(query.get("token", [None])[0]):
            return self._refuse(
                HTTPStatus.FORBIDDEN,
                "the token is missing or wrong: open the address `lecture12 review` printed",
            )
        if url.path != "/":
            return self._refuse(HTTPStatus.NOT_FOUND, "there is one page here: /")
        book = self.server.book
        student = query.get("student", [book.students[0]])[0]
        if student not in book.students:
            return self._refuse(HTTPStatus.NOT_FOUND, f"no student {student[:200]!r} in grades.csv")
        nonce = secrets.token_urlsafe(16)
        with self.server.lock:
            page = review_page(
                book,
                self.server.code,
                student=student,
                token=self.server.token,
                nonce=nonce,
                saved=query.get("saved", [""])[0][:200],
            )
        self._send(HTTPStatus.OK, page, nonce)

    def do_POST(self):  # noqa: N802 - http.server's name
        if not self._host_ok():
            return self._refuse(HTTPStatus.FORBIDDEN, "this server answers only at its own address")
        if self.headers.get("Origin") not in self.server.origins:
            return self._refuse(HTTPStatus.FORBIDDEN, "a change must come from this page (Origin)")
        if urlsplit(self.path).path != "/save":
            return self._refuse(HTTPStatus.NOT_FOUND, "changes go to /save")
        kind = self.headers.get("Content-Type", "").split(";")[0].strip().lower()
        if kind != "application/x-www-form-urlencoded":
            return self._refuse(HTTPStatus.UNSUPPORTED_MEDIA_TYPE, "a change is a form")
        try:
            length = int(self.headers.get("Content-Length", ""))
        except ValueError:
            return self._refuse(HTTPStatus.LENGTH_REQUIRED, "a change needs a Content-Length")
        if not 0 <= length <= BODY_LIMIT:
            return self._refuse(
                HTTPStatus.REQUEST_ENTITY_TOO_LARGE, f"a change is at most {BODY_LIMIT} bytes"
            )
        body = self.rfile.read(length).decode("utf-8", "replace")
        try:
            form = parse_qs(body, keep_blank_values=True, max_num_fields=len(_FIELDS))
        except ValueError:
            return self._refuse(HTTPStatus.BAD_REQUEST, "too many fields")
        if not self._token_ok(form.get("token", [None])[0]):
            return self._refuse(HTTPStatus.FORBIDDEN, "the token is missing or wrong")
        values = {name: form.get(name, [""])[0] for name in _FIELDS}
        back = "/?" + urlencode({"token": self.server.token, "student": values["student"]})
        try:
            with self.server.lock:
                self.server.book.change(
                    values["student"],
                    values["notebook"],
                    values["exercise"],
                    values["score"],
                    values["comment"],
                )
        except (ReviewError, OSError) as error:  # a refused change, or a gradebook that cannot be written
            refused = isinstance(error, ReviewError)
            status = HTTPStatus.BAD_REQUEST if refused else HTTPStatus.INTERNAL_SERVER_ERROR
            nonce = secrets.token_urlsafe(16)
            page = error_page("Not saved", str(error), nonce=nonce, back=back)
            return self._send(status, page, nonce)
        saved = f"{values['notebook']}: {values['exercise']}"
        number = [(e.row.notebook, e.row.exercise) for e in self.server.book.of(values["student"])].index(
            (values["notebook"], values["exercise"])
        )  # the page opens at the exercise saved, where a keyboard's next Tab goes on
        self._send(
            HTTPStatus.SEE_OTHER,
            "",
            secrets.token_urlsafe(16),
            location=f"{back}&{urlencode({'saved': saved})}#ex-{number}",
        )


class ReviewServer(ThreadingHTTPServer):
    """Serve the review of ``book`` on ``127.0.0.1:port`` (0: a free one); ``url`` holds the token.

    Parameters
    ----------
    book : lecture12.review._book.Gradebook
        The graded class.
    code : dict or None
        ``code[student, notebook, exercise]``: the submitted code (None when not given).
    port : int
        The port (0 picks a free one).
    """

    daemon_threads = True

    def __init__(self, book, code, *, port: int = 0):
        super().__init__(("127.0.0.1", port), _Handler)
        self.book, self.code = book, code
        self.token = secrets.token_urlsafe(32)
        self.lock = threading.Lock()
        port = self.server_address[1]
        self.hosts = {f"127.0.0.1:{port}", f"localhost:{port}"}
        self.origins = {f"http://{host}" for host in self.hosts}

    @property
    def url(self) -> str:
        """The address to open: ``http://127.0.0.1:PORT/?token=...``."""
        return f"http://127.0.0.1:{self.server_address[1]}/?{urlencode({'token': self.token})}"
