"""The hubs' access control, rule by rule, between emulated boards: what each certificate may send board B.

Every effect is checked where it would land: a subscriber on board B's side (a plain client of B's own
hub, in B's namespace), a parameter's value as its stage's parameter server answers it, the replies a
query on board B gets. Every denied put has a positive control, the same put with a certificate that is
allowed (board B's, or the tuner's for parameters), made after it: it shows the path works, and since it
arrives, the denied one, sent earlier on the same path, had its chance to.
"""

from __future__ import annotations

import json
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import pytest

from lanepilot.perf.netns import Lab, can_run
from tests.pipeline import Run, TestPty
from tests.twoboard.boards import ENV, Background, Probe, board, link, rogue

pytestmark = [pytest.mark.slow, pytest.mark.skipif(can_run() is not None, reason=str(can_run()))]

BOARD_A_PUTS = ["camera/frame", "preprocess/edges", "stats/capture", "stats/preprocess", "params/preprocess/result"]
"""What board A's own stages put and board B reads (param results: the answer to a change of preprocess)."""
PARAM_SETS = ["params/tracking/set", "params/serial/set", "params/hough/set", "params/preprocess/set",
              "params/capture/set"]
NOT_BOARD_A = ["hough/lanes", "tracking/steering", "control/command", "serial/decision", "serial/telemetry",
               "stats/tracking", "params/tracking/result", "view/frame", *PARAM_SETS]
KEYS = BOARD_A_PUTS + NOT_BOARD_A
MAY_PUT = {
    "board-a": set(BOARD_A_PUTS),
    "viewer": set(),
    "tuner": {k for k in KEYS if k.startswith("params/")},
    "board-b": set(KEYS),
}
TOKENS = ["alive/capture", "alive/preprocess", "alive/view-renderer"]
"""Free keys on a board B running alone: board A's stages' and the web view renderer's."""
MAY_HOLD = {"board-a": {"alive/capture", "alive/preprocess"}, "viewer": set(), "tuner": set(), "board-b": set(TOKENS)}
ORDER = ["board-a", "viewer", "tuner", "board-b"]
"""Board B's certificate, allowed everything, goes last: the positive control of every put before it."""


def _marker(role: str) -> str:
    return f"rogue:{role}"


def test_each_certificate_puts_only_what_its_role_may(tmp_path: Path, lab: Lab, certs: Path, pty: TestPty) -> None:
    b = board(tmp_path, lab, certs, "B", "acl", serial=pty)
    probe = None
    try:
        b.wait_up()
        probe = Probe(tmp_path, lab, certs, b, KEYS, TOKENS)
        starts: dict[str, float] = {}
        reports: dict[str, Any] = {}
        for role in ORDER:
            starts[role] = time.monotonic()
            args = ["--data", _marker(role), "--seconds", "1.5", "--rate", "10"]
            args += [a for key in KEYS for a in ("--topic", key)] + [a for key in TOKENS for a in ("--token", key)]
            reports[role], stderr = rogue(lab, certs, role, "acl", *args)
            assert reports[role].get("connected"), (role, reports[role], stderr[-2000:])
        control = probe.wait_for(lambda p: p.samples(_marker("board-b")) == set(KEYS)
                                 and p.tokens(since=starts["board-b"]) == set(TOKENS), 15)
        assert control, (f"board B's own certificate must get everything through: "
                         f"{sorted(probe.samples(_marker('board-b')))}, tokens {probe.tokens(since=starts['board-b'])}")
    finally:
        if probe is not None:
            probe.close()
        b.stop()
        b.close()
    for role in ORDER:
        assert probe.samples(_marker(role)) == MAY_PUT[role], (role, reports[role])
    windows = list(zip(ORDER, [starts[r] for r in ORDER], [starts[r] for r in ORDER[1:]] + [float("inf")],
                       strict=True))
    for role, since, until in windows:
        assert probe.tokens(since, until) == MAY_HOLD[role], role


def _query(lab: Lab, b: Run, *topics: str) -> list[dict[str, Any]]:
    """A query on board B's side: every reply's key and payload."""
    args = ["--mode", "query", "--seconds", "3", *[a for t in topics for a in ("--topic", t)]]
    report, stderr = rogue(lab, Path(), None, b.vehicle, *args, host="b", local=b)
    assert report.get("connected"), stderr[-2000:]
    return report["replies"]


def _values(lab: Lab, b: Run) -> dict[str, dict[str, Any]]:
    """section -> its values, as the parameter servers on board B answer them."""
    return {body["section"]: body["values"] for body in (json.loads(r["payload"])
                                                        for r in _query(lab, b, "params/tracking", "params/serial"))}


def test_only_the_tuner_changes_board_b_and_firmware_parameters(tmp_path: Path, lab: Lab, certs: Path,
                                                                pty: TestPty) -> None:
    b = board(tmp_path, lab, certs, "B", "tune", serial=pty)
    try:
        b.wait_up()
        before = _values(lab, b)
        assert before["tracking"]["paa_window"] == 8 and before["pid"]["kp"] is None, before
        for role in ("board-a", "viewer", "tuner"):
            change = ["--topic", "params/tracking/set", "--data", json.dumps({"id": role, "values": {"paa_window": 5}}),
                      "--topic", "params/serial/set", "--data", json.dumps({"id": role, "values": {"kp": 0.7}}),
                      "--seconds", "1.0", "--rate", "5"]
            report, stderr = rogue(lab, certs, role, "tune", *change)
            assert report.get("connected") and all(report["matched"].values()), (role, report, stderr[-2000:])
            if role == "tuner":
                break
            now = _values(lab, b)
            assert (now["tracking"]["paa_window"], now["pid"]["kp"]) == (8, None), f"{role} changed parameters"
        deadline = time.monotonic() + 10
        while time.monotonic() < deadline:
            now = _values(lab, b)
            if (now["tracking"]["paa_window"], now["pid"]["kp"]) == (5, 0.7):
                break
            time.sleep(0.2)
        assert (now["tracking"]["paa_window"], now["pid"]["kp"]) == (5, 0.7), f"the tuner's change: {now}"
    finally:
        b.stop()
        b.close()


def test_board_a_serves_only_its_own_stages_parameters(tmp_path: Path, lab: Lab, certs: Path, pty: TestPty) -> None:
    b = board(tmp_path, lab, certs, "B", "serve", serial=pty)
    servers: list[Background] = []
    try:
        b.wait_up()
        for role in ORDER:
            servers.append(Background(lab, certs, role, "serve", "--mode", "queryable", "--data", _marker(role),
                                      "--topic", "params/capture", "--topic", "params/hough"))
        expected = {("params/capture", _marker("board-a")), ("params/capture", _marker("board-b")),
                    ("params/hough", _marker("board-b"))}
        deadline = time.monotonic() + 15
        while time.monotonic() < deadline:
            answered = {(r["key"].split("/", 2)[2], r["payload"]) for r in _query(lab, b, "params/*")
                        if r["payload"].startswith("rogue:")}
            if expected <= answered:
                break
            time.sleep(0.2)
    finally:
        for server in servers:
            server.close()
        b.stop()
        b.close()
    assert answered == expected, "board A answers for capture only; viewer and tuner answer for nothing"


def _param_cli(lab: Lab, b: Run, *args: str) -> subprocess.CompletedProcess[str]:
    """``lanepilot param`` run on board B, as a plain client of its hub."""
    argv = [sys.executable, "-m", "lanepilot.cli", "param", *args, "--router", f"tcp/127.0.0.1:{b.port}",
            "--vehicle", b.vehicle]
    return subprocess.run(lab.hosts["b"].command(argv), capture_output=True, text=True, timeout=60, env=ENV)


def test_param_tool_on_board_b_reads_and_sets_board_a_parameters(tmp_path: Path, lab: Lab, certs: Path,
                                                                  pty: TestPty) -> None:
    b = board(tmp_path, lab, certs, "B", "remote", serial=pty)
    a = None
    try:
        b.wait_up()
        a = board(tmp_path, lab, certs, "A", "remote")
        a.wait_up()
        deadline = time.monotonic() + 20
        while time.monotonic() < deadline:
            listed = _param_cli(lab, b, "list")
            if listed.returncode == 0:
                break
            time.sleep(0.5)
        assert listed.returncode == 0, listed.stderr[-2000:]
        assert "preprocess.canny_low = 50" in listed.stdout and "served by preprocess" in listed.stdout, listed.stdout
        assert "served by tracking" in listed.stdout
        changed = _param_cli(lab, b, "set", "preprocess.canny_low=40")
        assert changed.returncode == 0, changed.stderr[-2000:]
        assert "preprocess.canny_low = 40  (was 50)" in changed.stdout, changed.stdout
        got = _param_cli(lab, b, "get", "preprocess.canny_low")
        assert got.stdout.strip() == "preprocess.canny_low = 40", (got.stdout, got.stderr[-2000:])
    finally:
        b.stop()
        b.close()
        if a is not None:
            a.stop()
            a.close()
    assert "canny_low 50 -> 40" in a.stderr(), a.stderr()[-2000:]


def test_viewer_reads_everything(tmp_path: Path, lab: Lab, certs: Path, pty: TestPty) -> None:
    b = board(tmp_path, lab, certs, "B", "watch", serial=pty)
    out = tmp_path / "viewer.jsonl"
    watcher = None
    try:
        b.wait_up()
        watcher = Background(lab, certs, "viewer", "watch", "--mode", "subscribe", "--out", str(out),
                             "--topic", "stats/*", "--token", "alive/*")
        report, stderr = rogue(lab, certs, "viewer", "watch", "--mode", "query", "--topic", "params/*")
        wanted = {("sample", "stats/tracking"), ("sample", "stats/serial"), ("token", "alive/tracking")}
        deadline = time.monotonic() + 15
        while time.monotonic() < deadline:
            lines = out.read_text().splitlines() if out.exists() else []
            seen = {(r["kind"], r["key"].split("/", 2)[2]) for r in map(json.loads, lines)}
            if wanted <= seen:
                break
            time.sleep(0.2)
    finally:
        if watcher is not None:
            watcher.close()
        b.stop()
        b.close()
    assert wanted <= seen, seen
    sections = {json.loads(r["payload"])["section"] for r in report["replies"]}
    assert {"hough", "tracking", "pid"} <= sections, (report, stderr[-2000:])


def _laptop_control(lab: Lab, certs: Path, vehicle: str, command: str, role: str) -> subprocess.CompletedProcess[str]:
    """``lanepilot COMMAND`` from the third host (a laptop) over board B's TLS link with ``role``'s certificate."""
    argv = [sys.executable, "-m", "lanepilot.cli", command, "--vehicle", vehicle, "--connect", link(lab),
            "--certs", str(certs), "--role", role]
    return subprocess.run(lab.hosts["c"].command(argv), capture_output=True, text=True, timeout=120, env=ENV)


def test_only_the_operator_certificate_stops_and_arms_the_car_from_a_laptop(tmp_path: Path, lab: Lab, certs: Path,
                                                                           pty: TestPty) -> None:
    b = board(tmp_path, lab, certs, "B", "operate", serial=pty)
    a = board(tmp_path, lab, certs, "A", "operate")
    try:
        b.wait_up()
        a.wait_up()
        assert pty.wait_for(lambda v: sum(1 for _, x in v if x != 0) >= 10, 30), b.stderr()
        for role in ("viewer", "tuner"):
            sent = time.monotonic()
            result = _laptop_control(lab, certs, "operate", "stop", role)
            assert result.returncode == 0, (role, result.stderr[-2000:])
            assert pty.wait_for(lambda v, s=sent: sum(1 for t, x in v if t > s + 1.0 and x != 0) >= 10, 20), \
                f"board B stopped driving after the {role}'s stop: {b.stderr()[-2000:]}"
            assert not any(x == 0 for t, x in pty.snapshot() if t > sent), f"the {role}'s stop reached the car"
        stopped = time.monotonic()
        result = _laptop_control(lab, certs, "operate", "stop", "operator")
        assert result.returncode == 0, result.stderr[-2000:]
        assert pty.wait_for(lambda v: sum(1 for t, x in v if t > stopped and x == 0) >= 5, 20), "no stop"
        latched = next(t for t, x in pty.snapshot() if t > stopped and x == 0)
        assert pty.wait_for(lambda v: sum(1 for t, _ in v if t > latched) >= 10, 20), "keepalive stopped"
        assert {x for t, x in pty.snapshot() if t > latched} == {0}, "drove while emergency-stopped"
        armed = time.monotonic()
        result = _laptop_control(lab, certs, "operate", "arm", "operator")
        assert result.returncode == 0, result.stderr[-2000:]
        assert pty.wait_for(lambda v: any(t > armed and x != 0 for t, x in v), 20), "the operator's arm did not drive"
    finally:
        for run in (a, b):
            run.stop()
            run.close()
