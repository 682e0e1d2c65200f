"""Two boards in network namespaces: the paper's split over Zenoh with mutual TLS and access control.

Board A (camera) runs capture and preprocess; board B (Arduino) runs hough, tracking and serial to a
pty the test reads. Each board has its own network namespace and /dev/shm; they meet on a bridge.
"""

from __future__ import annotations

import itertools
import os
import signal
import time
from pathlib import Path

import pytest

from lanepilot.base.protocol import position_to_value
from lanepilot.perf.netns import Host, Lab, can_run
from tests.pipeline import Run, TestPty
from tests.twoboard.boards import LINK_PORT, Background, Probe, board, rogue

pytestmark = [pytest.mark.slow, pytest.mark.skipif(can_run() is not None, reason=str(can_run()))]

WIDTH = 320


def _wait_for_frame(run: Run, frame: int, timeout: float = 15.0) -> None:
    """Until board B's trace holds ``frame`` (the last one board A sent), or the deadline."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline and not any(r["frame"] >= frame for r in run.trace_records()):
        time.sleep(0.1)


def _summary(run: Run) -> str:
    lines = [line for line in run.stderr().splitlines() if "run summary" in line]
    return lines[-1] if lines else ""


def test_pipeline_across_two_boards_follows_the_lane(tmp_path: Path, lab: Lab, certs: Path, pty: TestPty) -> None:
    b = board(tmp_path, lab, certs, "B", "duo", serial=pty)
    a = None
    try:
        b.wait_up()
        a = board(tmp_path, lab, certs, "A", "duo", "--frames", "300")
        assert a.wait(120) == 0, a.stderr()
        _wait_for_frame(b, 300)
    finally:
        b.stop()
        b.close()
        if a is not None:
            a.close()
    records = [r for r in b.trace_records() if r.get("position") is not None]
    assert len(records) >= 250, f"{len(records)} frames crossed the link\n{a.stderr()[-2000:]}"
    for record in records:
        assert all(record["stage_ms"][s] is not None for s in ("capture", "preprocess", "hough", "tracking"))
    errors = sorted(abs(r["value"] - position_to_value(r["truth_center"] * WIDTH, WIDTH)) for r in records)
    assert errors[int(0.95 * len(errors))] <= 2
    summary = _summary(a)
    assert "edges" in summary, a.stderr()[-2000:]
    edge_bytes = float(summary.split("edges ")[1].split(" B/msg")[0])
    assert edge_bytes <= 12 * 1024, summary


@pytest.mark.parametrize("rate", ["100mbit", "20mbit"])
def test_shaped_link_holds_30_fps_without_drops(tmp_path: Path, lab: Lab, certs: Path, pty: TestPty,
                                                 rate: str) -> None:
    fps, frames = 30, 240
    lab.hosts["a"].shape(rate)
    b = board(tmp_path, lab, certs, "B", "tbf", serial=pty)
    a = sent = crossed = None
    try:
        b.wait_up()
        crossed = Probe(tmp_path, lab, certs, b, ["preprocess/edges"])
        a = board(tmp_path, lab, certs, "A", "tbf", "--frames", str(frames), "--fps", str(fps))
        a.wait_up()
        sent = Probe(tmp_path, lab, certs, a, ["preprocess/edges"], host="a")
        assert a.wait(120) == 0, a.stderr()
        crossed.wait_for(lambda p: frames in p.frames(), 15)
        _wait_for_frame(b, frames)
    finally:
        for probe in (sent, crossed):
            if probe is not None:
                probe.close()
        b.stop()
        b.close()
        if a is not None:
            a.close()
    # The link: every edge map board A's hub relayed (seen by a subscriber on board A) reached board B's hub
    # (seen by one on board B).
    assert len(sent.frames()) >= frames // 2, f"board A published {len(sent.frames())} edge maps"
    lost = sent.frames() - crossed.frames()
    assert len(lost) <= 2, f"edge maps lost on a {rate} link: {sorted(lost)[:20]}"
    # End to end, board B's stages may drop a frame when a loaded machine delays them (frames are "latest");
    # nine in ten reach the serial port.
    seen = {r["frame"] for r in b.trace_records()}
    assert len(seen) >= 0.9 * frames, f"{frames - len(seen)} of {frames} frames never reached board B's serial port"
    # The rate only has to be the configured one: never above it (the source is paced), and not far below it
    # on a loaded two-core machine running both boards.
    stamps = [r["capture_ns"] for r in b.trace_records()]
    measured = (len(stamps) - 1) / ((max(stamps) - min(stamps)) / 1e9)
    assert 0.5 * fps <= measured <= 1.05 * fps, f"{measured:.1f} fps for --fps {fps}"


def test_link_cut_stops_the_car_and_mends_itself(tmp_path: Path, lab: Lab, certs: Path, pty: TestPty) -> None:
    b = board(tmp_path, lab, certs, "B", "cut", serial=pty)
    a = None
    try:
        b.wait_up()
        a = board(tmp_path, lab, certs, "A", "cut")
        assert pty.wait_for(lambda v: any(x != 0 for _, x in v), 60), b.stderr()[-2000:] + a.stderr()[-2000:]
        lab.hosts["a"].link(up=False)
        cut = time.monotonic()
        assert pty.wait_for(lambda v: any(t > cut and x == 0 for t, x in v), 5)
        stop_at = next(t for t, x in pty.snapshot() if t > cut and x == 0)
        assert stop_at - cut <= 0.25, f"stop came {stop_at - cut:.3f} s after the cut"
        time.sleep(2.5)
        lab.hosts["a"].link(up=True)
        mended = time.monotonic()
        assert pty.wait_for(lambda v: any(t > mended and x != 0 for t, x in v), 10)
        resumed = next(t for t, x in pty.snapshot() if t > mended and x != 0)
        assert resumed - mended <= 2.0, f"commands resumed {resumed - mended:.2f} s after the link came back"
        assert "restarting" not in a.stderr() and "restarting" not in b.stderr()
    finally:
        b.stop()
        b.close()
        if a is not None:
            a.stop()
            a.close()


def test_killed_board_a_stage_restarts_and_board_b_resumes(tmp_path: Path, lab: Lab, certs: Path,
                                                            pty: TestPty) -> None:
    b = board(tmp_path, lab, certs, "B", "kill", serial=pty)
    a = None
    try:
        b.wait_up()
        a = board(tmp_path, lab, certs, "A", "kill")
        a.wait_up()
        assert pty.wait_for(lambda v: any(x != 0 for _, x in v), 60)
        os.kill(a.children()["preprocess"], signal.SIGKILL)
        killed = time.monotonic()
        assert pty.wait_for(lambda v: any(t > killed and x == 0 for t, x in v), 10), "stale input must stop"
        assert pty.wait_for(lambda v: any(t > killed + 0.5 and x != 0 for t, x in v), 30), a.stderr()[-2000:]
        assert "preprocess exited with code -9" in a.stderr()
    finally:
        b.stop()
        b.close()
        if a is not None:
            a.stop()
            a.close()


@pytest.mark.parametrize(("role", "gets_through"), [(None, False), ("board-a", False), ("viewer", False),
                                                  ("tuner", False), ("board-b", True)])
def test_rogue_host_cannot_steer_the_car(tmp_path: Path, lab: Lab, certs: Path, pty: TestPty,
                                         role: str | None, gets_through: bool) -> None:
    b = board(tmp_path, lab, certs, "B", "rogue", serial=pty)
    try:
        b.wait_up()
        report, stderr = rogue(lab, certs, role, "rogue", "--seconds", "3", "--value", "77")
        if gets_through:
            assert pty.wait_for(lambda v: any(x == 77 for _, x in v), 10), (report, stderr[-2000:])
        else:
            # The serial stage writes a command (a stop: 0) at least every keepalive period; the rogue's
            # 77 would be among the bytes written since. Wait for some written after the rogue is done.
            done = time.monotonic()
            assert pty.wait_for(lambda v: any(t > done + 0.5 for t, _ in v), 10), "the serial stage went quiet"
    finally:
        b.stop()
        b.close()
    values = {v for _, v in pty.snapshot()}
    if gets_through:
        assert report["connected"] and 77 in values, (report, stderr[-2000:])
    else:
        assert 77 not in values, report
        assert values <= {0}, values
        if role is None:
            assert not report["connected"], "a host without a certificate must not get a session"
        else:
            assert report["connected"], f"{role}'s certificate is valid; the access control must be what stops it"


def _send_queue(host: Host, peer: str) -> int:
    """Bytes this host has sent to ``peer`` that ``peer`` has not taken yet (TCP Send-Q)."""
    lines = host.run("ss", "-tnH", "dst", peer).stdout.splitlines()
    return sum(int(line.split()[2]) for line in lines if line.strip())


def test_a_stalled_remote_viewer_does_not_stall_the_car(tmp_path: Path, lab: Lab, certs: Path, pty: TestPty) -> None:
    """A laptop that stops reading (a stalled Wi-Fi link) while it subscribes to frames and steering fills
    board B's link to it. Steering is published with congestion control "block"; unless board B's hub
    downgrades it to "drop" on remote links, the hub would wait on the full link (up to Zenoh's 5 s before
    closing it) and stop relaying steering to the local serial stage meanwhile: the car would stop."""
    viewer_host = lab.hosts["c"]
    viewer_host.run("sysctl", "-w", "net.ipv4.tcp_rmem=4096 8192 16384")  # its buffers fill in a blink
    b = board(tmp_path, lab, certs, "B", "stall", serial=pty)
    a = viewer = None
    out = tmp_path / "viewer.jsonl"
    try:
        b.wait_up()
        a = board(tmp_path, lab, certs, "A", "stall")
        assert pty.wait_for(lambda v: any(x != 0 for _, x in v), 60), b.stderr()[-2000:] + a.stderr()[-2000:]
        viewer = Background(lab, certs, "viewer", "stall", "--mode", "subscribe", "--out", str(out),
                            "--topic", "camera/frame", "--topic", "tracking/steering")
        deadline = time.monotonic() + 20
        while time.monotonic() < deadline and "/tracking/steering" not in (out.read_text() if out.exists() else ""):
            time.sleep(0.1)
        assert "/tracking/steering" in out.read_text(), "the viewer must be receiving steering before it stalls"
        os.kill(viewer.proc.pid, signal.SIGSTOP)
        stalled = time.monotonic()
        longest = 0.0
        while time.monotonic() < stalled + 8 and longest <= 2.0:
            moving = [stalled] + [t for t, x in pty.snapshot() if t > stalled and x != 0] + [time.monotonic()]
            longest = max(later - earlier for earlier, later in itertools.pairwise(moving))
            time.sleep(0.1)
        queued = _send_queue(lab.hosts["b"], viewer_host.address)
        os.kill(viewer.proc.pid, signal.SIGCONT)
    finally:
        if viewer is not None:
            viewer.close()
        b.stop()
        b.close()
        if a is not None:
            a.stop()
            a.close()
    assert queued > 16384, f"board B's link to the stalled viewer must be full (Send-Q {queued} B)"
    assert longest <= 2.0, f"the car went {longest:.1f} s without steering while a remote viewer stalled"


def test_board_b_listens_only_where_configured(tmp_path: Path, lab: Lab, certs: Path, pty: TestPty) -> None:
    b = board(tmp_path, lab, certs, "B", "listen", serial=pty)
    try:
        b.wait_up()
        sockets = lab.hosts["b"].run("ss", "-ltnH").stdout.split("\n")
    finally:
        b.stop()
        b.close()
    local = {line.split()[3] for line in sockets if line.strip()}
    link = f"{lab.hosts['b'].address}:{LINK_PORT}"
    assert link in local
    assert all(addr.startswith("127.0.0.1:") or addr == link for addr in local), local


def test_single_board_listens_on_loopback_only(tmp_path: Path, lab: Lab, pty: TestPty) -> None:
    run = Run(tmp_path, serial=pty, wrap=lab.hosts["a"].command, label="single")
    try:
        run.wait_up()
        sockets = lab.hosts["a"].run("ss", "-ltnH").stdout.split("\n")
    finally:
        run.stop()
        run.close()
    local = {line.split()[3] for line in sockets if line.strip()}
    assert local and all(addr.startswith("127.0.0.1:") for addr in local), local
