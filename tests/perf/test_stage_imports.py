"""No stage loads a heavy library on its way to its first frame: each stage's modules, imported in a fresh
interpreter, leave numpy, OpenCV, scipy, matplotlib, cryptography, mcap and filterpy out of
``sys.modules``, except where the stage needs one for its first frame (``NEEDED``, with the reason).
The hub, the serial stage and the launcher of ``lanepilot run`` carry no pixels and load none of them
(numpy alone is about 14 MB of memory and 0.1 s of start-up a process).

A stage's path to its first frame is its ``python -m`` module (the wiring table's), the step it builds,
and for capture the frame sources the suite and the simulator read. Each of those libraries costs
0.2-1 s of start-up on two cores; a stage that needs one for its first frame would belong in this list
with the reason, not pass silently. Not timed: it fails on what is imported, never on how long it took.
"""

from __future__ import annotations

import importlib.util
import json
import subprocess
import sys

import pytest

from lanepilot.bus.wiring import HUB, PIPELINE, ProcessSpec

HEAVY = ("numpy", "cv2", "scipy", "matplotlib", "cryptography", "mcap", "filterpy")
PIXELS = {"numpy", "cv2"}
NEEDED = {"capture": PIXELS, "preprocess": PIXELS, "hough": PIXELS, "tracking": {"numpy", "filterpy", "scipy"}}
"""Capture, preprocess and hough work on pixels. Tracking's Kalman filters are filterpy's (a project
dependency, kept rather than a copy by hand), and filterpy loads numpy and scipy as it is imported;
the tracker needs them for its first frame."""
CAPTURE_SOURCES = ("lanepilot.stages.capture.memory", "lanepilot.stages.capture.synthetic")
"""Imported when the source opens (``sources.open_source``), before the first frame."""
PROBE = """
import importlib, json, sys
for name in sys.argv[1:]:
    importlib.import_module(name)
print(json.dumps(sorted({m.partition(".")[0] for m in sys.modules})))
"""


def _first_frame_modules(spec: ProcessSpec) -> list[str]:
    found = importlib.util.find_spec(spec.module)
    assert found is not None, spec.module
    is_package = found.submodule_search_locations is not None
    modules = [f"{spec.module}.__main__" if is_package else spec.module]
    if spec.step is not None:
        modules.append(spec.step.partition(":")[0])
    if spec.name == "capture":
        modules += CAPTURE_SOURCES
    return modules


def _loaded(modules: list[str]) -> set[str]:
    result = subprocess.run([sys.executable, "-c", PROBE, *modules], capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stderr[-3000:]
    return set(json.loads(result.stdout.strip().splitlines()[-1]))


@pytest.mark.parametrize("spec", [HUB, *PIPELINE], ids=lambda s: s.name)
def test_a_stage_starts_without_heavy_libraries(spec: ProcessSpec) -> None:
    loaded = _loaded(_first_frame_modules(spec))
    assert "zenoh" in loaded, "the probe imported the stage"
    heavy = loaded & set(HEAVY) - NEEDED.get(spec.name, set())
    assert not heavy, f"{spec.name} loads {sorted(heavy)} before its first frame"


def test_lanepilot_run_builds_its_parser_and_launcher_without_heavy_libraries() -> None:
    """Every ``lanepilot run`` builds the whole command line (every tool's options) before it spawns."""
    result = subprocess.run([sys.executable, "-c", "from lanepilot.cli import build_parser; build_parser()\n"
                             + PROBE, "lanepilot.launch.launcher", "lanepilot.launch.monitor"],
                            capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stderr[-3000:]
    loaded = set(json.loads(result.stdout.strip().splitlines()[-1]))
    assert "zenoh" in loaded, "the probe imported the launcher"
    assert not loaded & set(HEAVY), f"the launcher loads {sorted(loaded & set(HEAVY))}"


def test_the_probe_sees_a_heavy_library_when_one_is_imported() -> None:
    assert "mcap" in _loaded(["lanepilot.stages.hough.step", "mcap"])
