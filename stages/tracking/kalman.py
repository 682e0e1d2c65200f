"""A linear Kalman filter with numpy alone: the predict and update of ``filterpy.kalman.KalmanFilter``.

The tracker uses nothing of filterpy but this class's ``predict`` and ``update``, and those are numpy;
importing filterpy, though, loads its whole ``kalman`` package and its ``stats`` and ``common``
helpers, which import scipy (``scipy.linalg``, ``scipy.stats``): about a second of the tracking
stage's start-up, before its first frame, for the log-likelihood, discretisation and block helpers we
never call. This class does the same arithmetic in the same order (the Joseph-form covariance update
included), so its states match filterpy's to the bit; ``tests/perf/test_kalman_equivalence.py`` holds it to that.
"""

from __future__ import annotations

import numpy as np


class KalmanFilter:
    """State ``x`` (dim_x, 1), covariance ``P``, transition ``F``, process noise ``Q``, measurement
    function ``H`` and noise ``R``, with filterpy's defaults (zero state, identity matrices, zero ``H``)."""

    def __init__(self, dim_x: int, dim_z: int) -> None:
        self.dim_z = dim_z
        self.x = np.zeros((dim_x, 1))
        self.P = np.eye(dim_x)
        self.Q = np.eye(dim_x)
        self.F = np.eye(dim_x)
        self.H = np.zeros((dim_z, dim_x))
        self.R = np.eye(dim_z)
        self._identity = np.eye(dim_x)

    def predict(self, Q: np.ndarray | None = None) -> None:
        """x = Fx; P = FPF' + Q (``Q`` for this step only, else ``self.Q``)."""
        self.x = np.dot(self.F, self.x)
        self.P = np.dot(np.dot(self.F, self.P), self.F.T) + (self.Q if Q is None else Q)

    def update(self, z: np.ndarray, R: np.ndarray | None = None) -> None:
        """Fold in measurement ``z`` (dim_z, 1), with noise ``R`` for this step only, else ``self.R``."""
        r = self.R if R is None else R
        h = self.H
        y = z - np.dot(h, self.x)
        pht = np.dot(self.P, h.T)
        k = np.dot(pht, np.linalg.inv(np.dot(h, pht) + r))
        self.x = self.x + np.dot(k, y)
        i_kh = self._identity - np.dot(k, h)
        self.P = np.dot(np.dot(i_kh, self.P), i_kh.T) + np.dot(np.dot(k, r), k.T)
