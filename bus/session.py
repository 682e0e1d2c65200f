"""Zenoh session profiles: the explicit topology of who listens, who connects and how stages meet.

Topologies on one board:

- ``router`` (default): the launcher starts one Zenoh router per board first; it listens on loopback.
  Every stage is a client that connects to it. Stages never listen, so nothing but the router is
  reachable, and on two boards only the routers link (and hold TLS and access control).
- ``peer``: a peer mesh. A seed peer (the same process slot as the router) listens on loopback; stages
  are peers that connect to it, listen on an ephemeral loopback port, and learn of each other by gossip,
  then talk directly.

Multicast scouting is off in both: stages find each other only through the configured endpoints.
Shared memory is on, with Zenoh's transport optimisation so large payloads (frames, edges) travel
through /dev/shm without the publisher having to allocate SHM buffers itself.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from typing import Any

import zenoh

TOPOLOGIES = ("router", "peer")


@dataclass(frozen=True)
class BusConfig:
    topology: str = "router"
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
    retry_max_ms: int = 500
    lease_ms: int = 10000


def _base(bus: BusConfig, mode: str) -> dict[str, Any]:
    conf: dict[str, Any] = {
        "mode": mode,
        "scouting": {
            "multicast": {"enabled": bus.multicast_scouting},
            "gossip": {"enabled": bus.topology == "peer" or mode == "router"},
        },
        "transport": {
            "shared_memory": {
                "enabled": bus.shared_memory,
                "transport_optimization": {
                    "enabled": bus.shared_memory,
                    "pool_size": bus.shm_pool_bytes,
                    "message_size_threshold": bus.shm_threshold_bytes,
                },
            },
            "link": {"tx": {"lease": bus.lease_ms}},
        },
        "adminspace": {"enabled": False},
        "timestamping": {"enabled": {"router": False, "peer": False, "client": False}},
    }
    return conf


def _retry(bus: BusConfig) -> dict[str, Any]:
    return {"period_init_ms": 50, "period_max_ms": bus.retry_max_ms, "period_increase_factor": 2.0}


def hub_config_dict(bus: BusConfig) -> dict[str, Any]:
    """The board's hub: a router (router topology) or the seed peer (peer topology)."""
    mode = "router" if bus.topology == "router" else "peer"
    conf = _base(bus, mode)
    conf["listen"] = {"endpoints": [bus.router_endpoint, *bus.extra_listen]}
    conf["connect"] = {"endpoints": list(bus.extra_connect), "retry": _retry(bus), "timeout_ms": -1}
    return conf


def stage_config_dict(bus: BusConfig) -> dict[str, Any]:
    """A stage's session: a client of the router, or a peer of the mesh."""
    if bus.topology == "router":
        conf = _base(bus, "client")
        conf["listen"] = {"endpoints": []}
    else:
        conf = _base(bus, "peer")
        conf["listen"] = {"endpoints": ["tcp/127.0.0.1:0"]}
    conf["connect"] = {
        "endpoints": [bus.router_endpoint],
        "retry": _retry(bus),
        "timeout_ms": -1,
        "exit_on_failure": False,
    }
    return conf


def to_zenoh(conf: dict[str, Any]) -> zenoh.Config:
    return zenoh.Config.from_json5(json.dumps(conf))


def open_stage_session(bus: BusConfig) -> zenoh.Session:
    return zenoh.open(to_zenoh(stage_config_dict(bus)))


def open_hub_session(bus: BusConfig) -> zenoh.Session:
    return zenoh.open(to_zenoh(hub_config_dict(bus)))
