"""Helpers of the two-board tests: start a board, run the bus client ``rogue.py`` on a host."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import threading
import time
import uuid
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from lanepilot.deploy.certs import ca_file, role_files
from lanepilot.perf.netns import Host, Lab
from tests.pipeline import Run, TestPty

LINK_PORT = 7448
ROGUE = Path(__file__).with_name("rogue.py")
REPO = Path(__file__).resolve().parents[2]
ENV = {**os.environ, "PYTHONPATH": str(REPO)}


def tls_flags(certs: Path, role: str) -> list[str]:
    files = role_files(certs, role)
    return ["--set", f'bus.tls_ca="{ca_file(certs)}"', "--set", f'bus.tls_cert="{files.cert}"',
            "--set", f'bus.tls_key="{files.key}"']


def link(lab: Lab) -> str:
    """Board B's link endpoint, where board A's router and any laptop connect."""
    return f"tls/{lab.hosts['b'].address}:{LINK_PORT}"


def board(tmp: Path, lab: Lab, certs: Path, name: str, vehicle: str, *extra: str,
          serial: TestPty | None = None) -> Run:
    host: Host = lab.hosts[name.lower()]
    role = f"board-{name.lower()}"
    return Run(tmp, "--profile", "two-board", "--board", name, "--link", link(lab), *tls_flags(certs, role), *extra,
               serial=serial, vehicle=vehicle, wrap=host.command, label=name)


def rogue_argv(lab: Lab, certs: Path, role: str | None, vehicle: str, *args: str,
               local: Run | None = None) -> list[str]:
    """``rogue.py`` joining board B's link with ``role``'s certificate (None: no certificate), or with
    ``local`` a plain client of that board's own hub (run it on that board's host)."""
    if local is not None:
        return [sys.executable, str(ROGUE), "--endpoint", f"tcp/127.0.0.1:{local.port}", "--vehicle", vehicle, *args]
    argv = [sys.executable, str(ROGUE), "--endpoint", link(lab), "--vehicle", vehicle, "--ca", str(ca_file(certs)),
            *args]
    if role is not None:
        files = role_files(certs, role)
        argv += ["--cert", str(files.cert), "--key", str(files.key)]
    return argv


def rogue(lab: Lab, certs: Path, role: str | None, vehicle: str, *args: str, host: str = "c",
          local: Run | None = None) -> tuple[dict[str, Any], str]:
    """Run ``rogue.py`` to its end on ``host``; its report and its stderr."""
    argv = rogue_argv(lab, certs, role, vehicle, *args, local=local)
    result = subprocess.run(lab.hosts[host].command(argv), capture_output=True, text=True, timeout=120, env=ENV)
    lines = result.stdout.strip().splitlines()
    return (json.loads(lines[-1]) if lines else {}), result.stderr


class Background:
    """``rogue.py`` in a mode that lasts (subscribe, queryable), up once it has said it is ready."""

    def __init__(self, lab: Lab, certs: Path, role: str | None, vehicle: str, *args: str, host: str = "c",
                 local: Run | None = None, timeout: float = 60) -> None:
        argv = rogue_argv(lab, certs, role, vehicle, *args, "--seconds", "600", local=local)
        self.proc = subprocess.Popen(lab.hosts[host].command(argv), stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                     text=True, env=ENV)
        self.lines: list[str] = []
        self._ready = threading.Event()
        self._reader = threading.Thread(target=self._read, daemon=True)
        self._reader.start()
        if not self._ready.wait(timeout):
            self.close()
            raise AssertionError(f"rogue.py {' '.join(args)} did not get ready:\n{self.proc.stderr.read()[-2000:]}")

    def _read(self) -> None:
        assert self.proc.stdout is not None
        for line in self.proc.stdout:
            self.lines.append(line)
            if '"ready"' in line:
                self._ready.set()

    def close(self) -> dict[str, Any]:
        """Stop it; its final report."""
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGTERM)
        try:
            self.proc.wait(20)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait(10)
        self._reader.join(5)
        reports = [json.loads(line) for line in self.lines if line.strip() and '"ready"' not in line]
        return reports[-1] if reports else {}


class Probe(Background):
    """A subscriber on a board's side (a plain client of that board's own hub, board B's unless told):
    what actually reached that board."""

    def __init__(self, tmp: Path, lab: Lab, certs: Path, run: Run, topics: Sequence[str],
                 tokens: Sequence[str] = (), host: str = "b") -> None:
        self.out = tmp / f"probe-{uuid.uuid4().hex[:6]}.jsonl"
        args = ["--mode", "subscribe", "--out", str(self.out)]
        args += [a for t in topics for a in ("--topic", t)] + [a for t in tokens for a in ("--token", t)]
        super().__init__(lab, certs, None, run.vehicle, *args, host=host, local=run)

    def records(self) -> list[dict[str, Any]]:
        if not self.out.exists():
            return []
        return [json.loads(line) for line in self.out.read_text().splitlines() if line.endswith("}")]

    def frames(self) -> set[int]:
        """Frame ids of the bus messages that arrived."""
        return {r["frame"] for r in self.records() if r["kind"] == "sample" and r["frame"] is not None}

    def samples(self, payload: str) -> set[str]:
        """Keys (suffixes after lanepilot/<vehicle>/) on which a sample with this payload arrived."""
        return {r["key"].split("/", 2)[2] for r in self.records() if r["kind"] == "sample" and r["payload"] == payload}

    def tokens(self, since: float = 0.0, until: float = float("inf")) -> set[str]:
        """Keys (suffixes) of liveliness tokens that appeared between ``since`` and ``until`` (monotonic)."""
        return {r["key"].split("/", 2)[2] for r in self.records() if r["kind"] == "token" and since <= r["t"] < until}

    def wait_for(self, predicate: Callable[[Probe], bool], timeout: float) -> bool:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if predicate(self):
                return True
            time.sleep(0.05)
        return predicate(self)
