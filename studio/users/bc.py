"""Behaviour cloning of the motion policy from the planner user (a warm start for PPO).

The planner (IK + minimum-jerk path + inverse dynamics + static optimization) is a
feedback controller: given the arm's state it returns excitations that bring the
tip onto the active button. ``PlannerExpert`` runs it in the shadow of the
environment, so it labels every state the env visits, whoever drives the arm.

``dagger`` aggregates data over rounds (Ross et al. 2011): round 0 is driven by
the planner itself (with exploration noise); in later rounds the cloned policy
drives with probability 1 - beta per step while the planner keeps labelling, so
the data covers the states that the policy's own mistakes lead to. After each
round the policy mean is refit by least squares (MSE on the tanh-squashed mean).
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Callable

import numpy as np

from studio.sim.simulate import Target
from studio.users.motion_env import MotionEnv
from studio.users.motion_task import excitation_to_action
from studio.users.planner import PlannerConfig, PlannerUser

QUICK_S = 4.0   # a target counts as a success when pressed within 4 s (as in the cost map)


class PlannerExpert:
    """The planner user (without motor noise) labelling the states of a ``MotionEnv``."""

    def __init__(self, env: MotionEnv,
                 config: PlannerConfig = PlannerConfig(noise=0.0, aim_sd=0.0)):
        self.env = env
        self.planner = PlannerUser(env.scene, config)
        self._scratch = env.scene.make_data()
        self._rng = np.random.default_rng(0)   # unused: the labelling planner has no noise
        self.state = None

    def reset(self) -> None:
        """Call after ``env.reset``: a fresh planner state aimed at the env's first target."""
        s = self.env.scene
        state, _ = self.planner.initial(s, self._scratch)
        self.state, _ = self.planner.start(s, self.env.data, state, self._target(), self._rng)

    def retarget(self) -> None:
        """Call after a step that pressed: aim at the env's new target from here."""
        self.state, _ = self.planner.start(self.env.scene, self.env.data, self.state,
                                           self._target(), self._rng)

    def _target(self) -> Target:
        """The env's active button as the planner sees a target."""
        b = self.env.button
        return Target(b.position, b.size, b.frame)

    def label(self) -> np.ndarray:
        """The planner's action (in [-1, 1]) for the env's current state; advances its clock."""
        u, self.state = self.planner.act(self.env.scene, self.env.data, self.state, self._rng)
        return excitation_to_action(u)


@dataclass
class Batch:
    obs: np.ndarray       # (n, 52) float32
    action: np.ndarray    # (n, 32) float32, the planner's label
    presses: int
    targets: int
    quick: int            # targets pressed within 4 s
    driver_policy: float  # fraction of steps the learner drove
    reward: float         # mean env reward per step


def collect(env: MotionEnv, steps: int, seed: int, beta: float = 1.0,
            policy: Callable[[np.ndarray], np.ndarray] | None = None,
            noise: float = 0.1, progress: Callable[[int], None] | None = None) -> Batch:
    """Roll out ``steps`` control steps, labelling each visited state with the planner.

    With probability ``beta`` per step (and always when ``policy`` is None) the
    planner's action drives, else ``policy(obs)``; ``noise`` is the std of Gaussian
    exploration noise added to the driving action (in action units).
    """
    rng = np.random.default_rng([seed, 17])
    expert = PlannerExpert(env)
    X = np.empty((steps, env.observation_space.shape[0]), np.float32)
    Y = np.empty((steps, env.action_space.shape[0]), np.float32)
    obs, _ = env.reset(seed=int(rng.integers(2**31)))
    expert.reset()
    presses = targets = quick = driven = 0
    reward = 0.0
    for k in range(steps):
        a_exp = expert.label()
        X[k], Y[k] = obs, a_exp
        if policy is None or rng.random() < beta:
            a = a_exp
        else:
            a = policy(obs)
            driven += 1
        if noise > 0:
            a = a + noise * rng.standard_normal(a.shape)
        obs, r, _, truncated, info = env.step(np.clip(a, -1, 1).astype(np.float32))
        reward += r
        age = info["target_age_s"]
        if info["pressed"]:
            presses += 1
            expert.retarget()
            if age <= QUICK_S + 1e-9:          # pressed in time
                targets += 1
                quick += 1
        elif abs(age - QUICK_S) < 1e-9:       # 4 s passed without a press
            targets += 1
        if truncated:
            obs, _ = env.reset(seed=int(rng.integers(2**31)))
            expert.reset()
        if progress and (k + 1) % 500 == 0:
            progress(k + 1)
    return Batch(X, Y, presses, max(targets, 1), quick, driven / max(steps, 1),
                 reward / max(steps, 1))


def fit_actor(policy, X: np.ndarray, Y: np.ndarray, epochs: int, seed: int,
              lr: float = 1e-3, batch_size: int = 256,
              log: Callable[[str], None] | None = None) -> float:
    """Fit an SB3 ActorCriticPolicy's action mean to Y by MSE; returns the final loss.

    Only the actor (policy_net + action_net) is trained; the critic and log_std stay.
    """
    import torch

    g = torch.Generator().manual_seed(seed)
    params = (list(policy.mlp_extractor.policy_net.parameters())
              + list(policy.action_net.parameters()))
    opt = torch.optim.Adam(params, lr=lr)
    Xt, Yt = torch.as_tensor(X), torch.as_tensor(Y)
    n = len(Xt)
    loss_avg = float("nan")
    sched = torch.optim.lr_scheduler.CosineAnnealingLR(opt, T_max=max(1, epochs * (n // batch_size + 1)))
    policy.train()
    for ep in range(epochs):
        perm = torch.randperm(n, generator=g)
        total = 0.0
        for i in range(0, n, batch_size):
            idx = perm[i:i + batch_size]
            latent = policy.mlp_extractor.forward_actor(policy.extract_features(
                Xt[idx], policy.pi_features_extractor))
            loss = torch.mean((policy.action_net(latent) - Yt[idx]) ** 2)
            opt.zero_grad()
            loss.backward()
            opt.step()
            sched.step()
            total += float(loss.detach()) * len(idx)
        loss_avg = total / n
        if log:
            log(f"bc epoch {ep + 1}/{epochs}: mse {loss_avg:.4f}")
    policy.eval()
    return loss_avg


def actor_numpy(policy):
    """A fast numpy copy of the actor (for driving rollouts during collection)."""
    from studio.users.rl_user import NumpyPolicy
    return NumpyPolicy.from_state_dict(policy.state_dict())


def dagger(policy, env: MotionEnv, round_steps: tuple[int, ...], betas: tuple[float, ...],
           seed: int, epochs: int = 30, noise: float = 0.1,
           on_round: Callable[[dict], None] | None = None,
           progress: Callable[[int], None] | None = None) -> list[dict]:
    """Behaviour cloning with data aggregation; returns one statistics row per round.

    Round r collects ``round_steps[r]`` control steps with the learner driving with
    probability 1 - ``betas[r]`` per step (round 0 should have beta 1: the planner
    drives), adds them to the data set and refits the actor on all data so far.
    """
    X_all, Y_all, stats = [], [], []
    done = 0
    t0 = time.perf_counter()
    for r, (n, beta) in enumerate(zip(round_steps, betas)):
        driver = None if beta >= 1.0 else actor_numpy(policy).mean
        offset = done
        b = collect(env, n, seed=seed * 1000 + r, beta=beta, policy=driver, noise=noise,
                    progress=(lambda k: progress(offset + k)) if progress else None)
        done += n
        X_all.append(b.obs)
        Y_all.append(b.action)
        loss = fit_actor(policy, np.concatenate(X_all), np.concatenate(Y_all), epochs=epochs,
                         seed=seed + r)
        row = {"round": r, "beta": beta, "steps": done, "data": sum(len(x) for x in X_all),
               "quick_press_rate": b.quick / b.targets, "reward_per_step": b.reward,
               "learner_fraction": b.driver_policy, "mse": loss,
               "wall_s": time.perf_counter() - t0}
        stats.append(row)
        if on_round:
            on_round(row)
    return stats
