"""What the version tests share: the superseded id and its successor, made; and the native
vector env's rewards and a reward term equal to the single envs' on the same seeds and
actions."""

import gymnasium as gym
import numpy as np
import pytest

import wmr_gym


def superseded_and_current(old_id, new_id, **kwargs):
    """``(gym.make(old_id), gym.make(new_id))``, after checking that ``new_id`` is a current id,
    ``old_id`` a superseded one, and that making ``old_id`` warns that it is out of date."""
    assert new_id in wmr_gym.ENV_IDS
    assert old_id in wmr_gym.SUPERSEDED_ENV_IDS
    with pytest.warns(DeprecationWarning, match=f"{old_id} is out of date"):
        old = gym.make(old_id, **kwargs)
    return old, gym.make(new_id, **kwargs)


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
