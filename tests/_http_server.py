"""A real HTTP server on 127.0.0.1 for download tests, misbehaving on request.

URLs are ``/<behaviour>/<name>``; ``name`` selects a payload, ``behaviour`` how it is served:

``good``           200, or 206 for ``Range: bytes=N-`` (416 when N is past the end)
``norange``        always 200 with the whole payload, ignoring Range
``corrupt``        200, right length, one byte changed
``truncate-once``  first request: announces the full Content-Length, sends half, closes; then ``good``
``truncate``       every request sends only half of what it announces
``drop-once``      first request: sends a third, then resets the connection (TCP RST); then ``good``
``stall-once``     first request: sends the headers, then stalls for 1.5 s; then ``good``
``500-once``       first request: 500; then ``good``
``500``            always 500
``404``            always 404
``slow``           ``good``, sent in 10 pieces with 20 ms pauses
``drip``           200 with the full Content-Length, then one 100-byte piece every 50 ms (a server
                   that never trips a socket timeout yet would take minutes)
``to-host``        302 to the same path under ``good`` at ``localhost`` (another host name, same server)
``to-same``        302 to the same path under ``good`` at ``127.0.0.1`` (the same host)
``to-file``        302 to ``file:///etc/hostname``
``flood``          200 announcing :data:`FLOOD_BYTES` (200 MiB) and sending them, whatever the payload,
                   until the client hangs up
``flood-unannounced``  the same without a Content-Length (the end is the connection's close)
"""

from __future__ import annotations

import socket
import struct
import threading
import time
from dataclasses import dataclass
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer


#: What ``flood`` sends: far more than any pinned file.
FLOOD_BYTES = 200 * 1024 * 1024


@dataclass
class Seen:
    """One request as the server saw it."""

    path: str
    range: str | None
    status: int
    bytes_sent: int = 0


class PayloadServer:
    """Serve ``payloads`` (name -> bytes) on an ephemeral port; record every request."""

    def __init__(self, payloads: dict[str, bytes]):
        self.payloads = payloads
        self.requests: list[Seen] = []
        self._lock = threading.Lock()
        self._first_seen: set[str] = set()
        self._httpd = ThreadingHTTPServer(("127.0.0.1", 0), _make_handler(self))
        self._httpd.daemon_threads = True
        self._thread = threading.Thread(target=self._httpd.serve_forever, daemon=True)

    def __enter__(self) -> PayloadServer:
        self._thread.start()
        return self

    def __exit__(self, *exc) -> None:
        self._httpd.shutdown()
        self._httpd.server_close()

    def url(self, behaviour: str, name: str) -> str:
        return f"http://127.0.0.1:{self._httpd.server_address[1]}/{behaviour}/{name}"

    def reset(self) -> None:
        with self._lock:
            self.requests.clear()
            self._first_seen.clear()

    def _is_first(self, path: str) -> bool:
        with self._lock:
            first = path not in self._first_seen
            self._first_seen.add(path)
            return first

    def _record(self, seen: Seen) -> None:
        with self._lock:
            self.requests.append(seen)


def _make_handler(server: PayloadServer):
    class Handler(BaseHTTPRequestHandler):
        def log_message(self, *args):  # keep test output clean
            pass

        def do_GET(self):
            behaviour, _, name = self.path.lstrip("/").partition("/")
            seen = Seen(self.path, self.headers.get("Range"), status=0)
            server._record(seen)
            payload = server.payloads.get(name)
            if payload is None or behaviour == "404":
                seen.status = 404
                self.send_error(404, "Not Found")
                return
            first = server._is_first(self.path)
            if behaviour in ("to-host", "to-same", "to-file"):
                port = server._httpd.server_address[1]
                host = {"to-host": "localhost", "to-same": "127.0.0.1"}.get(behaviour)
                seen.status = 302
                self.send_response(302)
                self.send_header("Location", f"http://{host}:{port}/good/{name}" if host else "file:///etc/hostname")
                self.send_header("Content-Length", "0")
                self.end_headers()
                return
            if behaviour in ("flood", "flood-unannounced"):
                seen.status = 200
                self.send_response(200)
                if behaviour == "flood":
                    self.send_header("Content-Length", str(FLOOD_BYTES))
                self.end_headers()
                piece = bytes(64 * 1024)
                for _ in range(FLOOD_BYTES // len(piece)):
                    if not self._send(seen, piece):
                        break  # the client hung up
                self.close_connection = True
                return
            if behaviour == "500" or (behaviour == "500-once" and first):
                seen.status = 500
                self.send_error(500, "Internal Server Error")
                return
            if behaviour == "corrupt":
                middle = len(payload) // 2
                payload = payload[:middle] + bytes([payload[middle] ^ 0xFF]) + payload[middle + 1:]
            start = 0 if behaviour == "norange" else _range_start(seen.range)
            if start >= len(payload) and start > 0:
                seen.status = 416
                self.send_response(416)
                self.send_header("Content-Range", f"bytes */{len(payload)}")
                self.send_header("Content-Length", "0")
                self.end_headers()
                return
            body = payload[start:]
            seen.status = 206 if start else 200
            self.send_response(seen.status)
            if start:
                self.send_header("Content-Range", f"bytes {start}-{len(payload) - 1}/{len(payload)}")
            self.send_header("Content-Length", str(len(body)))
            self.send_header("Accept-Ranges", "bytes")
            self.end_headers()
            if behaviour == "truncate" or (behaviour == "truncate-once" and first):
                self._send(seen, body[: len(body) // 2])
                self.close_connection = True  # clean close (FIN) before Content-Length is reached
            elif behaviour == "drop-once" and first:
                self._send(seen, body[: len(body) // 3])
                # SO_LINGER 0 makes close() send a reset instead of a clean end of stream.
                self.connection.setsockopt(socket.SOL_SOCKET, socket.SO_LINGER, struct.pack("ii", 1, 0))
                self.connection.close()
            elif behaviour == "stall-once" and first:
                self.wfile.flush()
                time.sleep(1.5)
            elif behaviour == "drip":
                for i in range(0, len(body), 100):
                    if not self._send(seen, body[i: i + 100]):
                        break  # the client gave up
                    time.sleep(0.05)
            elif behaviour == "slow":
                step = -(-len(body) // 10)
                for i in range(0, len(body), step):
                    self._send(seen, body[i: i + step])
                    time.sleep(0.02)
            else:
                self._send(seen, body)

        def _send(self, seen: Seen, data: bytes) -> bool:
            # Counted before the write: the client may have read every byte (and the test may be
            # looking) before this thread runs again after write() returns.
            seen.bytes_sent += len(data)
            try:
                self.wfile.write(data)
            except OSError:  # the client gave up (e.g. timed out); nothing to do
                self.close_connection = True
                return False
            return True

        def finish(self):
            try:
                super().finish()
            except OSError:  # socket already closed by drop-once
                pass

    return Handler


def _range_start(header: str | None) -> int:
    """Start of ``bytes=N-`` (the only form the client sends); 0 without a header."""
    if not header:
        return 0
    unit, _, spec = header.partition("=")
    assert unit.strip() == "bytes" and spec.endswith("-"), f"unexpected Range header {header!r}"
    return int(spec[:-1])
