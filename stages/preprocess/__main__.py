"""``python -m lanepilot.stages.preprocess``: the preprocess stage process (the generic shell, ``transform.py``)."""

from lanepilot.stages.transform import main

if __name__ == "__main__":
    raise SystemExit(main("preprocess"))
