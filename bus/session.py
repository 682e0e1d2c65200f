"""Zenoh session profiles: the explicit topology of who listens, who connects and how stages meet.

Topologies on one board:

- ``peer`` (the default on one board): a peer mesh. A seed peer (the hub, started first by the
  launcher) listens on loopback; stages are peers that connect to it, listen on an ephemeral loopback
  port, learn of each other by gossip, then talk directly. Tools joining as clients of the hub
  (viewers, recorders, ``lanepilot arm``) still see every topic.
- ``router``: the launcher starts one Zenoh router per board first; it listens on loopback. Every
  stage is a client that connects to it. Stages never listen, so nothing but the router is reachable.
  Two boards always use it: only the routers link, and they hold TLS and access control.

The default was chosen by the perf suite (``lanepilot perf``, perf/README.md), which runs both side
by side. The router relays every message, and its relay alone is about a seventh of the pipeline's
CPU at 30 fps (0.9 of 6.6 ms a frame); the peer mesh moves part of that into the stages, which then
send to each subscriber themselves. Over two suite runs and an interleaved A/B, on two cores and on
one, the peer mesh gave 7-53 % more frames/s unpaced, CPU per frame from 12 % less to 4 % more
(less in five of six comparisons), 7-24 MB less PSS and a first command 0.3-0.7 s sooner; median
latencies were the same within the machine's noise. Nothing but loopback is reachable in either.

Multicast scouting is off in both: stages find each other only through the configured endpoints.
Shared memory is on, with Zenoh's transport optimisation so large payloads (frames, edges) travel
through /dev/shm without the publisher having to allocate SHM buffers itself.
"""

from __future__ import annotations

import json
import socket
from typing import Any

import zenoh

from lanepilot.base.schema.bus import BusConfig
from lanepilot.bus.topics import CONTROL, EDGES, FRAMES, KEY_ROOT, TOPICS, Delivery, alive_key, stats_key
from lanepilot.bus.wiring import stages_for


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
    """The board's hub: a router (router topology) or the seed peer (peer topology).

    Two boards: board B's hub listens on ``link_endpoint`` besides loopback; board A's hub connects to
    it and keeps retrying (at most ``retry_max_ms`` apart), so a cut link mends by itself. With TLS the
    link is mutually authenticated and the access-control rules below decide who may publish what.
    """
    mode = "router" if bus.topology == "router" else "peer"
    conf = _base(bus, mode)
    listen = [bus.router_endpoint, *bus.extra_listen]
    connect = list(bus.extra_connect)
    if bus.link_endpoint and bus.board == "B":
        listen.append(bus.link_endpoint)
    if bus.link_endpoint and bus.board == "A":
        connect.append(bus.link_endpoint)
    conf["listen"] = {"endpoints": listen, "retry": _retry(bus), "timeout_ms": -1}
    conf["connect"] = {"endpoints": connect, "retry": _retry(bus), "timeout_ms": -1}
    if bus.tls:
        conf["transport"]["link"]["tls"] = tls_dict(bus, listen=True)
        if bus.access_control:
            conf["access_control"] = access_control_dict()
    if overwrites := remote_link_qos(bus):
        conf["qos"] = {"network": overwrites}
    return conf


def command_keys() -> list[str]:
    """Key expressions of every COMMAND topic (steering, control), from the topic table."""
    return [t.key("*") for t in TOPICS.values() if t.delivery is Delivery.COMMAND]


def remote_link_qos(bus: BusConfig) -> list[dict[str, Any]]:
    """``qos.network`` overwrites of a two-board hub: commands it sends over a remote link are downgraded
    from block to drop.

    Commands are published with congestion control ``block`` so that no local subscriber ever misses one.
    But the hub forwards a message to every subscriber from the one task that reads the publisher's link:
    if it blocked on a full link towards the other board or a laptop, it would stop relaying the same
    stage's commands to the local serial stage too, and the car would go blind for as long as the remote
    link stays stuck (Zenoh closes a link blocked for 5 s). So on the egress of remote links, steering and
    control are ``drop``: a command that finds the link's queue full waits at most Zenoh's
    ``wait_before_drop`` (1 ms) and is dropped, the next one 33 ms later replaces it, and local delivery
    keeps its ``block``. Remote links are told apart from loopback by protocol: ``link_endpoint``'s
    (``tls``, ``quic``), which local stages never use. A ``tcp/`` link (a trusted LAN without TLS) uses the
    same protocol as the stages, so there every interface but loopback that exists when the hub starts is
    named instead; an interface that appears later is not covered.
    """
    if not bus.link_endpoint:
        return []
    item: dict[str, Any] = {"id": "commands-drop-on-remote-links", "messages": ["put"], "key_exprs": command_keys(),
                            "overwrite": {"congestion_control": "drop"}, "flows": ["egress"]}
    protocol = bus.link_endpoint.split("/", 1)[0]
    if protocol == "tcp":
        interfaces = sorted(name for _, name in socket.if_nameindex() if name != "lo")
        if not interfaces:
            return []
        item["interfaces"] = interfaces
    else:
        item["link_protocols"] = [protocol]
    return [item]


def tls_dict(bus: BusConfig, listen: bool) -> dict[str, Any]:
    tls: dict[str, Any] = {
        "root_ca_certificate": bus.tls_ca,
        "enable_mtls": True,
        "connect_private_key": bus.tls_key,
        "connect_certificate": bus.tls_cert,
        "verify_name_on_connect": True,
    }
    if listen:
        tls["listen_private_key"] = bus.tls_key
        tls["listen_certificate"] = bus.tls_cert
    return tls


_ALL = ["put", "delete", "declare_subscriber", "query", "declare_queryable", "reply", "liveliness_token",
        "declare_liveliness_subscriber", "liveliness_query"]
_READ = ["declare_subscriber", "query", "declare_liveliness_subscriber", "liveliness_query"]
"""What a watching remote sends: it subscribes and asks, nothing it sends can change anything."""

PARAMS_ROOT = f"{KEY_ROOT}/*/params"
"""``lanepilot/<vehicle>/params/<stage>`` (see ``lanepilot.stages.paramserver``): a stage's live parameters."""


def board_a_publishes() -> list[str]:
    """The keys board A's stages put that board B reads: edges for hough; frames for the web view's renderer
    and the recorder when they run on board B (Zenoh sends frames over the link only while one of them
    subscribes); and the stats reports of board A's own stages, for the status line and ``lanepilot top``."""
    keys = [FRAMES.key("*"), EDGES.key("*")]
    keys += [stats_key("*", p.name) for p in stages_for("A")]
    return keys


def access_control_dict() -> dict[str, Any]:
    """Who may do what on a board's hub, by the certificate common names of ``lanepilot certs``.

    Default deny. Rules are ingress rules (what a remote may send us); everything we send out is allowed.

    - ``local`` (anything on loopback: the board's own stages and tools) and ``board-b`` may do anything.
    - ``board-a`` may read everything (subscribe, query, liveliness); put only frames, edges and the stats
      of its own stages (capture, preprocess); hold the liveliness tokens of those stages and of its own hub
      (``hub-A``, so board B sees board A's hub restart; never ``hub`` or ``hub-B``); and serve their
      parameters: declare the queryable ``params/<stage>``, reply to it, and put ``params/<stage>/result``,
      the answer to a change, so ``lanepilot param`` on board B reads and sets board A's values. It may
      never put on any stage's ``params/<stage>/set``, nor on lanes, steering, control, decisions or
      telemetry, nor serve or hold tokens of board B's stages.
    - ``viewer`` may only read: subscribe, query, liveliness subscriber and query. No put, no token, no
      queryable.
    - ``tuner`` (a laptop that tunes) may read like the viewer and put on ``params/**``: it changes any
      stage's parameters, board A's and the firmware's PID gains included, and never steers or controls.
    - ``operator`` (a laptop that arms and stops the car) may read like the viewer and put on the control
      topic only (arm, disarm, emergency stop): never steering, never parameters.
    """
    root = f"{KEY_ROOT}/**"
    own = [p.name for p in stages_for("A")]
    return {
        "enabled": True,
        "default_permission": "deny",
        "rules": [
            {"id": "everything", "permission": "allow", "flows": ["ingress", "egress"], "messages": _ALL,
             "key_exprs": [root]},
            {"id": "send-to-remotes", "permission": "allow", "flows": ["egress"], "messages": _ALL,
             "key_exprs": [root]},
            {"id": "read", "permission": "allow", "flows": ["ingress"], "messages": _READ, "key_exprs": [root]},
            {"id": "board-a-publish", "permission": "allow", "flows": ["ingress"], "messages": ["put"],
             "key_exprs": board_a_publishes()},
            {"id": "board-a-alive", "permission": "allow", "flows": ["ingress"], "messages": ["liveliness_token"],
             "key_exprs": [alive_key("*", stage) for stage in own] + [alive_key("*", "hub-A")]},
            {"id": "board-a-serve-params", "permission": "allow", "flows": ["ingress"],
             "messages": ["declare_queryable", "reply"], "key_exprs": [f"{PARAMS_ROOT}/{stage}" for stage in own]},
            {"id": "board-a-param-results", "permission": "allow", "flows": ["ingress"], "messages": ["put"],
             "key_exprs": [f"{PARAMS_ROOT}/{stage}/result" for stage in own]},
            {"id": "tune", "permission": "allow", "flows": ["ingress"], "messages": ["put"],
             "key_exprs": [f"{PARAMS_ROOT}/**"]},
            {"id": "operate", "permission": "allow", "flows": ["ingress"], "messages": ["put"],
             "key_exprs": [CONTROL.key("*")]},
        ],
        "subjects": [
            {"id": "local", "interfaces": ["lo"]},
            {"id": "board-b", "cert_common_names": ["lanepilot-board-b"]},
            {"id": "board-a", "cert_common_names": ["lanepilot-board-a"]},
            {"id": "viewer", "cert_common_names": ["lanepilot-viewer"]},
            {"id": "tuner", "cert_common_names": ["lanepilot-tuner"]},
            {"id": "operator", "cert_common_names": ["lanepilot-operator"]},
        ],
        "policies": [
            {"rules": ["everything"], "subjects": ["local", "board-b"]},
            {"rules": ["send-to-remotes", "read", "board-a-publish", "board-a-alive", "board-a-serve-params",
                       "board-a-param-results"], "subjects": ["board-a"]},
            {"rules": ["send-to-remotes", "read"], "subjects": ["viewer"]},
            {"rules": ["send-to-remotes", "read", "tune"], "subjects": ["tuner"]},
            {"rules": ["send-to-remotes", "read", "operate"], "subjects": ["operator"]},
        ],
    }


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


def remote_config_dict(endpoint: str, tls_ca: str = "", tls_cert: str = "", tls_key: str = "",
                       timeout_ms: int = -1) -> dict[str, Any]:
    """A tool on another machine (viewer, operator laptop) joining a board's hub as a client.

    With ``timeout_ms`` >= 0, opening fails after that long instead of waiting for the hub forever.
    """
    conf = _base(BusConfig(shared_memory=False), "client")
    conf["connect"] = {"endpoints": [endpoint], "timeout_ms": timeout_ms, "exit_on_failure": timeout_ms >= 0,
                       "retry": {"period_init_ms": 100, "period_max_ms": 500, "period_increase_factor": 2.0}}
    conf["listen"] = {"endpoints": []}
    if tls_ca:
        tls: dict[str, Any] = {"root_ca_certificate": tls_ca, "verify_name_on_connect": True}
        if tls_cert:
            tls.update({"enable_mtls": True, "connect_private_key": tls_key, "connect_certificate": tls_cert})
        conf["transport"]["link"]["tls"] = tls
    return conf
