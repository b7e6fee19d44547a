"""Training of the RL motion agent: behaviour-cloning warm start, then PPO fine-tuning.

(placeholder header; the full module follows)
"""

from __future__ import annotations

import torch
from stable_baselines3 import PPO
from stable_baselines3.common.policies import ActorCriticPolicy
from torch import nn


class TanhMeanPolicy(ActorCriticPolicy):
    """SB3's Gaussian actor-critic with a tanh on the action mean (appendix A.2's 'Tanh').

    The mean lies in (-1, 1); the Gaussian sample is clipped to [-1, 1] by SB3 before
    it reaches the env (and the env clips again), and the excitation is (a + 1) / 2.
    The log-probability is that of the unclipped Gaussian, as in SB3's PPO.
    """

    def _build(self, lr_schedule) -> None:
        super()._build(lr_schedule)
        self.action_net = nn.Sequential(self.action_net, nn.Tanh())


POLICY_KWARGS = dict(net_arch=dict(pi=[256, 256], vf=[256, 256]), activation_fn=nn.LeakyReLU)


def make_model(env, seed: int, log_std_init: float = -1.6, **ppo_kwargs) -> PPO:
    torch.set_num_threads(1)
    kw = dict(n_steps=4000, batch_size=1000, n_epochs=5, learning_rate=5e-5, gamma=0.99,
              gae_lambda=0.95, clip_range=0.2, target_kl=None, verbose=0, device="cpu")
    kw.update(ppo_kwargs)
    return PPO(TanhMeanPolicy, env, seed=seed,
               policy_kwargs=dict(POLICY_KWARGS, log_std_init=log_std_init), **kw)
