"""Two emulated boards for the two-board configuration: network namespaces on a bridge, root only.

Each board is a namespace with a veth into a bridge in a namespace of its own, and each process runs
with a private /dev/shm, so nothing crosses between boards but the link (Zenoh would otherwise share
memory across namespaces). Names are unique per suite run and ``close`` removes everything. The same
layout as the two-board tests (``tests/twoboard/netns.py``), reduced to what the suite needs.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import uuid
from collections.abc import Sequence
from dataclasses import dataclass, field

SUBNET = "10.78.0"


def unavailable() -> str | None:
    """None when namespaces can be made here, else why not."""
    if os.geteuid() != 0:
        return "network namespaces need root"
    for tool in ("ip", "unshare"):
        if shutil.which(tool) is None:
            return f"{tool} is not installed (iproute2, util-linux)"
    return None


def _run(*argv: str) -> None:
    subprocess.run(list(argv), check=True, capture_output=True, text=True)


@dataclass(frozen=True)
class Board:
    name: str
    netns: str
    address: str

    def wrap(self, argv: Sequence[str]) -> list[str]:
        """``argv`` run on this board: its namespace, a private mount namespace and its own /dev/shm."""
        return ["ip", "netns", "exec", self.netns, "unshare", "--ipc", "--mount", "--propagation", "private",
                "sh", "-c", 'mount -t tmpfs tmpfs /dev/shm && exec "$@"', "sh", *argv]


@dataclass
class Lab:
    tag: str = field(default_factory=lambda: uuid.uuid4().hex[:6])
    boards: dict[str, Board] = field(default_factory=dict)

    def __post_init__(self) -> None:
        self.bridge = f"lpp{self.tag}br"
        _run("ip", "netns", "add", self.bridge)
        self._in_bridge("ip", "link", "add", "br0", "type", "bridge")
        self._in_bridge("ip", "link", "set", "br0", "up")

    def _in_bridge(self, *argv: str) -> None:
        _run("ip", "netns", "exec", self.bridge, *argv)

    def add(self, name: str) -> Board:
        index = len(self.boards) + 1
        netns, inside, outside = f"lpp{self.tag}{name}", f"w{self.tag}{name}", f"c{self.tag}{name}"
        address = f"{SUBNET}.{index}"
        _run("ip", "netns", "add", netns)
        _run("ip", "link", "add", inside, "type", "veth", "peer", "name", outside)
        _run("ip", "link", "set", inside, "netns", netns)
        _run("ip", "link", "set", outside, "netns", self.bridge)
        self._in_bridge("ip", "link", "set", outside, "master", "br0")
        self._in_bridge("ip", "link", "set", outside, "up")
        for argv in (("ip", "addr", "add", f"{address}/24", "dev", inside), ("ip", "link", "set", inside, "up"),
                     ("ip", "link", "set", "lo", "up")):
            _run("ip", "netns", "exec", netns, *argv)
        board = Board(name, netns, address)
        self.boards[name] = board
        return board

    def close(self) -> None:
        for board in self.boards.values():
            subprocess.run(["ip", "netns", "del", board.netns], capture_output=True)
        subprocess.run(["ip", "netns", "del", self.bridge], capture_output=True)
