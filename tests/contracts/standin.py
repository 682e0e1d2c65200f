"""Putting the picamera2 stand-in where ``import picamera2`` finds it: this process, or a run's stages."""

from __future__ import annotations

import importlib
import json
import os
import sys
from pathlib import Path
from types import ModuleType
from typing import Any

import pytest

STANDIN_DIR = Path(__file__).resolve().parent / "picamera2_standin"
SCENARIO_ENV = "PICAMERA2_STANDIN_SCENARIO"


def use_standin(monkeypatch: pytest.MonkeyPatch, **scenario: Any) -> ModuleType:
    """Make ``import picamera2`` give the stand-in, here and in subprocesses, playing ``scenario``."""
    monkeypatch.setenv(SCENARIO_ENV, json.dumps(scenario))
    monkeypatch.syspath_prepend(str(STANDIN_DIR))
    monkeypatch.setenv("PYTHONPATH", os.pathsep.join(p for p in (str(STANDIN_DIR), os.environ.get("PYTHONPATH"))
                                                     if p))
    monkeypatch.setitem(sys.modules, "picamera2", None)  # remembers what was there, restored after the test
    del sys.modules["picamera2"]
    module = importlib.import_module("picamera2")
    assert Path(module.__file__ or "").is_relative_to(STANDIN_DIR), "a real picamera2 shadows the stand-in"
    monkeypatch.setattr(module.Picamera2, "instances", [])
    return module
