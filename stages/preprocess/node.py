"""Preprocess stage process: frames -> masked Canny edge maps."""

from __future__ import annotations

import logging

from lanepilot.bus.messages import EDGES_PACKED, EDGES_RAW, Edges, Frame
from lanepilot.bus.node import StageNode
from lanepilot.bus.topics import EDGES, FRAMES
from lanepilot.config import AppConfig
from lanepilot.lifecycle import StopFlag
from lanepilot.stage_runner import run_stage
from lanepilot.stages.preprocess.core import preprocess, roi_top_row

log = logging.getLogger("preprocess")


def preprocess_loop(config: AppConfig, node: StageNode, stop: StopFlag) -> None:
    params = config.preprocess
    encoding = EDGES_PACKED if config.bus.pack_edges else EDGES_RAW
    frames = node.subscribe(FRAMES)
    edges_pub = node.publisher(EDGES)
    node.ready()
    while not stop.is_set():
        item = frames.take(timeout=0.2)
        if item is None:
            continue
        frame: Frame = item[0]
        image = frame.image()
        edges = preprocess(image, params)
        edges_pub.put(Edges.pack(edges, encoding, header=frame.header.derive(),
                                 roi_top=roi_top_row(frame.height, params),
                                 truth_center=frame.truth_center, truth_row=frame.truth_row))


def main(argv: list[str] | None = None) -> int:
    return run_stage("preprocess", preprocess_loop, argv)


if __name__ == "__main__":
    raise SystemExit(main())
