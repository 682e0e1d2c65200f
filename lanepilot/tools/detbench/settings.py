"""What one ``lanepilot bench-detector`` run is asked to do: plain data, shared by every bench."""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from lanepilot.base.config import AppConfig, load_config

__all__ = ["BENCHES", "PAPER", "Settings", "default_data_dir"]

BENCHES = ("real", "sim-labels", "closed-loop", "realtime", "sequence", "cost")
"""Every bench, in the order they run (the issue's)."""
PAPER = "paper"


def default_data_dir() -> Path:
    """``$LANEPILOT_DATA``, else ``../shared/data/lanes`` from the current folder (the repo root), as eval."""
    env = os.environ.get("LANEPILOT_DATA")
    return Path(env) if env else Path("..") / "shared" / "data" / "lanes"


@dataclass(frozen=True)
class Settings:
    """The run's choices. ``preset``/``camera`` None: the config's defaults (what ``lanepilot run`` uses)."""

    out: Path
    preset: str | None = None
    camera: str | None = None
    quick: bool = False
    only: tuple[str, ...] = BENCHES
    data: Path = field(default_factory=default_data_dir)
    labels: Path | None = None
    tracks: tuple[str, ...] = ()
    """Closed loop: these tracks (names or files) instead of the built-in ten."""
    worlds: tuple[str, ...] = ()
    """Closed loop: these worlds instead of every world."""
    jobs: int = 1
    overrides: dict[str, dict[str, Any]] = field(default_factory=dict)

    def config(self, camera: str | None = None, extra: dict[str, dict[str, Any]] | None = None) -> AppConfig:
        """The chosen preset at ``camera`` (default: the run's camera), with ``--set`` and ``extra`` laid over."""
        return load_config(None, preset=self.preset, camera=camera or self.camera, overrides=merge(self.overrides,
                                                                                                    extra or {}))

    def paper_config(self, extra: dict[str, dict[str, Any]] | None = None) -> AppConfig:
        """The paper's pipeline as it is: its preset at its camera, no overrides but ``extra``."""
        return load_config(None, preset=PAPER, camera=PAPER, overrides=extra or {})

    @property
    def preset_name(self) -> str:
        return self.config().preset

    @property
    def camera_name(self) -> str:
        return self.config().camera


def merge(a: dict[str, dict[str, Any]], b: dict[str, dict[str, Any]]) -> dict[str, dict[str, Any]]:
    """Override layers, ``b`` over ``a``, section by section."""
    out = {section: dict(values) for section, values in a.items()}
    for section, values in b.items():
        out.setdefault(section, {}).update(values)
    return out
