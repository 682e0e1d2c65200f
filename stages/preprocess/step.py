"""Preprocess as one step, frame in, edges out: what the process shell and the in-process runner share."""

from __future__ import annotations

import numpy as np

from lanepilot.base.messages import EDGES_PACKED, EDGES_RAW, Edges, Frame
from lanepilot.base.schema.preprocess import PreprocessParams
from lanepilot.stages.preprocess.core import Preprocessor, roi_top_row
from lanepilot.stages.threads import limit_opencv_threads


class PreprocessStep:
    def __init__(self, params: PreprocessParams, pack_edges: bool = False) -> None:
        """``pack_edges``: bit-pack the edge maps (``[bus] pack_edges``, worth it across a network)."""
        limit_opencv_threads()
        self.params = params
        self.encoding = EDGES_PACKED if pack_edges else EDGES_RAW
        self._pre = Preprocessor(self.params)
        self._edges = np.empty((0, 0), np.uint8)
        """The edge map is drawn into this buffer, not a new array per frame: ``Edges.pack`` copies it out
        anyway (measured: about 30 us a frame less)."""

    def retune(self, params: PreprocessParams) -> None:
        """Live parameters (``lanepilot param set``): a new preprocessor for the next frame."""
        self._pre = Preprocessor(params)
        self.params = params

    def __call__(self, frame: Frame) -> Edges:
        if self._edges.shape != (frame.height, frame.width):
            self._edges = np.empty((frame.height, frame.width), np.uint8)
        edges = self._pre(frame.image(), out=self._edges)
        return Edges.pack(edges, self.encoding, header=frame.header.derive(),
                          roi_top=roi_top_row(frame.height, self.params),
                          truth_center=frame.truth_center, truth_row=frame.truth_row)
