"""The ``[bus]`` section: topology, endpoints, shared memory, the two-board link and its TLS files."""

from __future__ import annotations

from dataclasses import dataclass, field

TOPOLOGIES = ("router", "peer")


@dataclass(frozen=True)
class BusConfig:
    topology: str = "peer"
    router_endpoint: str = "tcp/127.0.0.1:7447"
    shared_memory: bool = True
    shm_threshold_bytes: int = 4096
    shm_pool_bytes: int = 8 * 1024 * 1024
    multicast_scouting: bool = False
    extra_listen: list[str] = field(default_factory=list)
    """Endpoints the router listens on besides its loopback one (two-board links)."""
    extra_connect: list[str] = field(default_factory=list)
    """Endpoints the router connects to (the other board's router)."""
    pack_edges: bool = False
    """Bit-pack edge maps (8x fewer bytes); worth it across a network, not through shared memory."""
    gray_frames: bool = True
    """Frames go on the bus as luma only (77 KB, not 230 KB) when preprocessing reads no colour."""
    retry_max_ms: int = 500
    lease_ms: int = 10000
    board: str = "single"
    """Which board this process runs on (single, A, B); the launcher sets it from --board."""
    link_endpoint: str = ""
    """Board B's router address for the two-board link, e.g. tls/board-b.local:7448. B listens on it
    (and only on it besides loopback); A connects to it."""
    tls_ca: str = ""
    tls_cert: str = ""
    tls_key: str = ""
    access_control: bool = True
    """With TLS on: only board B's certificate (and local stages) may publish commands (``access_control_dict``)."""

    def __post_init__(self) -> None:
        if self.topology not in TOPOLOGIES:
            raise ValueError(f"topology must be one of {TOPOLOGIES}, got {self.topology!r}")
        if self.board not in ("single", "A", "B"):
            raise ValueError(f"board must be single, A or B, got {self.board!r}")
        tls = [bool(self.tls_ca), bool(self.tls_cert), bool(self.tls_key)]
        if any(tls) and not all(tls):
            raise ValueError("tls_ca, tls_cert and tls_key must be given together")
        if self.link_endpoint and self.topology != "router":
            raise ValueError("two boards link their routers: set topology = \"router\" with a link_endpoint")
        if self.link_endpoint and not self.link_endpoint.startswith(("tls/", "tcp/", "quic/")):
            raise ValueError(f"link_endpoint {self.link_endpoint!r}: expected tls/HOST:PORT (or tcp/ on a trusted LAN)")

    @property
    def tls(self) -> bool:
        return bool(self.tls_ca)
