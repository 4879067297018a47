"""WMRPointToPoseGoal-v1: the goal-conditioned point to pose (Dict observation, compute_reward)."""

import math

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import wmr_gym
from wmr_gym.controllers import ThesisPointToPose
from wmr_gym.tasks.point_to_pose_goal import GOAL_INFO_KEYS

GOAL_ID = "WMRPointToPoseGoal-v1"
FLAT_ID = "WMRPointToPose-v2"
REWARD_TYPES = ["sparse", "dense"]
OBS_NAMES = (
    "speed",
    "yaw_rate",
    "x_est",
    "y_est",
    "cos_theta_est",
    "sin_theta_est",
    "last_action_left",
    "last_action_right",
)


def make_vec(env_id, n, **kw):
    return gym.make_vec(env_id, num_envs=n, vectorization_mode="vector_entry_point", **kw)


def lockstep(seed, reward_type, steps=400, **kw):
    """The baseline controller on the flat env, its actions applied to the goal env too (same
    seed): every goal-env transition (obs, reward, terminated, info) and the flat env's, until
    the goal env terminates."""
    flat, goal = gym.make(FLAT_ID, **kw).unwrapped, gym.make(GOAL_ID, reward_type=reward_type, **kw)
    goal = goal.unwrapped
    fobs, finfo = flat.reset(seed=seed)
    gobs, ginfo = goal.reset(seed=seed)
    ctrl = ThesisPointToPose.from_env(flat)
    state = None
    out = {"g": [(gobs, None, False, ginfo)], "f": [(fobs, None, False, finfo)]}
    for _ in range(steps):
        action, state = ctrl.predict(fobs, state)
        fobs, fr, fterm, _, finfo = flat.step(action)
        gobs, gr, gterm, _, ginfo = goal.step(action)
        out["f"].append((fobs, fr, fterm, finfo))
        out["g"].append((gobs, gr, gterm, ginfo))
        if gterm:
            break
    return out


def batch(transitions):
    """Stored transitions (the step's obs, reward, terminated, info) -> arrays."""
    obs = [t[0] for t in transitions]
    return (
        np.stack([o["achieved_goal"] for o in obs]),
        np.stack([o["desired_goal"] for o in obs]),
        np.array([t[1] for t in transitions]),
        np.array([t[2] for t in transitions]),
        [t[3] for t in transitions],
    )


def wrap(a):
    return (a + np.pi) % (2 * np.pi) - np.pi


@pytest.fixture(scope="module")
def episodes():
    """Two seeded lockstep episodes per reward type (the baseline reaches each goal)."""
    return {rt: [lockstep(seed, rt) for seed in (0, 5)] for rt in REWARD_TYPES}


# --- spaces and registration -------------------------------------------------------------------
def test_registered_with_dict_spaces_and_goal_methods():
    assert GOAL_ID in wmr_gym.GOAL_ENV_IDS and GOAL_ID not in wmr_gym.ENV_IDS
    env = gym.make(GOAL_ID)
    space = env.observation_space
    assert isinstance(space, gym.spaces.Dict)
    assert set(space) == {"observation", "achieved_goal", "desired_goal"}
    assert space["observation"].shape == (8,) and space["achieved_goal"].shape == (4,)
    assert space["desired_goal"] == space["achieved_goal"]
    assert env.unwrapped.observation_layout.names == OBS_NAMES
    assert env.action_space == gym.make(FLAT_ID).action_space
    assert env.spec.max_episode_steps == 600
    for name in ("compute_reward", "compute_terminated", "compute_truncated"):
        assert callable(getattr(env.unwrapped, name))
    assert not hasattr(gym.make(FLAT_ID).unwrapped, "compute_reward")  # flat ids unchanged


@pytest.mark.parametrize("reward_type", REWARD_TYPES)
def test_gymnasium_check_env(reward_type):
    check_env(gym.make(GOAL_ID, reward_type=reward_type).unwrapped)


@pytest.mark.parametrize("reward_type", REWARD_TYPES)
def test_sb3_check_env(reward_type):
    from stable_baselines3.common.env_checker import check_env as sb3_check

    # SB3 calls env.compute_reward, which Gymnasium 1.x wrappers do not forward: pass the env
    sb3_check(gym.make(GOAL_ID, reward_type=reward_type).unwrapped, warn=True)


def test_bad_options_and_inputs_are_named_errors():
    with pytest.raises(ValueError, match="reward_type"):
        gym.make(GOAL_ID, reward_type="shaped")
    with pytest.raises(ValueError, match="position_tolerance_m"):
        gym.make(GOAL_ID, position_tolerance_m=-1)
    env = gym.make(GOAL_ID).unwrapped
    g = np.array([1.0, 2.0, 1.0, 0.0], dtype=np.float32)
    with pytest.raises(ValueError, match="copy_info_dict"):
        env.compute_reward(g, g, {})  # what HER passes without copy_info_dict=True
    with pytest.raises(ValueError, match="copy_info_dict"):
        env.compute_reward(np.stack([g, g]), np.stack([g, g]), [{}, {}])
    info = {"v_m_per_s": 0.0, "w_rad_per_s": 0.0, "collision": False}
    with pytest.raises(ValueError, match="achieved_goal"):
        env.compute_reward(g[:3], g, info)
    with pytest.raises(ValueError, match="batch shape"):
        env.compute_reward(np.stack([g] * 3), np.stack([g] * 3), [info, info])
    from wmr_gym.envs.base import WMRGoalEnv

    with pytest.raises(ValueError, match="GoalTask"):
        WMRGoalEnv(task="wmr_gym.tasks.point_to_pose:PointToPoseTask")


# --- the reward, by hand ---------------------------------------------------------------------
def _goal(x, y, deg):
    return np.array([x, y, math.cos(math.radians(deg)), math.sin(math.radians(deg))])


@pytest.mark.parametrize(
    "achieved, v, w, collision, success",
    [
        (_goal(1.0, 2.0, 30.0), 0.0, 0.0, False, True),
        (_goal(1.14, 2.0, 30.0), 0.0, 0.0, False, True),  # 0.14 m < 0.15 m
        (_goal(1.0, 2.16, 30.0), 0.0, 0.0, False, False),  # 0.16 m
        (_goal(1.0, 2.0, 39.0), 0.0, 0.0, False, True),  # 9 deg < 10 deg
        (_goal(1.0, 2.0, 19.0), 0.0, 0.0, False, False),  # 11 deg
        (_goal(1.0, 2.0, 30.0), 0.09, 0.0, False, True),  # stopped: |v| < 0.1 m/s
        (_goal(1.0, 2.0, 30.0), -0.11, 0.0, False, False),
        (_goal(1.0, 2.0, 30.0), 0.0, -0.19, False, True),  # |w| < 0.2 rad/s
        (_goal(1.0, 2.0, 30.0), 0.0, 0.21, False, False),
        (_goal(1.0, 2.0, 30.0), 0.0, 0.0, True, False),  # touching a wall
    ],
)
def test_sparse_reward_and_termination_by_hand(achieved, v, w, collision, success):
    env = gym.make(GOAL_ID).unwrapped
    desired = _goal(1.0, 2.0, 30.0)
    info = {"v_m_per_s": v, "w_rad_per_s": w, "collision": collision}
    assert env.compute_reward(achieved, desired, info) == (0.0 if success else -1.0)
    assert env.compute_terminated(achieved, desired, info) == success
    assert env.compute_truncated(achieved, desired, info) == False  # noqa: E712


def test_dense_reward_by_hand_and_tolerance_options():
    env = gym.make(GOAL_ID, reward_type="dense").unwrapped
    info = {"v_m_per_s": 0.0, "w_rad_per_s": 0.0, "collision": False}
    # 3-4-5 triangle, opposite headings: 5 m + 0.5 m * chord 2
    assert env.compute_reward(_goal(3, 4, 90), _goal(0, 0, -90), info) == pytest.approx(-6.0)
    # 90 deg apart: chord sqrt(2)
    r = env.compute_reward(_goal(1, 1, 0), _goal(1, 1, 90), info)
    assert r == pytest.approx(-0.5 * math.sqrt(2))
    assert env.compute_reward(_goal(1, 1, 45), _goal(1, 1, 45), info) == 0.0
    loose = gym.make(GOAL_ID, position_tolerance_m=0.5, heading_tolerance_deg=30).unwrapped
    assert loose.compute_reward(_goal(1.4, 1, 25), _goal(1, 1, 0), info) == 0.0
    assert loose.compute_reward(_goal(1.6, 1, 0), _goal(1, 1, 0), info) == -1.0
    assert loose.compute_reward(_goal(1, 1, 35), _goal(1, 1, 0), info) == -1.0


# --- compute_reward equals step --------------------------------------------------------------
@pytest.mark.parametrize("reward_type", REWARD_TYPES)
def test_compute_reward_over_stored_transitions_equals_step_rewards(episodes, reward_type):
    n_success = 0
    for ep in episodes[reward_type]:
        ag, dg, rew, term, infos = batch(ep["g"][1:])
        assert len(rew) > 50
        # as HER passes them: an array of info dicts; also a list, and a dict of arrays
        np.testing.assert_array_equal(
            gym.make(GOAL_ID, reward_type=reward_type).unwrapped.compute_reward(
                ag, dg, np.array(infos)
            ),
            rew,
        )
        env = gym.make(GOAL_ID, reward_type=reward_type).unwrapped
        np.testing.assert_array_equal(env.compute_reward(ag, dg, infos), rew)
        columns = {k: np.array([i[k] for i in infos]) for k in GOAL_INFO_KEYS}
        np.testing.assert_array_equal(env.compute_reward(ag, dg, columns), rew)
        for k in range(len(rew)):  # one transition at a time, as SB3's check_env
            assert env.compute_reward(ag[k], dg[k], infos[k]) == rew[k]
        np.testing.assert_array_equal(env.compute_terminated(ag, dg, np.array(infos)), term)
        assert not env.compute_truncated(ag, dg, infos).any()
        assert [i["is_success"] for i in infos] == list(term)
        # independently of the env's code: from the estimate, the goal and the true body rates
        est = np.stack([i["pose_estimate"] for i in infos])
        goal = np.stack([i["goal"] for i in infos])
        vel = np.stack([i["velocity"] for i in infos])
        dist = np.hypot(*(est[:, :2] - goal[:, :2]).T)
        eth = wrap(est[:, 2] - goal[:, 2])
        ok = (dist < 0.15) & (np.abs(eth) < math.radians(10))
        ok &= (np.abs(vel[:, 0]) < 0.1) & (np.abs(vel[:, 1]) < 0.2)
        ok &= ~np.array([i["collision"] for i in infos])
        np.testing.assert_array_equal(term, ok)
        assert term[-1] and not term[:-1].any()  # success ends the episode
        n_success += int(term[-1])
        if reward_type == "sparse":
            np.testing.assert_array_equal(rew, np.where(ok, 0.0, -1.0))
        else:
            expect = -(dist + 0.5 * 2 * np.abs(np.sin(eth / 2)))
            np.testing.assert_allclose(rew, expect, atol=2e-5)
            terms = np.array(
                [[i["reward_terms"]["distance"], i["reward_terms"]["heading"]] for i in infos]
            )
            np.testing.assert_allclose(terms.sum(axis=1), rew, atol=1e-12)
            np.testing.assert_allclose(-terms[:, 0], dist, atol=2e-5)
    assert n_success == 2


def test_same_seed_same_episode_as_the_flat_id():
    kw = {"domain_randomization": True, "load_mass_kg": 5.0}
    for seed in (3, 4):
        flat, goal = gym.make(FLAT_ID, **kw), gym.make(GOAL_ID, **kw)
        fobs, finfo = flat.reset(seed=seed)
        gobs, ginfo = goal.reset(seed=seed)
        np.testing.assert_array_equal(ginfo["pose"], finfo["pose"])
        np.testing.assert_array_equal(ginfo["goal"], finfo["goal"])
        assert ginfo["randomization"] == finfo["randomization"]
        assert ginfo["params"] == finfo["params"]
        gx, gy, gth = finfo["goal"]
        np.testing.assert_allclose(
            gobs["desired_goal"], [gx, gy, math.cos(gth), math.sin(gth)], atol=1e-6
        )
        lay = flat.unwrapped.observation_layout
        rng = np.random.default_rng(seed)
        for _ in range(60):
            a = rng.uniform(-0.4, 0.4, 2).astype(np.float32)
            fobs, _, _, _, finfo = flat.step(a)
            gobs, _, _, _, ginfo = goal.step(a)
            np.testing.assert_array_equal(ginfo["pose"], finfo["pose"])
            np.testing.assert_array_equal(ginfo["pose_estimate"], finfo["pose_estimate"])
            np.testing.assert_array_equal(ginfo["motor_torque"], finfo["motor_torque"])
            np.testing.assert_array_equal(gobs["observation"], fobs[[lay[n] for n in OBS_NAMES]])
            np.testing.assert_array_equal(
                gobs["achieved_goal"], fobs[[lay[n] for n in OBS_NAMES[2:6]]]
            )
            assert ginfo["v_m_per_s"] == ginfo["velocity"][0] == finfo["velocity"][0]
            assert ginfo["w_rad_per_s"] == ginfo["velocity"][1]
        assert np.hypot(*(finfo["pose"][:2] - finfo["pose_estimate"][:2])) < 1.0
        assert ginfo["time_s"] == pytest.approx(3.0)


def test_a_collision_does_not_end_the_episode():
    env = gym.make(GOAL_ID)
    env.reset(seed=0, options={"start_pose": (13.0, 0.0, 0.0)})  # facing the wall at x = 15 m
    hits = 0
    for _ in range(80):
        _, r, term, trunc, info = env.step(np.array([0.6, 0.6], dtype=np.float32))
        hits += info["collision"]
        assert not term and not trunc and r == -1.0
    assert hits > 10 and info["cost"] == 1.0


# --- the native vector env --------------------------------------------------------------------
@pytest.mark.parametrize("reward_type", REWARD_TYPES)
def test_vector_env_dict_batches_match_single_envs(reward_type):
    n, seed, steps = 8, 21, 40
    venv = make_vec(GOAL_ID, n, reward_type=reward_type)
    assert isinstance(venv.single_observation_space, gym.spaces.Dict)
    assert venv.single_observation_space == gym.make(GOAL_ID).observation_space
    vobs, _ = venv.reset(seed=seed)
    assert venv.observation_space.contains(vobs)
    assert {k: v.shape for k, v in vobs.items()} == {
        "observation": (n, 8),
        "achieved_goal": (n, 4),
        "desired_goal": (n, 4),
    }
    rng = np.random.default_rng(1)
    actions = rng.uniform(-0.3, 0.3, (steps, n, 2)).astype(np.float32)
    vhist = []
    for k in range(steps):
        vobs, vrew, vterm, vtrunc, vinfo = venv.step(actions[k])
        assert venv.observation_space.contains(vobs)
        assert not vterm.any() and not vtrunc.any()
        u = venv.unwrapped
        np.testing.assert_array_equal(
            u.compute_reward(vobs["achieved_goal"], vobs["desired_goal"], vinfo), vrew
        )
        vhist.append((vobs, vrew))
    for i in range(n):
        env = gym.make(GOAL_ID, reward_type=reward_type)
        obs, _ = env.reset(seed=seed + i)
        for k in range(steps):
            obs, r, *_ = env.step(actions[k, i])
            for key in obs:
                np.testing.assert_allclose(obs[key], vhist[k][0][key][i], atol=1e-5)
            assert r == pytest.approx(vhist[k][1][i], abs=1e-5)


def test_vector_same_step_final_obs_and_sb3_adapter_infos_feed_compute_reward():
    from wmr_gym.sb3 import make_sb3_vec_env

    venv = make_sb3_vec_env(
        GOAL_ID, 3, seed=0, env_kwargs={"max_episode_steps": 5}, info_keys=GOAL_INFO_KEYS
    )
    obs = venv.reset()
    assert set(obs) == {"observation", "achieved_goal", "desired_goal"}
    still = {"v_m_per_s": 0.0, "w_rad_per_s": 0.0, "collision": False}
    (r0,) = venv.env_method(
        "compute_reward", obs["achieved_goal"], obs["desired_goal"], [still] * 3, indices=[0]
    )
    assert r0.shape == (3,)
    u = venv.venv
    for _ in range(5):
        obs, rew, done, infos = venv.step(np.full((3, 2), 0.5, dtype=np.float32))
        for i in range(3):
            nxt = infos[i]["terminal_observation"] if done[i] else {k: v[i] for k, v in obs.items()}
            assert u.compute_reward(nxt["achieved_goal"], nxt["desired_goal"], infos[i]) == rew[i]
    assert done.all() and all(infos[i]["TimeLimit.truncated"] for i in range(3))
    assert not np.allclose(
        infos[0]["terminal_observation"]["achieved_goal"], obs["achieved_goal"][0]
    )


# --- SAC + HER ---------------------------------------------------------------------------------
def _sac_her(env, **kw):
    import torch
    from stable_baselines3 import SAC, HerReplayBuffer

    torch.set_num_threads(1)
    return SAC(
        "MultiInputPolicy",
        env,
        replay_buffer_class=HerReplayBuffer,
        replay_buffer_kwargs={
            "n_sampled_goal": 4,
            "goal_selection_strategy": "future",
            "copy_info_dict": True,  # compute_reward reads the stop condition from info
        },
        batch_size=64,
        buffer_size=5000,
        train_freq=4,
        policy_kwargs={"net_arch": [32, 32]},
        seed=0,
        device="cpu",
        **kw,
    )


def _check_relabelled(model, min_stored):
    buf = model.replay_buffer
    stored = buf.ep_length[: buf.pos] > 0  # transitions of complete episodes
    assert stored.sum() >= min_stored
    samples = buf.sample(512)  # 80% relabelled by compute_reward
    assert set(np.unique(samples.rewards.cpu().numpy())) <= {-1.0, 0.0}


def test_sac_with_her_replay_buffer_runs():
    from stable_baselines3.common.env_util import make_vec_env

    env = make_vec_env(GOAL_ID, n_envs=1, seed=0, env_kwargs={"max_episode_steps": 100})
    model = _sac_her(env, learning_starts=200)
    model.learn(2000)
    assert model.num_timesteps == 2000
    _check_relabelled(model, 1000)


def test_sac_with_her_on_the_native_vector_env():
    from wmr_gym.sb3 import make_sb3_vec_env

    env = make_sb3_vec_env(
        GOAL_ID, 4, seed=0, env_kwargs={"max_episode_steps": 50}, info_keys=GOAL_INFO_KEYS
    )
    model = _sac_her(env, learning_starts=200)
    model.learn(600)
    assert model.num_timesteps >= 600
    _check_relabelled(model, 100)


def test_sac_hyperparameters_build_sac_with_her_as_rl_zoo3_would():
    from pathlib import Path

    import yaml
    from stable_baselines3 import SAC, HerReplayBuffer
    from stable_baselines3.common.env_util import make_vec_env

    path = Path(__file__).resolve().parent.parent / "wmr_gym" / "agents" / "hyperparams" / "sac.yml"
    hp = dict(yaml.safe_load(path.read_text())[GOAL_ID])
    n_envs, env_kwargs = hp.pop("n_envs"), hp.pop("env_kwargs")
    assert hp.pop("n_timesteps") > 0
    normalize = eval(hp.pop("normalize"))  # rl-zoo3 evaluates these strings
    assert normalize["norm_reward"] is False  # HER's relabelled rewards are not normalised
    for key in ("policy_kwargs", "replay_buffer_class", "replay_buffer_kwargs"):
        hp[key] = eval(hp[key], {"HerReplayBuffer": HerReplayBuffer})
    assert hp["replay_buffer_class"] is HerReplayBuffer
    assert hp["replay_buffer_kwargs"]["copy_info_dict"] is True
    steps = env_kwargs.get("max_episode_steps", 600)  # (the entry may train on shorter ones)
    assert hp["learning_starts"] >= steps * n_envs  # one full episode per sub-env first
    hp["buffer_size"] = 10_000  # (the file's 1e6 would allocate a million info dicts)
    env = make_vec_env(GOAL_ID, n_envs=n_envs, seed=0, env_kwargs=env_kwargs)
    model = SAC(env=env, device="cpu", **hp)
    assert model.gamma == hp["gamma"] and isinstance(model.replay_buffer, HerReplayBuffer)
