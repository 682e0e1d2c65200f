"""The soak's bus client on another board: a ``Probe`` in a process of its own, spoken to over a pipe.

On two emulated boards the car's hub listens on board B's loopback, which only processes in B's network
namespace can reach, and only a board's certificate may send control over the link. So the soak starts
this agent inside board B (``python -m lanepilot.perf.soak.agent ENDPOINT VEHICLE``), sends it commands
as JSON lines on stdin (``arm`` / ``disarm`` / ``estop``, ``garbage``) and reads what it sees as JSON
lines on stdout: liveliness changes, malformed counts, command times. ``RemoteProbe`` is the soak's
side, with the same methods as ``Probe``. CLOCK_MONOTONIC is one clock for every namespace, so the
times compare with the soak's own.
"""

from __future__ import annotations

import json
import logging
import random
import subprocess
import sys
import threading
import time
from collections.abc import Sequence

from lanepilot.perf.soak.probe import AliveEvent, wait_up

log = logging.getLogger("soak")

REPLY_TIMEOUT_S = 30.0


def main(argv: Sequence[str]) -> int:
    from lanepilot.base.schema.bus import BusConfig
    from lanepilot.bus.session import open_stage_session
    from lanepilot.perf.soak.probe import Probe

    endpoint, vehicle = argv
    out_lock = threading.Lock()

    def emit(message: dict[str, object]) -> None:
        with out_lock:
            sys.stdout.write(json.dumps(message) + "\n")
            sys.stdout.flush()

    with open_stage_session(BusConfig(router_endpoint=endpoint)) as session:
        probe = Probe(session, vehicle, on_alive=lambda e: emit({"alive": e.name, "up": e.up, "t": e.t_s}))
        emit({"ready": True})
        stop = threading.Event()
        for line in sys.stdin:
            request = json.loads(line)
            command = request["command"]
            if command == "quit":
                break
            if command == "garbage":
                probe.garbage(float(request["seconds"]), random.Random(int(request["seed"])), stop)
                emit({"done": "garbage", "sent": probe.garbage_sent, "decode_errors": probe.errors_by_process()})
            else:
                emit({"done": command, "t": probe.control(command), "decode_errors": probe.errors_by_process()})
        probe.close()
    return 0


class RemoteProbe:
    """The soak's handle on an agent: the ``Probe`` methods chaos and the run use, over the pipe."""

    def __init__(self, argv: list[str]) -> None:
        self._proc = subprocess.Popen(argv, stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
        self.alive: list[AliveEvent] = []
        self.decode_errors: dict[tuple[str, int], dict[str, int]] = {}
        self.garbage_sent = 0
        self._lock = threading.Lock()
        self._replies: list[dict[str, object]] = []
        self._changed = threading.Condition(self._lock)
        self._reader = threading.Thread(target=self._read, name="agent", daemon=True)
        self._reader.start()
        if self._wait_reply("ready") is None:
            raise RuntimeError("the soak's agent on board B did not start")

    def _read(self) -> None:
        assert self._proc.stdout is not None
        for line in self._proc.stdout:
            message = json.loads(line)
            with self._changed:
                if "alive" in message:
                    self.alive.append(AliveEvent(float(message["t"]), str(message["alive"]), bool(message["up"])))
                else:
                    self._replies.append(message)
                    for key, counts in dict(message.get("decode_errors", {})).items():
                        stage, _, pid = key.partition("/")
                        self.decode_errors[(stage, int(pid))] = counts
                self._changed.notify_all()

    def _wait_reply(self, key: str) -> dict[str, object] | None:
        deadline = time.monotonic() + REPLY_TIMEOUT_S
        with self._changed:
            while time.monotonic() < deadline:
                for i, reply in enumerate(self._replies):
                    if key in reply or reply.get("done") == key:
                        return self._replies.pop(i)
                self._changed.wait(0.1)
        return None

    def _send(self, request: dict[str, object]) -> None:
        assert self._proc.stdin is not None
        self._proc.stdin.write(json.dumps(request) + "\n")
        self._proc.stdin.flush()

    def wait_up(self, name: str, after_s: float, timeout_s: float) -> float | None:
        return wait_up(self.alive, self._lock, name, after_s, timeout_s)

    def control(self, command: str, wait_s: float = 3.0) -> float:
        self._send({"command": command})
        reply = self._wait_reply(command)
        if reply is None:
            raise RuntimeError(f"the soak's agent did not send {command}")
        return float(reply["t"])  # type: ignore[arg-type]

    def garbage(self, seconds: float, rng: random.Random, stop: threading.Event) -> None:
        self._send({"command": "garbage", "seconds": seconds, "seed": rng.randrange(1 << 30)})
        reply = self._wait_reply("garbage")
        if reply is not None:
            self.garbage_sent = int(reply["sent"])  # type: ignore[call-overload]

    def close(self) -> None:
        try:
            self._send({"command": "quit"})
            self._proc.wait(10)
        except (OSError, subprocess.TimeoutExpired):
            self._proc.kill()
            self._proc.wait(5)


if __name__ == "__main__":
    logging.basicConfig(level=logging.WARNING, stream=sys.stderr)
    raise SystemExit(main(sys.argv[1:]))
