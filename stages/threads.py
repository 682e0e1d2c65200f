"""OpenCV on one thread in every stage, in the stage processes and in-process alike.

OpenCV's default pool has a worker per core, and between jobs its workers spin and ``sched_yield``:
at 30 fps a stage then spends more CPU waking and parking them than the parallel part saves, because
the images are small (320x240) and the other stages already occupy the other core. Measured over the
whole pipeline at 30 fps on two cores (perf/README.md): 6.3 -> 5.7 ms of CPU per frame, and in one
process no change in CPU per frame. The call is process-wide and idempotent.
"""

from __future__ import annotations

OPENCV_THREADS = 1


def limit_opencv_threads() -> None:
    import cv2

    cv2.setNumThreads(OPENCV_THREADS)
