"""The RL user: a trained PPO motion policy driving the 32 muscles in the core's simulation.

``load_rl_user(scene)`` reads ``models/motion_policy.zip`` (a stable-baselines3 PPO
file) and its card ``models/motion_policy.json``. The policy's actor is copied into
numpy once (torch is imported only then), so each 50 ms control step costs a few
small matrix products. Actions are sampled from the policy's Gaussian with the
``rng`` that the core hands to ``act`` (seeded per segment), so trials differ and
the same seed gives the same numbers.
"""

from __future__ import annotations

import hashlib
import json
import os
from dataclasses import dataclass, replace
from pathlib import Path

import mujoco
import numpy as np

from studio.design.task import CONTROL_DT
from studio.sim.scene import Scene, get_scene, physics_versions
from studio.sim.simulate import Target
from studio.users.errors import UserError
from studio.users.motion_task import (
    OBS_SIZE,
    MotionTask,
    action_to_excitation,
    obs_layout_json,
    rest_activation,
)

# The shipped policy lives in the repository's models/; FATIGUE_STUDIO_MODELS points elsewhere.
MODELS_DIR = Path(os.environ.get("FATIGUE_STUDIO_MODELS")
                  or Path(__file__).resolve().parents[2] / "models")
POLICY_FILE = "motion_policy.zip"
CARD_FILE = "motion_policy.json"
TRAIN_COMMAND = "python -m studio train-motion"
LEAKY_SLOPE = 0.01   # torch.nn.LeakyReLU's default negative slope


def file_hash(path: Path) -> str:
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()[:16]


class NumpyPolicy:
    """The actor of the PPO policy (256x256 LeakyReLU, tanh mean, state-independent std)."""

    def __init__(self, weights: list[tuple[np.ndarray, np.ndarray]], log_std: np.ndarray):
        self.weights = [(np.asarray(w, dtype=np.float64), np.asarray(b, dtype=np.float64))
                        for w, b in weights]
        self.std = np.exp(np.asarray(log_std, dtype=np.float64))

    @classmethod
    def from_state_dict(cls, sd: dict) -> "NumpyPolicy":
        """From an SB3 policy state dict (tensors or arrays)."""
        def arr(k):
            v = sd[k]
            return v.detach().cpu().numpy() if hasattr(v, "detach") else np.asarray(v)
        hidden = sorted({int(k.split(".")[2]) for k in sd
                         if k.startswith("mlp_extractor.policy_net.") and k.endswith(".weight")})
        weights = [(arr(f"mlp_extractor.policy_net.{i}.weight"),
                    arr(f"mlp_extractor.policy_net.{i}.bias")) for i in hidden]
        weights.append((arr("action_net.0.weight"), arr("action_net.0.bias")))
        return cls(weights, arr("log_std"))

    def mean(self, obs: np.ndarray) -> np.ndarray:
        """Mean action in [-1, 1] for one observation (or a batch, last axis = features)."""
        x = np.asarray(obs, dtype=np.float64)
        for w, b in self.weights[:-1]:
            x = x @ w.T + b
            x = np.where(x > 0, x, LEAKY_SLOPE * x)
        w, b = self.weights[-1]
        return np.tanh(x @ w.T + b)

    def sample(self, obs: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """A draw from the Gaussian N(mean, std), clipped to [-1, 1] as SB3 clips it."""
        mu = self.mean(obs)
        return np.clip(mu + self.std * rng.standard_normal(mu.shape), -1.0, 1.0)


def load_policy_file(path: Path) -> NumpyPolicy:
    """The actor of an SB3 PPO zip: its ``policy.pth`` tensors only (imports torch lazily).

    Nothing pickled is loaded (``weights_only``), so the file neither runs code nor
    depends on where the training classes lived when it was saved.
    """
    import io
    import zipfile

    import torch
    torch.set_num_threads(1)
    with zipfile.ZipFile(path) as z, z.open("policy.pth") as f:
        state = torch.load(io.BytesIO(f.read()), map_location="cpu", weights_only=True)
    return NumpyPolicy.from_state_dict(state)


REST_LOWER_S = 1.0   # seconds a rest gives the relaxed arm to sink before its hold
MOTOR_NOISE = 0.05   # SD of the motor noise on excitations: the planner's (PlannerConfig.noise)
COMPETENT_SUCCESS = 0.95   # cost-map success on a body for the card to say the policy serves it


@dataclass(frozen=True)
class RLState:
    target: np.ndarray | None = None   # world point to reach; None while resting
    t: float = 0.0                     # seconds since the target appeared
    rest_until: float | None = None    # during a rest: t at which the arm has sunk (s)


class RLUser:
    """A Controller (see ``studio.sim.simulate``) whose excitations come from a PPO policy.

    ``cache_id`` is the hash of the policy file: evaluations cached for one policy
    are never served for another. By default the user acts with the policy's mean action
    plus the planner's seeded, signal-dependent motor noise (``noise``: SD of the
    multiplicative noise on each excitation), so the exploration noise of training is not
    counted as the user's effort; ``deterministic=False`` samples the policy's Gaussian
    instead (as in training).
    """

    name = "rl"

    def __init__(self, scene: Scene, policy: NumpyPolicy, card: dict, cache_id: str,
                 deterministic: bool = True, noise: float = MOTOR_NOISE):
        self.task = MotionTask(scene)
        self.policy = policy
        self.card = card
        self.cache_id = cache_id
        self.deterministic = deterministic
        self.noise = float(noise)

    def identity(self) -> dict:
        """The policy file's hash and the action rule (for the trial fingerprint)."""
        return {"policy": self.cache_id, "deterministic": bool(self.deterministic),
                "noise": self.noise}

    def initial(self, scene: Scene, data: mujoco.MjData):
        a = rest_activation(scene)
        scene.set_posture(data, scene.rest_z)
        return RLState(), a

    def start(self, scene: Scene, data: mujoco.MjData, state: RLState, target: Target,
              rng: np.random.Generator) -> tuple[RLState, np.ndarray]:
        """The policy reaches for the button's centre; a rest relaxes every muscle."""
        if target.is_rest:
            return RLState(None, 0.0, REST_LOWER_S), target.position
        aim = np.asarray(target.position, dtype=float).copy()
        return RLState(aim), aim

    def act(self, scene: Scene, data: mujoco.MjData, state: RLState,
            rng: np.random.Generator, capacity: np.ndarray | None = None
            ) -> tuple[np.ndarray, RLState]:
        """The policy's excitations; ``capacity`` (fatigue acting) is not an observation of
        this policy: the simulation bounds its excitations by it."""
        nxt = replace(state, t=state.t + CONTROL_DT)
        if state.target is None:
            return np.zeros(len(scene.muscle_ids)), nxt
        obs = self.task.observe(data, state.target)
        a = self.policy.mean(obs) if self.deterministic else self.policy.sample(obs, rng)
        u = action_to_excitation(a)
        if self.noise > 0:
            u = np.clip(u * (1.0 + self.noise * rng.standard_normal(len(u))), 0.0, 1.0)
        return u, nxt

    def rested(self, state: RLState) -> bool:
        return state.rest_until is not None and state.t >= state.rest_until - 1e-9

    def settled(self, state: RLState) -> bool:
        """The policy moves on as soon as it has pressed."""
        return True


def policy_body_hash(scene: Scene) -> str:
    """The body a policy must know to serve this scene: a left arm is its right twin's exact
    mirror (same size and strength), so a right-arm policy serves it, observations mirrored."""
    body = scene.body
    if body.arm == "left":
        return get_scene(replace(scene.config, body=replace(body, arm="right"))).body_hash
    return scene.body_hash


def served_bodies(card: dict) -> set[str]:
    """The bodies a card's policy serves: the one it was trained on, and those it was
    validated on (card['validated_bodies'], success at least COMPETENT_SUCCESS)."""
    served = {card.get("body_hash")}
    served |= {b["body_hash"] for b in card.get("validated_bodies", [])
               if b.get("success", 0.0) >= COMPETENT_SUCCESS}
    return served


def check_versions(card: dict, policy_path: Path) -> None:
    """UserError naming both versions when the card's MuJoCo or myo-sim (those that change a
    body's physics, ``physics_versions()``) differs from the installed one."""
    made = card.get("versions", {})
    for name, here in physics_versions().items():
        if made.get(name) is not None and made[name] != here:
            raise UserError(f"the motion policy in {policy_path} was made with {name} "
                            f"{made[name]}, and {name} {here} is installed; install "
                            f"{name}=={made[name]} (pyproject.toml pins it) or retrain with "
                            f"`{TRAIN_COMMAND}`")


def load_rl_user(scene: Scene, models_dir: str | Path | None = None,
                 deterministic: bool = True, noise: float | None = None) -> RLUser:
    """The shipped RL user; a missing or stale policy raises UserError naming the fix."""
    d = Path(models_dir) if models_dir is not None else MODELS_DIR
    policy_path, card_path = d / POLICY_FILE, d / CARD_FILE
    if not policy_path.is_file() or not card_path.is_file():
        missing = policy_path if not policy_path.is_file() else card_path
        raise UserError(f"no trained motion policy: {missing} is missing; train one with "
                        f"`{TRAIN_COMMAND}`")
    try:
        card = json.loads(card_path.read_text())
    except (OSError, ValueError) as exc:
        raise UserError(f"cannot read the policy card {card_path} ({exc}); retrain with "
                        f"`{TRAIN_COMMAND}`") from None
    check_versions(card, policy_path)
    served = served_bodies(card)
    needed = policy_body_hash(scene)
    if needed not in served:
        b = scene.body
        raise UserError(f"the motion policy in {policy_path} was trained for body "
                        f"{card.get('body_hash')!r} and validated on {len(served) - 1} other(s), "
                        f"not on this {b.arm} arm of scale {b.scale:.3f} and strength "
                        f"{b.strength:g} (body {needed!r}); validate it for the design's "
                        f"people with `{TRAIN_COMMAND} --design FILE --out DIR` (DIR a copy "
                        "of the models directory, then FATIGUE_STUDIO_MODELS=DIR), or retrain")
    layout = card.get("observation_layout", {})
    if layout.get("size") != OBS_SIZE or layout.get("terms") != obs_layout_json()["terms"]:
        raise UserError(f"the motion policy in {policy_path} expects another observation layout; "
                        f"retrain with `{TRAIN_COMMAND}`")
    try:
        policy = load_policy_file(policy_path)
    except Exception as exc:  # a corrupt or foreign zip: one line, not a traceback
        raise UserError(f"cannot load the motion policy {policy_path} ({type(exc).__name__}: "
                        f"{exc}); retrain with `{TRAIN_COMMAND}`") from None
    return RLUser(scene, policy, card, file_hash(policy_path), deterministic,
                  MOTOR_NOISE if noise is None else noise)
