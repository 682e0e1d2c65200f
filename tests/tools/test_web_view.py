"""The live web view in a real browser during a real run: overlay pixels, counter, slow clients, rendering gate."""

from __future__ import annotations

import json
import struct
import time
import urllib.request
from pathlib import Path

import cv2
import numpy as np
import pytest

from lanepilot.base.config import PreprocessParams
from lanepilot.base.messages import Lanes, Steering
from lanepilot.base.schema.lanes import LANE_MODELS
from lanepilot.tools.view.overlay import RED, draw
from tests.pipeline import Run, TestPty, free_port
from tests.tools.browser import Browser, WebSocketClient

REPO = Path(__file__).resolve().parents[2]
SCREENSHOT = REPO / "docs" / "web-view.png"
SCALE = 2


def _wait(predicate, timeout: float, what: str):  # type: ignore[no-untyped-def]
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        value = predicate()
        if value:
            return value
        time.sleep(0.1)
    raise AssertionError(f"timed out waiting for {what}")


def _state(port: int) -> dict | None:  # type: ignore[type-arg]
    try:
        return json.loads(urllib.request.urlopen(f"http://127.0.0.1:{port}/state", timeout=5).read())
    except OSError:
        return None


def _newest(port: int) -> int:
    """The newest frame tracking has decided on, as the view server knows it."""
    return max(r["frame"] for r in _wait(lambda: (_state(port) or {}).get("history"), 30, "history"))


WINDOW = 45
"""Frames (3 s at the runs' 15 fps) compared with and without a stalled client: counted in frames, not
seconds, so a loaded machine makes the test slower, not different."""


def _red_mask(image: np.ndarray) -> np.ndarray:
    b, g, r = (image[..., i].astype(int) for i in range(3))
    return (r > 160) & (g < 90) & (b < 90)


def _green_mask(image: np.ndarray) -> np.ndarray:
    b, g, r = (image[..., i].astype(int) for i in range(3))
    return (g > 140) & (r < 90) & (b < 90)


def test_overlay_draws_the_averaged_lanes_in_red_where_they_are() -> None:
    image = np.full((240, 320, 3), 90, np.uint8)
    lanes = Lanes(width=320, height=240, roi_top=120, left_slope=-1.0, left_intercept=250.0, right_slope=1.0,
                  right_intercept=-70.0)
    out = draw(image, lanes, Steering(width=320, height=240, roi_top=120, position=160.0, stop=False),
               PreprocessParams())
    red = _red_mask(out)
    for y in (130, 180, 230):
        xs = np.flatnonzero(red[y])
        assert abs(xs[xs < 160].mean() - (250 - y)) <= 1.5 and abs(xs[xs > 160].mean() - (y + 70)) <= 1.5
    assert tuple(out[5, 5]) == (90, 90, 90) and RED == (0, 0, 255)


def test_overlay_draws_a_centre_line_model_s_line_in_both_colours() -> None:
    """A centre-line car has no left or right lane: the one line it follows is drawn, hough's red and
    tracking's green."""
    image = np.full((240, 320, 3), 90, np.uint8)
    lanes = Lanes(width=320, height=240, roi_top=120, model=LANE_MODELS.index("centre"), centre_slope=-2.0,
                  centre_intercept=560.0)
    steering = Steering(width=320, height=240, roi_top=120, position=160.0, stop=False, centre_slope=2.0,
                        centre_intercept=-160.0)
    out = draw(image, lanes, steering, PreprocessParams())
    red, green = _red_mask(out), _green_mask(out)
    for y in (130, 180, 230):
        assert abs(np.flatnonzero(red[y]).mean() - (560 - y) / 2.0) <= 1.5, y
        assert abs(np.flatnonzero(green[y]).mean() - (y + 160) / 2.0) <= 1.0, y



def _lane_x(line: list[float] | None, y: float) -> float | None:
    if not line or line[0] is None:
        return None
    return (y - line[1]) / line[0]


@pytest.mark.slow
def test_web_view_in_chromium_shows_the_traced_lanes_and_a_slow_client_costs_no_frames(
        tmp_path: Path, request: pytest.FixtureRequest) -> None:
    """Also writes the README's screenshot, docs/web-view.png, when it is missing or with --update-refs."""
    port = free_port()
    pty = TestPty(tmp_path / "tty")
    run = Run(tmp_path, "--fps", "15", "--view", "--view-port", str(port), serial=pty)
    browser = slow = None
    try:
        run.wait_up()
        _wait(lambda: _state(port), 30, "the view server")
        assert _state(port)["clients"] == 0  # type: ignore[index]
        browser = Browser(tmp_path / "chromium-profile", 1100, 860)
        browser.call("Page.navigate", url=f"http://127.0.0.1:{port}/")
        _wait(lambda: (browser.evaluate("Number(document.getElementById('count').textContent)") or 0) > 5, 30,
              "frames on the page")
        first = browser.evaluate("[Number(document.getElementById('count').textContent), "
                                 "Number(document.getElementById('frame').textContent)]")
        _wait(lambda: browser.evaluate("Number(document.getElementById('frame').textContent)") > first[1] + 5, 30,
              "the frame counter to advance")

        def shown() -> int:
            return int(browser.evaluate("Number(document.getElementById('count').textContent)"))

        baseline_start = _newest(port)
        _wait(lambda: _newest(port) > baseline_start + WINDOW, 60, f"{WINDOW} frames before the stalled client")
        slow = WebSocketClient("127.0.0.1", port, "/ws", rcvbuf=4096)
        slow_start = _newest(port)
        shown_before = shown()
        # A stalled client that stalled the others would keep the browser's count where it is until the deadline.
        _wait(lambda: _newest(port) > slow_start + WINDOW and shown() > shown_before + 10, 60,
              "a stalled client must not stall the others: the browser's frames to go on")
        slow_end = _newest(port)
        assert _state(port)["clients"] == 2  # type: ignore[index]
        backlog = 0
        while True:
            message = slow.receive()
            n = struct.unpack(">I", message[:4])[0]
            if json.loads(message[4:4 + n])["frame"] >= slow_end - 3:
                break
            backlog += 1
        assert backlog < 20, "only what the kernel's socket buffers held: the server queues nothing"

        browser.evaluate("document.getElementById('pause').click()")
        # Painted frames, not time: two animation frames after the pause the canvas on screen is the last drawn.
        browser.evaluate("new Promise((done) => requestAnimationFrame(() => requestAnimationFrame(done)))",
                         await_promise=True)
        frame_id = browser.evaluate("Number(document.getElementById('frame').textContent)")
        rect = browser.evaluate("(() => { const r = document.getElementById('camera').getBoundingClientRect(); "
                                "return [r.left, r.top, r.width, r.height, window.devicePixelRatio]; })()")
        shot = browser.screenshot()
        assert browser.evaluate("Number(document.getElementById('frame').textContent)") == frame_id
    finally:
        if slow is not None:
            slow.close()
        if browser is not None:
            browser.close()
        run.stop()
        run.close()
        pty.close()

    records = {r["frame"]: r for r in run.trace_records()}
    window, baseline = range(slow_start + 1, slow_end), range(baseline_start + 1, slow_start)
    assert len(window) > 30 and len(baseline) > 30
    missing = [f for f in window if f not in records]
    usual = [f for f in baseline if f not in records]
    # A viewer that pushed back on the bus would cost most of the window; a busy machine costs a burst.
    allowed = len(usual) + max(3, len(window) // 20)
    assert len(missing) <= allowed, f"frames dropped while a client was stalled: {missing}; before: {usual}"

    left, top, width, height, ratio = rect
    assert ratio == 1 and (width, height) == (320 * SCALE, 240 * SCALE)
    canvas = shot[int(top):int(top + height), int(left):int(left + width)]
    frame = cv2.resize(canvas, (320, 240), interpolation=cv2.INTER_AREA)
    record = records[frame_id]
    # The trace holds tracking's lanes, drawn green; hough's averaged lane of the same frame is drawn red
    # over them, so where the two agree the green line is under the red one.
    drawn = _green_mask(canvas) | _red_mask(canvas)
    checked = 0
    for y in range(130, 236, 8):
        xs = np.flatnonzero(drawn[y * SCALE + 1]) / SCALE
        for side in ("left", "right"):
            expected = _lane_x(record.get(side), y)
            if expected is None or not 4 <= expected <= 316:
                continue
            near = xs[np.abs(xs - expected) <= 2]
            assert near.size, f"frame {frame_id} row {y}: no tracked lane drawn at the traced {side} x {expected:.1f}"
            checked += 1
    assert checked >= 12, f"only {checked} lane rows checked"
    assert frame.shape == (240, 320, 3)
    if request.config.getoption("--update-refs") or not SCREENSHOT.exists():
        SCREENSHOT.parent.mkdir(exist_ok=True)
        cv2.imwrite(str(SCREENSHOT), shot)


@pytest.mark.slow
def test_nothing_is_rendered_while_nobody_watches(tmp_path: Path) -> None:
    port = free_port()
    run = Run(tmp_path, "--fps", "15", "--view", "--view-port", str(port))
    try:
        run.wait_up()
        _wait(lambda: _state(port), 30, "the view server")
        first = _newest(port)
        _wait(lambda: _newest(port) >= first + 15, 60, "15 frames decided with nobody watching")
        assert "someone is watching" not in run.stderr(), "rendered before anybody watched"
        client = WebSocketClient("127.0.0.1", port, "/ws")
        deadline = time.monotonic() + 30.0
        while True:  # the first frames after the watcher came may precede their feature map on a busy machine
            message = client.receive()
            n = struct.unpack(">I", message[:4])[0]
            header = json.loads(message[4:4 + n])
            if header["edges"] > 0 or time.monotonic() > deadline:
                break
        camera = cv2.imdecode(np.frombuffer(message[4 + n:4 + n + header["camera"]], np.uint8), cv2.IMREAD_COLOR)
        assert camera.shape == (240, 320, 3) and header["edges"] > 0
        client.close()
        _wait(lambda: _state(port)["clients"] == 0, 30, "the client to leave")  # type: ignore[index]
        _wait(lambda: "nobody is watching" in run.stderr(), 30, "rendering to stop")
    finally:
        run.stop()
        run.close()
    log = run.stderr()
    assert log.count("someone is watching") == 1 and "nobody is watching" in log
    assert log.index("all 5 stages up") < log.index("someone is watching"), "no rendering before a client came"
