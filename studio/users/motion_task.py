"""The motion agent's task: what it observes, what counts as a press, what it is rewarded.

dm_control-style split: this module reads named quantities of a ``Scene`` (free
joints, muscle activations, controller tip, reference point) and advances the 3CC-r
fatigue state; ``studio.users.motion_env.MotionEnv`` is a thin Gymnasium adapter over it
and ``studio.users.rl_user.RLUser`` builds the very same observation inside the core's
forward simulation, so a policy sees identical inputs in training and evaluation.

No torch here: the planner paths import nothing heavy.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from studio.design.task import PRESS_BEHIND, PRESS_DEPTH
from studio.sim import fatigue
from studio.sim.press import touches
from studio.sim.scene import CanvasFrame, Scene
from studio.sim.simulate import control_step, frame_skip

# Observation layout: (name, size). The card of a trained policy stores this.
OBS_LAYOUT: tuple[tuple[str, int], ...] = (
    ("joint_angle", 7),        # free-joint angles mapped from their range to [-1, 1]
    ("joint_velocity", 7),     # free-joint velocities / VEL_SCALE
    ("activation", 32),        # muscle activations in [0, 1]
    ("tip", 3),                # controller tip minus the reference point (world axes) / POS_SCALE
    ("target_rel_tip", 3),     # active target minus controller tip (world axes) / POS_SCALE
)
OBS_SIZE = sum(n for _, n in OBS_LAYOUT)
N_MUSCLES = 32
VEL_SCALE = 5.0      # rad/s that map to 1
POS_SCALE = 0.2      # metres that map to 1
OBS_LIMIT = 10.0     # every observation entry is clipped to [-OBS_LIMIT, OBS_LIMIT]


def obs_layout_json() -> dict:
    """The observation layout as plain data (for a policy's card)."""
    slices, start = [], 0
    for name, n in OBS_LAYOUT:
        slices.append({"name": name, "start": start, "size": n})
        start += n
    return {"size": OBS_SIZE, "terms": slices, "vel_scale": VEL_SCALE, "pos_scale": POS_SCALE,
            "clip": OBS_LIMIT, "action": "32 excitations in [-1, 1], excitation = (a + 1) / 2"}


@dataclass(frozen=True)
class RewardConfig:
    """Reward per control step (section 3.4.3 and 3.7.2 of the method).

    press: bonus for a press. sequence: bonus for completing a sequence (sequence
    variant only). effort_weight: multiplies C_eff (3CC-r). The distance term
    exp(-d) - 1 (d in metres) has no weight, as in the method.
    """

    press: float = 5.0
    sequence: float = 15.0
    effort_weight: float = 0.01


REWARD_TERMS = ("press", "distance", "effort", "sequence")


def action_to_excitation(action: np.ndarray) -> np.ndarray:
    """Policy action in [-1, 1] (clipped) to muscle excitation in [0, 1]."""
    return (np.clip(np.asarray(action, dtype=float), -1.0, 1.0) + 1.0) * 0.5


def excitation_to_action(u: np.ndarray) -> np.ndarray:
    return np.asarray(u, dtype=float) * 2.0 - 1.0


_REST: dict[str, np.ndarray] = {}


def rest_activation(scene: Scene) -> np.ndarray:
    """Activations that hold the rest posture (the planner's static solution, cached per scene).

    Episodes and RL trials start here with fresh muscles, like planner trials, so
    every user's F starts without a spurious offset.
    """
    if scene.hash not in _REST:
        from studio.users.planner import PlannerUser
        _, a = PlannerUser(scene).initial(scene, scene.make_data())
        _REST[scene.hash] = np.asarray(a, dtype=float).copy()
    return _REST[scene.hash].copy()


@dataclass(frozen=True)
class Button:
    """A target button for the motion agent: the canvas plane it lies on, its centre there
    (u, v, metres) and its side (metres). ``position`` is its centre in the world."""

    frame: CanvasFrame
    uv: tuple[float, float]
    size: float

    @property
    def position(self) -> np.ndarray:
        return self.frame.to_world(np.asarray(self.uv))


class MotionTask:
    """Observation, press detection, reward and 3CC-r bookkeeping over one ``Scene``."""

    def __init__(self, scene: Scene, reward: RewardConfig = RewardConfig()):
        self.scene = scene
        self.reward = reward
        lo, hi = scene.joint_range[:, 0], scene.joint_range[:, 1]
        # A left arm is the right arm's exact mirror in x (same joint angles, same muscle
        # lengths): a right-arm policy serves it with the x of every position mirrored.
        self._mirror = np.array([-1.0, 1.0, 1.0]) if scene.body.arm == "left" else np.ones(3)
        self._z_mid = 0.5 * (lo + hi)
        self._z_half = 0.5 * (hi - lo)
        self.frame_skip = frame_skip(scene)

    # -- observation -------------------------------------------------------------------
    def observe(self, data: mujoco.MjData, target: np.ndarray) -> np.ndarray:
        """The 52-entry observation (float32) from the kinematics stored in ``data``.

        Call it after ``mj_step1`` (or ``mj_forward``), as the core does before ``act``.
        """
        s = self.scene
        z = data.qpos[s.free_qpos]
        zdot = data.qvel[s.free_dof]
        tip = data.site_xpos[s.tip_site]
        obs = np.concatenate([
            (z - self._z_mid) / self._z_half,
            zdot / VEL_SCALE,
            data.act[s.muscle_ids],
            self._mirror * (tip - s.reference_point) / POS_SCALE,
            self._mirror * (np.asarray(target, dtype=float) - tip) / POS_SCALE,
        ])
        return np.clip(obs, -OBS_LIMIT, OBS_LIMIT).astype(np.float32)

    # -- episode bookkeeping -----------------------------------------------------------
    def reset(self, data: mujoco.MjData) -> fatigue.FatigueState:
        """Rest posture, activations at its static solution, fresh muscles."""
        s = self.scene
        mujoco.mj_resetData(s.model, data)
        a = rest_activation(s)
        s.set_posture(data, s.rest_z)
        data.act[s.muscle_ids] = a
        mujoco.mj_forward(s.model, data)
        return fatigue.fresh_state(a)

    def physics_step(self, data: mujoco.MjData, excitation: np.ndarray,
                     fstate: fatigue.FatigueState) -> tuple[fatigue.FatigueState, float, np.ndarray]:
        """One control step after the policy's action: ``simulate.control_step``, the one
        that ``simulate.run_segment`` runs for every simulated user.

        ``data`` must hold a completed ``mj_step1``. Returns (fatigue state, C_eff,
        tip position used for the press check).
        """
        fstate, c = control_step(self.scene, data, excitation, fstate, self.frame_skip)
        return fstate, float(c), data.site_xpos[self.scene.tip_site].copy()

    def is_press(self, tip: np.ndarray, button: "Button", previous: np.ndarray | None = None
                 ) -> bool:
        """The evaluation's press (``studio.sim.press``): the tip touching the button's square."""
        return touches(button.frame, button.uv, button.size, PRESS_DEPTH, PRESS_BEHIND, tip,
                       previous)

    def reward_terms(self, tip: np.ndarray, target: np.ndarray, c_eff: float, pressed: bool,
                     sequence_done: bool = False) -> dict[str, float]:
        """Each reward term of one control step; the reward is their sum."""
        d = float(np.linalg.norm(tip - target))
        r = self.reward
        return {"press": r.press if pressed else 0.0,
                "distance": float(np.exp(-d) - 1.0),
                "effort": -r.effort_weight * float(c_eff),
                "sequence": r.sequence if sequence_done else 0.0}
