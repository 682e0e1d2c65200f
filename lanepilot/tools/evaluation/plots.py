"""The error histogram: lateral error per source, in % of the width, against the 2 % and 3 % marks."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

from .scoring import SourceSummary

__all__ = ["error_histogram"]


def error_histogram(path: Path, summaries: Sequence[SourceSummary], title: str) -> None:
    """Write a PNG histogram of each source's lateral errors (Agg backend: no display needed)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 4), dpi=100)
    top = max([max(s.errors) for s in summaries if s.errors] + [4.0])
    bins = [i * top / 40 for i in range(41)]
    for s in summaries:
        if s.errors:
            ax.hist(s.errors, bins=bins, alpha=0.5, label=f"{s.source} (n={len(s.errors)})")
    for mark in (2.0, 3.0):
        ax.axvline(mark, color="grey", linestyle="--", linewidth=1)
    ax.set_xlabel("lateral error of the lane centre at the lower row, % of image width")
    ax.set_ylabel("frames")
    ax.set_title(title)
    if any(s.errors for s in summaries):
        ax.legend()
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
