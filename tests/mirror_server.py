"""A local mirror of the ISDC archive tree for tests: files on disk served on 127.0.0.1.

``build_mirror(root, days)`` writes tiny daily archives (members at top level, real names such
as ``ACC1A_2018-06-06_C_04.txt``) and a TN-01_SOE.txt in the archive layout under ``root``.
``MirrorServer(root)`` serves that tree under ``/grace-fo/`` on a free port of 127.0.0.1, in a
thread, and counts the requests per path. Faults are injected per path (relative to the
tree root, e.g. ``Level-1A/.../gracefo_1A_2018-06-06_RL04.ascii.noLRI.tgz``):

* ``"404"``       answer 404;
* ``"500"``       answer 500 the first ``times`` requests, then serve normally;
* ``"truncate"``  announce the full Content-Length, send half the body, close (``times`` or always);
* ``"corrupt"``   send bytes that are not gzip, with a correct Content-Length;
* ``"slow"``      wait ``delay_s`` before answering (``times`` or always).

``times=None`` means every request. Nothing here talks to anything but 127.0.0.1.
"""

from __future__ import annotations

import datetime as dt
import socket
import tempfile
import threading
from collections import Counter
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from pathlib import Path
from urllib.parse import unquote, urlsplit

from cmoffset.io import archive_relpath, product_filename
from cmoffset.simulate.level1 import write_daily_archive

PREFIX = "/grace-fo"
PRODUCTS_BY_LEVEL = {"1A": ("ACC1A",), "1B": ("SCA1B", "MAG1B")}
CORRUPT_BYTES = b"<html><body>Service temporarily unavailable</body></html>\n" * 4


def member_name(product: str, day: dt.date, satellite: str) -> str:
    return product_filename(product, day, satellite)


def member_text(product: str, day: dt.date, satellite: str) -> bytes:
    """Small stand-in content; the fetch layer only moves bytes, it does not parse them."""
    return (f"header:\n  product: {product}\n  date: {day.isoformat()}\n  satellite: {satellite}\n"
            f"# End of YAML header\n").encode() + b"0 0 0\n" * 50


def write_tgz(path: Path, members: dict[str, bytes]) -> Path:
    """A daily archive with the given top-level members, packed by ``cmoffset.io``."""
    with tempfile.TemporaryDirectory() as tmp:
        files = []
        for name, data in members.items():
            (Path(tmp) / name).write_bytes(data)
            files.append(Path(tmp) / name)
        return write_daily_archive(path, files)


def build_mirror(root, days, satellites=("C", "D"), with_mag=True, soe_text=None,
                 skip: dict | None = None) -> dict:
    """Write the daily 1A/1B archives of ``days``, TN-01_SOE.txt and TN-01a_SCE.txt under ``root``.

    ``skip`` maps (level, day) -> products to leave out of that archive (absent members).
    Returns {(level, day): path of the archive}.
    """
    root = Path(root)
    skip = skip or {}
    out = {}
    for day in days:
        for level, products in PRODUCTS_BY_LEVEL.items():
            members = {}
            for product in products:
                if product == "MAG1B" and not with_mag:
                    continue
                if product in skip.get((level, day), ()):
                    continue
                for sat in satellites:
                    members[member_name(product, day, sat)] = member_text(product, day, sat)
            out[(level, day)] = write_tgz(root / archive_relpath(level, day), members)
    soe = soe_text or "0.0  GRACEC MTEA 3  0.0 0.0 0.0  Initial default\n580030000.0 GRACEC IPU 1 1 test record\n"
    docs = {"TN-01_SOE.txt": soe, "TN-01a_SCE.txt": SCE_TEXT}
    (root / "DOCUMENTS" / "TECHNICAL_NOTES").mkdir(parents=True, exist_ok=True)
    for name, text in docs.items():
        (root / name).write_text(text)
        (root / "DOCUMENTS" / "TECHNICAL_NOTES" / name).write_text(text)
    return out


#: the mirror's TN-01a_SCE.txt: one GRACE-C campaign in the real wording (2018-06-04, a test) and a look-alike
SCE_TEXT = """# GRACE-FO SPACECRAFT_EVENTS (test mirror)
2018-05-24 GRACE-C performed a calibration maneuver from 06:19:26 to 06:21:33 (2.0 cm/sec) using both OCT thrusters
2018-06-04 GRACE-C performed CoM calibration test - NOM-AH from 11:31 - 14:48
                                                  - Roll maneuver at 11:44
                                                  - Pitch maneuver at 13:19
                                                  - Yaw maneuver at 14:40 - cmccullo
"""


def free_port() -> int:
    """A TCP port on 127.0.0.1 with nothing listening (bound, then released)."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class MirrorServer:
    """Serve ``root`` at ``http://127.0.0.1:<port>/grace-fo/`` with injectable faults."""

    def __init__(self, root):
        self.root = Path(root).resolve()
        self.requests: Counter = Counter()
        self.heads: Counter = Counter()       # HEAD requests (sizes asked, nothing sent)
        self.faults: dict[str, dict] = {}
        self.in_flight = 0
        self.max_in_flight = 0
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._httpd = ThreadingHTTPServer(("127.0.0.1", 0), self._handler_class())
        self._httpd.daemon_threads = True
        self.port = self._httpd.server_address[1]
        self._thread = threading.Thread(target=self._httpd.serve_forever, kwargs={"poll_interval": 0.05},
                                        daemon=True)

    @property
    def base_url(self) -> str:
        """The ``fetch.isdc_url`` to use in a test config."""
        return f"http://127.0.0.1:{self.port}{PREFIX}"

    def set_fault(self, relpath: str, kind: str, times: int | None = None, delay_s: float = 1.0):
        if kind not in ("404", "500", "truncate", "corrupt", "slow"):
            raise ValueError(f"unknown fault {kind}")
        with self._lock:
            self.faults[relpath.strip("/")] = {"kind": kind, "left": times, "delay_s": delay_s}

    def count(self, relpath: str) -> int:
        with self._lock:
            return self.requests[relpath.strip("/")]

    def total(self) -> int:
        with self._lock:
            return sum(self.requests.values())

    def _take_fault(self, rel: str):
        """The fault to apply to this request (consumes one of ``times``), or None."""
        with self._lock:
            self.requests[rel] += 1
            f = self.faults.get(rel)
            if f is None:
                return None
            if f["left"] is None:
                return f
            if f["left"] <= 0:
                return None
            f["left"] -= 1
            return f

    def _handler_class(self):
        server = self

        class Handler(BaseHTTPRequestHandler):
            protocol_version = "HTTP/1.1"

            def log_message(self, *args):  # keep test output quiet
                pass

            def _send(self, code: int, body: bytes, length: int | None = None):
                self.send_response(code)
                self.send_header("Content-Type", "application/octet-stream")
                self.send_header("Content-Length", str(len(body) if length is None else length))
                self.end_headers()
                self.wfile.write(body)
                self.wfile.flush()

            def do_HEAD(self):  # noqa: N802 (http.server API): the size, no body, no fault
                path = unquote(urlsplit(self.path).path)
                rel = path[len(PREFIX) + 1:].strip("/") if path.startswith(PREFIX + "/") else ""
                with server._lock:
                    server.heads[rel] += 1
                target = (server.root / rel).resolve()
                found = bool(rel) and server.root in target.parents and target.is_file()
                self.send_response(200 if found else 404)
                self.send_header("Content-Type", "application/octet-stream")
                self.send_header("Content-Length", str(target.stat().st_size if found else 0))
                self.end_headers()

            def do_GET(self):  # noqa: N802 (http.server API)
                with server._lock:
                    server.in_flight += 1
                    server.max_in_flight = max(server.max_in_flight, server.in_flight)
                try:
                    self._get()
                finally:
                    with server._lock:
                        server.in_flight -= 1

            def _get(self):
                path = unquote(urlsplit(self.path).path)
                if not path.startswith(PREFIX + "/"):
                    self._send(404, b"not found\n")
                    return
                rel = path[len(PREFIX) + 1:].strip("/")
                fault = server._take_fault(rel)
                target = (server.root / rel).resolve()
                inside = server.root in target.parents
                if fault is not None and fault["kind"] == "slow":
                    if server._stop.wait(fault["delay_s"]):
                        return
                if fault is not None and fault["kind"] == "404":
                    self._send(404, b"not found\n")
                    return
                if fault is not None and fault["kind"] == "500":
                    self._send(500, b"internal error\n")
                    return
                if not inside or not target.is_file():
                    self._send(404, b"not found\n")
                    return
                body = target.read_bytes()
                if fault is not None and fault["kind"] == "corrupt":
                    self._send(200, CORRUPT_BYTES)
                    return
                if fault is not None and fault["kind"] == "truncate":
                    self.send_response(200)
                    self.send_header("Content-Type", "application/octet-stream")
                    self.send_header("Content-Length", str(len(body)))
                    self.send_header("Connection", "close")
                    self.end_headers()
                    self.wfile.write(body[: len(body) // 2])
                    self.wfile.flush()
                    self.close_connection = True
                    return
                self._send(200, body)

        return Handler

    def start(self) -> "MirrorServer":
        self._thread.start()
        return self

    def stop(self) -> None:
        self._stop.set()
        self._httpd.shutdown()
        self._httpd.server_close()
        self._thread.join(timeout=2)

    def __enter__(self):
        return self.start()

    def __exit__(self, *exc):
        self.stop()
