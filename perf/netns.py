"""Emulated boards: network namespaces on one Linux bridge, each process with its own /dev/shm. Root only.

The one lab of the project: the perf suite's two-board configuration and the two-board tests
(``tests/twoboard``) both build their boards here. It lives in the perf package because the suite is
installed code and may not import from ``tests``; the tests import it from here.

Each host is a network namespace with a veth into a bridge that lives in a namespace of its own, so
nothing touches the host machine's network, and the addresses (``SUBNET``.1, .2, ... in the order the
hosts are added) exist only inside one lab: two labs with the same addresses never see each other.
Every command given a host's ``command`` also gets a private mount namespace with a fresh tmpfs on
/dev/shm, because Zenoh's shared memory would otherwise carry messages between boards past the link.

Names carry a random tag, so parallel runs (two pytest sessions, a test run beside the perf suite)
never collide, and ``close`` tears down everything made so far, also when building the lab failed
half way or a test left processes running in it.
"""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import uuid
from collections.abc import Sequence
from dataclasses import dataclass
from types import TracebackType

SUBNET = "10.77.0"
"""The lab's /24; host n (from 1) is ``SUBNET.n``."""

TOOLS = {"ip": "iproute2", "tc": "iproute2", "unshare": "util-linux"}

_IFNAMSIZ = 15
"""Longest interface name Linux takes; the veth names are a letter, the tag and the host's name."""


def can_run() -> str | None:
    """None when a lab can be made here, else the one-line reason to skip (or to skip a configuration)."""
    if os.geteuid() != 0:
        return "network namespaces need root (CI runs as root)"
    for tool, package in TOOLS.items():
        if shutil.which(tool) is None:
            return f"{tool} is not installed ({package})"
    return None


def _ip(*args: str) -> None:
    subprocess.run(["ip", *args], check=True, capture_output=True, text=True)


def _in(netns: str, *argv: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(["ip", "netns", "exec", netns, *argv], check=True, capture_output=True, text=True)


@dataclass(frozen=True)
class Host:
    """One emulated board (or laptop, or rogue): its namespace, its end of the veth and its address."""

    name: str
    netns: str
    dev: str
    address: str

    def command(self, argv: Sequence[str]) -> list[str]:
        """``argv`` run on this host: its network namespace, a private mount namespace and its own /dev/shm.

        A wrapper, not a run, so callers keep their own Popen (pinning, logs, process groups)."""
        return ["ip", "netns", "exec", self.netns, "unshare", "--ipc", "--mount", "--propagation", "private",
                "sh", "-c", 'mount -t tmpfs tmpfs /dev/shm && exec "$@"', "sh", *argv]

    def run(self, *argv: str) -> subprocess.CompletedProcess[str]:
        """A short command in this host's network namespace (``ss``, ``sysctl``, ``tc``); raises if it fails."""
        return _in(self.netns, *argv)

    def link(self, up: bool) -> None:
        """Cut (``up=False``) or mend this host's link to the bridge, as a pulled cable would."""
        self.run("ip", "link", "set", self.dev, "up" if up else "down")

    def shape(self, rate: str) -> None:
        """Token-bucket shaping of everything this host sends, e.g. ``"20mbit"``. tbf, because netem (delay,
        loss) needs sch_netem, which kernels such as the CI's do not have."""
        self.run("tc", "qdisc", "replace", "dev", self.dev, "root", "tbf", "rate", rate, "burst", "64kb",
                 "latency", "50ms")

    def tx_bytes(self) -> int:
        """Bytes this host has sent on its link since it was made."""
        return int(self.run("cat", f"/sys/class/net/{self.dev}/statistics/tx_bytes").stdout.strip())


class Lab:
    """A bridge and any number of hosts on it; ``close`` (or leaving a ``with``) removes it all."""

    def __init__(self, tag: str | None = None, subnet: str = SUBNET) -> None:
        self.tag = tag if tag is not None else uuid.uuid4().hex[:6]
        self.subnet = subnet
        self.hosts: dict[str, Host] = {}
        self.bridge_ns = f"lp{self.tag}br"
        self._made: list[tuple[str, str]] = []
        """(namespace, root-side veth) of every host begun, so a half-made one is removed too."""
        try:
            _ip("netns", "add", self.bridge_ns)
            _in(self.bridge_ns, "ip", "link", "add", "br0", "type", "bridge")
            _in(self.bridge_ns, "ip", "link", "set", "br0", "up")
        except BaseException:
            self.close()
            raise

    def __enter__(self) -> Lab:
        return self

    def __exit__(self, kind: type[BaseException] | None, error: BaseException | None,
                 trace: TracebackType | None) -> None:
        self.close()

    def add(self, name: str) -> Host:
        """A new host on the bridge, up, with the next address; on failure ``close`` still removes it."""
        if name in self.hosts:
            raise ValueError(f"host {name!r} is already in the lab")
        inside, outside = f"v{self.tag}{name}", f"b{self.tag}{name}"
        if len(inside) > _IFNAMSIZ:
            raise ValueError(f"host name {name!r} is too long for an interface name ({inside})")
        netns = f"lp{self.tag}{name}"
        self._made.append((netns, inside))
        _ip("netns", "add", netns)
        _ip("link", "add", inside, "type", "veth", "peer", "name", outside)
        _ip("link", "set", inside, "netns", netns)
        _ip("link", "set", outside, "netns", self.bridge_ns)
        _in(self.bridge_ns, "ip", "link", "set", outside, "master", "br0")
        _in(self.bridge_ns, "ip", "link", "set", outside, "up")
        host = Host(name, netns, inside, f"{self.subnet}.{len(self.hosts) + 1}")
        host.run("ip", "addr", "add", f"{host.address}/24", "dev", inside)
        host.run("ip", "link", "set", inside, "up")
        host.run("ip", "link", "set", "lo", "up")
        self.hosts[name] = host
        return host

    def close(self) -> None:
        """Kill what still runs in the lab, then delete its namespaces; never raises, safe to call twice.

        Processes are killed first because a namespace outlives its name while anything runs in it."""
        for netns in [netns for netns, _ in self._made] + [self.bridge_ns]:
            _kill_all_in(netns)
            subprocess.run(["ip", "netns", "del", netns], capture_output=True)
        for _, inside in self._made:  # only there if adding failed before the veth moved into its namespace
            subprocess.run(["ip", "link", "del", inside], capture_output=True)
        self._made.clear()
        self.hosts.clear()


def _kill_all_in(netns: str) -> None:
    pids = subprocess.run(["ip", "netns", "pids", netns], capture_output=True, text=True).stdout.split()
    for pid in pids:
        try:
            os.kill(int(pid), signal.SIGKILL)
        except (ProcessLookupError, ValueError):
            pass
