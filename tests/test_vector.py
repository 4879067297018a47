import re
import sys
import types
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from gymnasium.vector import AutoresetMode

import wmr_gym
from wmr_gym.envs.vector import WMRVectorEnv

IDS = list(wmr_gym.ENV_IDS)
ROOT = Path(__file__).resolve().parent.parent


def make_vec(env_id, n, **kw):
    return gym.make_vec(env_id, num_envs=n, vectorization_mode="vector_entry_point", **kw)


@pytest.mark.parametrize("env_id", IDS)
def test_make_vec_gives_the_native_vector_env(env_id):
    venv = make_vec(env_id, 3)
    assert isinstance(venv.unwrapped, WMRVectorEnv)
    single = gym.make(env_id)
    assert venv.single_observation_space == single.observation_space
    assert venv.single_action_space == single.action_space
    assert venv.observation_space.shape == (3, *single.observation_space.shape)
    assert venv.metadata["autoreset_mode"] == AutoresetMode.NEXT_STEP
    obs, info = venv.reset(seed=0)
    assert venv.observation_space.contains(obs)
    assert info["_pose"].all() and info["pose"].shape == (3, 3)


@pytest.mark.parametrize("env_id", IDS)
def test_sub_env_i_draws_the_episode_of_a_single_env_seeded_seed_plus_i(env_id):
    n, seed = 4, 11
    kw = {"domain_randomization": True}
    venv = make_vec(env_id, n, **kw)
    _, vinfo = venv.reset(seed=seed)
    for i in range(n):
        env = gym.make(env_id, **kw)
        _, info = env.reset(seed=seed + i)
        np.testing.assert_array_equal(vinfo["pose"][i], info["pose"])
        assert vinfo["randomization"]["radius_left_m"][i] == info["randomization"]["radius_left_m"]
        assert (
            vinfo["randomization"]["body_mass_scale"][i] == info["randomization"]["body_mass_scale"]
        )
        u, vu = env.unwrapped, venv.unwrapped
        assert u.world == vu.sim.worlds[i]  # the same room (or arena)
        if "goal" in info:
            np.testing.assert_array_equal(vinfo["goal"][i], info["goal"])


@pytest.mark.parametrize("env_id", IDS)
def test_same_actions_give_the_same_trajectories_as_single_envs(env_id):
    n, seed, steps = 3, 5, 100
    rng = np.random.default_rng(0)
    # gentle torques that keep every robot clear of the walls: forward and back, turning
    t = np.arange(steps) * 0.05
    base = 0.15 * np.sin(2 * np.pi * t / 2.0)[:, None, None]
    actions = (base + rng.normal(0, 0.05, (steps, n, 2))).astype(np.float32)
    kw = {"domain_randomization": True}
    venv = make_vec(env_id, n, **kw)
    venv.reset(seed=seed)
    vposes = []
    for k in range(steps):
        _, _, term, trunc, info = venv.step(actions[k])
        assert not info["collision"].any() and not term.any() and not trunc.any()
        vposes.append(info["pose"].copy())
    for i in range(n):
        env = gym.make(env_id, **kw)
        env.reset(seed=seed + i)
        for k in range(steps):
            *_, info = env.step(actions[k, i])
            assert np.max(np.abs(info["pose"] - vposes[k][i])) < 1e-6, (i, k)
        assert np.hypot(*(info["pose"][:2] - vposes[0][i][:2])) > 0.05  # it moved


def _crash_options(env_id):
    # facing a wall from close by: full torque ends the episode by collision within steps
    if env_id == "WMRWallFollow-v2":
        return {"case": "thesis_1", "start_pose": (0.2, 0.0, np.pi)}
    return {"start_pose": (12.5, 0.0, 0.0), "goal_pose": (0.0, 0.0, 0.0)}


@pytest.mark.parametrize("env_id", IDS)
def test_next_step_autoreset_convention(env_id):
    venv = make_vec(env_id, 2)
    obs0, _ = venv.reset(seed=0, options=_crash_options(env_id))
    full = np.ones((2, 2), dtype=np.float32)
    for _ in range(40):
        obs, rew, term, trunc, info = venv.step(full)
        if term.any():
            break
    assert term.all() and info["collision"].all() and (rew < -5).all()
    last = obs.copy()
    obs, rew, term, trunc, info = venv.step(full)  # ignored: this step resets both
    assert not term.any() and not trunc.any() and (rew == 0).all()
    assert info["_randomization"].all()  # reset entries, masked for the sub-envs reset
    assert not np.allclose(obs, last)
    # the new episodes are drawn (not the crash options): they start away from walls
    assert (info["cost"] < 1).all()


def test_truncation_after_max_episode_steps_then_reset():
    venv = make_vec("WMRPointToPose-v2", 2, max_episode_steps=3)
    venv.reset(seed=0)
    zero = np.zeros((2, 2), dtype=np.float32)
    for _ in range(2):
        *_, term, trunc, _ = venv.step(zero)
        assert not trunc.any()
    *_, term, trunc, info = venv.step(zero)
    assert trunc.all() and not term.any()
    _, rew, term, trunc, info = venv.step(zero)
    assert not trunc.any() and (rew == 0).all() and info["_randomization"].all()
    assert (info["time_s"] == 0).all()


def test_same_step_autoreset_reports_final_observation():
    env_id = "WMRWallFollow-v2"
    venv = make_vec(env_id, 2, autoreset_mode="SameStep")
    assert venv.metadata["autoreset_mode"] == AutoresetMode.SAME_STEP
    venv.reset(seed=0, options=_crash_options(env_id))
    full = np.ones((2, 2), dtype=np.float32)
    for _ in range(40):
        obs, rew, term, trunc, info = venv.step(full)
        if term.any():
            break
    assert term.all() and (rew < -5).all()
    assert info["_final_obs"].all() and info["final_info"]["collision"].all()
    assert not info["collision"].any()  # the returned state is the new episode's
    final = np.stack(info["final_obs"])
    assert not np.allclose(final, obs)


def test_reset_mask_resets_only_those_sub_envs():
    venv = make_vec("WMRPointToPose-v2", 3)
    venv.reset(seed=0)
    for _ in range(5):
        venv.step(np.full((3, 2), 0.3, dtype=np.float32))
    _, info = venv.reset(options={"reset_mask": np.array([False, True, False])})
    assert info["time_s"].tolist() == [0.25, 0.0, 0.25]
    assert info["_randomization"].tolist() == [False, True, False]
    with pytest.raises(ValueError, match="reset_mask"):
        venv.reset(options={"reset_mask": [1, 0]})


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"torque_limit_nm": 50.0}, "torque_limit_nm"),
        ({"load_mass_kg": "heavy"}, "load_mass_kg"),
        ({"control_dt": 0.033}, "control_dt"),
        ({"num_envs": 0}, "num_envs"),
        ({"autoreset_mode": "Disabled"}, "autoreset_mode"),
    ],
)
def test_make_vec_validates_like_make(kwargs, match):
    kw = dict(kwargs)
    n = kw.pop("num_envs", 2)
    with pytest.raises(ValueError, match=match):
        make_vec("WMRPointToPose-v2", n, **kw)


def test_unknown_option_is_a_type_error_as_for_make():
    with pytest.raises(TypeError):
        make_vec("WMRPointToPose-v2", 2, no_such_option=1)


def test_actions_checked():
    venv = make_vec("WMRPointToPose-v2", 2)
    venv.reset(seed=0)
    with pytest.raises(ValueError, match="shape"):
        venv.step(np.zeros((3, 2)))
    with pytest.raises(ValueError, match="finite"):
        venv.step(np.array([[0.0, 0.0], [np.nan, 0.0]]))
    *_, info = venv.step(np.array([[2.0, 0.0], [0.5, 0.5]]))
    assert info["action_clipped"].tolist() == [True, False]


def test_render_rgb_array_one_frame_per_sub_env():
    pytest.importorskip("pygame")
    venv = make_vec("WMRWallFollow-v2", 2, render_mode="rgb_array")
    venv.reset(seed=0)
    venv.step(np.zeros((2, 2), dtype=np.float32))
    frames = venv.render()
    assert len(frames) == 2 and frames[0].shape == (640, 640, 3)
    assert not np.array_equal(frames[0], frames[1])  # two different rooms


def test_sb3_adapter_and_ppo_learn_a_few_steps():
    pytest.importorskip("stable_baselines3")
    import torch
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import VecMonitor, VecNormalize

    from wmr_gym.sb3 import make_sb3_vec_env

    torch.set_num_threads(1)
    venv = make_sb3_vec_env("WMRPointToPose-v2", 8, seed=0)
    assert venv.get_attr("control_dt") == [0.05] * 8
    assert venv.env_is_wrapped(gym.Wrapper) == [False] * 8
    env = VecNormalize(VecMonitor(venv))
    model = PPO("MlpPolicy", env, n_steps=64, batch_size=128, n_epochs=1, seed=0)
    model.learn(2048)
    assert model.num_timesteps == 2048
    assert np.all(np.isfinite(env.obs_rms.mean)) and env.obs_rms.count > 2000


def test_sb3_adapter_terminal_observation_and_seeding():
    pytest.importorskip("stable_baselines3")
    from wmr_gym.sb3 import make_sb3_vec_env

    a = make_sb3_vec_env("WMRWallFollow-v2", 2, seed=3)
    b = make_sb3_vec_env("WMRWallFollow-v2", 2, seed=3)
    np.testing.assert_array_equal(a.reset(), b.reset())
    a.set_options(_crash_options("WMRWallFollow-v2"))
    obs = a.reset()
    for _ in range(40):
        obs, rew, done, infos = a.step(np.ones((2, 2), dtype=np.float32))
        if done.any():
            break
    assert done.all()
    for i in range(2):
        assert infos[i]["collision"] is True and infos[i]["TimeLimit.truncated"] is False
        assert infos[i]["terminal_observation"].shape == (11,)
        assert not np.allclose(infos[i]["terminal_observation"], obs[i])


def _load_docs_task():
    text = (ROOT / "docs" / "adding_a_task.md").read_text()
    code = re.search(r"```python\n(.*?)```", text, re.S).group(1)
    mod = types.ModuleType("corridor_example")
    sys.modules["corridor_example"] = mod
    exec(compile(code, "docs/adding_a_task.md", "exec"), mod.__dict__)
    return mod


def test_the_documented_third_task_is_one_module_and_one_line():
    _load_docs_task()
    env = gym.make("WMRCorridor-v0")
    check_env(env.unwrapped, skip_render_check=True)
    obs, _ = env.reset(seed=0)
    assert env.unwrapped.observation_layout["speed"] == 4
    total = 0.0
    lay = env.unwrapped.observation_layout
    for _ in range(200):
        # steer by the named observations: back to the centre line, heading along it
        turn = 0.5 * (obs[lay["sin_theta_est"]] + 0.5 * obs[lay["y_est"]])
        a = np.clip([0.2 + turn, 0.2 - turn], -1, 1).astype(np.float32)
        obs, r, term, trunc, info = env.step(a)
        total += r
        if term or trunc:
            break
    assert info["is_success"] and total > 5  # steered through the corridor
    venv = make_vec("WMRCorridor-v0", 8, load_mass_kg=20.0)
    obs, _ = venv.reset(seed=0)
    assert obs.shape == (8, 6)
    venv.step(np.full((8, 2), 0.3, dtype=np.float32))


@pytest.mark.parametrize("env_id", IDS)
def test_single_env_info_is_the_vector_info_of_its_row(env_id):
    from wmr_gym.envs.base import row_info

    env = gym.make(env_id)
    env.reset(seed=2)
    for _ in range(30):
        *_, info = env.step(np.array([0.4, -0.2], dtype=np.float32))
    sim = env.unwrapped.sim
    ref = row_info(sim.info_arrays(), 0)
    mine = sim.info_row(0)
    assert set(mine) == set(ref)
    for key, val in ref.items():
        np.testing.assert_array_equal(mine[key], val, err_msg=key)
        assert type(mine[key]) is type(val), key


@pytest.mark.parametrize("env_id", IDS)
def test_random_steps_stay_inside_the_declared_spaces(env_id):
    venv = make_vec(env_id, 16, domain_randomization=True)
    obs, _ = venv.reset(seed=1)
    venv.action_space.seed(1)
    for _ in range(200):
        obs, rew, term, trunc, info = venv.step(venv.action_space.sample())
        assert venv.observation_space.contains(obs)
        assert np.all(np.isfinite(rew)) and rew.dtype == np.float64
        assert term.dtype == bool and trunc.dtype == bool


def test_vector_env_pickles_and_continues_identically():
    import pickle

    venv = make_vec("WMRPointToPose-v2", 4)
    venv.reset(seed=3)
    a = np.full((4, 2), 0.2, dtype=np.float32)
    for _ in range(5):
        venv.step(a)
    clone = pickle.loads(pickle.dumps(venv.unwrapped))
    for _ in range(20):
        o1, r1, *_ = venv.step(a)
        o2, r2, *_ = clone.step(a)
        np.testing.assert_array_equal(o1, o2)
        np.testing.assert_array_equal(r1, r2)


def test_episode_metrics_sum_the_reward_terms_and_reach_the_logger():
    pytest.importorskip("stable_baselines3")
    import torch
    from stable_baselines3 import PPO

    from wmr_gym.sb3 import EnvMetricsCallback, make_sb3_vec_env

    venv = make_sb3_vec_env("WMRWallFollow-v2", 2, seed=0)
    venv.set_options(_crash_options("WMRWallFollow-v2"))
    venv.reset()
    total = np.zeros(2)
    for _ in range(40):
        _, rew, done, infos = venv.step(np.ones((2, 2), dtype=np.float32))
        total += rew
        if done.any():
            break
    assert done.all()
    for i in range(2):
        m = infos[i]["episode_metrics"]
        terms = sum(v for k, v in m.items() if k.startswith("reward/"))
        assert terms == pytest.approx(total[i], rel=1e-5)  # the terms add up to the return
        assert m["collided"] == 1.0 and m["reward/collision"] == -10.0
        assert 0.9 <= m["saturated_fraction"] <= 1.0  # full torque every step
    torch.set_num_threads(1)
    from stable_baselines3.common.logger import KVWriter, Logger

    class Capture(KVWriter):
        def __init__(self):
            self.rows = []

        def write(self, key_values, key_excluded, step=0):
            self.rows.append(dict(key_values))

        def close(self):
            pass

    cap = Capture()
    short = make_sb3_vec_env("WMRPointToPose-v2", 8, seed=0, env_kwargs={"max_episode_steps": 20})
    model = PPO("MlpPolicy", short, n_steps=32, batch_size=128, n_epochs=1, seed=0)
    model.set_logger(Logger(None, [cap]))
    model.learn(32 * 8 * 2, callback=EnvMetricsCallback())
    logged = [r for r in cap.rows if "env/success_rate" in r]
    assert logged, cap.rows
    row = logged[-1]
    assert 0.0 <= row["env/success_rate"] <= 1.0 and 0.0 <= row["env/saturated_fraction"] <= 1.0
    assert "env/reward/approach" in row and "env/cost_per_step" in row


def test_a_robot_never_touches_or_senses_another_sub_envs_walls():
    # thesis_2 runs along one open wall: at full torque robot 0 leaves its 200 m region and
    # drives through where sub-env 1's walls stand; it must neither collide nor see them
    venv = make_vec("WMRWallFollow-v2", 2, sensor_noise=0.0, max_episode_steps=None)
    venv.reset(seed=0, options={"case": "thesis_2"})
    u = venv.unwrapped
    ahead = u.observation_layout["sonar_front"]
    far = 0.0
    for _ in range(300):
        obs, _, term, _, info = venv.step(np.ones((2, 2), dtype=np.float32))
        assert not info["collision"].any() and not term.any()
        assert (obs[:, ahead] == 8.0).all()  # nothing ahead: the thesis wall is beside it
        far = max(far, info["pose"][0, 0])
    assert far > 250.0  # robot 0 crossed sub-env 1's region (its walls at x = 200 +/- 1.1)


def test_partial_reset_keeps_the_other_rows_goals_and_their_seeds():
    venv = make_vec("WMRPointToPose-v2", 3)
    _, info0 = venv.reset(seed=0)
    goals = info0["goal"].copy()
    _, info = venv.reset(seed=5, options={"reset_mask": np.array([True, False, False])})
    np.testing.assert_array_equal(info["goal"][1:], goals[1:])  # not wiped by the reset entry
    assert info["_goal"].all()
    single = gym.make("WMRPointToPose-v2")
    _, ref = single.reset(seed=5)
    np.testing.assert_array_equal(info["goal"][0], ref["goal"])  # row 0 from seed 5 + 0
    with pytest.raises(ValueError, match="first reset"):
        make_vec("WMRPointToPose-v2", 2).reset(options={"reset_mask": np.array([True, False])})


def test_noise_stream_is_not_sub_env_zeros_episode_stream():
    venv = make_vec("WMRWallFollow-v2", 2)
    venv.reset(seed=3)
    u = venv.unwrapped
    a = u.np_random.random(8)
    b = np.random.default_rng(3).random(8)  # what sub-env 0's generator starts with
    assert not np.allclose(a, b)


def test_same_step_reset_rows_do_not_mix_two_episodes_in_info():
    venv = make_vec("WMRWallFollow-v2", 2, autoreset_mode="SameStep")
    venv.reset(seed=0, options=_crash_options("WMRWallFollow-v2"))
    for _ in range(40):
        *_, term, _, info = venv.step(np.ones((2, 2), dtype=np.float32))
        if term.any():
            break
    assert term.all()
    assert not info["_reward_terms"].any() and not info["_is_success"].any()
    assert info["final_info"]["_reward_terms"].all()


@pytest.mark.parametrize(
    "bad",
    [
        np.zeros((2, 1)),
        np.zeros((1, 2)),
        np.array([True, False]),
        np.array([1 + 0j, 0]),
        np.ma.masked_array([0.1, 0.2]),
    ],
)
def test_one_rule_for_actions(bad):
    env = gym.make("WMRPointToPose-v2").unwrapped
    env.reset(seed=0)
    with pytest.raises(ValueError, match="action"):
        env.step(bad)
    env.step([0.1, 0.2])  # a list of two numbers is fine
    env.step(np.array([1, 0]))  # and integers


def test_undeclared_reset_options_are_errors_for_a_new_task():
    _load_docs_task()
    env = gym.make("WMRCorridor-v0")
    with pytest.raises(ValueError, match="start_pose"):
        env.reset(seed=0, options={"start_pose": (5.0, 1.0, 1.0)})


def test_sb3_info_keys_must_be_scalar_entries():
    pytest.importorskip("stable_baselines3")
    from wmr_gym.sb3 import make_sb3_vec_env

    venv = make_sb3_vec_env("WMRPointToPose-v2", 2, seed=0, info_keys=("pose",))
    venv.reset()
    with pytest.raises(ValueError, match="pose"):
        venv.step(np.zeros((2, 2), dtype=np.float32))
    ok = make_sb3_vec_env("WMRPointToPose-v2", 2, seed=0, info_keys=("cost", "collision"))
    ok.reset()
    _, _, _, infos = ok.step(np.zeros((2, 2), dtype=np.float32))
    assert set(infos[0]) == {"cost", "collision"} and isinstance(infos[0]["cost"], float)
