"""Behaviour-cloning warm start for PPO: imitate a classical controller, then fine-tune.

The demonstrator acts in seeded episodes (seeds from 50,000, disjoint from training and
evaluation seeds) with Gaussian noise added to the *executed* action (so that the data also
covers states a little off the demonstrator's path, as in DART), while the label is always the
demonstrator's clean action. The PPO policy's Gaussian mean is then fitted to the labels by
mean-squared error on the VecNormalize-normalised observations, whose statistics are set from
the same data. The critic is not fitted here; :class:`ActorWarmup` keeps the actor frozen for
the first PPO updates so that the critic can catch up before the policy moves.
"""

from __future__ import annotations

import sys
from typing import TYPE_CHECKING, Any, cast

import gymnasium as gym
import numpy as np

if TYPE_CHECKING:
    from stable_baselines3.common.running_mean_std import RunningMeanStd

EXPERTS = {
    "WMRWallFollow-v1": "ThesisWallFollow",
    "WMRWallFollow-v2": "ThesisWallFollow",
    "WMRPointToPose-v1": "PolarPointToPose",
    "WMRPointToPose-v2": "PolarPointToPose",
    "WMRPointToPose-v3": "PolarPointToPose",
}


def collect(
    env_id: str,
    n_transitions: int,
    env_kwargs: dict,
    noise: float = 0.1,
    seed: int = 50_000,
    progress: bool = True,
) -> tuple[np.ndarray, np.ndarray, dict[str, float]]:
    """(observations, demonstrator actions, stats) from noisy demonstrator rollouts."""
    import wmr_gym.controllers as ctl

    if env_id not in EXPERTS:
        raise SystemExit(f"no demonstrator for {env_id}; known: {sorted(EXPERTS)}")
    env = gym.make(env_id, **env_kwargs)
    cls = getattr(ctl, EXPERTS[env_id])
    rng = np.random.default_rng(seed)
    obs_buf: list[np.ndarray]
    act_buf: list[np.ndarray]
    obs_buf, act_buf = [], []
    episodes = successes = 0
    ep = 0
    try:
        from tqdm import tqdm

        bar = tqdm(
            total=n_transitions,
            desc=f"demonstrations ({EXPERTS[env_id]})",
            file=sys.stderr,
            disable=not progress,
        )
    except ImportError:  # pragma: no cover
        bar = None
    while len(obs_buf) < n_transitions:
        expert = cls.from_env(env)
        obs, _ = env.reset(seed=seed + ep)
        ep += 1
        state = None
        while True:
            a, state = expert.predict(obs, state)
            obs_buf.append(obs)
            act_buf.append(a)
            executed = np.clip(a + noise * rng.standard_normal(2), -1, 1).astype(np.float32)
            obs, _, term, trunc, info = env.step(executed)
            if bar:
                bar.update(1)
            if term or trunc or len(obs_buf) >= n_transitions:
                episodes += 1
                successes += bool(info.get("is_success", False))
                break
    if bar:
        bar.close()
    stats = {"episodes": episodes, "success_rate_with_noise": successes / max(episodes, 1)}
    return np.asarray(obs_buf, np.float32), np.asarray(act_buf, np.float32), stats


def pretrain(
    model,
    venv,
    obs: np.ndarray,
    actions: np.ndarray,
    epochs: int = 10,
    batch_size: int = 256,
    lr: float = 1e-3,
    seed: int = 0,
) -> float:
    """Fit the policy mean to the actions; returns the final mean-squared error."""
    import torch
    from stable_baselines3.common.vec_env import VecNormalize

    if isinstance(venv, VecNormalize) and venv.norm_obs:
        obs_rms = cast("RunningMeanStd", venv.obs_rms)  # flat observations: one RunningMeanStd
        obs_rms.mean = obs.mean(0).astype(np.float64)
        obs_rms.var = obs.var(0).astype(np.float64) + 1e-8
        obs_rms.count = float(len(obs))
        x = venv.normalize_obs(obs)
    else:
        x = obs
    policy = model.policy
    params = (
        list(policy.mlp_extractor.policy_net.parameters())
        + list(policy.action_net.parameters())
        + list(policy.features_extractor.parameters())
    )
    opt = torch.optim.Adam(params, lr=lr)
    xt = torch.as_tensor(x, dtype=torch.float32, device=policy.device)
    yt = torch.as_tensor(np.clip(actions, -1, 1), dtype=torch.float32, device=policy.device)
    gen = torch.Generator().manual_seed(seed)
    n = len(xt)
    loss_val = float("nan")
    for _ in range(epochs):
        perm = torch.randperm(n, generator=gen)
        total = 0.0
        for i in range(0, n, batch_size):
            idx = perm[i : i + batch_size]
            mean = policy.get_distribution(xt[idx]).distribution.mean
            loss = torch.mean((mean - yt[idx]) ** 2)
            opt.zero_grad()
            loss.backward()
            opt.step()
            total += float(loss.detach()) * len(idx)
        loss_val = total / n
    return loss_val


def actor_parameters(policy) -> list[Any]:
    return (
        list(policy.mlp_extractor.policy_net.parameters())
        + list(policy.action_net.parameters())
        + [policy.log_std]
    )


def make_actor_warmup(timesteps: int):
    """A callback freezing the actor (and its log-std) for the first ``timesteps``."""
    from stable_baselines3.common.callbacks import BaseCallback

    class ActorWarmup(BaseCallback):
        def _on_training_start(self) -> None:
            self._frozen = True
            for p in actor_parameters(self.model.policy):
                p.requires_grad_(False)

        def _on_step(self) -> bool:
            if self._frozen and self.num_timesteps >= timesteps:
                for p in actor_parameters(self.model.policy):
                    p.requires_grad_(True)
                self._frozen = False
            return True

    return ActorWarmup()
