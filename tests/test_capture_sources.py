"""Capture sources, resize and pacing: files written to tmp_path, a fake clock, no hardware."""

from __future__ import annotations

import logging
import math
import random
import sys
from pathlib import Path

import cv2
import numpy as np
import pytest

from lanepilot.stages.capture.files import ImageSource, VideoSource
from lanepilot.stages.capture.pacing import Pacer
from lanepilot.stages.capture.source import FrameSource, SourceError, resize_to
from lanepilot.stages.capture.sources import open_source

W, H = 64, 48


def _level_image(level: int) -> np.ndarray:
    """A flat frame whose brightness identifies it, robust to lossy codecs."""
    return np.full((H, W, 3), level, dtype=np.uint8)


def _levels(source: FrameSource, n: int) -> list[int | None]:
    out: list[int | None] = []
    for _ in range(n):
        frame = source.read()
        out.append(None if frame is None else int(round(float(frame.image.mean()))))
    return out


def _write_video(path: Path, levels: list[int], fps: float = 25.0) -> None:
    fourcc = "MJPG" if path.suffix == ".avi" else "mp4v"
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*fourcc), fps, (W, H))
    assert writer.isOpened(), f"this OpenCV cannot write {fourcc}"
    for level in levels:
        writer.write(_level_image(level))
    writer.release()


def _close_to(got: list[int | None], want: list[int | None], tol: int = 6) -> bool:
    return len(got) == len(want) and all(
        (g is None and w is None) or (g is not None and w is not None and abs(g - w) <= tol)
        for g, w in zip(got, want, strict=True)
    )


def _error(spec: str, **kwargs: object) -> str:
    with pytest.raises(SourceError) as info:
        open_source(spec, **kwargs)  # type: ignore[arg-type]
    message = str(info.value)
    assert message and "\n" not in message, "a SourceError is one line for the user"
    return message


# --- image folders and globs -------------------------------------------------------------------------


@pytest.fixture
def image_folder(tmp_path: Path) -> Path:
    folder = tmp_path / "frames"
    folder.mkdir()
    for i in (1, 2, 10):  # natural order: 1, 2, 10 (plain sorting would give 1, 10, 2)
        cv2.imwrite(str(folder / f"frame{i}.png"), _level_image(20 * i))
    (folder / "notes.txt").write_text("not an image")
    return folder


def test_folder_reads_in_order_then_ends(image_folder: Path) -> None:
    with open_source(str(image_folder)) as source:
        assert isinstance(source, ImageSource)
        assert source.nominal_fps is None
        assert _levels(source, 5) == [20, 40, 200, None, None]


def test_folder_frames_are_bgr_uint8(image_folder: Path) -> None:
    with open_source(str(image_folder)) as source:
        frame = source.read()
    assert frame is not None
    assert frame.image.dtype == np.uint8 and frame.image.shape == (H, W, 3)
    assert frame.truth_center is None and frame.source_time_ns is None


def test_folder_loop_restarts(image_folder: Path) -> None:
    with open_source(str(image_folder), loop=True) as source:
        assert _levels(source, 7) == [20, 40, 200, 20, 40, 200, 20]


def test_glob_and_single_image(image_folder: Path) -> None:
    with open_source(str(image_folder / "frame*.png")) as source:
        assert _levels(source, 4) == [20, 40, 200, None]
    with open_source(str(image_folder / "frame2.png"), loop=True) as source:
        assert _levels(source, 3) == [40, 40, 40]


def test_fps_override_for_folders(image_folder: Path) -> None:
    with open_source(str(image_folder), fps=12.5) as source:
        assert source.nominal_fps == 12.5


def test_unreadable_image_is_skipped(image_folder: Path, caplog: pytest.LogCaptureFixture) -> None:
    (image_folder / "frame3.png").write_bytes(b"not a png")
    with caplog.at_level(logging.WARNING), open_source(str(image_folder)) as source:
        assert _levels(source, 4) == [20, 40, 200, None]
    assert "frame3.png" in caplog.text


def test_close_ends_reading(image_folder: Path) -> None:
    source = open_source(str(image_folder))
    with source:
        assert source.read() is not None
    assert source.read() is None
    source.close()


def test_iteration_stops_at_end(image_folder: Path) -> None:
    with open_source(str(image_folder)) as source:
        assert len(list(source)) == 3


# --- video files --------------------------------------------------------------------------------------


@pytest.mark.parametrize("suffix", [".mp4", ".avi"])
def test_video_reads_to_end(tmp_path: Path, suffix: str) -> None:
    path = tmp_path / f"clip{suffix}"
    levels = [30 + 20 * i for i in range(8)]
    _write_video(path, levels, fps=25.0)
    with open_source(str(path)) as source:
        assert isinstance(source, VideoSource)
        assert source.nominal_fps == pytest.approx(25.0, abs=0.01)
        assert _close_to(_levels(source, 10), [*levels, None, None])


def test_video_loop_restarts(tmp_path: Path) -> None:
    path = tmp_path / "clip.avi"
    _write_video(path, [40, 120, 200])
    with open_source(str(path), loop=True) as source:
        assert _close_to(_levels(source, 7), [40, 120, 200, 40, 120, 200, 40])


def test_video_fps_override(tmp_path: Path) -> None:
    path = tmp_path / "clip.avi"
    _write_video(path, [40, 120], fps=25.0)
    with open_source(str(path), fps=10.0) as source:
        assert source.nominal_fps == 10.0


def test_comma_separated_parts_read_in_order(tmp_path: Path) -> None:
    parts = []
    for n, levels in enumerate([[30, 50], [90, 110, 130], [200]]):
        path = tmp_path / f"road_part{n:02d}.mp4"
        _write_video(path, levels, fps=20.0)
        parts.append(str(path))
    want = [30, 50, 90, 110, 130, 200]
    with open_source(",".join(parts)) as source:
        assert source.nominal_fps == pytest.approx(20.0, abs=0.01)
        assert _close_to(_levels(source, 7), [*want, None])
    with open_source(" , ".join(parts), loop=True) as source:
        assert _close_to(_levels(source, 8), [*want, 30, 50])
    with open_source(str(tmp_path / "road_part*.mp4")) as source:
        assert isinstance(source, VideoSource)
        assert _close_to(_levels(source, 7), [*want, None])


# --- errors: one clear line each ----------------------------------------------------------------------


def test_missing_video(tmp_path: Path) -> None:
    missing = tmp_path / "foo.mp4"
    assert _error(str(missing)) == f"video file not found: {missing}"


def test_missing_part_is_named(tmp_path: Path) -> None:
    good = tmp_path / "a.avi"
    _write_video(good, [50])
    missing = tmp_path / "b.avi"
    assert _error(f"{good},{missing}") == f"video file not found: {missing}"


def test_garbage_video(tmp_path: Path) -> None:
    path = tmp_path / "broken.mp4"
    path.write_bytes(b"\x00garbage" * 100)
    message = _error(str(path))
    assert str(path) in message and ("cannot open video file" in message or "no readable frames" in message)


def test_empty_folder(tmp_path: Path) -> None:
    empty = tmp_path / "empty"
    empty.mkdir()
    (empty / "readme.txt").write_text("no images here")
    assert _error(str(empty)).startswith("no images (")


def test_glob_matching_nothing(tmp_path: Path) -> None:
    assert _error(str(tmp_path / "*.png")).startswith("no files match:")


def test_bad_camera_index() -> None:
    assert "camera 97" in _error("camera:97")
    assert "camera 97" in _error("97")


def test_bad_camera_spec() -> None:
    assert "camera:N" in _error("camera:front")


def test_picamera_not_installed(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setitem(sys.modules, "picamera2", None)  # makes `import picamera2` raise ImportError
    message = _error("picamera")
    assert message.startswith("picamera2 is not installed")
    assert "apt install python3-picamera2" in message


def test_unknown_and_empty_spec(tmp_path: Path) -> None:
    assert _error(str(tmp_path / "nowhere")).startswith("source not found:")
    assert _error("  ").startswith("empty source")
    assert "synthetic:SEED" in _error("synthetic:abc")


# --- resize_to -----------------------------------------------------------------------------------------


def test_resize_to_skips_when_already_that_size() -> None:
    image = np.zeros((240, 320, 3), dtype=np.uint8)
    assert resize_to(image, 320, 240) is image


def test_resize_to_uses_area_averaging() -> None:
    checker = np.indices((480, 640)).sum(axis=0) % 2 * 255
    image = np.repeat(checker[:, :, None], 3, axis=2).astype(np.uint8)
    small = resize_to(image, 320, 240)
    assert small.shape == (240, 320, 3) and small.dtype == np.uint8
    assert np.all(np.abs(small.astype(int) - 128) <= 1), "INTER_AREA averages each 2x2 block"


# --- Pacer ---------------------------------------------------------------------------------------------


def test_pacer_has_no_drift_over_many_ticks() -> None:
    rate = 30.0
    period = 1.0 / rate
    pacer = Pacer(rate)
    rng = random.Random(1)
    now = 1000.0
    ticks = []
    for _ in range(20000):
        now += pacer.wait_s(now)  # the shell sleeps this long
        ticks.append(now)
        now += rng.uniform(0.0, 0.9 * period)  # work that always fits in a period
    start = ticks[0]
    errors = [abs(t - (start + k * period)) for k, t in enumerate(ticks)]
    assert max(errors) < 1e-6
    assert pacer.skipped == 0


def test_pacer_makes_up_a_small_delay_on_the_grid() -> None:
    pacer = Pacer(10.0)
    assert pacer.wait_s(0.0) == 0.0  # tick 0 at t=0
    assert pacer.wait_s(0.15) == 0.0  # tick 1 was due at 0.1: go now
    assert pacer.wait_s(0.15) == pytest.approx(0.05)  # tick 2 stays at 0.2
    assert pacer.skipped == 0


def test_pacer_skips_missed_ticks_after_a_stall_without_bursting() -> None:
    rate = 10.0
    period = 1.0 / rate
    pacer = Pacer(rate)
    now = 0.0
    for _ in range(5):  # ticks 0..4 on time
        now += pacer.wait_s(now)
    assert now == pytest.approx(0.4)
    now += 0.65  # a stall: now 1.05, ticks 5..9 (0.5..0.9) were missed, tick 10 is 0.05 late
    assert pacer.wait_s(now) == 0.0  # exactly one frame goes out at once
    assert pacer.skipped == 5
    emitted = [now]
    for _ in range(5):
        now += pacer.wait_s(now)
        emitted.append(now)
    # back on the original grid at 1.1, 1.2, ...: no burst of make-up frames
    assert emitted[1:] == pytest.approx([1.1, 1.2, 1.3, 1.4, 1.5])
    gaps = np.diff(emitted)
    assert np.all(gaps >= period * 0.5 - 1e-9)


def test_pacer_at_most_one_extra_frame_per_period_under_random_stalls() -> None:
    rate = 30.0
    period = 1.0 / rate
    pacer = Pacer(rate)
    rng = random.Random(7)
    now = 0.0
    ticks = []
    for _ in range(5000):
        now += pacer.wait_s(now)
        ticks.append(now)
        now += rng.choice([0.2, 0.5, 0.9, 1.7, 4.3]) * period
    ticks_arr = np.array(ticks)
    window_counts = np.searchsorted(ticks_arr, ticks_arr + period - 1e-9) - np.arange(len(ticks_arr))
    assert window_counts.max() <= 2
    assert len(ticks) / (ticks[-1] - ticks[0]) <= rate + 1e-6


def test_pacer_unpaced_and_invalid_rates() -> None:
    pacer = Pacer(None)
    assert [pacer.wait_s(t) for t in (0.0, 0.0, 5.0)] == [0.0, 0.0, 0.0]
    for bad in (0.0, -1.0, math.inf, math.nan):
        with pytest.raises(ValueError):
            Pacer(bad)


def test_pacer_reset_starts_a_new_schedule() -> None:
    pacer = Pacer(10.0)
    pacer.wait_s(0.0)
    pacer.reset()
    assert pacer.wait_s(50.0) == 0.0
    assert pacer.wait_s(50.0) == pytest.approx(0.1)
