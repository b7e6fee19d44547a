"""A Gymnasium environment for the RL motion agent (a thin adapter over ``MotionTask``)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import gymnasium as gym
import mujoco
import numpy as np
from gymnasium import spaces

from studio.design.geometry import CANVAS, Canvas, Layout
from studio.design.task import CONTROL_DT
from studio.sim.kinematics import solve_ik
from studio.sim.scene import MAX_BUTTONS, Scene, SceneConfig, canvas_frame, get_scene
from studio.users.motion_task import (
    N_MUSCLES,
    OBS_LIMIT,
    OBS_SIZE,
    REWARD_TERMS,
    Button,
    MotionTask,
    RewardConfig,
    action_to_excitation,
)


@dataclass(frozen=True)
class Workspace:
    """Where the motion agent's targets come from when it trains for any button in reach.

    Each episode draws a canvas plane in front of the user (distance, right, up: metres
    from the eyes; tilt: degrees), and each target a point on it (u, v within the
    extents, metres from its centre) with a button side ``size`` (metres), all uniform.
    A point the arm cannot reach (inverse kinematics misses it by more than
    ``reach_tol`` metres) is drawn again.
    """

    distance: tuple[float, float] = (0.40, 0.70)
    right: tuple[float, float] = (-0.15, 0.15)
    up: tuple[float, float] = (-0.25, 0.10)
    tilt: tuple[float, float] = (-15.0, 30.0)
    u: tuple[float, float] = (-0.40, 0.40)
    v: tuple[float, float] = (-0.22, 0.22)
    size: tuple[float, float] = (0.03, 0.12)
    reach_tol: float = 0.005


#: The planner's reaching posture and joint weights (its IK decides what is in reach).
_IK_PREF = np.array((1.2, 1.1, 0.5, 1.1, 0.0, 0.13, 0.0))
_IK_SEEDS = (_IK_PREF, np.array((1.7, 1.3, 1.1, 0.5, 0.0, 0.13, 0.0)))
_IK_WEIGHTS = np.array((1.0, 1.0, 1.0, 1.0, 4.0, 4.0, 4.0))

ENV_ID = "FatigueStudio/ButtonPress-v0"
TRAIN_EPISODE_S = 60.0


class MotionEnv(gym.Env):
    """The myo-sim arm presses buttons that appear at random cells of the canvas.

    One step is one control step of 50 ms (25 physics steps of 2 ms). Episodes start
    at the rest posture with the activations of its static solution and fresh muscles;
    the 3CC-r fatigue state is carried through the whole episode. After each press a
    new button appears, from wherever the arm is: at a random other cell of the
    method's canvas, or (``workspace``, see ``Workspace``) anywhere in reach on a
    canvas plane drawn for the episode, with a random size. An episode is truncated
    after ``episode_s`` seconds (60 s as in the method); it never terminates early.

    ================  ====  ===========================================================
    observation       size  meaning
    ================  ====  ===========================================================
    joint_angle          7  free joints (elv_angle ... flexion), range mapped to [-1, 1]
    joint_velocity       7  free-joint velocities in rad/s divided by 5
    activation          32  muscle activations in [0, 1] (DELT1 ... PQ)
    tip                  3  controller tip minus the reference point 0.58 m ahead of the eye, world axes, metres / 0.2
    target_rel_tip       3  active target minus controller tip, world axes, metres / 0.2
    ================  ====  ===========================================================

    All 52 entries are float32, clipped to [-10, 10].

    ================  ====  ===========================================================
    action            size  meaning
    ================  ====  ===========================================================
    excitation          32  in [-1, 1], clipped, sent to the muscles as (a + 1) / 2
    ================  ====  ===========================================================

    ================  ===========================================================
    reward term       per control step
    ================  ===========================================================
    press             +5 when the tip touches the active button's square on its
                      canvas plane (``studio.sim.press``, the evaluation's rule)
    distance          exp(-d) - 1, d = tip-to-target distance in metres
    effort            -0.01 * C_eff, C_eff = ||MA - TL|| of 3CC-r this step
    sequence          +15 when the last button of a sequence is pressed
                      (sequence variant only; 0 otherwise)
    ================  ===========================================================

    ``info`` carries each term under ``reward_terms`` (they sum to the reward) and
    ``pressed``, ``presses``, ``cell`` (-1 in the workspace), ``distance``, ``c_eff``,
    ``target_age_s`` (seconds the pressed or active target had been shown).

    Sequence variant (``sequence=True``): ``sequence_length`` buttons at distinct
    random cells are all visible, a small target sphere (``scene.show_target``) marks
    the active one, the observation's target is that sphere, and completing the
    sequence earns +15 and starts a new one.
    """

    metadata = {"render_modes": []}

    def __init__(self, scene: Scene | None = None, episode_s: float = TRAIN_EPISODE_S,
                 sequence: bool = False, sequence_length: int = 3,
                 reward: RewardConfig = RewardConfig(), cell_weights: np.ndarray | None = None,
                 workspace: Workspace | None = None):
        super().__init__()
        if not 1 <= sequence_length <= MAX_BUTTONS:
            raise ValueError(f"sequence_length {sequence_length} not in 1..{MAX_BUTTONS}")
        self.scene = scene or get_scene(SceneConfig(button_sizes=(0.10,) * MAX_BUTTONS))
        self.task = MotionTask(self.scene, reward)
        if workspace is not None and sequence:
            raise ValueError("the sequence variant draws cells of the method's canvas; "
                             "expected workspace=None with sequence=True")
        self.workspace = workspace
        self.button: Button | None = None
        self.episode_steps = int(round(episode_s / CONTROL_DT))
        self.sequence = bool(sequence)
        self.sequence_length = int(sequence_length) if sequence else 1
        self.cell_weights = None
        self.set_cell_weights(cell_weights)
        self.observation_space = spaces.Box(-OBS_LIMIT, OBS_LIMIT, (OBS_SIZE,), np.float32)
        self.action_space = spaces.Box(-1.0, 1.0, (N_MUSCLES,), np.float32)
        self.data = self.scene.make_data()
        self._cells_world = self.scene.cells_world()
        self.cells: tuple[int, ...] = ()
        self.active = 0
        self.target = np.zeros(3)
        self.fatigue = None
        self.t = 0
        self.target_t = 0
        self.presses = 0

    # -- targets -----------------------------------------------------------------------
    def set_cell_weights(self, weights) -> None:
        """Relative probability of each of the 18 cells for new targets (None: uniform).

        A curriculum hook: training can show the cells the policy still misses more often.
        """
        if weights is None:
            self.cell_weights = None
            return
        w = np.asarray(weights, dtype=float)
        if w.shape != (CANVAS.n_cells,) or np.any(w < 0) or w.sum() <= 0:
            raise ValueError(f"cell weights must be 18 non-negative numbers, got {weights!r}")
        self.cell_weights = w

    def _draw_cells(self, avoid: int | None) -> tuple[int, ...]:
        n = CANVAS.n_cells
        p = np.ones(n) if self.cell_weights is None else self.cell_weights.copy()
        out: list[int] = []
        for _ in range(self.sequence_length):
            q = p.copy()
            q[out] = 0.0                      # distinct cells within a sequence
            if avoid is not None and not out:
                q[avoid] = 0.0                # never the cell just pressed
            out.append(int(self.np_random.choice(n, p=q / q.sum())))
        return tuple(out)

    def _draw_button(self) -> Button:
        """A target anywhere in reach on this episode's canvas plane (workspace mode)."""
        w, rng = self.workspace, self.np_random
        for _ in range(50):
            uv = (float(rng.uniform(*w.u)), float(rng.uniform(*w.v)))
            b = Button(self._frame, uv, float(rng.uniform(*w.size)))
            errors = [solve_ik(self.scene, b.position, z0, _IK_PREF, data=self._ik_data,
                               joint_weights=_IK_WEIGHTS).error for z0 in _IK_SEEDS]
            if min(errors) <= w.reach_tol:
                return b
        return b

    def _draw_canvas(self) -> None:
        w, rng = self.workspace, self.np_random
        c = Canvas(distance=float(rng.uniform(*w.distance)), right=float(rng.uniform(*w.right)),
                   up=float(rng.uniform(*w.up)), tilt=float(rng.uniform(*w.tilt)))
        d = self.scene.make_data()
        self.scene.set_posture(d, self.scene.rest_z)
        self._frame = canvas_frame(self.scene.eye(d), c)

    def _show(self) -> None:
        s, d = self.scene, self.data
        if self.workspace is not None:
            self.button = self._draw_button()
            self.target = self.button.position
            s.show_buttons(d, None)
            s.show_target(d, self.target)
            self.target_t = 0
            return
        cell = self.cells[self.active]
        self.button = Button(s.frame, CANVAS.cell_uv(cell), float(s.button_sizes[0]))
        self.target = self._cells_world[cell].copy()
        layout = Layout(self.cells)
        if self.sequence:
            s.show_buttons(d, layout)
            s.show_target(d, self.target)
        else:
            s.show_buttons(d, layout, only=0)
            s.show_target(d, None)
        self.target_t = 0

    # -- Gymnasium API -----------------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        self.fatigue = self.task.reset(self.data)
        if self.workspace is not None:
            self._ik_data = self.scene.make_data()
            self._draw_canvas()
            self.cells, self.active = (-1,), 0
        else:
            self.cells, self.active = self._draw_cells(None), 0
        self._show()
        self._tip = self.scene.tip(self.data)
        self.t, self.presses = 0, 0
        mujoco.mj_step1(self.scene.model, self.data)
        return self.task.observe(self.data, self.target), {"cell": self.cells[0]}

    def step(self, action):
        u = action_to_excitation(action)
        self.fatigue, c_eff, tip = self.task.physics_step(self.data, u, self.fatigue)
        self.t += 1
        self.target_t += 1
        target, cell, age = self.target, self.cells[self.active], self.target_t * CONTROL_DT
        pressed = self.task.is_press(tip, self.button, self._tip)
        self._tip = tip
        done_seq = False
        if pressed:
            self.presses += 1
            self.active += 1
            if self.active == len(self.cells):
                done_seq = self.sequence
                self.cells = (-1,) if self.workspace is not None else self._draw_cells(
                    self.cells[-1])
                self.active = 0
            self._show()
        terms = self.task.reward_terms(tip, target, c_eff, pressed, done_seq)
        reward = float(sum(terms[k] for k in REWARD_TERMS))
        mujoco.mj_step1(self.scene.model, self.data)
        obs = self.task.observe(self.data, self.target)
        truncated = self.t >= self.episode_steps
        info = {"reward_terms": terms, "pressed": pressed, "presses": self.presses, "cell": cell,
                "distance": float(np.linalg.norm(tip - target)), "c_eff": c_eff,
                "target_age_s": age}
        return obs, reward, False, truncated, info


def register() -> str:
    """Register the env with Gymnasium (idempotent); returns its id."""
    if ENV_ID not in gym.registry:
        gym.register(ENV_ID, entry_point="studio.users.motion_env:MotionEnv")
    return ENV_ID
