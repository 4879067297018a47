import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import wmr_gym  # noqa: F401
from wmr_gym.agents.common import load_hyperparams, parse_literal
from wmr_gym.agents.policy import ModelLoadError, load_policy

ROOT = Path(__file__).resolve().parent.parent


def _train(tmp_path, *extra, timeout=300):
    cmd = [
        sys.executable,
        "-m",
        "agents.train",
        "--env",
        "WMRPointToPose-v2",
        "--n-envs",
        "2",
        "-n",
        "512",
        "--log-folder",
        str(tmp_path),
        "--eval-freq",
        "512",
        "--eval-episodes",
        "1",
        "--save-freq",
        "512",
        "--no-progress",
        *extra,
    ]
    return subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, timeout=timeout)


@pytest.fixture(scope="module")
def trained(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("train")
    proc = _train(tmp)
    assert proc.returncode == 0, proc.stderr[-3000:]
    return tmp, proc


def test_training_smoke_writes_a_complete_run(trained):
    tmp, proc = trained
    run = tmp / "ppo" / "WMRPointToPose-v2_1"
    for f in (
        "WMRPointToPose-v2/config.yml",  # rl-zoo3's layout: <run>/<env>/
        "WMRPointToPose-v2/args.yml",
        "WMRPointToPose-v2/command.txt",
        "WMRPointToPose-v2.zip",
        "WMRPointToPose-v2/vecnormalize.npz",
        "best_model.zip",
        "best_model.vecnormalize.npz",
        "train_summary.json",
    ):
        assert (run / f).is_file(), f
    assert list((run / "checkpoints").glob("model_*_steps.zip"))
    assert list((run / "checkpoints").glob("model_vecnormalize_*_steps.npz"))
    # the one pickle is rl-zoo3's (it reads nothing else); our loader reads the npz beside it
    assert list(run.rglob("*.pkl")) == [run / "WMRPointToPose-v2" / "vecnormalize.pkl"]
    assert list((run / "tb").iterdir())  # TensorBoard logs
    summary = json.loads((run / "train_summary.json").read_text())
    assert summary["num_timesteps"] == 512 and summary["timesteps_per_s"] > 0
    assert "timesteps/s" in proc.stdout


def test_save_load_round_trip_acts_like_the_model(trained):
    tmp, _ = trained
    path = tmp / "ppo" / "WMRPointToPose-v2_1" / "WMRPointToPose-v2.zip"
    pol = load_policy(path, env="WMRPointToPose-v2")
    assert pol.stats is not None and pol.stats.source.endswith("vecnormalize.npz")
    env = gym.make("WMRPointToPose-v2")
    obs, _ = env.reset(seed=0)
    # the npz statistics normalise exactly as SB3's VecNormalize does with them
    from stable_baselines3.common.vec_env import DummyVecEnv

    vn = pol.stats.to_vecnormalize(DummyVecEnv([lambda: gym.make("WMRPointToPose-v2")]))
    assert not np.allclose(vn.normalize_obs(obs), obs)  # it does change the observation
    np.testing.assert_array_equal(pol._normalize(obs), vn.normalize_obs(obs).astype(np.float32))
    # a whole episode: the loaded policy on the raw env acts, step for step, as SB3's own
    # path (the model behind VecNormalize with the saved statistics, not updating them)
    vn.training = False  # (a training VecNormalize would update its statistics on reset)
    vn.seed(4)
    wrapped = vn.reset()
    obs, _ = env.reset(seed=4)
    for step in range(120):
        a_ours, _ = pol.predict(obs)
        a_sb3, _ = pol.model.predict(wrapped, deterministic=True)
        np.testing.assert_array_equal(a_ours, a_sb3[0], err_msg=f"step {step}")
        obs, _, term, trunc, _ = env.step(a_ours)
        wrapped, _, done, _ = vn.step(a_sb3)
        assert bool(done[0]) == (term or trunc)
        if done[0]:
            break
        np.testing.assert_array_equal(vn.get_original_obs()[0], obs)


def test_resume_continues_the_timestep_count(trained):
    tmp, _ = trained
    model = tmp / "ppo" / "WMRPointToPose-v2_1" / "WMRPointToPose-v2.zip"
    proc = _train(tmp, "-i", str(model))
    assert proc.returncode == 0, proc.stderr[-3000:]
    summary = json.loads((tmp / "ppo" / "WMRPointToPose-v2_2" / "train_summary.json").read_text())
    assert summary["num_timesteps"] == 1024


def test_evaluate_cli_writes_json(trained, tmp_path):
    tmp, _ = trained
    model = tmp / "ppo" / "WMRPointToPose-v2_1" / "WMRPointToPose-v2.zip"
    out = tmp_path / "eval.json"
    proc = subprocess.run(
        [
            sys.executable,
            "-m",
            "agents.evaluate",
            str(model),
            "--env",
            "WMRPointToPose-v2",
            "--episodes",
            "2",
            "--seed",
            "3",
            "--json",
            str(out),
            "--png",
            str(tmp_path / "t.png"),
        ],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert proc.returncode == 0, proc.stderr[-2000:]
    res = json.loads(out.read_text())
    assert "success_rate" in res and len(res["episodes"]) == 2
    assert [e["seed"] for e in res["episodes"]] == [3, 4]
    assert (tmp_path / "t.png").stat().st_size > 0


def test_missing_or_corrupt_model_is_a_clear_error(tmp_path):
    with pytest.raises(ModelLoadError, match="does not exist"):
        load_policy(tmp_path / "missing.zip")
    bad = tmp_path / "bad.zip"
    bad.write_bytes(b"not a zip at all")
    with pytest.raises(ModelLoadError, match="not an SB3 model"):
        load_policy(bad)
    import zipfile

    fake = tmp_path / "fake.zip"
    with zipfile.ZipFile(fake, "w") as z:
        z.writestr("data", "{broken json")
    with pytest.raises(ModelLoadError, match="could not be loaded"):
        load_policy(fake)
    proc = subprocess.run(
        [sys.executable, "-m", "agents.evaluate", str(bad), "--env", "WMRPointToPose-v2"],
        cwd=ROOT,
        capture_output=True,
        text=True,
    )
    assert proc.returncode == 2 and "bad.zip" in proc.stderr


def test_ctrl_c_saves_model_and_statistics(tmp_path):
    cmd = [
        sys.executable,
        "-m",
        "agents.train",
        "--env",
        "WMRWallFollow-v2",
        "--n-envs",
        "2",
        "-n",
        "1000000",
        "--log-folder",
        str(tmp_path),
        "--eval-freq",
        "100000000",
        "--save-freq",
        "100000000",
        "--checkpoint-minutes",
        "0.02",
        "--no-progress",
    ]
    proc = subprocess.Popen(
        cmd, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
    )
    run = tmp_path / "ppo" / "WMRWallFollow-v2_1"
    try:
        # --checkpoint-minutes 0.02 (1.2 s): a wall-clock checkpoint comes although --save-freq
        # is never reached; interrupt once one is there (so training is well under way)
        deadline = time.time() + 120
        while not list(run.glob("checkpoints/model_*_steps.zip")) and time.time() < deadline:
            assert proc.poll() is None, proc.communicate()[1][-2000:]
            time.sleep(0.2)
        time.sleep(0.5)
        proc.send_signal(signal.SIGINT)
        out, err = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
    assert proc.returncode == 130, err[-2000:]
    assert "interrupted" in err
    assert (run / "WMRWallFollow-v2.zip").is_file()
    assert (run / "WMRWallFollow-v2" / "vecnormalize.npz").is_file()
    assert json.loads((run / "train_summary.json").read_text())["interrupted"] is True
    load_policy(run / "WMRWallFollow-v2.zip", env="WMRWallFollow-v2")
    ckpts = sorted((run / "checkpoints").glob("model_*_steps.zip"))
    assert ckpts, "no wall-clock checkpoint within 120 s"
    pol = load_policy(ckpts[-1], env="WMRWallFollow-v2")  # its statistics beside it
    assert pol.stats.source.endswith(
        ckpts[-1].stem.replace("model_", "model_vecnormalize_") + ".npz"
    )


def test_hyperparameters_in_rl_zoo_format():
    for env_id in wmr_gym.ENV_IDS:
        hp = load_hyperparams("ppo", env_id)
        assert {"n_envs", "n_timesteps", "policy", "normalize", "env_kwargs"} <= set(hp)
        assert isinstance(parse_literal(hp["policy_kwargs"]), dict)
    with pytest.raises(KeyError, match="CartPole"):
        load_hyperparams("ppo", "CartPole-v1")


@pytest.mark.skipif(os.environ.get("WMR_SKIP_PRETRAINED") == "1", reason="asked to skip")
@pytest.mark.parametrize("env_id", wmr_gym.ENV_IDS)
def test_shipped_pretrained_policy_loads_and_acts(env_id):
    path = ROOT / "wmr_gym" / "pretrained" / f"{env_id}.zip"
    if not path.is_file():
        pytest.skip(f"no shipped policy {path.name}")
    pol = load_policy(path, env=env_id)
    assert pol.stats.source == str(path.with_suffix(".vecnormalize.npz"))
    assert not list(path.parent.glob("*.pkl"))  # shipped statistics cannot run code
    env = gym.make(env_id)
    obs, _ = env.reset(seed=0)
    a, _ = pol.predict(obs)
    assert a.shape == (2,) and np.all(np.isfinite(a))


def test_behaviour_cloning_warm_start_and_hyperparameter_override(tmp_path):
    proc = _train(
        tmp_path,
        "--bc-transitions",
        "600",
        "--bc-epochs",
        "2",
        "--actor-warmup",
        "256",
        "--freeze-normalization",
        "-params",
        "learning_rate:1e-4",
        "n_epochs:2",
    )
    assert proc.returncode == 0, proc.stderr[-3000:]
    run = tmp_path / "ppo" / "WMRPointToPose-v2_1"
    bc = json.loads((run / "bc.json").read_text())
    assert bc["transitions"] == 600 and bc["mse"] < 0.05
    import yaml

    cfg = yaml.safe_load((run / "WMRPointToPose-v2" / "config.yml").read_text())
    assert cfg["learning_rate"] == 1e-4 and cfg["n_epochs"] == 2
    summary = json.loads((run / "train_summary.json").read_text())
    assert summary["behaviour_cloning"]["transitions"] == 600
    # --freeze-normalization: after 512 PPO steps the saved statistics are still those of the
    # demonstrations (the same 600 transitions, collected again here)
    from wmr_gym.agents.bc import collect
    from wmr_gym.agents.normalization import load_npz

    obs, _, _ = collect("WMRPointToPose-v2", 600, {}, noise=0.1, progress=False)
    stats = load_npz(run / "WMRPointToPose-v2" / "vecnormalize.npz")
    np.testing.assert_allclose(stats.obs_mean, obs.mean(0), rtol=1e-6, atol=1e-6)
    np.testing.assert_allclose(stats.obs_var, obs.var(0) + 1e-8, rtol=1e-5, atol=1e-6)
    assert stats.obs_count == 600


def test_cloned_policy_imitates_the_demonstrator():
    import torch
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import VecNormalize

    from wmr_gym.agents.bc import collect, pretrain
    from wmr_gym.agents.common import make_vec_env

    torch.set_num_threads(1)
    obs, act, stats = collect("WMRPointToPose-v2", 3000, {}, noise=0.1)
    assert stats["success_rate_with_noise"] > 0.5 and obs.shape == (3000, 16)
    venv = VecNormalize(make_vec_env("WMRPointToPose-v2", 1, 0, {}))
    model = PPO("MlpPolicy", venv, seed=0, policy_kwargs={"log_std_init": -2.3})
    before = float(
        np.mean((model.predict(venv.normalize_obs(obs), deterministic=True)[0] - act) ** 2)
    )
    mse = pretrain(model, venv, obs, act, epochs=20)
    assert mse < 0.2 * before
    np.testing.assert_allclose(venv.obs_rms.mean, obs.mean(0), rtol=1e-5, atol=1e-6)


def _shipped(env_id):
    path = ROOT / "wmr_gym" / "pretrained" / f"{env_id}.zip"
    if not path.is_file():
        pytest.skip(f"no shipped policy {path.name}")
    return path


def _vecnormalize_pickle(stats, path):
    """Write ``stats`` as SB3 and rl-zoo3 do: a pickled VecNormalize."""
    from stable_baselines3.common.vec_env import DummyVecEnv

    vn = stats.to_vecnormalize(DummyVecEnv([lambda: gym.make("WMRPointToPose-v2")]))
    path.parent.mkdir(parents=True, exist_ok=True)
    vn.save(str(path))


def test_statistics_found_in_rl_zoo3_and_sb3_layouts(tmp_path):
    """rl-zoo3: <run>/<env>.zip, <run>/best_model.zip, <run>/rl_model_<n>_steps.zip, all with
    <run>/<env>/vecnormalize.pkl; SB3 CheckpointCallback: <prefix>_vecnormalize_<n>_steps.pkl."""
    import shutil

    src = _shipped("WMRPointToPose-v2")
    shipped = load_policy(src, env="WMRPointToPose-v2")
    obs = gym.make("WMRPointToPose-v2").reset(seed=5)[0]
    want = shipped.predict(obs)[0]
    run = tmp_path / "ppo" / "WMRPointToPose-v2_1"
    _vecnormalize_pickle(shipped.stats, run / "WMRPointToPose-v2" / "vecnormalize.pkl")
    for name in ("WMRPointToPose-v2.zip", "best_model.zip", "rl_model_4000_steps.zip"):
        shutil.copyfile(src, run / name)
        pol = load_policy(run / name, env="WMRPointToPose-v2")
        assert pol.stats.source == str(run / "WMRPointToPose-v2" / "vecnormalize.pkl"), name
        np.testing.assert_array_equal(pol.predict(obs)[0], want)
    # without the env id, the one <run>/*/vecnormalize.pkl is found for best_model.zip
    assert load_policy(run / "best_model.zip").stats.source.endswith("vecnormalize.pkl")
    ckpt = tmp_path / "sb3" / "rl_model_500_steps.zip"
    ckpt.parent.mkdir()
    shutil.copyfile(src, ckpt)
    _vecnormalize_pickle(shipped.stats, ckpt.parent / "rl_model_vecnormalize_500_steps.pkl")
    (ckpt.parent / "vec_normalize.pkl").write_bytes(b"must not be picked over the checkpoint's")
    pol = load_policy(ckpt, env="WMRPointToPose-v2")
    assert pol.stats.source.endswith("rl_model_vecnormalize_500_steps.pkl")
    np.testing.assert_array_equal(pol.predict(obs)[0], want)


def test_statistics_of_another_shape_are_refused(tmp_path):
    import shutil

    from wmr_gym.agents.normalization import load_npz, save_npz

    model = tmp_path / "WMRPointToPose-v2.zip"
    shutil.copyfile(_shipped("WMRPointToPose-v2"), model)
    wf = load_npz(ROOT / "wmr_gym" / "pretrained" / "WMRWallFollow-v2.vecnormalize.npz")
    save_npz(wf, tmp_path / "WMRPointToPose-v2.vecnormalize.npz")
    with pytest.raises(ModelLoadError, match=r"shape \(11,\).*\(16,\)"):
        load_policy(model)


def test_shipped_point_to_pose_policy_needs_its_statistics():
    """The issue's silent failure: without its statistics the policy fails; with them it works.
    (The behaviour-cloned policy of the v1 id, whose raw observations fail every time; the
    from-scratch v2 policy, which reads only goal-relative fields of order 1, still reached
    6 of seeds 1000-1009 without them, against 10 with them, when measured.)"""
    from wmr_gym.evaluation import run_episode

    path = _shipped("WMRPointToPose-v1")
    env = gym.make("WMRPointToPose-v1")
    seeds = (1000, 1001, 1002)  # the shipped evaluation's seeds: 99% success there
    normal = load_policy(path, env=env)
    raw = load_policy(path, env=env, normalize=False)
    assert raw.stats is None
    ok = [run_episode(env, normal, s).success for s in seeds]
    ok_raw = [run_episode(env, raw, s).success for s in seeds]
    assert sum(ok) >= 2 and sum(ok_raw) == 0, (ok, ok_raw)


def test_space_check_refuses_other_shapes_and_actions_and_warns_on_bounds_only():
    from types import SimpleNamespace

    from gymnasium import spaces

    from wmr_gym.agents.policy import SpaceMismatchError, check_spaces

    env = gym.make("WMRPointToPose-v2")
    obs, act = env.observation_space, env.action_space

    def model(o, a):
        return SimpleNamespace(observation_space=o, action_space=a)

    assert check_spaces(model(obs, act), env, "m.zip", "WMRPointToPose-v2") is None
    wider = spaces.Box(obs.low * 2, obs.high * 2, dtype=obs.dtype)
    warning = check_spaces(model(wider, act), env, "m.zip", "WMRPointToPose-v2")
    assert warning and "bounds" in warning and "m.zip" in warning
    other_act = spaces.Box(-2.0, 2.0, (2,), np.float32)
    with pytest.raises(SpaceMismatchError, match=r"action space Box\(shape=\(2,\).*high=2\)"):
        check_spaces(model(obs, other_act), env, "m.zip", "WMRPointToPose-v2")
    as_float64 = spaces.Box(
        obs.low.astype(np.float64), obs.high.astype(np.float64), dtype=np.float64
    )
    with pytest.raises(SpaceMismatchError, match="float64"):
        check_spaces(model(as_float64, act), env, "m.zip", "WMRPointToPose-v2")


# --- SAC (+ HER on the goal-conditioned id) through agents.train ------------------------------
GOAL_ID = "WMRPointToPoseGoal-v1"


def _train_sac(tmp_path, env_id, *params):
    """A short SAC run of agents.train, in process (a few hundred steps, small networks)."""
    from wmr_gym.agents.train import main

    return main(
        [
            "--env",
            env_id,
            "--algo",
            "sac",
            "--n-envs",
            "2",
            "-n",
            "300",
            "--log-folder",
            str(tmp_path),
            "--eval-freq",
            "300",
            "--eval-episodes",
            "2",
            "--save-freq",
            "200",
            "--no-progress",
            "-params",
            "batch_size:32",
            "buffer_size:2000",
            "gradient_steps:1",
            "policy_kwargs:dict(net_arch=[32, 32])",
            *params,
        ]
    )


@pytest.fixture(scope="module")
def goal_run(tmp_path_factory):
    """SAC + HER for 300 steps on the goal id through agents.train (its summary, its stdout)."""
    import contextlib
    import io

    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        summary = _train_sac(
            tmp_path_factory.mktemp("sac"),
            GOAL_ID,
            "learning_starts:100",
            "env_kwargs:{'reward_type': 'sparse', 'max_episode_steps': 50}",
        )
    return summary, out.getvalue()


def test_sac_with_her_runs_on_the_goal_id_through_train(goal_run):
    import zipfile

    from stable_baselines3 import HerReplayBuffer

    from wmr_gym.agents.normalization import FORMAT_DICT, load_npz
    from wmr_gym.agents.policy import SB3Policy

    summary, stdout = goal_run
    assert summary["num_timesteps"] == 300 and not summary["interrupted"]
    assert "timesteps/s" in stdout and summary["timesteps_per_s"] > 0
    run = Path(summary["run_dir"])
    assert (run / "best_model.zip").is_file() and list(run.glob("checkpoints/model_*_steps.zip"))
    data = json.loads(zipfile.ZipFile(run / f"{GOAL_ID}.zip").read("data"))
    assert data["replay_buffer_class"]["__module__"] == HerReplayBuffer.__module__
    # per-key statistics of the Dict observation, plain arrays
    with np.load(run / GOAL_ID / "vecnormalize.npz", allow_pickle=False) as d:
        assert str(d["format"]) == FORMAT_DICT
    stats = load_npz(run / GOAL_ID / "vecnormalize.npz")
    assert stats.keys == ["achieved_goal", "desired_goal", "observation"]
    assert all(stats.obs_count[k] > 300 for k in stats.keys)  # every step of every robot
    pol = load_policy(run / f"{GOAL_ID}.zip", env=GOAL_ID)
    assert isinstance(pol, SB3Policy) and pol.stats.keys == stats.keys
    from wmr_gym.evaluation import run_episode

    rec = run_episode(gym.make(GOAL_ID, max_episode_steps=20), pol, seed=3)
    assert rec.steps == 20  # the goal policy runs in the evaluation loop


def test_sac_on_a_flat_id_through_train(tmp_path):
    summary = _train_sac(tmp_path, "WMRPointToPose-v2", "learning_starts:50")
    assert summary["num_timesteps"] == 300
    pol = load_policy(Path(summary["model"]), env="WMRPointToPose-v2")
    obs, _ = gym.make("WMRPointToPose-v2").reset(seed=0)
    assert pol.predict(obs)[0].shape == (2,)


@pytest.mark.parametrize(
    "env_id, params, message",
    [
        (
            GOAL_ID,
            ["replay_buffer_kwargs:dict(copy_info_dict=False)"],
            "compute_reward reads info.*copy_info_dict=True",
        ),
        (GOAL_ID, ["learning_starts:1000"], r"learning_starts must be >= .* = 1200.*got 1000"),
        (
            "WMRPointToPose-v2",
            ["replay_buffer_class:HerReplayBuffer", "learning_starts:5000"],
            "HerReplayBuffer needs a goal-conditioned env",
        ),
        ("WMRPointToPose-v2", ["policy:MultiInputPolicy"], "use MlpPolicy"),
        (GOAL_ID, ["tau:0"], r"tau must be a number in \(0, 1\], got 0"),
        (GOAL_ID, ["replay_buffer_kwargs:dict(n_sampled_goal=0)"], "n_sampled_goal is an integer"),
    ],
)
def test_sac_and_her_misconfigurations_are_named_before_training(
    tmp_path, capsys, env_id, params, message
):
    import re

    from wmr_gym.agents.train import main

    with pytest.raises(SystemExit) as exc:
        main(
            ["--env", env_id, "--algo", "sac", "--n-envs", "2", "--log-folder", str(tmp_path)]
            + ["-params", "env_kwargs:{'max_episode_steps': 600}", *params]
        )
    assert exc.value.code == 2
    assert re.search(message, capsys.readouterr().err), message
    assert not (tmp_path / "sac").exists()  # nothing written


def test_dict_statistics_round_trip_and_normalise_as_vecnormalize(tmp_path):
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    from wmr_gym.agents.normalization import StatisticsError, load_npz, save_npz

    vn = VecNormalize(
        DummyVecEnv([lambda: gym.make(GOAL_ID)]), norm_obs_keys=["observation", "desired_goal"]
    )
    vn.seed(0)
    vn.reset()
    rng = np.random.default_rng(0)
    for _ in range(30):
        vn.step(rng.uniform(-1, 1, (1, 2)))
    raw = vn.get_original_obs()
    from wmr_gym.agents.normalization import NormStats

    path = save_npz(NormStats.from_vecnormalize(vn), tmp_path / "s.npz")
    stats = load_npz(path)
    assert stats.keys == ["observation", "desired_goal"]
    ours, sb3 = stats.normalize(raw), vn.normalize_obs(raw)
    for k in raw:
        np.testing.assert_array_equal(ours[k], sb3[k])
    np.testing.assert_array_equal(ours["achieved_goal"], raw["achieved_goal"])  # not normalised
    assert not np.allclose(ours["observation"], raw["observation"])
    again = stats.to_vecnormalize(DummyVecEnv([lambda: gym.make(GOAL_ID)]), training=False)
    for k in stats.keys:
        np.testing.assert_array_equal(again.normalize_obs(raw)[k], sb3[k])
    with pytest.raises(StatisticsError, match="per key of a dict observation"):
        stats.to_vecnormalize(DummyVecEnv([lambda: gym.make("WMRPointToPose-v2")]))


def test_goal_policy_on_the_flat_env_sees_the_goal_envs_observations():
    """The adapter's observation, built from the flat env's, is the goal env's own on the same
    seeded episode under the same actions (the desired heading's cos/sin up to float32)."""
    from types import SimpleNamespace

    from wmr_gym.agents.policy import GoalPolicyOnFlatEnv, goal_counterpart
    from wmr_gym.tasks.point_to_pose_goal import PointToPoseGoalTask

    flat, goal = gym.make("WMRPointToPose-v2"), gym.make(GOAL_ID)
    assert goal_counterpart(flat) == (GOAL_ID, PointToPoseGoalTask)
    assert goal_counterpart(goal) is None and goal_counterpart(gym.make("WMRWallFollow-v2")) is None
    inner = SimpleNamespace(stats=None, path="m.zip", model=None)
    adapter = GoalPolicyOnFlatEnv(
        inner, flat.unwrapped.observation_layout, PointToPoseGoalTask, GOAL_ID
    )
    rng = np.random.default_rng(1)
    for seed in (0, 5):
        of, _ = flat.reset(seed=seed)
        og, _ = goal.reset(seed=seed)
        for _ in range(60):
            conv = adapter.goal_observation(of)
            np.testing.assert_array_equal(conv["observation"], og["observation"])
            np.testing.assert_array_equal(conv["achieved_goal"], og["achieved_goal"])
            np.testing.assert_allclose(conv["desired_goal"], og["desired_goal"], atol=1e-6)
            a = rng.uniform(-0.3, 0.3, 2).astype(np.float32)
            of, _, t1, _, _ = flat.step(a)
            og, _, t2, _, _ = goal.step(a)
            if t1 or t2:
                break


def test_benchmark_runs_a_goal_policy_beside_the_flat_envs_controllers(goal_run, tmp_path):
    """``wmr-gym benchmark --controller sb3:GOAL_MODEL`` on the flat id: the same seeded
    episodes as the baseline, and the goal policy drives them (its episodes are its own)."""
    from wmr_gym.benchmarks.compare import main as compare

    model = goal_run[0]["model"]
    rows = compare(
        [
            "--env",
            "WMRPointToPose-v2",
            "--controller",
            "baseline",
            "--controller",
            f"sb3:{model}",
            "--episodes",
            "2",
            "--seed",
            "5",
            "--out",
            str(tmp_path),
            "--no-plots",
            "--no-progress",
        ]
    )
    assert [r["controller"] for r in rows] == ["baseline", f"sb3:{model}"]
    episodes = json.loads((tmp_path / "episodes.json").read_text())
    by = {}
    for e in episodes:
        by.setdefault(e["controller"], []).append(e)
    assert [e["seed"] for e in by["baseline"]] == [e["seed"] for e in by[f"sb3:{model}"]] == [5, 6]
    # the untrained goal policy does not drive as the baseline does (it acts, on its own)
    assert [e["steps"] for e in by[f"sb3:{model}"]] != [e["steps"] for e in by["baseline"]]
    # on the wall-following env the goal policy does not fit: a named error before any episode
    proc = subprocess.run(
        [sys.executable, "-m", "benchmarks.compare", "--env", "WMRWallFollow-v2"]
        + ["--controller", f"sb3:{model}", "--episodes", "1", "--out", str(tmp_path / "x")],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert proc.returncode == 2 and "does not fit env WMRWallFollow-v2" in proc.stderr


def test_learning_curve_script_plots_a_runs_evaluations(goal_run, tmp_path):
    from wmr_gym.agents.plot_curves import main as plot_curves

    run = Path(goal_run[0]["run_dir"])
    out, data = tmp_path / "c.png", tmp_path / "c.json"
    curves = plot_curves([f"{run}=SAC", "--out", str(out), "--data", str(data)])
    with np.load(run / "eval" / "evaluations.npz") as d:
        want = d["successes"].mean(axis=1).tolist()
        steps = d["timesteps"].tolist()
    assert curves[0]["success_rate"] == want and curves[0]["timesteps"] == steps == [300]
    assert curves[0]["label"] == "SAC" and curves[0]["env"] == GOAL_ID
    assert json.loads(data.read_text())["curves"] == json.loads(json.dumps(curves))
    assert out.stat().st_size > 0
    again = tmp_path / "d.png"
    plot_curves(["--from-data", str(data), "--out", str(again)])
    assert again.stat().st_size > 0


def _needs_rl_zoo3():
    """Skip without rl_zoo3, without importing it here (see :data:`ZOO_REPLAY`)."""
    import importlib.util

    if importlib.util.find_spec("rl_zoo3") is None:
        pytest.skip("rl_zoo3 is not installed (pip install -e '.[zoo]')")


#: rl_zoo3.enjoy's loading, call for call (get_model_path, get_saved_hyperparams, create_test_env,
#: ALGOS[algo].load), run in a subprocess: importing rl_zoo3 replaces gymnasium's TimeLimit
#: process-wide (rl_zoo3.gym_patches), which would change later tests in this process. Prints
#: the env it made, the model, and its actions over up to 150 steps of the episode seeded 3.
ZOO_REPLAY = """
import json, os, sys
import numpy as np
from huggingface_sb3 import EnvironmentName
from rl_zoo3 import ALGOS, create_test_env, get_saved_hyperparams
from rl_zoo3.utils import get_model_path

import wmr_gym  # noqa: F401  (enjoy's --gym-packages wmr_gym)

folder, env_id, algo, load_best = sys.argv[1], sys.argv[2], sys.argv[3], sys.argv[4] == "1"
name = EnvironmentName(env_id)
_, model_path, log_path = get_model_path(1, folder, algo, name, load_best)
hyperparams, stats_path = get_saved_hyperparams(
    os.path.join(log_path, name), norm_reward=False, test_mode=True
)
hyperparams.pop("env_kwargs", None)
env = create_test_env(name.gym_id, n_envs=1, stats_path=stats_path, seed=3,
                      should_render=False, hyperparams=hyperparams, env_kwargs={})
custom = {"learning_rate": 0.0, "lr_schedule": lambda _: 0.0, "clip_range": lambda _: 0.0}
model = ALGOS[algo].load(model_path, custom_objects=custom, device="cpu")
obs, actions, raw = env.reset(), [], []
for _ in range(150):
    a, _ = model.predict(obs, deterministic=True)
    actions.append(a[0].tolist())
    raw.append((env.get_original_obs() if hasattr(env, "get_original_obs") else obs)[0].tolist())
    obs, _, done, _ = env.step(a)
    if done[0]:
        break
rms = getattr(env, "obs_rms", None)
print(json.dumps({
    "model_path": model_path, "vecnormalize": type(env).__name__ == "VecNormalize",
    "training": getattr(env, "training", None), "norm_reward": getattr(env, "norm_reward", None),
    "mean": None if rms is None else rms.mean.tolist(),
    "var": None if rms is None else rms.var.tolist(),
    "actions": actions, "raw": raw,
}))
"""


def _rl_zoo3_replay(folder, env_id, algo="ppo", load_best=False):
    _needs_rl_zoo3()
    cmd = [sys.executable, "-c", ZOO_REPLAY, str(folder), env_id, algo, "1" if load_best else "0"]
    proc = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr[-3000:]
    out = json.loads(proc.stdout.strip().splitlines()[-1])
    return out, np.array(out["actions"]), np.array(out["raw"])


def _our_actions(model_path, env_id, seed, n):
    pol = load_policy(model_path, env=env_id)
    env = gym.make(env_id)
    obs, _ = env.reset(seed=seed)
    out = []
    for _ in range(n):
        a, _ = pol.predict(obs)
        out.append(a)
        obs, _, term, trunc, _ = env.step(a)
        if term or trunc:
            break
    return pol, np.array(out)


def test_an_agents_train_run_replays_through_rl_zoo3_with_its_normalisation(trained):
    """rl-zoo3 finds <run>/<env>/config.yml (normalize), args.yml and vecnormalize.pkl, so its
    enjoy runs the policy on normalised observations, acting step for step as our loader does."""
    from wmr_gym.agents.normalization import load_npz

    tmp, _ = trained
    env, zoo_actions, raw = _rl_zoo3_replay(tmp, "WMRPointToPose-v2")
    model_path = env["model_path"]
    assert model_path.endswith("ppo/WMRPointToPose-v2_1/WMRPointToPose-v2.zip")
    assert env["vecnormalize"] and env["training"] is False and env["norm_reward"] is False
    ours = load_npz(tmp / "ppo" / "WMRPointToPose-v2_1" / "WMRPointToPose-v2" / "vecnormalize.npz")
    np.testing.assert_array_equal(env["mean"], ours.obs_mean)
    np.testing.assert_array_equal(env["var"], ours.obs_var)
    assert not np.allclose(ours.normalize(raw[0]), raw[0])  # the statistics matter
    pol, our_actions = _our_actions(model_path, "WMRPointToPose-v2", 3, len(zoo_actions))
    assert pol.stats.source.endswith("vecnormalize.npz")  # ours never reads the pickle
    np.testing.assert_allclose(zoo_actions, our_actions, rtol=1e-5, atol=1e-6)


def test_rl_zoo3_enjoy_command_replays_an_agents_train_run(trained):
    _needs_rl_zoo3()
    tmp, _ = trained
    cmd = [sys.executable, "-m", "rl_zoo3.enjoy", "--algo", "ppo", "--env", "WMRPointToPose-v2"]
    cmd += ["--gym-packages", "wmr_gym", "-f", str(tmp), "--exp-id", "1", "--no-render"]
    cmd += ["-n", "20", "--num-threads", "1"]
    proc = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert "Loading running average" in proc.stdout, proc.stdout


@pytest.fixture(scope="module")
def zoo_run(tmp_path_factory):
    """A real rl-zoo3 training run (256 timesteps, one evaluation) on our hyperparameter file."""
    _needs_rl_zoo3()
    tmp = tmp_path_factory.mktemp("zoo")
    cmd = [sys.executable, "-m", "rl_zoo3.train", "--algo", "ppo", "--env", "WMRPointToPose-v2"]
    cmd += ["--gym-packages", "wmr_gym", "-conf", str(ROOT / "wmr_gym/agents/hyperparams/ppo.yml")]
    cmd += ["-params", "n_envs:2", "n_steps:128", "batch_size:64", "n_epochs:1", "-n", "256"]
    cmd += ["--eval-freq", "256", "--eval-episodes", "1", "--num-threads", "1", "--seed", "0"]
    cmd += ["-f", str(tmp), "--verbose", "0"]
    proc = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr[-3000:]
    run = tmp / "ppo" / "WMRPointToPose-v2_1"
    assert (run / "best_model.zip").is_file() and (run / "WMRPointToPose-v2.zip").is_file()
    assert (run / "WMRPointToPose-v2" / "vecnormalize.pkl").is_file()
    return tmp, run


def test_rl_zoo3_best_model_is_evaluated_with_its_statistics(zoo_run, capsys):
    """rl-zoo3's best_model.zip with <run>/<env>/vecnormalize.pkl: our loader finds the pickle
    and acts as rl-zoo3's own enjoy --load-best does, step for step; agents.evaluate too."""
    from wmr_gym.agents.evaluate import main

    tmp, run = zoo_run
    env, zoo_actions, raw = _rl_zoo3_replay(tmp, "WMRPointToPose-v2", load_best=True)
    assert env["model_path"].endswith("best_model.zip") and env["vecnormalize"]
    pol, our_actions = _our_actions(env["model_path"], "WMRPointToPose-v2", 3, len(zoo_actions))
    assert pol.stats.source == str(run / "WMRPointToPose-v2" / "vecnormalize.pkl")
    assert not np.allclose(pol.stats.normalize(raw[0]), raw[0])  # the statistics matter
    np.testing.assert_allclose(zoo_actions, our_actions, rtol=1e-5, atol=1e-6)
    summary = main([str(run / "best_model.zip"), "--env", "WMRPointToPose-v2", "--episodes", "1"])
    assert summary["statistics"] == str(run / "WMRPointToPose-v2" / "vecnormalize.pkl")
    assert summary["episodes"] == 1
