import math
import pickle

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import wmr_gym
from wmr_gym.envs.wall_follow import WMRWallFollowEnv

IDS = list(wmr_gym.ENV_IDS)


@pytest.mark.parametrize("env_id", IDS)
@pytest.mark.parametrize("render_mode", [None, "rgb_array", "human"])
def test_gymnasium_check_env(env_id, render_mode):
    env = gym.make(env_id, render_mode=render_mode)
    check_env(env.unwrapped, skip_render_check=False)
    env.close()


@pytest.mark.parametrize("env_id", IDS)
def test_sb3_check_env(env_id):
    from stable_baselines3.common.env_checker import check_env as sb3_check

    env = gym.make(env_id)
    sb3_check(env, warn=True)


def test_string_entry_point_form():
    env = gym.make("wmr_gym:WMRWallFollow-v2")
    assert env.spec.max_episode_steps == 600
    env.reset(seed=1)


def _rollout(env_id, seed, n=120, **kw):
    env = gym.make(env_id, **kw)
    obs, info = env.reset(seed=seed)
    rng = np.random.default_rng(123)
    out = [obs]
    for _ in range(n):
        obs, r, term, trunc, info = env.step(rng.uniform(-0.6, 0.6, 2).astype(np.float32))
        out.append(np.concatenate([obs, [r], info["pose"]]))
        if term or trunc:
            obs, info = env.reset()
    return np.concatenate(out)


@pytest.mark.parametrize("env_id", IDS)
def test_same_seed_same_actions_identical(env_id):
    a = _rollout(env_id, 7, domain_randomization=True)
    b = _rollout(env_id, 7, domain_randomization=True)
    np.testing.assert_array_equal(a, b)
    c = _rollout(env_id, 8, domain_randomization=True)
    assert not np.array_equal(a, c)


@pytest.mark.parametrize("env_id", IDS)
def test_pickle_round_trip(env_id):
    env = gym.make(env_id)
    env.reset(seed=3)
    env.step(env.action_space.sample())
    clone = pickle.loads(pickle.dumps(env))
    a = np.array([0.2, -0.1], dtype=np.float32)
    o1 = env.step(a)[0]
    o2 = clone.step(a)[0]
    np.testing.assert_allclose(o1, o2, atol=1e-5)


def test_async_vector_env_both_ids():
    for env_id in IDS:
        envs = gym.vector.AsyncVectorEnv([lambda i=env_id: gym.make(i) for _ in range(2)])
        obs, _ = envs.reset(seed=0)
        obs, r, term, trunc, info = envs.step(np.zeros((2, 2), dtype=np.float32))
        assert obs.shape[0] == 2 and np.all(np.isfinite(obs))
        envs.close()


def test_sb3_subproc_vec_env_both_ids():
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import SubprocVecEnv

    for env_id in IDS:
        venv = make_vec_env("wmr_gym:" + env_id, n_envs=2, seed=0, vec_env_cls=SubprocVecEnv)
        venv.reset()
        obs, r, done, info = venv.step(np.zeros((2, 2), dtype=np.float32))
        assert obs.shape[0] == 2
        venv.close()


@pytest.mark.parametrize("env_id", IDS)
def test_nan_action_is_an_error_and_out_of_range_is_clipped(env_id):
    env = gym.make(env_id)
    env.reset(seed=0)
    with pytest.raises(ValueError, match="finite"):
        env.step(np.array([np.nan, 0.0], dtype=np.float32))
    _, _, _, _, info = env.step(np.array([5.0, -7.0], dtype=np.float32))
    assert info["action_clipped"]
    np.testing.assert_allclose(info["motor_torque"], [30.0, -30.0])
    with pytest.raises(ValueError, match="shape"):
        env.step(np.zeros(3, dtype=np.float32))


def test_info_contract_and_torque_mapping():
    env = gym.make("WMRPointToPose-v2", torque_limit_nm=10.0)
    _, info = env.reset(seed=0)
    assert "randomization" in info
    _, _, _, _, info = env.step(np.array([0.5, -0.25], dtype=np.float32))
    for key in (
        "pose",
        "pose_estimate",
        "motor_torque",
        "saturated",
        "reward_terms",
        "cost",
        "is_success",
    ):
        assert key in info
    np.testing.assert_allclose(info["motor_torque"], [5.0, -2.5])  # left, right
    assert info["reward_terms"] and math.isfinite(sum(info["reward_terms"].values()))


@pytest.mark.parametrize(
    "kwargs,name",
    [
        ({"load_mass_kg": -1.0}, "load_mass_kg"),
        ({"torque_limit_nm": 45.0}, "torque_limit_nm"),
        ({"sensor_noise": math.nan}, "sensor_noise"),
        ({"command_latency_steps": 1.5}, "command_latency_steps"),
        ({"physics_dt": 0.03}, "physics_dt"),
        ({"domain_randomization": {"gravity": 0.1}}, "gravity"),
    ],
)
def test_bad_options_name_the_option(kwargs, name):
    with pytest.raises(ValueError, match=name):
        gym.make("WMRWallFollow-v2", **kwargs)


def test_bad_render_mode_named():
    with pytest.raises(ValueError, match="render_mode"):
        WMRWallFollowEnv(render_mode="ascii")


def test_unknown_option_and_reset_option_are_errors():
    with pytest.raises(TypeError):
        gym.make("WMRWallFollow-v2", load_kg=20.0)
    env = gym.make("WMRPointToPose-v2")
    with pytest.raises(ValueError, match="colour"):
        env.reset(seed=0, options={"colour": "red"})
    with pytest.raises(ValueError, match="case"):
        env.reset(seed=0, options={"case": "nope"})


def test_rates_declared_and_validated():
    env = gym.make("WMRWallFollow-v2", physics_dt=0.005, control_dt=0.1)
    assert env.unwrapped.metadata["physics_dt"] == 0.005
    assert env.unwrapped.metadata["control_dt"] == 0.1
    assert env.unwrapped.metadata["render_fps"] == 10
    assert env.unwrapped.n_substeps == 20


def test_thesis_cases_selectable():
    env = gym.make("WMRPointToPose-v2")
    _, info = env.reset(seed=0, options={"case": "thesis_load"})
    np.testing.assert_allclose(info["pose"], [0, 0, 0])
    np.testing.assert_allclose(info["goal"], [1.5, 7.0, math.pi / 2])
    assert info["params"]["load_mass_kg"] == 20.0
    env = gym.make("WMRWallFollow-v2")
    _, info = env.reset(seed=0, options={"case": "thesis_2"})
    np.testing.assert_allclose(info["pose"], [5.0, 0.0, 0.0])


def test_domain_randomization_reported_and_reproducible():
    env = gym.make("WMRPointToPose-v2", domain_randomization=True)
    _, i1 = env.reset(seed=5)
    _, i2 = env.reset(seed=5)
    _, i3 = env.reset(seed=6)
    assert i1["randomization"] == i2["randomization"] != i3["randomization"]
    assert set(i1["randomization"]) >= {"body_mass_scale", "friction_scale", "radius_left_m"}


def test_command_latency_delays_torque():
    env = gym.make("WMRPointToPose-v2", command_latency_steps=2)
    env.reset(seed=0)
    a = np.array([0.5, 0.5], dtype=np.float32)
    torques = [env.step(a)[4]["motor_torque"][0] for _ in range(3)]
    assert torques == [0.0, 0.0, 15.0]


def test_collision_terminates_with_cost():
    env = gym.make("WMRWallFollow-v2", sensor_noise=0.0)
    env.reset(seed=0, options={"case": "thesis_1"})
    info = {}
    for _ in range(200):  # turn left into the wall at x = -1
        _, _, term, _, info = env.step(np.array([0.2, 0.6], dtype=np.float32))
        if term:
            break
    assert term and info["collision"] and info["cost"] == 1.0 and not info["is_success"]
    assert info["reward_terms"]["collision"] == -10.0


def test_rgb_array_shows_the_robot():
    env = gym.make("WMRWallFollow-v2", render_mode="rgb_array")
    env.reset(seed=0)
    img = env.render()
    assert img.shape == (640, 640, 3) and img.dtype == np.uint8
    assert len(np.unique(img.reshape(-1, 3), axis=0)) > 4
    env.close()


def test_reference_distance_reset_option():
    env = WMRWallFollowEnv()
    obs, info = env.reset(seed=0, options={"reference_distance_m": 2.0})
    assert obs[10] == pytest.approx(2.0) and info["reference_distance_m"] == 2.0


def test_sonar_parameters_are_options():
    env = gym.make(
        "WMRWallFollow-v2", sonar={"n_rays": 9, "update_period_s": 0.05, "max_range_m": 6.0}
    )
    env.reset(seed=0)
    specs = env.unwrapped.sonars.specs
    assert all(s.n_rays == 9 and s.update_period_s == 0.05 and s.max_range_m == 6.0 for s in specs)
    with pytest.raises(ValueError, match="colour"):
        gym.make("WMRWallFollow-v2", sonar={"colour": 1})
    with pytest.raises(ValueError, match="dropout_prob"):
        gym.make("WMRWallFollow-v2", sonar={"dropout_prob": 2.0})


def test_reference_distance_option_places_the_start_at_that_distance():
    # the start is drawn for the reference distance asked for, so the reward's true distance
    # error and the sonars' estimate agree at reset (issue 12, item 5)
    env = gym.make("WMRWallFollow-v2", sensor_noise=0.0)
    lay = env.unwrapped.observation_layout
    agree = 0
    for seed in range(40):
        obs, info = env.reset(seed=seed, options={"reference_distance_m": 3.0})
        assert abs(info["distance_error_m"]) <= 0.5 + 0.15  # +/- 0.5 m, heading +/- 20 deg
        if obs[lay["wall_seen"]] > 0.5:
            est = obs[lay["wall_distance_error"]]
            agree += np.sign(est) == np.sign(info["distance_error_m"]) or abs(est) < 0.05
    assert agree >= 35


def test_wall_follow_random_starts_never_touch_a_wall():
    """v1: the random start keeps the body START_CLEARANCE_M off the wall (v0 could start in
    contact: seed 197 collided with a zero action on its first step)."""
    from wmr_gym.tasks.wall_follow import START_CLEARANCE_M

    venv = gym.make_vec("WMRWallFollow-v2", num_envs=64, vectorization_mode="vector_entry_point")
    for seed in (0, 64, 128, 192):
        venv.reset(seed=seed)
        sim = venv.unwrapped.sim
        gap = sim.plant.clearance_bounded(sim.walls, 1.0)
        assert gap.min() >= START_CLEARANCE_M - 1e-9, (seed, int(gap.argmin()), gap.min())
    venv.close()


@pytest.mark.parametrize(
    "name, latest",
    [("WMRWallFollow", "v2"), ("WMRPointToPose", "v3"), ("WMRPointToPoseGoal", "v1")],
)
def test_v0_ids_point_to_the_latest_version(name, latest):
    """v1 changed the dynamics and observation bounds: asking for v0 is Gymnasium's error
    naming the latest version, not a silently different env."""
    with pytest.raises(gym.error.DeprecatedEnv, match=f"{name}-{latest}"):
        with pytest.warns(DeprecationWarning):
            gym.make(f"{name}-v0")
