"""Opening the source a ``--source`` spec names: synthetic, memory, cameras, videos, images.

Sources only decode: they hand out BGR uint8 frames at their native size (``source``: the interface;
``files``, ``cameras``, ``synthetic``, ``memory``: the kinds). Resizing to the working size and pacing
(``pacing``) are the shell's job, because both come from config.

A source that cannot be opened raises `SourceError` with one human-readable line; the shell prints it and
exits non-zero, so users never see a traceback for a missing camera or a typo in a path.
"""

from __future__ import annotations

import glob
import os

from .cameras import DEFAULT_CAMERA_SIZE, CameraSource, PiCameraSource
from .files import IMAGE_EXTENSIONS, VIDEO_EXTENSIONS, ImageSource, VideoSource, folder_images, has_ext, natural_key
from .source import FrameSource, SourceError

SPEC_HELP = (
    "expected synthetic[:SEED], picamera, camera:N, a video file (or comma-separated parts), "
    "an image folder or a glob, or memory[:SPEC] (preloaded)"
)


def _parse_seed(spec: str, default: int) -> int:
    _, _, tail = spec.partition(":")
    if not tail:
        return default
    try:
        return int(tail)
    except ValueError:
        raise SourceError(f"bad source '{spec}': expected synthetic:SEED with an integer SEED") from None


def open_source(
    spec: str,
    *,
    loop: bool = False,
    seed: int = 0,
    fps: float | None = None,
    size: tuple[int, int] | None = None,
) -> FrameSource:
    """Open the source a config value or `--source` names.

    `loop` restarts files, folders and globs at their end. `seed` picks the synthetic road (a
    `synthetic:SEED` spec overrides it). `fps` overrides the declared rate of synthetic roads, folders and
    videos and is requested from cameras. `size` is the native size asked of cameras and the synthetic
    road (640x480 by default); files keep their own. `memory[:SPEC]` preloads frames of SPEC (the
    synthetic road by default) and stores them at `size` (see `memory`).
    """
    spec = spec.strip()
    if not spec:
        raise SourceError(f"empty source: {SPEC_HELP}")
    lowered = spec.lower()
    if lowered == "memory" or lowered.startswith("memory:"):
        from .memory import MemorySource, inner_spec

        inner = inner_spec(spec)
        return MemorySource.preload(lambda: open_source(inner, loop=loop, seed=seed, fps=fps), size)
    if lowered == "synthetic" or lowered.startswith("synthetic:"):
        from .synthetic import SyntheticRoad

        width, height = size or DEFAULT_CAMERA_SIZE
        return SyntheticRoad(seed=_parse_seed(spec, seed), width=width, height=height, fps=fps)
    if lowered in ("picamera", "picamera2"):
        return PiCameraSource(size=size or DEFAULT_CAMERA_SIZE, fps=fps)
    if lowered.startswith("camera:") or lowered.isdigit():
        index = lowered.removeprefix("camera:")
        if not index.isdigit():
            raise SourceError(f"bad source '{spec}': expected camera:N with N a device index such as 0")
        return CameraSource(int(index), size=size or DEFAULT_CAMERA_SIZE, fps=fps)
    if os.path.isdir(spec):
        images = folder_images(spec)
        if not images:
            raise SourceError(f"no images ({', '.join(IMAGE_EXTENSIONS)}) in folder: {spec}")
        return ImageSource(images, loop=loop, fps=fps)
    if os.path.isfile(spec):
        if has_ext(spec, IMAGE_EXTENSIONS):
            return ImageSource([spec], loop=loop, fps=fps)
        return VideoSource([spec], loop=loop, fps=fps)
    if any(ch in spec for ch in "*?["):
        matches = sorted((p for p in glob.glob(spec) if os.path.isfile(p)), key=natural_key)
        if not matches:
            raise SourceError(f"no files match: {spec}")
        if all(has_ext(p, VIDEO_EXTENSIONS) for p in matches):
            return VideoSource(matches, loop=loop, fps=fps)
        images = [p for p in matches if has_ext(p, IMAGE_EXTENSIONS)]
        if not images:
            raise SourceError(f"no images ({', '.join(IMAGE_EXTENSIONS)}) match: {spec}")
        return ImageSource(images, loop=loop, fps=fps)
    if "," in spec:
        return VideoSource([p.strip() for p in spec.split(",") if p.strip()], loop=loop, fps=fps)
    if has_ext(spec, VIDEO_EXTENSIONS):
        raise SourceError(f"video file not found: {spec}")
    if has_ext(spec, IMAGE_EXTENSIONS):
        raise SourceError(f"image file not found: {spec}")
    raise SourceError(f"source not found: {spec} ({SPEC_HELP})")
