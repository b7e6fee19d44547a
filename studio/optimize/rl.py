"""The UI agent (method section 3.4.4, appendix A.1): PPO proposing layouts.

The agent is stable-baselines3 PPO on ``studio.optimize.ui_env.UILayoutEnv``. To fit the
optimizer interface, ``learn()`` runs in a worker thread and the environment hands
each proposed layout to ``suggest`` and waits for ``report``: the driver's objective
then scores it (cached, budgeted, cancellable) like any other method's proposal.
A layout with a repeated cell never leaves the environment (penalty, no simulation).

Appendix A.1 and what this machine's budget changed (tuned by replaying the
exhaustive table of the planner user, which is the objective for trial seed 0;
numbers in docs/optimization.md):

==================  ======================  ============================================
parameter           method (A.1, 3.4.4)     here
==================  ======================  ============================================
policy network      2 x 128, LeakyReLU      same (separate policy and value heads)
features            LayerNorm, 64, LeakyReLU SB3's flattening: with the extractor the
                                            replays reached the optimum less often
                                            (``layer_norm_features=True`` keeps it)
learning rate       linear 1e-4 -> 1e-6     linear 3e-3 -> 1e-5: 1e-4 learns too slowly
                                            for a budget of a few thousand evaluations
gamma, GAE lambda   0, 0                    same (one-step episodes)
total timesteps     1e6                     at most 60,000, and at most ``budget``
                                            distinct simulated layouts
parallel workers    12                      4 environments in one process (DummyVecEnv):
                                            repeated layouts are cache hits, so worker
                                            processes would only add overhead
rollout steps       320 per worker          32 per environment (128 per update)
batch size          960                     32
target KL           0.05                    same
duplicate penalty   "large"                 3 (three buttons): 100 swamps the effort
                                            differences after advantage normalization and
                                            doubled the layouts visited; reward -1 for five
restarts            (none)                  a policy that found no new layout in 1,000
                                            steps has converged; a fresh policy (next
                                            seed) continues on the same cache: a single
                                            run collapses onto one layout after a few
                                            hundred distinct ones
==================  ======================  ============================================
"""

from __future__ import annotations

import queue
import threading
from dataclasses import asdict, dataclass

import numpy as np

from studio.design.task import get_task
from studio.optimize.base import Optimizer
from studio.optimize.objective import LayoutScore


@dataclass(frozen=True)
class UIAgentConfig:
    """PPO settings of the UI agent (see the module docstring for the reasons)."""

    n_envs: int = 4
    n_steps: int = 32
    batch_size: int = 32
    n_epochs: int = 10
    learning_rate_start: float = 3e-3
    learning_rate_end: float = 1e-5
    gamma: float = 0.0
    gae_lambda: float = 0.0
    target_kl: float = 0.05
    clip_range: float = 0.2
    ent_coef: float = 0.0
    hidden: int = 128
    layer_norm_features: bool = False
    features: int = 64
    total_timesteps: int = 60_000
    duplicate_penalty_three: float = 3.0
    patience: int = 1_000


class _Stop(Exception):
    """Raised inside the learner thread to end ``learn()`` early."""


def _converged_callback(agent: "UIAgent", patience: int):
    from stable_baselines3.common.callbacks import BaseCallback

    class Converged(BaseCallback):
        """Stops ``learn()`` when ``patience`` timesteps brought no new layout."""

        converged = False

        def _on_step(self) -> bool:
            if self.num_timesteps - agent._last_new_step >= patience:
                self.converged = True
                return False
            return True

    return Converged()


def _features_extractor():
    import torch
    from stable_baselines3.common.torch_layers import BaseFeaturesExtractor

    class LayerNormExtractor(BaseFeaturesExtractor):
        """Appendix A.1's feature extractor: LayerNorm, then Linear to 64, LeakyReLU."""

        def __init__(self, observation_space, features_dim: int = 64):
            super().__init__(observation_space, features_dim)
            n = int(np.prod(observation_space.shape))
            self.net = torch.nn.Sequential(torch.nn.LayerNorm(n), torch.nn.Linear(n, features_dim),
                                           torch.nn.LeakyReLU())

        def forward(self, obs):
            return self.net(obs)

    return LayerNormExtractor


def build_ppo(env, seed: int, cfg: UIAgentConfig):
    """SB3 PPO with the UI agent's network and schedule, on ``env`` (a VecEnv)."""
    import torch
    from stable_baselines3 import PPO

    torch.set_num_threads(1)
    lr0, lr1 = cfg.learning_rate_start, cfg.learning_rate_end
    policy_kwargs = dict(net_arch=dict(pi=[cfg.hidden, cfg.hidden], vf=[cfg.hidden, cfg.hidden]),
                         activation_fn=torch.nn.LeakyReLU)
    if cfg.layer_norm_features:
        policy_kwargs.update(features_extractor_class=_features_extractor(),
                             features_extractor_kwargs=dict(features_dim=cfg.features))
    return PPO("MlpPolicy", env, learning_rate=lambda p: lr1 + (lr0 - lr1) * p,
               n_steps=cfg.n_steps, batch_size=cfg.batch_size, n_epochs=cfg.n_epochs,
               gamma=cfg.gamma, gae_lambda=cfg.gae_lambda, target_kl=cfg.target_kl,
               clip_range=cfg.clip_range, ent_coef=cfg.ent_coef, policy_kwargs=policy_kwargs,
               seed=seed, verbose=0, device="cpu")


def _batched(base):
    """``base`` (SB3's DummyVecEnv) that hands all its environments' actions of a step to
    ``prefetch`` (as layouts: each environment's ``layout_of`` its action) before stepping
    them one by one, so their layouts are scored together."""

    class BatchedVecEnv(base):
        def __init__(self, env_fns, prefetch):
            super().__init__(env_fns)
            self._prefetch = prefetch

        def step_wait(self):
            self._prefetch([env.layout_of(a) for env, a in zip(self.envs, self.actions)])
            return super().step_wait()

    return BatchedVecEnv


class UIAgent(Optimizer):
    """PPO's proposals, one layout at a time, through the suggest/report interface."""

    name = "rl"
    default_budget = 2500

    @classmethod
    def default_budget_for(cls, space) -> int:
        """Three presses per trial (method-three): 2,500 evaluations (replayed on the
        exhaustive table, 12 of 12 seeds reached the optimum within them); more presses
        (method-five's nine): 800, as an evaluation simulates three times as many."""
        presses = get_task(space.design).presses_per_trial
        return cls.default_budget if presses <= 3 else 800

    def __init__(self, config: UIAgentConfig = UIAgentConfig()):
        super().__init__()
        self.cfg = config
        self._thread: threading.Thread | None = None
        self.timesteps = 0
        self.restarts = 0
        self._seen: set = set()
        self._last_new_step = 0
        self._run_steps = 0

    def configure(self, space, budget, seed) -> None:
        super().configure(space, budget, seed)
        from stable_baselines3.common.vec_env import DummyVecEnv

        from studio.optimize.ui_env import UILayoutEnv

        self._to_driver: queue.Queue = queue.Queue()
        self._to_agent: queue.Queue = queue.Queue()
        self._closing = False
        penalty = self.cfg.duplicate_penalty_three
        self.envs = [UILayoutEnv(self._handoff, design=space.design, duplicate_penalty=penalty)
                     for _ in range(self.cfg.n_envs)]
        env_iter = iter(self.envs)
        self._scored: dict[tuple[int, ...], list[LayoutScore]] = {}
        self.vec = _batched(DummyVecEnv)([lambda: next(env_iter) for _ in self.envs],
                                          self._prefetch)
        self.vec.seed(seed)
        self.model = build_ppo(self.vec, seed, self.cfg)
        self._done_steps = 0
        self.runs: list[dict] = []
        self._thread = threading.Thread(target=self._learn, name="ui-agent-ppo", daemon=True)
        self._thread.start()

    # -- the learner thread -------------------------------------------------------------
    def _prefetch(self, layouts: list[tuple[int, ...]]) -> None:
        """Called by the VecEnv (learner thread) before its environments step: ask the
        driver to score every valid layout of this step at once (one batch on the
        executor); each environment's ``_handoff`` then takes its score."""
        valid = [lay for lay in layouts if len(set(lay)) == len(lay)]
        if not valid:
            return
        self._to_driver.put(("layouts", valid))
        for _ in valid:
            kind, payload = self._to_agent.get()
            if kind == "stop":
                raise _Stop()
            self._scored.setdefault(payload.layout, []).append(payload)

    def _handoff(self, layout: tuple[int, ...]) -> LayoutScore:
        """Called by the env (learner thread): the score of ``layout`` (prefetched for the
        whole step by ``_prefetch``)."""
        scored = self._scored.get(tuple(layout))
        if scored:
            payload = scored.pop(0)
        else:                            # not prefetched: ask for this one alone
            self._to_driver.put(("layouts", [tuple(layout)]))
            kind, payload = self._to_agent.get()
            if kind == "stop":
                raise _Stop()
        if payload.layout not in self._seen:
            self._seen.add(payload.layout)
            self._last_new_step = self.model.num_timesteps
        return payload

    def _learn(self) -> None:
        """PPO until ``total_timesteps``; a policy that stopped finding new layouts for
        ``patience`` steps has converged, and a fresh one (next seed) starts, sharing
        the objective's cache, for the timesteps that remain."""
        try:
            remaining = self.cfg.total_timesteps
            while remaining >= self.cfg.n_envs * self.cfg.n_steps:
                self._last_new_step = 0
                cb = _converged_callback(self, self.cfg.patience)
                seen_before = len(self._seen)
                try:
                    self.model.learn(total_timesteps=remaining, callback=cb)
                finally:
                    self._done_steps += int(self.model.num_timesteps)
                    self.runs.append({"timesteps": int(self.model.num_timesteps),
                                      "new_layouts": len(self._seen) - seen_before,
                                      "converged": bool(cb.converged),
                                      "policy_layout": list(self.policy_layout())})
                remaining -= int(self.model.num_timesteps)
                if not cb.converged:
                    break
                self.restarts += 1
                # Seeds stay below 2**32 (numpy's legacy seeding, which SB3 uses).
                self.model = build_ppo(self.vec, (self.seed + 7919 * self.restarts) % 2**32,
                                       self.cfg)
        except _Stop:
            pass
        except BaseException as exc:  # surfaced to the driver by suggest()
            self._to_driver.put(("error", exc))
            return
        self._to_driver.put(("done", None))

    # -- the optimizer interface --------------------------------------------------------
    def suggest(self, max_n: int = 1) -> list[tuple[int, ...]]:
        kind, payload = self._to_driver.get()
        if kind == "layouts":
            return list(payload)
        if kind == "error":
            raise payload
        return []

    def report(self, layout, score: LayoutScore) -> None:
        super().report(layout, score)
        self._to_agent.put(("score", score))

    def close(self) -> None:
        if self._thread is None:
            return
        self._to_agent.put(("stop", None))
        # Drain until the learner ends: it may be mid-rollout asking for more layouts.
        while self._thread.is_alive():
            try:
                kind, _ = self._to_driver.get(timeout=0.1)
            except queue.Empty:
                continue
            if kind == "layouts":
                self._to_agent.put(("stop", None))
        self._thread.join()
        self._thread = None
        self.timesteps = self._done_steps

    def policy_layout(self) -> tuple[int, ...]:
        """The current policy's greedy layout: the most likely cell of each button (its
        argmax action) from the first observation of an episode (the static layout)."""
        env = self.envs[0]
        action, _ = self.model.predict(env.initial_observation(), deterministic=True)
        return env.layout_of(action)

    def extra(self) -> dict:
        """Timesteps, restarts, each PPO run's greedy layout when it ended, and the final
        policy's (``policy_layout``: the last run's, i.e. the policy when training stopped)."""
        out = {"timesteps": self.timesteps, "restarts": self.restarts, "ppo": asdict(self.cfg),
               "runs": [dict(r) for r in self.runs]}
        if self.runs:
            out["policy_layout"] = list(self.runs[-1]["policy_layout"])
        return out


def score_policy_layouts(extra: dict, peek, evaluate) -> dict:
    """F of each PPO run's greedy layout, and of the final policy's (``policy_effort``).

    peek(layout) -> LayoutScore or None: the objective's score when it costs nothing
    (scored during the run, or a repeated cell). evaluate(layout) -> mean F: scores the
    final policy's layout when the run never did (outside the budget; then
    ``policy_scored_after`` is True). A layout with two buttons in one cell has no F
    (``policy_valid`` False, ``policy_effort`` None).
    """
    out: dict = {"runs": [dict(r) for r in extra.get("runs", [])]}
    for run in out["runs"]:
        s = peek(tuple(run["policy_layout"]))
        run["policy_effort"] = s.effort if s is not None and s.valid else None
        run["policy_valid"] = s is None or s.valid
    if "policy_layout" not in extra:
        return out
    layout = tuple(extra["policy_layout"])
    s = peek(layout)
    out["policy_valid"] = s is None or s.valid
    out["policy_scored_after"] = False
    if s is None:
        out["policy_effort"] = float(evaluate(layout)) if evaluate is not None else None
        out["policy_scored_after"] = evaluate is not None
    else:
        out["policy_effort"] = s.effort if s.valid else None
    if out["runs"]:
        out["runs"][-1]["policy_effort"] = out["policy_effort"]
    return out
