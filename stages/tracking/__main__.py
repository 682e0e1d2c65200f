"""``python -m lanepilot.stages.tracking``: the tracking stage process (the generic shell, ``stages/transform.py``)."""

from lanepilot.stages.transform import main

if __name__ == "__main__":
    raise SystemExit(main("tracking"))
