"""MuJoCo's muscle force curves, vectorized over muscles.

force = gain * activation + bias, both <= 0 (newtons along the tendon). These
mirror ``mju_muscleGain`` and ``mju_muscleBias`` (tests/test_muscles.py checks they agree) so a
controller can evaluate all 32 muscles in a few numpy operations.
"""

from __future__ import annotations

import numpy as np

_MINVAL = 1e-15


class MuscleParams:
    """Per-muscle constants read once from a compiled model."""

    def __init__(self, model, ids: np.ndarray):
        prm = model.actuator_gainprm[ids, :9]
        self.range_lo, self.range_hi = prm[:, 0], prm[:, 1]
        self.lengthrange = model.actuator_lengthrange[ids].copy()
        acc0 = model.actuator_acc0[ids]
        force = prm[:, 2]
        self.F0 = np.where(force < 0, prm[:, 3] / np.maximum(_MINVAL, acc0), force)
        self.lmin, self.lmax, self.vmax = prm[:, 4], prm[:, 5], prm[:, 6]
        self.fpmax, self.fvmax = prm[:, 7], prm[:, 8]
        bprm = model.actuator_biasprm[ids, :9]   # the passive curve reads biasprm
        self.b_range_lo, self.b_range_hi = bprm[:, 0], bprm[:, 1]
        bforce = bprm[:, 2]
        self.b_F0 = np.where(bforce < 0, bprm[:, 3] / np.maximum(_MINVAL, acc0), bforce)
        self.b_lmax, self.b_fpmax = bprm[:, 5], bprm[:, 7]
        self.b_L0 = (self.lengthrange[:, 1] - self.lengthrange[:, 0]) / np.maximum(
            _MINVAL, self.b_range_hi - self.b_range_lo)
        self.L0 = (self.lengthrange[:, 1] - self.lengthrange[:, 0]) / np.maximum(
            _MINVAL, self.range_hi - self.range_lo)
        # The curves' per-muscle constants, computed once (the same values, every call).
        self._lr0 = self.lengthrange[:, 0].copy()
        self._L0_div = np.maximum(_MINVAL, self.L0)
        self._v_div = np.maximum(_MINVAL, self.L0 * self.vmax)
        self._a = 0.5 * (self.lmin + 1.0)
        self._b = 0.5 * (1.0 + self.lmax)
        self._d1 = np.maximum(_MINVAL, self._a - self.lmin)
        self._d2 = np.maximum(_MINVAL, 1.0 - self._a)
        self._d3 = np.maximum(_MINVAL, self._b - 1.0)
        self._d4 = np.maximum(_MINVAL, self.lmax - self._b)
        self._y = self.fvmax - 1.0
        self._y_div = np.maximum(_MINVAL, self._y)
        self._b_L0_div = np.maximum(_MINVAL, self.b_L0)
        self._bb = 0.5 * (1.0 + self.b_lmax)
        self._bb_div = np.maximum(_MINVAL, self._bb - 1.0)
        self._b_peak = -self.b_F0 * self.b_fpmax

    def normalized_length(self, length: np.ndarray) -> np.ndarray:
        return self.range_lo + (length - self._lr0) / self._L0_div

    # The piecewise curves pick their branch with nested np.where, last branch first, which
    # selects exactly what np.select over the branches in order would (and costs less).
    def gain(self, length: np.ndarray, velocity: np.ndarray) -> np.ndarray:
        L = self.normalized_length(length)
        V = velocity / self._v_div
        lmin, lmax, a, b = self.lmin, self.lmax, self._a, self._b
        x1 = (L - lmin) / self._d1
        x2 = (1.0 - L) / self._d2
        x3 = (L - 1.0) / self._d3
        x4 = (lmax - L) / self._d4
        FL = np.where(L <= b, 1.0 - 0.5 * x3 * x3, 0.5 * x4 * x4)
        FL = np.where(L <= 1.0, 1.0 - 0.5 * x2 * x2, FL)
        FL = np.where(L <= a, 0.5 * x1 * x1, FL)
        FL = np.where((L < lmin) | (L > lmax), 0.0, FL)
        y = self._y
        FV = np.where(V <= y, self.fvmax - (y - V) ** 2 / self._y_div, self.fvmax)
        FV = np.where(V <= 0.0, (V + 1.0) ** 2, FV)
        FV = np.where(V <= -1.0, 0.0, FV)
        return -self.F0 * FL * FV

    def bias(self, length: np.ndarray) -> np.ndarray:
        L = self.b_range_lo + (length - self._lr0) / self._b_L0_div
        b = self._bb
        x_lo = (L - 1.0) / self._bb_div
        x_hi = (L - b) / self._bb_div
        out = np.where(L <= b, self._b_peak * 0.5 * x_lo * x_lo, self._b_peak * (0.5 + x_hi))
        return np.where(L <= 1.0, 0.0, out)
