"""WMRWallFollow-v2: v1 plus a precision reward term; the reward curriculum that trains it."""

import math

import gymnasium as gym
import numpy as np
import pytest
from version_checks import assert_vector_matches_singles, superseded_and_current

from wmr_gym.tasks.wall_follow import PRECISION_CAP_M, PRECISION_WEIGHT


def _hard_torques(n: int, seed: int = 3) -> np.ndarray:
    """Full-torque bang-bang segments and reversals (not only gentle driving)."""
    rng = np.random.default_rng(seed)
    seq = np.repeat(rng.uniform(-1.0, 1.0, size=(n // 8 + 1, 2)), 8, axis=0)[:n]
    return seq.astype(np.float32)


def test_v2_is_v1_plus_the_precision_term():
    v1, v2 = superseded_and_current("WMRWallFollow-v1", "WMRWallFollow-v2")
    assert v1.unwrapped.task.reward_weights["precision"] == 0.0
    assert v2.unwrapped.task.reward_weights["precision"] == PRECISION_WEIGHT == 10.0
    charged = steps = 0
    for seed in (0, 1, 2):
        o1, i1 = v1.reset(seed=seed)
        o2, _ = v2.reset(seed=seed)
        for a in _hard_torques(200, seed):
            o1, r1, t1, u1, i1 = v1.step(a)
            o2, r2, t2, u2, i2 = v2.step(a)
            steps += 1
            np.testing.assert_array_equal(o1, o2)  # same observation and dynamics
            assert (t1, u1, i1["collision"]) == (t2, u2, i2["collision"])
            assert i1["reward_terms"]["precision"] == 0.0
            for k, v in i1["reward_terms"].items():
                if k != "precision":
                    assert i2["reward_terms"][k] == v
            p = i2["reward_terms"]["precision"]
            assert r2 == pytest.approx(r1 + p, abs=1e-12)
            charged += p < 0
            if t1 or u1:
                break
    assert charged > 0.2 * steps


@pytest.mark.parametrize("x0", [0.05, -0.04, 0.30])
def test_precision_term_is_the_capped_error_per_metre_followed(x0):
    """Thesis case 1: wall x = -1, reference line x = 0 along +y. Drive straight along the
    line at a fixed offset: each step costs weight x min(|offset|, 10 cm) x the metres moved
    along the wall (from the poses), the metres counted up to the target speed x dt."""
    env = gym.make("WMRWallFollow-v2")
    dt, v_max = env.unwrapped.control_dt, env.unwrapped.target_speed
    _, info = env.reset(seed=0, options={"case": "thesis_1", "start_pose": (x0, 0.0, math.pi / 2)})
    y = info["pose"][1]
    capped = uncapped = 0
    for k in range(60):
        a = 0.15 if k < 30 else 0.0  # speed up past the target speed, then coast
        _, _, term, trunc, info = env.step(np.array([a, a], np.float32))
        x, y_new = info["pose"][0], info["pose"][1]
        assert x == pytest.approx(x0, abs=1e-6)  # straight: the offset stays
        dy = y_new - y
        y = y_new
        moved = min(max(dy, 0.0), v_max * dt)
        capped += dy > v_max * dt
        uncapped += 0 < dy < v_max * dt
        expected = -10.0 * min(abs(x0), PRECISION_CAP_M) * moved
        assert info["reward_terms"]["precision"] == pytest.approx(expected, rel=1e-6, abs=1e-12)
        assert not (term or trunc)
    assert capped > 0 and uncapped > 0  # both sides of the speed cap were exercised


def test_precision_weight_option_and_vector_env_agree():
    env = gym.make("WMRWallFollow-v2", precision_weight=2.5)
    assert env.unwrapped.task.reward_weights["precision"] == 2.5
    assert_vector_matches_singles(
        "WMRWallFollow-v2", (10, 11, 12), _hard_torques(40), "precision", abs_term=1e-12,
        precision_weight=2.5,
    )  # fmt: skip


@pytest.mark.parametrize("bad", [-1.0, float("nan"), True, "5", 1e4])
def test_precision_weight_bad_values_are_named(bad):
    with pytest.raises(ValueError, match="precision_weight"):
        gym.make("WMRWallFollow-v2", precision_weight=bad)


@pytest.mark.parametrize("env_id", ["WMRWallFollow-v2", "WMRPointToPose-v2"])
def test_set_reward_weights_changes_the_reward_and_names_bad_input(env_id):
    env = gym.make(env_id)
    weights = env.unwrapped.set_reward_weights()
    assert (
        weights == env.unwrapped.task.reward_weights
        and weights is not env.unwrapped.task.reward_weights
    )
    env.reset(seed=4)
    _, r_full, *_, info = env.step(np.array([0.3, -0.2], np.float32))
    terms = info["reward_terms"]
    assert r_full == pytest.approx(sum(terms.values()), abs=1e-12)
    # with every term at weight 0 the reward is 0; each term scales with its weight
    env.unwrapped.set_reward_weights(**{k: 0.0 for k in weights})
    env.reset(seed=4)
    _, r_zero, *_, info0 = env.step(np.array([0.3, -0.2], np.float32))
    assert r_zero == 0.0 and all(v == 0.0 for v in info0["reward_terms"].values())
    env.unwrapped.set_reward_weights(**{k: 2 * v for k, v in weights.items()})
    env.reset(seed=4)
    _, r_double, *_, info2 = env.step(np.array([0.3, -0.2], np.float32))
    for k, v in terms.items():
        assert info2["reward_terms"][k] == pytest.approx(2 * v, rel=1e-9, abs=1e-15)
    assert r_double == pytest.approx(2 * r_full, rel=1e-9, abs=1e-12)
    with pytest.raises(ValueError, match=r"unknown reward term\(s\) \['nope'\]"):
        env.unwrapped.set_reward_weights(nope=1.0)
    with pytest.raises(ValueError, match=r"option reward_weights\['torque'\] must be finite"):
        env.unwrapped.set_reward_weights(torque=-1.0)
    with pytest.raises(ValueError, match="must be a dict"):
        env.unwrapped.set_reward_weights([("torque", 1.0)])
    venv = gym.make_vec(env_id, num_envs=2, vectorization_mode="vector_entry_point")
    assert venv.unwrapped.set_reward_weights(torque=0.0)["torque"] == 0.0
    both = venv.unwrapped.set_reward_weights({"torque": 0.5}, collision=3.0)  # a dict, keywords
    assert both["torque"] == 0.5 and both["collision"] == 3.0


def test_reward_curriculum_holds_the_term_then_restores_it():
    """An SB3 run on the native vector env (behind VecNormalize): the training envs' precision
    weight is 0 until half the run, then the id's own; a separate env is not touched. (That
    the weights make the reward: test_set_reward_weights_changes_the_reward...)"""
    from stable_baselines3 import PPO
    from stable_baselines3.common.callbacks import BaseCallback
    from stable_baselines3.common.vec_env import VecNormalize

    from wmr_gym.sb3 import RewardCurriculum, make_sb3_vec_env

    venv = VecNormalize(make_sb3_vec_env("WMRWallFollow-v2", 4, seed=0), norm_reward=False)
    other = make_sb3_vec_env("WMRWallFollow-v2", 2, seed=9)  # e.g. an evaluation env
    seen: list[tuple[int, float]] = []

    class Watch(BaseCallback):
        def _on_step(self):
            w = self.training_env.env_method("set_reward_weights")[0]["precision"]
            seen.append((self.num_timesteps, w))
            assert other.env_method("set_reward_weights")[0]["precision"] == PRECISION_WEIGHT
            return True

    model = PPO("MlpPolicy", venv, n_steps=64, batch_size=64, n_epochs=1, seed=0, device="cpu")
    cb = RewardCurriculum(hold={"precision": 0.0}, until_fraction=0.5)
    model.learn(1024, callback=[cb, Watch()])
    assert cb.switch_at == 512
    assert {w for t, w in seen if t < 512} == {0.0}
    assert {w for t, w in seen if t >= 512} == {PRECISION_WEIGHT}
    assert len(seen) == 1024 // 4
    # a second learn() call holds again for the first half of its own timesteps
    cb2 = RewardCurriculum(hold={"precision": 1.0}, until_fraction=0.25)
    seen.clear()
    model.learn(1024, callback=[cb2, Watch()], reset_num_timesteps=False)
    assert cb2.switch_at == 1024 + 256
    assert {w for t, w in seen if t < 1280} == {1.0}
    assert {w for t, w in seen if t >= 1280} == {PRECISION_WEIGHT}


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"hold": {}}, "hold must be a dict"),
        ({"hold": {"precision": 0.0}, "until_fraction": 0.0}, "until_fraction"),
        ({"hold": {"precision": 0.0}, "until_fraction": 1.5}, "until_fraction"),
    ],
)
def test_reward_curriculum_bad_arguments_are_named(kwargs, match):
    from wmr_gym.sb3 import RewardCurriculum

    with pytest.raises(ValueError, match=match):
        RewardCurriculum(**kwargs)


def test_reward_curriculum_unknown_term_is_named_at_training_start():
    from stable_baselines3 import PPO

    from wmr_gym.sb3 import RewardCurriculum, make_sb3_vec_env

    model = PPO(
        "MlpPolicy",
        make_sb3_vec_env("WMRWallFollow-v2", 2, seed=0),
        n_steps=32,
        batch_size=64,
        device="cpu",
    )
    with pytest.raises(ValueError, match=r"unknown reward term\(s\) \['skid'\]"):
        model.learn(64, callback=RewardCurriculum(hold={"skid": 0.0}))


def test_hyperparameter_callbacks_are_made_and_bad_ones_named():
    from wmr_gym.agents.common import load_hyperparams
    from wmr_gym.agents.train import HyperparameterError, make_callbacks
    from wmr_gym.sb3 import RewardCurriculum

    assert make_callbacks(None, "x") == []
    (cb,) = make_callbacks(load_hyperparams("ppo", "WMRWallFollow-v2")["callback"], "ppo.yml")
    assert isinstance(cb, RewardCurriculum)
    assert cb.hold == {"precision": 0.0} and cb.until_fraction == 0.5
    assert "callback" not in load_hyperparams("ppo", "WMRWallFollow-v1")
    for value, match in [
        ("os.system", "must name a class of wmr_gym. or stable_baselines3., .*'os.system'"),
        ("wmr_gym.sb3.Nope", "cannot find callback wmr_gym.sb3.Nope"),
        ("wmr_gym.sb3.ObservationFields", "is not an SB3 callback class"),
        ([{"wmr_gym.sb3.RewardCurriculum": {"hold": {}}}], "hold must be a dict"),
        ([{"wmr_gym.sb3.RewardCurriculum": [1]}], "arguments must be a dict"),
        ([{"a": 1, "b": 2}], "one class path"),
    ]:
        with pytest.raises(HyperparameterError, match=match):
            make_callbacks(value, "here.yml")


def test_train_refuses_a_bad_callback_before_making_a_run(tmp_path, capsys):
    import yaml

    from wmr_gym.agents import train
    from wmr_gym.agents.common import load_hyperparams

    hp = load_hyperparams("ppo", "WMRWallFollow-v2")
    hp["callback"] = [{"wmr_gym.sb3.RewardCurriculum": {"hold": {"precision": 0.0}, "x": 1}}]
    conf = tmp_path / "ppo.yml"
    conf.write_text(yaml.safe_dump({"WMRWallFollow-v2": hp}))
    with pytest.raises(SystemExit) as e:
        train.main(["--env", "WMRWallFollow-v2", "-conf", str(conf), "-f", str(tmp_path / "runs")])
    assert e.value.code == 2
    assert "callback wmr_gym.sb3.RewardCurriculum" in capsys.readouterr().err
    assert not (tmp_path / "runs").exists()


def test_rl_zoo3_makes_the_same_curriculum_from_ppo_yml():
    zoo_utils = pytest.importorskip("rl_zoo3.utils")
    from wmr_gym.agents.common import load_hyperparams
    from wmr_gym.sb3 import RewardCurriculum

    (cb,) = zoo_utils.get_callback_list(load_hyperparams("ppo", "WMRWallFollow-v2"))
    assert isinstance(cb, RewardCurriculum) and cb.hold == {"precision": 0.0}


def test_reward_weights_option_sets_weights_and_names_bad_input():
    env = gym.make("WMRPointToPose-v2", reward_weights={"time": 1.0, "skid": 0.0})
    w = env.unwrapped.task.reward_weights
    assert w["time"] == 1.0 and w["skid"] == 0.0 and w["success"] == 10.0
    venv = gym.make_vec(
        "WMRWallFollow-v2",
        num_envs=2,
        vectorization_mode="vector_entry_point",
        reward_weights={"precision": 3.0},
    )
    assert venv.unwrapped.task.reward_weights["precision"] == 3.0
    for bad, match in [
        ({"tim": 1.0}, r"reward_weights: unknown reward term\(s\) \['tim'\]"),
        ({"time": -1.0}, r"option reward_weights\['time'\] must be finite"),
        ([1.0], "option reward_weights must be a dict"),
    ]:
        with pytest.raises(ValueError, match=match):
            gym.make("WMRPointToPose-v2", reward_weights=bad)
    from wmr_gym.agents.common import check_env_kwargs

    assert check_env_kwargs("WMRPointToPose-v2", {"reward_weights": {"time": 1.0}}, "x") is None


def test_shipped_v2_policy_is_from_scratch_holds_the_line_and_acts_as_recorded():
    from shipped_records import check_from_scratch_record

    rec, episodes = check_from_scratch_record("WMRWallFollow-v2")
    # issue 10 item 2: straight-wall RMS <= 3 cm, no collisions (recorded and re-run)
    ev = rec["evaluation"]
    assert ev["tracking_error_rms_straight_m"] <= 0.03 and ev["collision_rate"] == 0.0
    assert not any(e.collision for e in episodes)
    rms = [e.tracking_error_rms_straight_m for e in episodes]
    # to 1e-3, not to the bit: 100 closed-loop episodes amplify the last bits in which NumPy
    # and numba builds differ (recorded 0.0203923 m; re-run with numpy 2.4.6, numba 0.68.1:
    # 0.0203905 m), while the success rate above is re-run exactly
    assert float(np.nanmean(rms)) == pytest.approx(ev["tracking_error_rms_straight_m"], rel=1e-3)
