"""Muscle fatigue models, pure numpy (no MuJoCo).

3CC-r (three-compartment controller with rest recovery; Looft et al. 2018): each
muscle's motor units are active (MA), resting (MR) or fatigued (MF), in fractions
of maximum voluntary contraction, with MA + MR + MF = 1. The target load TL is the
muscle's activation. All functions broadcast over leading axes, so one call
advances any batch of rollouts x muscles.

Consumed Endurance (Hincapie-Ramos et al. 2014) maps a relative shoulder load to
Rohmert's endurance time and sums the fraction of it used.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np


@dataclass(frozen=True)
class ThreeCCrParams:
    """Rates in 1/s: F fatigue, R recovery, r rest multiplier, LD/LR development/relaxation."""

    F: float = 0.0146
    R: float = 0.0022
    r: float = 7.5
    LD: float = 10.0
    LR: float = 10.0


#: The method's rates: what every simulation uses unless a caller passes its own.
DEFAULT_PARAMS = ThreeCCrParams()


class FatigueState(NamedTuple):
    """Compartments as fractions of MVC, each of shape (..., n_muscles)."""

    MA: np.ndarray
    MR: np.ndarray
    MF: np.ndarray


def fresh_state(initial_load: np.ndarray) -> FatigueState:
    """Rested muscles already holding ``initial_load`` (MA = TL, MF = 0)."""
    ma = np.clip(np.asarray(initial_load, dtype=float), 0.0, 1.0).copy()
    return FatigueState(ma, 1.0 - ma, np.zeros_like(ma))


def step(state: FatigueState, TL: np.ndarray, dt: float,
         p: ThreeCCrParams | None = None) -> tuple[FatigueState, np.ndarray]:
    """One forward-Euler step of 3CC-r; returns the new state and C_eff = ||MA - TL||_2.

    C_eff is computed from the new MA against this step's TL and reduces over the
    last (muscle) axis. The transfer C is clipped so every compartment stays in [0, 1].
    p: rates (default DEFAULT_PARAMS, read at each call).
    """
    p = DEFAULT_PARAMS if p is None else p
    MA, MR, MF = state
    # np.minimum(np.maximum(x, lo), hi) is np.clip(x, lo, hi), value for value, with less
    # overhead per call (this runs once per control step).
    TL = np.minimum(np.maximum(np.asarray(TL, dtype=float), 0.0), 1.0)
    gap = TL - MA
    below = MA < TL
    C = np.where(below & (MR > gap), p.LD * gap, np.where(below, p.LD * MR, p.LR * gap))
    rR = np.where(MA >= TL, p.r * p.R, p.R)
    # Clip the transfer so that MA and MR stay within [0, 1].
    c_lo = np.maximum(-MA / dt + p.F * MA, -(1.0 - MR) / dt + rR * MF)
    c_hi = np.minimum((1.0 - MA) / dt + p.F * MA, MR / dt + rR * MF)
    C = np.minimum(np.maximum(C, c_lo), np.maximum(c_lo, c_hi))
    dMA = (C - p.F * MA) * dt
    dMF = (p.F * MA - rR * MF) * dt
    MF_new = np.minimum(np.maximum(MF + dMF, 0.0), 1.0)
    # MR + (-C + rR*MF) dt, written as the remainder so the sum stays exactly 1
    # (clipping only removes floating-point round-off at the bounds).
    MR_new = np.minimum(np.maximum(1.0 - (MA + dMA) - MF_new, 0.0), 1.0)
    MA_new = 1.0 - MR_new - MF_new
    new = FatigueState(MA_new, MR_new, MF_new)
    d = MA_new - TL
    return new, np.sqrt(np.add.reduce(d * d, axis=-1))     # np.linalg.norm(d, axis=-1)


class FatigueTrace(NamedTuple):
    """A 3CC-r run over time: compartments (T, ..., n) and C_eff (T, ...)."""

    MA: np.ndarray
    MR: np.ndarray
    MF: np.ndarray
    c_eff: np.ndarray
    final: FatigueState


def run(TL: np.ndarray, dt: float, state: FatigueState | None = None,
        p: ThreeCCrParams | None = None) -> FatigueTrace:
    """3CC-r over a load series TL of shape (T, ..., n_muscles), time on axis 0.

    ``state`` defaults to fresh muscles holding TL[0].
    """
    TL = np.asarray(TL, dtype=float)
    s = fresh_state(TL[0]) if state is None else state
    MA = np.empty_like(TL)
    MR = np.empty_like(TL)
    MF = np.empty_like(TL)
    c_eff = np.empty(TL.shape[:-1])
    for t in range(TL.shape[0]):
        s, c = step(s, TL[t], dt, p)
        MA[t], MR[t], MF[t], c_eff[t] = s.MA, s.MR, s.MF, c
    return FatigueTrace(MA, MR, MF, c_eff, s)


# -- Consumed Endurance ------------------------------------------------------------------

CE_THRESHOLD = 0.15  # below 15 % of maximum strength, Rohmert's curve predicts no fatigue
ROHMERT = (1236.5, 0.618, 72.5)  # endurance s = a / (percent - 15) ** b - c (equation 5)


def rohmert_endurance_time(relative_load: np.ndarray) -> np.ndarray:
    """Endurance time in seconds (equation 5); infinite at or below 15 % of maximum."""
    f = np.asarray(relative_load, dtype=float) * 100.0
    out = np.full(f.shape, np.inf)
    above = f > CE_THRESHOLD * 100.0
    a, b, c = ROHMERT
    out[above] = a / (f[above] - 15.0) ** b - c
    # Near 100 % the curve dips below zero: clamp to a short, positive endurance.
    return np.where(np.isfinite(out), np.maximum(out, 1e-3), out)


def consumed_endurance(relative_load: np.ndarray, dt: float) -> np.ndarray:
    """CE per step in percent (equation 6 applied to each interval of length dt).

    ``relative_load``: shoulder load over maximum, shape (T, ...). Summing the
    result over time gives the total CE of the interaction.
    """
    return dt / rohmert_endurance_time(relative_load) * 100.0
