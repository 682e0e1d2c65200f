"""Emulated boards: network namespaces on one Linux bridge, each with its own /dev/shm.

Each board is a namespace with a veth into a bridge that lives in its own namespace, so nothing
touches the host's network. Names are unique per test run, and ``close`` always tears everything down.
Addresses are in 10.77.0.0/24 and exist only inside these namespaces.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import uuid
from collections.abc import Sequence
from dataclasses import dataclass, field


def can_run() -> str | None:
    """None when namespaces can be made here, else the one-line reason to skip."""
    if os.geteuid() != 0:
        return "network namespaces need root (CI runs as root)"
    for tool in ("ip", "unshare", "tc"):
        if shutil.which(tool) is None:
            return f"{tool} not installed (iproute2 / util-linux)"
    return None


def _ip(*args: str) -> None:
    subprocess.run(["ip", *args], check=True, capture_output=True, text=True)


@dataclass
class Host:
    name: str
    netns: str
    dev: str
    address: str

    def command(self, argv: Sequence[str]) -> list[str]:
        """argv run inside this host: its network namespace, a private mount namespace and /dev/shm."""
        return ["ip", "netns", "exec", self.netns, "unshare", "--ipc", "--mount", "--propagation", "private",
                "sh", "-c", 'mount -t tmpfs tmpfs /dev/shm && exec "$@"', "sh", *argv]

    def run(self, *argv: str) -> subprocess.CompletedProcess[str]:
        return subprocess.run(["ip", "netns", "exec", self.netns, *argv], check=True, capture_output=True,
                              text=True)

    def link(self, up: bool) -> None:
        self.run("ip", "link", "set", self.dev, "up" if up else "down")

    def shape(self, rate: str) -> None:
        """Token-bucket shaping of everything this host sends (netem is not available here)."""
        self.run("tc", "qdisc", "replace", "dev", self.dev, "root", "tbf", "rate", rate, "burst", "64kb",
                 "latency", "50ms")

    def tx_bytes(self) -> int:
        out = self.run("cat", f"/sys/class/net/{self.dev}/statistics/tx_bytes").stdout
        return int(out.strip())


@dataclass
class Lab:
    """A bridge and any number of hosts on it."""

    tag: str = field(default_factory=lambda: uuid.uuid4().hex[:6])
    hosts: dict[str, Host] = field(default_factory=dict)

    def __post_init__(self) -> None:
        self.bridge_ns = f"lp{self.tag}br"
        _ip("netns", "add", self.bridge_ns)
        self._bridge_exec("ip", "link", "add", "br0", "type", "bridge")
        self._bridge_exec("ip", "link", "set", "br0", "up")

    def _bridge_exec(self, *argv: str) -> None:
        subprocess.run(["ip", "netns", "exec", self.bridge_ns, *argv], check=True, capture_output=True)

    def add(self, name: str) -> Host:
        index = len(self.hosts) + 1
        netns = f"lp{self.tag}{name}"
        inside, outside = f"v{self.tag}{name}", f"b{self.tag}{name}"
        _ip("netns", "add", netns)
        _ip("link", "add", inside, "type", "veth", "peer", "name", outside)
        _ip("link", "set", inside, "netns", netns)
        _ip("link", "set", outside, "netns", self.bridge_ns)
        self._bridge_exec("ip", "link", "set", outside, "master", "br0")
        self._bridge_exec("ip", "link", "set", outside, "up")
        host = Host(name, netns, inside, f"10.77.0.{index}")
        host.run("ip", "addr", "add", f"{host.address}/24", "dev", inside)
        host.run("ip", "link", "set", inside, "up")
        host.run("ip", "link", "set", "lo", "up")
        self.hosts[name] = host
        return host

    def close(self) -> None:
        for host in self.hosts.values():
            subprocess.run(["ip", "netns", "pids", host.netns], capture_output=True)
            subprocess.run(["ip", "netns", "del", host.netns], capture_output=True)
        subprocess.run(["ip", "netns", "del", self.bridge_ns], capture_output=True)
