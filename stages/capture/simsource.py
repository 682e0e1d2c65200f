"""The ``sim`` capture source, pure part: a simulator camera frame -> the capture stage's frame.

With ``capture.source = "sim"`` the capture stage takes its frames from the simulator's camera topic
(``sim/camera``) instead of a device; the bus side lives in ``node.py``. The frame is resized to the
working size as any source's is, stamped with the time capture received it (the pipeline's latency
starts there, as with a camera), and keeps the simulator's frame id, by which the simulator matches
the serial stage's decision to the frame it rendered.
"""

from __future__ import annotations

from lanepilot.base.codec import Header
from lanepilot.base.messages import Frame
from lanepilot.stages.capture.source import resize_to

SIM_SOURCE = "sim"


def captured_frame(sim: Frame, width: int, height: int, capture_ns: int) -> Frame:
    image = resize_to(sim.image(), width, height)
    return Frame(header=Header(frame_id=sim.header.frame_id, capture_ns=capture_ns), width=width, height=height,
                 channels=sim.channels, truth_center=sim.truth_center, truth_row=sim.truth_row, pixels=image.tobytes())
