"""The first command is a short demo: ``lanepilot sim`` with no flags drives one lap and writes a
small WebM video; ``--full`` is the track's own laps. Cheap checks, and one short real run."""

from __future__ import annotations

import json
import logging
import math
import os
import re
import struct
import subprocess
import sys
import threading
import time
from pathlib import Path

import cv2
import numpy as np
import pytest

from lanepilot.cli import build_parser
from lanepilot.launch.simrun import with_laps
from lanepilot.sim import video
from lanepilot.sim.loop import SimShell
from lanepilot.sim.options import SimOptions
from lanepilot.sim.record import FrameRecord
from lanepilot.sim.trackfile import load_track, parse_track
from lanepilot.sim.world import World, WorldParams
from lanepilot.tools.simulate import DEFAULT_LAPS, DEFAULT_TRACK, laps_of

TRACKS = Path(__file__).resolve().parent / "tracks"


def _sim_args(*argv: str):  # type: ignore[no-untyped-def]
    return build_parser().parse_args(["sim", *argv])


# ---- laps: the default is one, --full the track's own ------------------------------------------------


def test_no_flags_drive_one_lap_of_the_oval() -> None:
    args = _sim_args()
    assert args.track == DEFAULT_TRACK == "oval" and DEFAULT_LAPS == 1
    assert laps_of(args) == 1
    oval = load_track(args.track)
    assert oval.laps == 5, "the track's own number, which --full drives"
    demo = with_laps(oval, laps_of(args))
    assert demo.laps == 1 and demo.length_m == pytest.approx(oval.lap_length_m)
    assert 40 < demo.length_m < 45


@pytest.mark.parametrize(("argv", "laps"), [
    (["--full"], None),
    (["--laps", "3"], 3),
    (["--laps", "1"], 1),
    (["--all"], None),
    (["--all", "--laps", "1"], 1),
    (["--track", "hairpins"], 1),
])
def test_laps_from_the_command_line(argv: list[str], laps: int | None) -> None:
    assert laps_of(_sim_args(*argv)) == laps


def test_full_drives_the_tracks_own_laps() -> None:
    oval = load_track("oval")
    full = with_laps(oval, laps_of(_sim_args("--full")))
    assert full.laps == oval.laps == 5 and full.length_m == pytest.approx(5 * oval.lap_length_m)


def test_an_open_track_is_driven_start_to_end_whatever_the_laps() -> None:
    hairpins = load_track("hairpins")
    assert not hairpins.closed
    assert with_laps(hairpins, laps_of(_sim_args("--track", "hairpins"))) is hairpins


def test_full_and_laps_do_not_go_together(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit):
        _sim_args("--full", "--laps", "2")
    assert "not allowed with argument" in capsys.readouterr().err


def test_the_options_carry_the_cli_laps() -> None:
    from lanepilot.tools.simulate import _options

    assert _options(_sim_args()).laps == 1
    assert _options(_sim_args("--full")).laps is None


def test_the_library_default_is_still_the_tracks_own_laps() -> None:
    """The benchmark and the tuner build SimOptions themselves: with no --laps they drive every lap (the
    benchmark's 6 fps rows are every track in full; its 30 fps rows are run with --laps 1)."""
    from lanepilot.tools.simbench import main as benchmark_main  # noqa: F401 - it imports

    assert SimOptions().laps is None
    oval = load_track("oval")
    assert with_laps(oval, SimOptions().laps) is oval


def test_help_documents_the_default() -> None:
    parser = build_parser()
    sub = next(a for a in parser._actions if a.__class__.__name__ == "_SubParsersAction")
    text = " ".join(sub.choices["sim"].format_help().split())  # type: ignore[attr-defined]
    assert "one lap of the oval" in text
    assert "--full" in text and "every lap of the track" in text
    assert "video.webm" in text and "VP8" in text


# ---- the progress line ---------------------------------------------------------------------------------


def _shell(track_laps: int) -> SimShell:
    track = with_laps(load_track("oval"), track_laps)
    world = World(track, WorldParams(), None)
    return SimShell(world, None, lambda: None, SimOptions(), protocol="framed",  # type: ignore[arg-type]
                    car_keepalive_ms=100, serial_pid=lambda: None, stop=threading.Event())


def test_progress_line_says_lap_share_distance_frames_rate_and_offset(caplog: pytest.LogCaptureFixture) -> None:
    shell = _shell(2)
    caplog.set_level(logging.INFO, logger="sim")
    shell._log_progress(0)
    assert not caplog.records, "the first call only marks the start"
    shell._next_log = 0.0
    shell._progress_mark = (time.monotonic() - 2.0, 0)
    pr = shell.world.progress
    pr.s_total = 60.0
    pr.max_abs_lateral = 0.031
    shell._log_progress(82)
    (line,) = [r.getMessage() for r in caplog.records]
    assert re.fullmatch(r"oval: lap 2/2  70%  60\.0 m  82 frames  \d+ fps  max offset 3\.1 cm", line), line
    fps = int(line.split(" fps")[0].rsplit(" ", 1)[1])
    assert 10 <= fps <= 41, "82 frames in a little over 2 s"


def test_progress_line_counts_departures_and_stays_quiet_between_lines(caplog: pytest.LogCaptureFixture) -> None:
    shell = _shell(1)
    caplog.set_level(logging.INFO, logger="sim")
    shell._log_progress(0)
    shell._log_progress(10)
    assert not caplog.records, "not again before 5 s"
    shell._next_log = 0.0
    shell.world.progress.departures = 2
    shell._log_progress(20)
    assert caplog.records[-1].getMessage().startswith("oval: lap 1/1")
    assert caplog.records[-1].getMessage().endswith("2 departures")


# ---- the video -------------------------------------------------------------------------------------


@pytest.mark.parametrize(("fps", "step"), [(30.0, 5), (6.0, 1), (10.0, 2), (15.0, 3), (60.0, 10), (0.5, 1)])
def test_the_video_keeps_at_most_six_frames_a_second(fps: float, step: int) -> None:
    assert video.frame_step(fps) == step
    assert fps / step <= video.MAX_FPS


def _record(world: World, frame: int, **extra: object) -> FrameRecord:
    st = world.vehicle.state
    pr = world.progress
    return FrameRecord(frame=frame, t_s=world.t_ms / 1000, x=st.x, y=st.y, psi_deg=math.degrees(st.psi),
                       speed_mps=st.speed, s_m=pr.s_total, lateral_m=pr.lateral, heading_error_deg=0.0,
                       wheel_excess_m=-0.1, departed=False, pwm_left=100, pwm_right=100, motors_on=True,
                       truth_px=world.truth_center(), watchdog_trips=0, **extra)  # type: ignore[arg-type]


@pytest.fixture(scope="module")
def straight() -> World:
    return World(parse_track({"closed": False, "segments": [{"straight": 6.0}]}, "t"), WorldParams(), None)


def test_annotate_draws_on_the_working_size_view_over_a_band(straight: World) -> None:
    image = straight.render(0)
    before = image.copy()
    left = [-1.322, 291.9]  # (40, 239) to (130, 120) at the working size
    out = video.annotate(image, _record(straight, 1, detected_left=left, value=28, reason="change"),
                         roi_top=120, work_width=320, setpoint=160.0, track_label="t")
    assert out.shape == (240 + video.BAND, 320, 3)
    assert np.array_equal(image, before), "pure: the camera frame is not drawn on"
    b, g, r = (int(v) for v in out[200, int(round((200 - left[1]) / left[0]))])
    assert r > 200 and g < 80 and b < 80, "the detected left line in red"
    assert out[240:].max() > 200, "numbers in the band"


def test_the_video_is_a_webm_that_opens_with_every_kept_frame(tmp_path: Path, straight: World) -> None:
    path = tmp_path / video.VIDEO_FILE
    assert path.name == "video.webm"
    writer = video.VideoWriter(path, 30.0, straight)
    for k in range(23):
        straight.place(0.5 + 0.02 * k, 0.0, 0.0)
        writer.add(straight.render(k), _record(straight, k + 1))
    writer.close()
    assert writer.frames == 5 and writer.fps == 6.0, "frames 1, 6, 11, 16, 21 of 23"
    assert path.read_bytes()[:4] == b"\x1a\x45\xdf\xa3" and b"webm" in path.read_bytes()[:64], "an EBML WebM file"
    cap = cv2.VideoCapture(str(path))
    try:
        assert cap.isOpened()
        assert struct.pack("<I", int(cap.get(cv2.CAP_PROP_FOURCC))) == b"VP80"
        assert (cap.get(cv2.CAP_PROP_FRAME_WIDTH), cap.get(cv2.CAP_PROP_FRAME_HEIGHT)) == (320, 240 + video.BAND)
        assert cap.get(cv2.CAP_PROP_FPS) == pytest.approx(6.0)
        frames = []
        while True:
            ok, frame = cap.read()
            if not ok:
                break
            frames.append(frame)
    finally:
        cap.release()
    assert len(frames) == 5
    assert frames[0].shape == (240 + video.BAND, 320, 3)
    assert 1_000 < path.stat().st_size < 500_000
    assert writer.encode_s > 0 and writer.error is None


def test_opening_a_webm_says_nothing_alarming_on_stderr(tmp_path: Path, straight: World,
                                                       capfd: pytest.CaptureFixture[str]) -> None:
    writer = video.VideoWriter(tmp_path / "v.webm", 6.0, straight)
    writer.close()
    assert "not supported" not in capfd.readouterr().err


# ---- one short real run ----------------------------------------------------------------------------


@pytest.mark.slow
@pytest.mark.timeout(300)
def test_a_short_real_run_writes_the_webm_video(tmp_path: Path) -> None:
    """The whole pipeline on a 12 m straight at 10 fps (about 20 s): the video has every other frame."""
    out = tmp_path / "run"
    cmd = [sys.executable, "-m", "lanepilot.cli", "sim", "--track", str(TRACKS / "straight.toml"), "--fps", "10",
           "--out", str(out)]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=240, check=False,
                          env={**os.environ, "XDG_RUNTIME_DIR": str(tmp_path)})
    summary = json.loads((out / "summary.json").read_text())
    assert proc.returncode == 0 and summary["completed"], proc.stderr[-3000:]
    assert not (out / "video.mp4").exists()
    cap = cv2.VideoCapture(str(out / "video.webm"))
    try:
        n = 0
        while cap.read()[0]:
            n += 1
    finally:
        cap.release()
    assert n == math.ceil(summary["frames"] / 2), (n, summary["frames"])
    assert f"video.webm: {n} frames at 5 fps" in proc.stderr
    assert "not supported with codec" not in proc.stderr
