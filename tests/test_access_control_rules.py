"""The hub config's access control and QoS overwrites are what their docstrings say (no network needed).

``allowed`` evaluates the ACL dict the way Zenoh does for the rules we write (allow rules, default deny):
a message is allowed when a rule of one of the subject's policies names its flow and message type and
has a key expression that includes the message's key. The tests in tests/twoboard check the same rules
against real routers.
"""

from __future__ import annotations

import copy
import socket
from pathlib import Path
from typing import Any

import pytest
import zenoh

from lanepilot.bus.session import (
    BusConfig,
    access_control_dict,
    command_keys,
    hub_config_dict,
    open_hub_session,
    to_zenoh,
)
from lanepilot.bus.topics import (
    CONTROL,
    DECISIONS,
    EDGES,
    FRAMES,
    LANES,
    STEERING,
    TELEMETRY,
    TOPICS,
    VIEW,
    Delivery,
    alive_key,
    stats_key,
)
from lanepilot.deploy.certs import ROLES, ca_file, common_name, make_certs, role_files
from lanepilot.stages.paramserver import params_key
from tests.pipeline import free_port

V = "car"
STAGES = ("capture", "preprocess", "hough", "tracking", "serial")
READ = ("declare_subscriber", "query", "declare_liveliness_subscriber", "liveliness_query")
WRITE = ("put", "delete", "declare_queryable", "reply", "liveliness_token")
EVERY_KEY = [t.key(V) for t in TOPICS.values() if t is not TOPICS["stats"]]
EVERY_KEY += [stats_key(V, s) for s in STAGES]
EVERY_KEY += [alive_key(V, s) for s in (*STAGES, "hub", "hub-A", "hub-B", "view-renderer")]
EVERY_KEY += [params_key(V, s) + tail for s in STAGES for tail in ("", "/set", "/result")]
EVERY_KEY += [f"lanepilot/{V}/control/state"]


def allowed(acl: dict[str, Any], subject: str, flow: str, message: str, key: str) -> bool:
    rules = {r["id"]: r for r in acl["rules"]}
    names = [name for policy in acl["policies"] if subject in policy["subjects"] for name in policy["rules"]]
    target = zenoh.KeyExpr(key)
    return any(flow in rules[n]["flows"] and message in rules[n]["messages"]
               and any(zenoh.KeyExpr(k).includes(target) for k in rules[n]["key_exprs"]) for n in names)


@pytest.fixture(scope="module")
def acl() -> dict[str, Any]:
    return access_control_dict()


def test_default_deny_allow_rules_only_and_a_subject_per_role(acl: dict[str, Any]) -> None:
    assert acl["enabled"] and acl["default_permission"] == "deny"
    assert all(rule["permission"] == "allow" for rule in acl["rules"]), "allowed() assumes allow rules only"
    subjects = {s["id"]: s for s in acl["subjects"]}
    assert subjects.pop("local") == {"id": "local", "interfaces": ["lo"]}
    assert {s["cert_common_names"][0] for s in subjects.values()} == {common_name(r) for r in ROLES}
    assert all(set(s) == {"id", "cert_common_names"} and len(s["cert_common_names"]) == 1 for s in subjects.values())
    assert {s for p in acl["policies"] for s in p["subjects"]} == {"local", *ROLES}
    referenced = {r for p in acl["policies"] for r in p["rules"]}
    assert referenced == {r["id"] for r in acl["rules"]}, "a rule no policy uses"
    with_stages = [t for t in TOPICS.values() if "*" in t.suffix]
    assert [t.name for t in with_stages] == ["stats"], "EVERY_KEY spells out only the stats keys"


@pytest.mark.parametrize("subject", ["local", "board-b"])
def test_local_stages_and_board_b_may_do_anything(acl: dict[str, Any], subject: str) -> None:
    for key in EVERY_KEY:
        for message in (*READ, *WRITE):
            assert allowed(acl, subject, "ingress", message, key), (message, key)


@pytest.mark.parametrize("subject", ["board-a", "viewer", "tuner", "operator"])
def test_every_remote_reads_everything_and_is_sent_everything(acl: dict[str, Any], subject: str) -> None:
    for key in [*EVERY_KEY, f"lanepilot/{V}/**", f"lanepilot/{V}/alive/*", "lanepilot/*/params/*"]:
        for message in READ:
            assert allowed(acl, subject, "ingress", message, key), (message, key)
        for message in (*READ, *WRITE):
            assert allowed(acl, subject, "egress", message, key), (message, key)


def test_board_a_publishes_only_what_board_b_reads_from_it(acl: dict[str, Any]) -> None:
    puts = {key for key in EVERY_KEY if allowed(acl, "board-a", "ingress", "put", key)}
    assert puts == {FRAMES.key(V), EDGES.key(V), stats_key(V, "capture"), stats_key(V, "preprocess"),
                    params_key(V, "capture") + "/result", params_key(V, "preprocess") + "/result"}
    for topic in (LANES, STEERING, CONTROL, DECISIONS, TELEMETRY, VIEW):
        assert not allowed(acl, "board-a", "ingress", "put", topic.key(V)), topic.name
    for stage in STAGES:
        assert not allowed(acl, "board-a", "ingress", "put", params_key(V, stage) + "/set"), stage
    assert not any(allowed(acl, "board-a", "ingress", "delete", key) for key in EVERY_KEY)


def test_board_a_serves_and_holds_tokens_for_its_own_stages_only(acl: dict[str, Any]) -> None:
    tokens = {key for key in EVERY_KEY if allowed(acl, "board-a", "ingress", "liveliness_token", key)}
    assert tokens == {alive_key(V, "capture"), alive_key(V, "preprocess"), alive_key(V, "hub-A")}
    for message in ("declare_queryable", "reply"):
        served = {key for key in EVERY_KEY if allowed(acl, "board-a", "ingress", message, key)}
        assert served == {params_key(V, "capture"), params_key(V, "preprocess")}, message


def test_viewer_only_reads(acl: dict[str, Any]) -> None:
    for key in [*EVERY_KEY, "lanepilot/**"]:
        for message in WRITE:
            assert not allowed(acl, "viewer", "ingress", message, key), (message, key)


def test_tuner_puts_parameters_and_nothing_else(acl: dict[str, Any]) -> None:
    puts = {key for key in EVERY_KEY if allowed(acl, "tuner", "ingress", "put", key)}
    assert puts == {key for key in EVERY_KEY if key.startswith(f"lanepilot/{V}/params/")}
    assert params_key(V, "serial") + "/set" in puts, "the firmware's PID gains"
    assert not allowed(acl, "tuner", "ingress", "put", STEERING.key(V))
    assert not allowed(acl, "tuner", "ingress", "put", CONTROL.key(V))
    for key in EVERY_KEY:
        for message in ("delete", "declare_queryable", "reply", "liveliness_token"):
            assert not allowed(acl, "tuner", "ingress", message, key), (message, key)


def test_operator_puts_control_and_nothing_else(acl: dict[str, Any]) -> None:
    puts = {key for key in EVERY_KEY if allowed(acl, "operator", "ingress", "put", key)}
    assert puts == {CONTROL.key(V)}, "arm, disarm and the emergency stop, from a laptop with its certificate"
    assert not allowed(acl, "operator", "ingress", "put", STEERING.key(V))
    for key in EVERY_KEY:
        for message in ("delete", "declare_queryable", "reply", "liveliness_token"):
            assert not allowed(acl, "operator", "ingress", message, key), (message, key)


def _two_board(board: str, link: str, **tls: str) -> BusConfig:
    return BusConfig(topology="router", board=board, link_endpoint=link, **tls)


def test_hub_acl_only_with_tls_and_access_control() -> None:
    tls = {"tls_ca": "ca.pem", "tls_cert": "b.pem", "tls_key": "b.key"}
    assert hub_config_dict(_two_board("B", "tls/10.0.0.2:7448", **tls))["access_control"] == access_control_dict()
    assert "access_control" not in hub_config_dict(_two_board("B", "tcp/10.0.0.2:7448"))
    off = BusConfig(topology="router", board="B", link_endpoint="tls/10.0.0.2:7448", access_control=False, **tls)
    assert "access_control" not in hub_config_dict(off)


def test_commands_are_the_command_topics() -> None:
    assert command_keys() == [t.key("*") for t in TOPICS.values() if t.delivery is Delivery.COMMAND]
    assert set(command_keys()) == {STEERING.key("*"), CONTROL.key("*")}


@pytest.mark.parametrize("board", ["A", "B"])
@pytest.mark.parametrize("protocol", ["tls", "quic"])
def test_both_hubs_downgrade_commands_to_drop_on_the_remote_link(board: str, protocol: str) -> None:
    conf = hub_config_dict(_two_board(board, f"{protocol}/10.0.0.2:7448"))
    assert conf["qos"]["network"] == [{
        "id": "commands-drop-on-remote-links", "messages": ["put"], "key_exprs": command_keys(),
        "overwrite": {"congestion_control": "drop"}, "flows": ["egress"], "link_protocols": [protocol]}]
    covered = [zenoh.KeyExpr(k) for k in conf["qos"]["network"][0]["key_exprs"]]
    for topic in TOPICS.values():
        hit = any(k.includes(zenoh.KeyExpr(topic.key(V).replace("*", "x"))) for k in covered)
        assert hit == (topic.delivery is Delivery.COMMAND), topic.name


def test_a_tcp_link_is_told_by_its_interfaces() -> None:
    item = hub_config_dict(_two_board("B", "tcp/10.0.0.2:7448"))["qos"]["network"][0]
    others = sorted(name for _, name in socket.if_nameindex() if name != "lo")
    assert "link_protocols" not in item and item["interfaces"] == others and "lo" not in item["interfaces"]


def test_one_board_has_no_overwrites() -> None:
    assert "qos" not in hub_config_dict(BusConfig())
    assert "qos" not in hub_config_dict(BusConfig(topology="router"))


def test_a_two_board_hub_opens_with_acl_and_overwrites(tmp_path: Path) -> None:
    make_certs(tmp_path, ["127.0.0.1"])
    files = role_files(tmp_path, "board-b")
    bus = BusConfig(topology="router", board="B", router_endpoint=f"tcp/127.0.0.1:{free_port()}",
                    link_endpoint=f"tls/127.0.0.1:{free_port()}", tls_ca=str(ca_file(tmp_path)),
                    tls_cert=str(files.cert), tls_key=str(files.key))
    conf = hub_config_dict(bus)
    assert conf["qos"]["network"] and conf["access_control"]["enabled"]
    with open_hub_session(bus) as session:
        assert str(session.zid())
    # Zenoh does read both sections (a session opening proves nothing if they were ignored).
    broken = copy.deepcopy(conf)
    broken["access_control"]["policies"][0]["subjects"] = ["nobody"]
    with pytest.raises(zenoh.ZError):
        zenoh.open(to_zenoh(broken))
    conf["qos"]["network"][0]["link_protocols"] = ["carrier-pigeon"]
    with pytest.raises(zenoh.ZError, match="carrier-pigeon"):
        zenoh.open(to_zenoh(conf))
