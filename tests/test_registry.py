"""How the ids are registered: namespace-free ids, listed under the package by Gymnasium."""

import re

import gymnasium as gym
import numpy as np

import wmr_gym


def _groups(text):
    """``gym.pprint_registry`` output -> {group: [ids]}."""
    groups, name = {}, None
    for line in text.splitlines():
        m = re.fullmatch(r"=+ (\S+) =+", line.strip())
        if m:
            name = m.group(1)
            groups.setdefault(name, [])
        elif name is not None:
            groups[name] += line.split()
    return groups


def test_pprint_registry_lists_every_id_under_the_package():
    groups = _groups(gym.pprint_registry(disable_print=True))
    ours = [*wmr_gym.ENV_IDS, *wmr_gym.GOAL_ENV_IDS, *wmr_gym.SUPERSEDED_ENV_IDS]
    assert sorted(groups["wmr_gym"]) == sorted(ours)
    for name, ids in groups.items():
        if name != "wmr_gym":
            assert not set(ids) & set(ours), (name, ids)


def test_ids_stay_namespace_free_and_make_both_ways():
    for env_id in (*wmr_gym.ENV_IDS, *wmr_gym.GOAL_ENV_IDS):
        spec = gym.spec(env_id)
        assert spec.namespace is None and spec.id == env_id
        assert spec.entry_point.startswith(f"{wmr_gym.ENTRY_POINTS}:")
        env = gym.make(env_id)
        assert type(env.unwrapped).__module__.startswith("wmr_gym.envs.")
        env.close()
        vec = gym.make_vec(env_id, num_envs=2, vectorization_mode="vector_entry_point")
        vec.reset(seed=0)
        vec.step(np.zeros((2, 2), dtype=np.float32))
        vec.close()


def test_a_registered_task_joins_the_group():
    env_id = "WMRTestRegistryTask-v0"
    wmr_gym.register_task(env_id, "wmr_gym.tasks.point_to_pose:PointToPoseTask")
    try:
        assert env_id in _groups(gym.pprint_registry(disable_print=True))["wmr_gym"]
        gym.make(env_id).close()
    finally:
        del gym.registry[env_id]
