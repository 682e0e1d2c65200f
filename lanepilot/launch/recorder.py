"""The recorder: every topic of a running car to MCAP (``lanepilot record``, ``run --record``, ``sim --record``).

It is a bus client like any tool. Zenoh's callback only checks a payload's header and hands
it to a bounded queue; a writer thread does the file work, so a slow SD card costs recorded messages
(counted as ``dropped``), never back-pressure on the stages. ``--split`` rolls to a new part file by
size or duration; ``--max-size`` caps the disk used: with ``--split`` the oldest parts are deleted (a
dashcam's ring), without it recording stops at the cap. See ``recording`` for the file layout.
"""

from __future__ import annotations

import contextlib
import json
import logging
import queue
import socket
import threading
import time
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO, Any

import zenoh
from mcap.writer import CompressionType, Writer

from lanepilot.base.messages import Frame
from lanepilot.bus.topics import TOPICS, Topic
from lanepilot.launch.recording import (
    IMAGE_SCHEMA,
    IMAGE_SCHEMA_NAME,
    IMAGE_SUFFIX,
    MESSAGE_ENCODING,
    METADATA_NAME,
    PROFILE,
    SCHEMA_ENCODING,
    image_record,
    looks_valid,
    ros1_schema,
    schema_name,
    to_record,
    topic_for_key,
)
from lanepilot.launch.recordopts import COMPRESSION_NAMES, Split

log = logging.getLogger("record")

PREVIEW_QUALITY = 80
QUEUE_DEPTH = 600
"""About 20 s of stats or 2 s of every topic at 30 Hz: a stall of the disk, not of the recorder."""
COMPRESSIONS = {name: CompressionType[name.upper()] for name in COMPRESSION_NAMES}


def part_path(base: Path, index: int) -> Path:
    return base.with_name(f"{base.stem}-{index:03d}{base.suffix or '.mcap'}")


@dataclass
class RecorderStats:
    recorded: dict[str, int] = field(default_factory=dict)
    bytes_in: int = 0
    dropped: int = 0
    invalid: int = 0
    parts: list[str] = field(default_factory=list)
    deleted_parts: int = 0
    capped: bool = False


class _Part:
    """One open MCAP file with its schemas and channels registered as they are first needed."""

    def __init__(self, path: Path, compression: CompressionType, metadata: dict[str, str], chunk_bytes: int) -> None:
        self.path = path
        self.file: IO[bytes] = path.open("wb")
        self.writer = Writer(self.file, compression=compression, chunk_size=chunk_bytes)
        self.writer.start(profile=PROFILE, library="lanepilot")
        self.writer.add_metadata(METADATA_NAME, metadata)
        self.opened = time.monotonic()
        self._schemas: dict[str, int] = {}
        self._channels: dict[str, int] = {}
        self._sequence: dict[int, int] = {}

    def channel(self, key: str, topic: Topic) -> int:
        channel = self._channels.get(key)
        if channel is None:
            spec = topic.message.SPEC
            name = schema_name(spec)
            if name not in self._schemas:
                self._schemas[name] = self.writer.register_schema(name, SCHEMA_ENCODING, ros1_schema(spec).encode())
            channel = self.writer.register_channel(key, MESSAGE_ENCODING, self._schemas[name],
                                                   {"topic": topic.name, "rate_hz": f"{topic.rate_hz:g}",
                                                    "delivery": topic.delivery.value})
            self._channels[key] = channel
        return channel

    def add(self, key: str, topic: Topic, wire: bytes, log_time_ns: int) -> None:
        channel = self.channel(key, topic)
        sequence = self._sequence.get(channel, 0)
        self._sequence[channel] = sequence + 1
        self.writer.add_message(channel, log_time_ns, to_record(topic.message.SPEC, wire), log_time_ns, sequence)

    def add_image(self, key: str, jpeg: bytes, frame_id: int, log_time_ns: int) -> None:
        """A JPEG preview of a frame on ``<key>/jpeg``, for Foxglove's Image panel."""
        channel = self._channels.get(key + IMAGE_SUFFIX)
        if channel is None:
            if IMAGE_SCHEMA_NAME not in self._schemas:
                self._schemas[IMAGE_SCHEMA_NAME] = self.writer.register_schema(IMAGE_SCHEMA_NAME, SCHEMA_ENCODING,
                                                                               IMAGE_SCHEMA.encode())
            channel = self.writer.register_channel(key + IMAGE_SUFFIX, MESSAGE_ENCODING,
                                                   self._schemas[IMAGE_SCHEMA_NAME], {"topic": "preview"})
            self._channels[key + IMAGE_SUFFIX] = channel
        sequence = self._sequence.get(channel, 0)
        self._sequence[channel] = sequence + 1
        self.writer.add_message(channel, log_time_ns, image_record(frame_id, log_time_ns, key, jpeg), log_time_ns,
                                sequence)

    def size(self) -> int:
        return self.file.tell()

    def close(self) -> None:
        self.writer.finish()
        self.file.close()


class Recorder:
    """Subscribes to everything of one vehicle and writes it to MCAP from a writer thread."""

    def __init__(self, session: zenoh.Session, vehicle: str, out: Path, *, metadata: dict[str, str],
                 compression: str = "zstd", split: Split | None = None, max_bytes: int = 0,
                 topics: set[str] | None = None, chunk_bytes: int = 1 << 20, images: bool = False) -> None:
        self.out = out
        self.vehicle = vehicle
        self.metadata = metadata
        self.compression = COMPRESSIONS[compression]
        self.split = split or Split()
        self.max_bytes = max_bytes
        self.topics = topics
        self.chunk_bytes = chunk_bytes
        self.images = images
        self.stats = RecorderStats()
        self._queue: queue.Queue[tuple[str, Topic, bytes, int] | None] = queue.Queue(QUEUE_DEPTH)
        self._known: dict[str, Topic | None] = {}
        self._part: _Part | None = None
        self._closed_bytes: list[tuple[Path, int]] = []
        self._writer = threading.Thread(target=self._write_loop, name="mcap-writer", daemon=True)
        self._writer.start()
        wanted = [t for t in TOPICS.values() if topics is None or t.name in topics]
        self._subs = [session.declare_subscriber(t.key(vehicle), self._on_sample) for t in wanted]

    def _topic(self, key: str) -> Topic | None:
        if key not in self._known:
            found = topic_for_key(key)
            wanted = found is not None and found[0] == self.vehicle and (
                self.topics is None or found[1].name in self.topics)
            self._known[key] = found[1] if found is not None and wanted else None
        return self._known[key]

    def _on_sample(self, sample: zenoh.Sample) -> None:
        now = time.time_ns()
        key = str(sample.key_expr)
        topic = self._topic(key)
        if topic is None:
            return
        wire = sample.payload.to_bytes()
        if not looks_valid(topic.message.SPEC, wire):
            self.stats.invalid += 1
            return
        try:
            self._queue.put_nowait((key, topic, wire, now))
        except queue.Full:
            self.stats.dropped += 1

    def _open_part(self) -> _Part:
        index = len(self.stats.parts) + self.stats.deleted_parts
        path = part_path(self.out, index) if self.split.bytes or self.split.seconds else self.out
        path.parent.mkdir(parents=True, exist_ok=True)
        part = _Part(path, self.compression, self.metadata, self.chunk_bytes)
        self.stats.parts.append(str(path))
        log.info("recording to %s", path)
        return part

    def _roll_due(self, part: _Part) -> bool:
        return bool((self.split.bytes and part.size() >= self.split.bytes)
                    or (self.split.seconds and time.monotonic() - part.opened >= self.split.seconds))

    def _close_part(self) -> None:
        if self._part is not None:
            self._part.close()
            self._closed_bytes.append((self._part.path, self._part.path.stat().st_size))
            self._part = None

    def _used(self) -> int:
        return sum(size for _, size in self._closed_bytes) + (self._part.size() if self._part else 0)

    def _enforce_cap(self) -> None:
        """Keep the parts under ``max_bytes``: delete the oldest closed parts, or stop without a split."""
        if not self.max_bytes or self._part is None:
            return
        split = bool(self.split.bytes or self.split.seconds)
        while split and self._closed_bytes and self._used() > self.max_bytes:
            oldest, _ = self._closed_bytes.pop(0)
            oldest.unlink(missing_ok=True)
            self.stats.parts.remove(str(oldest))
            self.stats.deleted_parts += 1
            log.warning("recording over %d bytes: deleted the oldest part %s", self.max_bytes, oldest)
        if not split and self._part.size() >= self.max_bytes:
            log.warning("recording reached --max-size (%d bytes); no more is recorded", self.max_bytes)
            self._close_part()
            self.stats.capped = True

    def _write_loop(self) -> None:
        while (item := self._queue.get()) is not None:
            if self.stats.capped:
                self.stats.dropped += 1
                continue
            key, topic, wire, log_time_ns = item
            if self._part is None:
                self._part = self._open_part()
            elif self._roll_due(self._part):
                self._close_part()
                self._part = self._open_part()
            self._part.add(key, topic, wire, log_time_ns)
            if self.images and topic.message is Frame:
                self._preview(key, wire, log_time_ns)
            self.stats.recorded[topic.name] = self.stats.recorded.get(topic.name, 0) + 1
            self.stats.bytes_in += len(wire)
            self._enforce_cap()
        self._close_part()

    def _preview(self, key: str, wire: bytes, log_time_ns: int) -> None:
        import cv2

        frame = Frame.decode(wire)
        ok, data = cv2.imencode(".jpg", frame.image(), [cv2.IMWRITE_JPEG_QUALITY, PREVIEW_QUALITY])
        if ok and self._part is not None:
            self._part.add_image(key, data.tobytes(), frame.header.frame_id, log_time_ns)

    def report(self) -> dict[str, Any]:
        s = self.stats
        return {"recorded": dict(s.recorded), "bytes_in": s.bytes_in, "dropped": s.dropped, "invalid": s.invalid,
                "parts": list(s.parts), "deleted_parts": s.deleted_parts, "capped": s.capped}

    def close(self) -> None:
        """Stop listening, write out what is queued, finish the file (its summary and index)."""
        for sub in self._subs:
            sub.undeclare()
        self._queue.put(None)
        self._writer.join()


def recording_metadata(config: Any) -> dict[str, str]:
    from lanepilot.base.config import dumps_json

    return {"config": dumps_json(config), "vehicle": config.vehicle, "source": config.capture.source,
            "host": socket.gethostname(), "started": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
            "topics": json.dumps({t.name: t.suffix for t in TOPICS.values()})}


@contextlib.contextmanager
def recording_of(config: Any, out: Path, exclude: str | None = None) -> Iterator[None]:
    """A recorder on ``config``'s bus for the length of the block: for runs that build their config
    themselves (``lanepilot sim``) rather than from ``run``'s flags. The launcher must wait for the
    ``recorder`` companion before it starts the source. The serial port is recorded by its file name
    only: a pty's path is this machine's, and a recording (a committed replay reference) travels."""
    import dataclasses

    from lanepilot.launch.runhooks import companion_process, config_file

    port_name = Path(config.serial.port).name
    portable = dataclasses.replace(config, serial=dataclasses.replace(config.serial, port=port_name))
    with config_file(portable) as path:
        argv = ["record", str(out), "--config-json", str(path), "--connect-timeout",
                str(config.launcher.start_timeout_s)]
        if exclude:
            argv += ["--exclude", exclude]
        with companion_process(argv, "recorder"):
            yield


