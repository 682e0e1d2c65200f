"""``python -m lanepilot.stages.hough``: the hough stage process (the generic shell, ``stages/transform.py``)."""

from lanepilot.stages.transform import main

if __name__ == "__main__":
    raise SystemExit(main("hough"))
