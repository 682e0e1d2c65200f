"""Shared fixtures: where the shared lane data lives, and a pty the test reads as the car's serial port."""

from __future__ import annotations

import os
from collections.abc import Iterator
from pathlib import Path

import pytest

from tests.pipeline import TestPty

REPO = Path(__file__).resolve().parents[1]


def lane_data_dir() -> Path:
    env = os.environ.get("LANEPILOT_DATA")
    return Path(env) if env else REPO.parent / "shared" / "data" / "lanes"


@pytest.fixture
def lane_data() -> Path:
    path = lane_data_dir()
    if not path.is_dir():
        pytest.skip(f"lane data not found at {path} (set LANEPILOT_DATA)")
    return path


@pytest.fixture
def pty(tmp_path: Path) -> Iterator[TestPty]:
    """The serial port a run writes to: the test decodes every byte that reaches it."""
    port = TestPty(tmp_path / "ttyTEST")
    yield port
    port.close()


def pytest_addoption(parser: pytest.Parser) -> None:
    parser.addoption("--update-refs", action="store_true", default=False,
                     help="rewrite the replay reference recordings (tests/tools/refs) from fresh runs")
