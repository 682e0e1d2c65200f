"""What eval hands back: the table, ``results.json`` and an overlay image of every failure."""

from __future__ import annotations

import json
import logging
import re
import shutil
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from .runner import FrameResult, SourceRun
from .scoring import Rate, SourceSummary

__all__ = ["draw", "format_table", "write_overlays", "write_results"]

log = logging.getLogger(__name__)

GREEN = (0, 200, 0)
RED = (0, 0, 255)
_OVERLAY_MAX_WIDTH = 960


def _pct(rate: Rate) -> str:
    if rate.n == 0 or rate.rate is None or rate.low is None or rate.high is None:
        return "-"
    return f"{100 * rate.rate:.0f}% [{100 * rate.low:.0f}-{100 * rate.high:.0f}] {rate.k}/{rate.n}"


def _num(value: float | None, digits: int = 2) -> str:
    return "-" if value is None else f"{value:.{digits}f}"


def format_table(summaries: Sequence[SourceSummary]) -> str:
    """One row per source; rates with their 95 % Wilson interval and k/n."""
    header = (
        "source",
        "frames",
        "both lanes [95% CI]",
        "all labelled [95% CI]",
        "left",
        "right",
        "err p50 %",
        "err p90 %",
        "err max %",
        "ms/frame",
    )
    rows = [header]
    for s in summaries:
        rows.append(
            (
                s.source,
                str(s.frames),
                _pct(s.both),
                _pct(s.all_found),
                _pct(s.left).split(" [")[0],
                _pct(s.right).split(" [")[0],
                _num(s.error_p50),
                _num(s.error_p90),
                _num(s.error_max),
                _num(s.ms_per_frame),
            )
        )
    widths = [max(len(r[i]) for r in rows) for i in range(len(header))]
    lines = ["  ".join(cell.ljust(w) for cell, w in zip(row, widths, strict=True)).rstrip() for row in rows]
    lines.insert(1, "  ".join("-" * w for w in widths))
    return "\n".join(lines)


def write_results(path: Path, runs: Sequence[SourceRun], root: Path, meta: dict[str, Any]) -> None:
    """``results.json``: the run's settings, a summary per source and one record per frame."""
    data = {
        **meta,
        "summary": {run.source: {**run.summary.as_dict(), "camera": run.camera} for run in runs},
        "frames": [result.record(root) | {"run": run.source} for run in runs for result in run.frames],
    }
    path.write_text(json.dumps(data, indent=1) + "\n", encoding="utf-8")


def _safe_name(result: FrameResult, root: Path) -> str:
    try:
        relative = str(result.label.image.relative_to(root))
    except ValueError:
        relative = result.label.image.name
    return re.sub(r"[^A-Za-z0-9._-]+", "_", relative.rsplit(".", 1)[0]) + ".jpg"


def draw(image: np.ndarray, result: FrameResult) -> np.ndarray:
    """The frame with the label in green (points at the scoring rows) and the detection in red."""
    out = image.copy()
    height, width = out.shape[:2]
    thick = max(2, width // 400)
    detection = result.detection
    if detection is not None:
        for side in ("left", "right"):
            line = detection.line_in_image(side)
            if line is None or line.slope == 0:
                continue
            y0, y1 = detection.roi_top_in_image(), float(height - 1)
            p0 = (int(round(line.x_at(y0))), int(round(y0)))
            p1 = (int(round(line.x_at(y1))), int(round(y1)))
            cv2.line(out, p0, p1, RED, thick, cv2.LINE_AA)
    tol = int(round(0.03 * width))
    for row in result.label.rows:
        for x in (row.x_left, row.x_right):
            if x is None:
                continue
            centre = (int(round(x)), row.y)
            cv2.circle(out, centre, thick * 2, GREEN, -1, cv2.LINE_AA)
            cv2.line(out, (centre[0] - tol, row.y), (centre[0] + tol, row.y), GREEN, max(1, thick // 2))
    s = result.score
    text = f"L {s.found_left} R {s.found_right} err {'-' if s.error_pct is None else f'{s.error_pct:.1f}%'}"
    scale = max(0.6, width / 1000)
    (tw, th), _ = cv2.getTextSize(text, cv2.FONT_HERSHEY_SIMPLEX, scale, 2)
    cv2.rectangle(out, (0, 0), (tw + 20, th + 20), (0, 0, 0), -1)
    cv2.putText(out, text, (10, th + 10), cv2.FONT_HERSHEY_SIMPLEX, scale, (255, 255, 255), 2)
    if width > _OVERLAY_MAX_WIDTH:
        scale = _OVERLAY_MAX_WIDTH / width
        out = cv2.resize(out, (_OVERLAY_MAX_WIDTH, int(round(height * scale))), interpolation=cv2.INTER_AREA)
    return out


def write_overlays(folder: Path, runs: Sequence[SourceRun], root: Path) -> int:
    """An overlay image of every failed frame (some labelled lane not found); returns how many.

    ``folder`` is eval's own: it is emptied first, so overlays of an earlier run never mix in.
    """
    if folder.is_dir():
        shutil.rmtree(folder)
    count = 0
    for run in runs:
        failed = [r for r in run.frames if r.score.failed and r.detection is not None]
        if not failed:
            continue
        target = folder / run.source
        target.mkdir(parents=True, exist_ok=True)
        for result in failed:
            image = cv2.imread(str(result.label.image), cv2.IMREAD_COLOR)
            if image is None:
                continue
            cv2.imwrite(str(target / _safe_name(result, root)), draw(image, result))
            count += 1
    log.info("%d failure overlays in %s", count, folder)
    return count
