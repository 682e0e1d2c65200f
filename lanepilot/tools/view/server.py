"""The web view's HTTP server: the page, its JSON state, and rendered frames as JPEG over a WebSocket.

Each browser gets the newest rendered frame whenever it is ready for one: its own thread waits for a
newer frame than the one it sent and writes it; if the browser (or its network) is slow, that write
blocks that thread alone and the frames in between are never queued, so a slow client loses frame
rate, never gains lag, and never slows the pipeline (the bus side only swaps one slot). The server
subscribes to rendered frames (and watches health, which means every topic) only while at least one
browser is connected; the frames subscription is what the renderer's matching status sees.

One WebSocket message per frame: a 4-byte big-endian length, a JSON header (frame id, sizes, the
tracked lanes and positions of that frame), the camera JPEG, then the edge-map JPEG.
"""

from __future__ import annotations

import collections
import json
import logging
import socket
import struct
import threading
from http import HTTPStatus
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from importlib import resources
from typing import Any

import zenoh

import lanepilot.tools.view.websocket as ws
from lanepilot.base.codec import DecodeError
from lanepilot.base.messages import SMOOTHINGS, SerialDecision, Steering, ViewFrame
from lanepilot.bus.topics import DECISIONS, STEERING, VIEW
from lanepilot.tools.health import HealthMonitor

log = logging.getLogger("view")

HISTORY = 300
SEND_TIMEOUT_S = 30.0
SEND_BUFFER_BYTES = 64 * 1024
"""A few frames at most: the kernel would otherwise grow a loopback socket's buffer to megabytes, which
for a slow browser is seconds of old frames."""


class ViewState:
    """What the page shows, fed from the bus: the newest rendered frame, recent positions, health."""

    def __init__(self, session: zenoh.Session, vehicle: str, rates: dict[str, float] | None = None) -> None:
        self.session = session
        self.vehicle = vehicle
        self.rates = rates
        self.health: HealthMonitor | None = None
        self._cond = threading.Condition()
        self.version = 0
        self.latest: ViewFrame | None = None
        self.clients = 0
        self.sent = 0
        self._steering: collections.OrderedDict[int, Steering] = collections.OrderedDict()
        self._values: collections.OrderedDict[int, int] = collections.OrderedDict()
        self._view_sub: Any = None
        self._subs = [session.declare_subscriber(STEERING.key(vehicle), self._on_steering),
                      session.declare_subscriber(DECISIONS.key(vehicle), self._on_decision)]

    def _on_steering(self, sample: zenoh.Sample) -> None:
        try:
            msg = Steering.decode(sample.payload.to_bytes())
        except DecodeError:
            return
        with self._cond:
            self._steering[msg.header.frame_id] = msg
            while len(self._steering) > HISTORY:
                self._steering.popitem(last=False)

    def _on_decision(self, sample: zenoh.Sample) -> None:
        try:
            msg = SerialDecision.decode(sample.payload.to_bytes())
        except DecodeError:
            return
        with self._cond:
            self._values[msg.header.frame_id] = msg.value
            while len(self._values) > HISTORY:
                self._values.popitem(last=False)

    def _on_view(self, sample: zenoh.Sample) -> None:
        try:
            msg = ViewFrame.decode(sample.payload.to_bytes())
        except DecodeError:
            return
        with self._cond:
            self.latest = msg
            self.version += 1
            self._cond.notify_all()

    def joined(self) -> None:
        with self._cond:
            self.clients += 1
            if self._view_sub is None:
                self._view_sub = self.session.declare_subscriber(VIEW.key(self.vehicle), self._on_view)
            if self.health is None:
                self.health = HealthMonitor(self.session, self.vehicle, self.rates)

    def left(self) -> None:
        with self._cond:
            self.clients -= 1
            if self.clients == 0 and self._view_sub is not None:
                self._view_sub.undeclare()
                self._view_sub = None
                self.latest = None
            if self.clients == 0 and self.health is not None:
                self.health.close()
                self.health = None

    def wait_newer(self, version: int, timeout: float) -> tuple[int, ViewFrame | None]:
        with self._cond:
            self._cond.wait_for(lambda: self.version != version, timeout)
            return self.version, self.latest

    def count_sent(self) -> None:
        with self._cond:
            self.sent += 1

    def frame_header(self, view: ViewFrame) -> dict[str, Any]:
        frame_id = view.header.frame_id
        with self._cond:
            steering = self._steering.get(frame_id)
            value = self._values.get(frame_id)
        header: dict[str, Any] = {"frame": frame_id, "width": view.width, "height": view.height,
                                  "camera": view.camera_bytes, "edges": len(view.jpeg) - view.camera_bytes,
                                  "value": value}
        if steering is not None:
            header.update({"left": [steering.left_slope, steering.left_intercept],
                           "right": [steering.right_slope, steering.right_intercept],
                           "centre": [steering.centre_slope, steering.centre_intercept],
                           "position": steering.position, "stop": steering.stop, "roi_top": steering.roi_top})
        return header

    def state(self) -> dict[str, Any]:
        """The page's JSON: positions and commands of recent frames, and every stage's health."""
        with self._cond:
            history = [{"frame": fid, "raw": s.position_raw, "paa": s.position_paa, "kalman": s.position_kalman,
                        "smoothing": SMOOTHINGS[s.smoothing], "value": self._values.get(fid)}
                       for fid, s in self._steering.items()]
            width = next(reversed(self._steering.values())).width if self._steering else 320
            clients, sent, health = self.clients, self.sent, self.health
        snapshot = health.snapshot() if health is not None else {"stages": {}, "topics": {}}
        return {"vehicle": self.vehicle, "width": width, "setpoint": width / 2, "history": history,
                "health": snapshot, "clients": clients, "frames_sent": sent}

    def close(self) -> None:
        for sub in self._subs:
            sub.undeclare()
        if self._view_sub is not None:
            self._view_sub.undeclare()
        if self.health is not None:
            self.health.close()


def _static(name: str) -> bytes:
    return resources.files("lanepilot.tools.view").joinpath("static", name).read_bytes()


class Handler(BaseHTTPRequestHandler):
    server: ViewServer
    protocol_version = "HTTP/1.1"

    def log_message(self, format: str, *args: Any) -> None:  # noqa: A002 - the stdlib's signature
        log.debug("%s %s", self.address_string(), format % args)

    def _send(self, status: HTTPStatus, body: bytes, content_type: str) -> None:
        self.send_response(status)
        self.send_header("Content-Type", content_type)
        self.send_header("Content-Length", str(len(body)))
        self.send_header("Cache-Control", "no-store")
        self.end_headers()
        self.wfile.write(body)

    def do_GET(self) -> None:  # noqa: N802 - the stdlib's name
        path = self.path.split("?", 1)[0]
        if path in ("/", "/index.html"):
            self._send(HTTPStatus.OK, _static("index.html"), "text/html; charset=utf-8")
        elif path == "/state":
            self._send(HTTPStatus.OK, json.dumps(self.server.view.state()).encode(), "application/json")
        elif path == "/ws" and self.headers.get("Upgrade", "").lower() == "websocket":
            self._websocket()
        else:
            self._send(HTTPStatus.NOT_FOUND, b"not found\n", "text/plain")

    def _websocket(self) -> None:
        key = self.headers.get("Sec-WebSocket-Key")
        if not key:
            self._send(HTTPStatus.BAD_REQUEST, b"no Sec-WebSocket-Key\n", "text/plain")
            return
        self.send_response(HTTPStatus.SWITCHING_PROTOCOLS)
        self.send_header("Upgrade", "websocket")
        self.send_header("Connection", "Upgrade")
        self.send_header("Sec-WebSocket-Accept", ws.accept_key(key))
        self.end_headers()
        self.wfile.flush()
        sock: socket.socket = self.connection
        sock.settimeout(SEND_TIMEOUT_S)
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_SNDBUF, SEND_BUFFER_BYTES)
        view = self.server.view
        closed = threading.Event()
        threading.Thread(target=self._read_until_close, args=(sock, closed), daemon=True).start()
        view.joined()
        version = 0
        try:
            while not closed.is_set() and not self.server.stopping.is_set():
                version, frame = view.wait_newer(version, 1.0)
                if frame is None:
                    continue
                header = json.dumps(view.frame_header(frame)).encode()
                sock.sendall(ws.frame(ws.OP_BINARY, struct.pack(">I", len(header)) + header + frame.jpeg))
                view.count_sent()
        except OSError as error:
            log.debug("websocket client gone: %s", error)
        finally:
            view.left()
            self.close_connection = True

    @staticmethod
    def _read_until_close(sock: socket.socket, closed: threading.Event) -> None:
        try:
            while True:
                opcode, payload = ws.read_frame(sock)
                if opcode == ws.OP_CLOSE:
                    break
                if opcode == ws.OP_PING:
                    sock.sendall(ws.frame(ws.OP_PONG, payload))
        except (OSError, ConnectionError, ValueError):
            pass
        closed.set()


class ViewServer(ThreadingHTTPServer):
    daemon_threads = True
    allow_reuse_address = True

    def __init__(self, address: tuple[str, int], view: ViewState) -> None:
        self.view = view
        self.stopping = threading.Event()
        super().__init__(address, Handler)

    def shutdown(self) -> None:
        self.stopping.set()
        super().shutdown()
