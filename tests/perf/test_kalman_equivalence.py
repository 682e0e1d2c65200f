"""The tracker's numpy Kalman filter gives filterpy's states to the bit, so dropping filterpy (and the
scipy it loads at start-up) changes no figure the tracking stage produces."""

from __future__ import annotations

import numpy as np
import pytest

from lanepilot.stages.tracking.kalman import KalmanFilter

filterpy_kalman = pytest.importorskip("filterpy.kalman", reason="filterpy is the reference")
STEPS = 300


def _pair(dim_x: int, dim_z: int, rng: np.random.Generator) -> tuple[KalmanFilter, object]:
    ours, theirs = KalmanFilter(dim_x, dim_z), filterpy_kalman.KalmanFilter(dim_x=dim_x, dim_z=dim_z)
    f = np.eye(dim_x) + np.diag(np.ones(dim_x - dim_z), dim_z)
    h = np.hstack([np.eye(dim_z), np.zeros((dim_z, dim_x - dim_z))])
    x0 = rng.normal(size=(dim_x, 1))
    p0 = np.diag(rng.uniform(0.5, 4.0, dim_x))
    for kf in (ours, theirs):
        kf.F, kf.H, kf.x, kf.P = f, h, x0.copy(), p0.copy()
        kf.R = np.eye(dim_z) * 2.0
        kf.Q = np.eye(dim_x) * 0.1
    return ours, theirs


@pytest.mark.parametrize(("dim_x", "dim_z"), [(4, 2), (2, 1)])
def test_every_step_matches_filterpy_to_the_bit(dim_x: int, dim_z: int) -> None:
    rng = np.random.default_rng(dim_x)
    ours, theirs = _pair(dim_x, dim_z, rng)
    for step in range(STEPS):
        q = None if step % 3 else np.diag(rng.uniform(0.01, 1.0, dim_x))
        for kf in (ours, theirs):
            kf.predict() if q is None else kf.predict(Q=q)
        if step % 5:
            z = rng.normal(scale=5.0, size=(dim_z, 1))
            r = None if step % 2 else np.diag(rng.uniform(0.5, 3.0, dim_z))
            for kf in (ours, theirs):
                kf.update(z) if r is None else kf.update(z, R=r)
        assert np.array_equal(ours.x, theirs.x) and np.array_equal(ours.P, theirs.P), f"step {step}"
