"""Fixtures of the two-board tests: the certificates, a lab of three hosts (a, b, c) and board B's pty."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import pytest

from lanepilot.deploy.certs import make_certs
from lanepilot.perf.netns import Lab


@pytest.fixture(scope="session")
def certs(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("certs")
    make_certs(out, ["10.77.0.2"])
    return out


@pytest.fixture
def lab() -> Iterator[Lab]:
    """Board A on 10.77.0.1, board B on 10.77.0.2, a third host (rogue or laptop) on 10.77.0.3."""
    lab = Lab()
    try:
        lab.add("a")
        lab.add("b")
        lab.add("c")
        yield lab
    finally:
        lab.close()
