"""Preprocess as one step, frame in, edges out: what the process shell and the in-process runner share."""

from __future__ import annotations

from lanepilot.bus.messages import EDGES_PACKED, EDGES_RAW, Edges, Frame
from lanepilot.config import AppConfig
from lanepilot.stages.preprocess.core import Preprocessor, roi_top_row


class PreprocessStep:
    def __init__(self, config: AppConfig) -> None:
        self.params = config.preprocess
        self.encoding = EDGES_PACKED if config.bus.pack_edges else EDGES_RAW
        self._pre = Preprocessor(self.params)

    def __call__(self, frame: Frame) -> Edges:
        edges = self._pre(frame.image())
        return Edges.pack(edges, self.encoding, header=frame.header.derive(),
                          roi_top=roi_top_row(frame.height, self.params),
                          truth_center=frame.truth_center, truth_row=frame.truth_row)
