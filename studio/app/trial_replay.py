"""A rollout turned into something to play: frames and muscle colours (figures: ``figures.py``).

Frame k is the state after control step k (time (k + 1) * dt). Four quantities can
colour the muscles: activation (the 3CC-r target load), MF (fatigued fraction),
capacity (1 - MF, what is left of each muscle: the default for a long task) and the
C_eff share, each muscle's part of C_eff(t)^2 = sum_m (MA_m - TL_m)^2, from the MA the
trial's own 3CC-r run kept (``Segment.MA``), so 3CC-r runs once per trial.

A long task (``[task] minutes``, or fatigue acting) also carries its evaluation's
endurance summary (``endurance``, ``summarize_endurance``'s dict) and the strength left
per region at every step (``strength``: shoulder, elbow, wrist; the capacities weighted
by the muscles' maximum forces, ``scene.max_force``, grouped by
``fatigue_sets.MUSCLE_REGION``, as ``Endurance.course`` samples them every 10 s).
A ten-minute trial is 12,000 frames: the replay holds its per-step arrays once, and
``binned`` reduces a series to at most a few hundred points for the figures.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from studio.sim.endurance import region_weights
from studio.sim.scene import Scene
from studio.sim.simulate import Rollout

QUANTITIES = {
    "activation": "activation (fraction of maximum)",
    "MF": "MF, fatigued fraction of motor units",
    "capacity": "capacity 1 - MF (fraction of maximum left, higher is fresher)",
    "share": "share of C_eff (MA - TL)^2 / |MA - TL|^2",
}
LONG_DEFAULT = "capacity"     # the colouring a long task's replay opens with
SHORT_DEFAULT = "activation"  # and every other one

# Viridis anchors (matplotlib's), interpolated linearly.
_VIRIDIS = np.array([
    [68, 1, 84], [72, 40, 120], [62, 74, 137], [49, 104, 142], [38, 130, 142],
    [31, 158, 137], [53, 183, 121], [109, 205, 89], [180, 222, 44], [253, 231, 37]], float)


def colormap(x: np.ndarray) -> np.ndarray:
    """Values in [0, 1] -> uint8 RGB (viridis)."""
    x = np.clip(np.nan_to_num(np.asarray(x, dtype=float)), 0.0, 1.0) * (len(_VIRIDIS) - 1)
    i = np.minimum(np.floor(x).astype(int), len(_VIRIDIS) - 2)
    f = (x - i)[..., None]
    return (_VIRIDIS[i] * (1 - f) + _VIRIDIS[i + 1] * f).round().astype(np.uint8)


def bin_size(n: int, max_points: int) -> int:
    """Steps per bin so that n steps make at most ``max_points`` bins."""
    return max(1, -(-n // max(1, max_points)))


def binned(x: np.ndarray, k: int) -> np.ndarray:
    """The mean of every ``k`` rows of ``x`` (the last bin: what is left)."""
    x = np.asarray(x)
    if k <= 1:
        return x
    n = len(x)
    full = n // k * k
    head = x[:full].reshape(n // k, k, *x.shape[1:]).mean(axis=1)
    if full == n:
        return head
    return np.concatenate([head, x[full:].mean(axis=0, keepdims=True)])


def legend_css(n: int = 10) -> str:
    stops = ", ".join(f"rgb({r},{g},{b})" for r, g, b in colormap(np.linspace(0, 1, n)))
    return f"linear-gradient(to right, {stops})"


@dataclass
class Replay:
    """Per-step series of one rollout, ready to draw."""

    user: str
    task: str
    layout: tuple[int, ...]
    seed: int
    dt: float
    qpos: np.ndarray            # (n, nq)
    c_eff: np.ndarray           # (n,)
    activation: np.ndarray      # (n, 32)
    MF: np.ndarray              # (n, 32)
    share: np.ndarray           # (n, 32)
    press_steps: tuple[int, ...]
    step_button: np.ndarray     # (n,) the button being reached at each step (-1: a rest)
    step_cell: np.ndarray       # (n,) (-1: a rest)
    success: bool
    effort: float
    sequence: tuple[int, ...] = ()      # the presses the trial asked for, in order
    names: tuple[str, ...] = ()         # the buttons' names, in layout order
    body: str = ""                      # the scene's body_hash: whose arm the qpos pose
    strength: np.ndarray | None = None  # (n, 3) strength left per region (REGIONS), fraction
    endurance: dict | None = None       # a long task's endurance summary (None otherwise)
    scales: dict = field(default_factory=dict, repr=False, compare=False)  # colour-scale tops

    @classmethod
    def from_rollout(cls, scene: Scene, controller, rollout: Rollout,
                     names: tuple[str, ...] = (), endurance: dict | None = None) -> "Replay":
        """``endurance``: the trial's evaluation summary (``Evaluation.endurance``); None
        for a trial of the method's kind."""
        act = rollout.series("activation")
        sq = (rollout.series("MA") - np.clip(act, 0, 1)) ** 2
        total = sq.sum(axis=1, keepdims=True)
        share = np.divide(sq, total, out=np.zeros_like(sq), where=total > 1e-18)
        steps_b = np.concatenate([np.full(s.steps, s.button) for s in rollout.segments])
        steps_c = np.concatenate([np.full(s.steps, s.cell) for s in rollout.segments])
        mf = rollout.series("MF")
        return cls(user=rollout.user, task=rollout.task, layout=rollout.layout.cells,
                   seed=rollout.seed, dt=rollout.dt, qpos=rollout.series("qpos"),
                   c_eff=rollout.series("c_eff"), activation=act, MF=mf,
                   share=share, press_steps=tuple(rollout.press_steps),
                   step_button=steps_b, step_cell=steps_c, success=rollout.success,
                   effort=rollout.effort, sequence=tuple(rollout.sequence),
                   names=tuple(names) or tuple(str(i + 1) for i in range(len(rollout.layout))),
                   body=scene.body_hash,
                   strength=(1.0 - mf) @ region_weights(scene) if endurance is not None else None,
                   endurance=endurance)

    @property
    def is_long(self) -> bool:
        """A long task's (or fatigue acting's) replay: it has endurance and strength left."""
        return self.endurance is not None

    @property
    def endurance_s(self) -> float | None:
        """Seconds until the arm gave out (None: it lasted, or not a long task)."""
        return None if self.endurance is None else self.endurance.get("endurance_s")

    @property
    def nbytes(self) -> int:
        """Bytes of the per-step arrays this replay holds."""
        return sum(v.nbytes for v in vars(self).values() if isinstance(v, np.ndarray))

    @property
    def n(self) -> int:
        return len(self.c_eff)

    @property
    def duration(self) -> float:
        return self.n * self.dt

    def times(self) -> np.ndarray:
        return (np.arange(self.n) + 1) * self.dt

    def frame_at(self, t: float) -> int:
        """The frame shown at time t seconds (clamped)."""
        return int(np.clip(round(t / self.dt) - 1, 0, self.n - 1))

    def quantity(self, name: str, rows=slice(None)) -> np.ndarray:
        """A quantity's (n, 32) series, or its ``rows`` (a frame, a slice): capacity is
        computed from MF for the rows asked, never kept."""
        if name not in QUANTITIES:
            raise KeyError(f"unknown quantity {name!r}; expected one of {', '.join(QUANTITIES)}")
        if name == "capacity":
            return 1.0 - self.MF[rows]
        return getattr(self, name)[rows]

    def scale(self, name: str) -> float:
        """Top of the colour scale for a quantity over the whole rollout (1 for the share
        and the capacity, fractions that reach 1)."""
        if name in ("share", "capacity"):
            return 1.0
        if name not in self.scales:
            self.scales[name] = float(np.max(self.quantity(name)))
        top = self.scales[name]
        return top if top > 1e-12 else 1.0

    def muscle_colors(self, frame: int, name: str) -> np.ndarray:
        """(32, 3) uint8 colours of the muscles at a frame."""
        return colormap(self.quantity(name, frame) / self.scale(name))

    def name(self, button: int) -> str:
        """A button's name ('1', '2', ... for the method's designs)."""
        return self.names[button] if 0 <= button < len(self.names) else str(button + 1)

    def presses_before(self, frame: int) -> int:
        return sum(1 for p in self.press_steps if p <= frame)
