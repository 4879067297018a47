"""One check the version tests share: the native vector env's rewards and a reward term equal
the single envs' on the same seeds and actions."""

import gymnasium as gym
import numpy as np
import pytest


def assert_vector_matches_singles(env_id, seeds, actions, term, abs_term=1e-9, **kwargs):
    """Step ``gym.make_vec(env_id, len(seeds), ...)`` and one ``gym.make(env_id)`` per seed
    with the same ``actions`` (one row per step, applied to every robot) until an episode ends;
    rewards agree to 1e-9 and ``info["reward_terms"][term]`` to ``abs_term``. Returns the
    singles' infos of every step (a list of lists), for further checks."""
    venv = gym.make_vec(
        env_id, num_envs=len(seeds), vectorization_mode="vector_entry_point", **kwargs
    )
    venv.reset(seed=list(seeds))
    singles = [gym.make(env_id, **kwargs) for _ in seeds]
    for e, s in zip(singles, seeds, strict=True):
        e.reset(seed=s)
    infos = []
    for a in actions:
        _, rv, tv, uv, iv = venv.step(np.tile(a, (len(seeds), 1)))
        step = []
        for k, e in enumerate(singles):
            _, r, *_rest, info = e.step(a)
            assert rv[k] == pytest.approx(r, abs=1e-9)
            assert iv["reward_terms"][term][k] == pytest.approx(
                info["reward_terms"][term], abs=abs_term
            )
            step.append(info)
        infos.append(step)
        if (tv | uv).any():
            break
    venv.close()
    return infos
