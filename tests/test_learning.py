"""What a researcher training on the envs relies on: the policy-side observation selection
(:class:`wmr_gym.sb3.ObservationFields`) and the env's own metrics in TensorBoard."""

import json
import shutil
import subprocess
import sys
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import wmr_gym  # noqa: F401

pytest.importorskip("stable_baselines3")
import torch  # noqa: E402
from stable_baselines3 import PPO  # noqa: E402

from wmr_gym.sb3 import ObservationFields, make_sb3_vec_env  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
P2P = "WMRPointToPose-v3"
FIELDS = ["goal_x_robot", "goal_y_robot", "speed"]


def _model(tmp_path=None):
    torch.manual_seed(0)
    venv = make_sb3_vec_env(P2P, 2, seed=0)
    kwargs = dict(
        features_extractor_class=ObservationFields,
        features_extractor_kwargs=dict(env_id=P2P, fields=FIELDS),
        net_arch=[8],
    )
    return PPO("MlpPolicy", venv, n_steps=8, batch_size=16, policy_kwargs=kwargs, seed=0)


def test_the_policy_sees_only_the_named_fields_and_keeps_them_when_loaded(tmp_path):
    model = _model()
    layout = gym.make(P2P).unwrapped.observation_layout
    obs = gym.make(P2P).reset(seed=3)[0]
    act = model.predict(obs, deterministic=True)[0]
    other = obs.copy()
    for name in ("x_est", "y_est", "goal_x", "goal_theta", "yaw_rate"):  # not selected
        other[layout[name]] += 1.5
    assert np.array_equal(model.predict(other, deterministic=True)[0], act)
    moved = obs.copy()
    moved[layout["goal_y_robot"]] += 1.5  # selected
    assert not np.allclose(model.predict(moved, deterministic=True)[0], act)
    model.save(tmp_path / "m.zip")
    loaded = PPO.load(tmp_path / "m.zip", device="cpu")
    assert loaded.policy.features_extractor.fields == tuple(FIELDS)
    for o in (obs, other, moved):
        assert np.array_equal(
            loaded.predict(o, deterministic=True)[0], model.predict(o, deterministic=True)[0]
        )


def test_observation_fields_name_what_is_wrong():
    space = gym.make(P2P).observation_space
    with pytest.raises(ValueError, match="no observation field.*'x_true'"):
        ObservationFields(space, P2P, ["speed", "x_true"])
    with pytest.raises(ValueError, match="repeat"):
        ObservationFields(space, P2P, ["speed", "speed"])
    with pytest.raises(ValueError, match="non-empty"):
        ObservationFields(space, P2P, [])
    wf_space = gym.make("WMRWallFollow-v2").observation_space
    with pytest.raises(ValueError, match="shape"):
        ObservationFields(wf_space, P2P, ["speed"])  # another env's observations


def test_tensorboard_gets_the_envs_metrics_from_a_training_run(tmp_path):
    pytest.importorskip("tensorboard")
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    tb = tmp_path / "tb"
    cmd = [
        sys.executable, "-m", "agents.train", "--env", P2P, "--n-envs", "4", "-n", "1024",
        "--log-folder", str(tmp_path / "runs"), "-tb", str(tb), "--eval-freq", "100000",
        "--no-progress", "-params", "n_steps:64", "batch_size:128", "n_epochs:1",
        "--env-kwargs", "max_episode_steps:20",
    ]  # fmt: skip
    proc = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr[-3000:]
    events = list(tb.rglob("events.out.tfevents.*"))
    assert events, list(tb.rglob("*"))
    acc = EventAccumulator(str(events[0].parent))
    acc.Reload()
    tags = set(acc.Tags()["scalars"])
    terms = gym.make(P2P).unwrapped.task.REWARD_WEIGHTS  # every reward term the task declares
    wanted = {"env/success_rate", "env/collision_rate", "env/saturated_fraction"}
    wanted |= {"env/cost_per_step"} | {f"env/reward/{t}" for t in terms}
    assert wanted <= tags, sorted(wanted - tags)
    # 4 robots x 256 steps of 20-step episodes: every rollout after the first ends episodes,
    # and the metrics are rates and fractions
    for tag in ("env/success_rate", "env/collision_rate", "env/saturated_fraction"):
        values = [e.value for e in acc.Scalars(tag)]
        assert len(values) == 4 and all(0.0 <= v <= 1.0 for v in values), (tag, values)
    # a time penalty is paid on every step: its episode sum is -weight * dt * 20 steps
    time_sum = acc.Scalars("env/reward/time")[-1].value
    assert time_sum == pytest.approx(-terms["time"] * 0.05 * 20, rel=1e-5)


def test_seeds_sweep_trains_evaluates_each_seed_and_resumes(tmp_path, capsys):
    pytest.importorskip("matplotlib")
    from wmr_gym.agents.seeds import main as seeds

    runs, out = tmp_path / "runs", tmp_path / "out"
    argv = ["--env", P2P, "--seeds", "0", "1", "-f", str(runs), "--out", str(out)]
    argv += ["-n", "256", "--n-envs", "2", "--episodes", "2", "--eval-freq", "128"]
    argv += ["-params", "n_steps:64", "batch_size:64", "n_epochs:1"]
    summary = seeds(argv)
    assert [(r["env"], r["seed"]) for r in summary["runs"]] == [(P2P, 0), (P2P, 1)]
    for r in summary["runs"]:
        ev = json.loads((out / r["evaluation"]).read_text())
        assert [e["seed"] for e in ev["episodes"]] == [1000, 1001]  # the held-out seeds
        assert r["success_rate"] == ev["success_rate"] and not r["demonstrations"]
        assert Path(r["run_dir"]).is_dir() and r["num_timesteps"] >= 256
    assert json.loads((out / "ppo_summary.json").read_text())["envs"][P2P]["runs"] == 2
    assert (out / "ppo_learning_curves.png").stat().st_size > 0
    before = sorted(p.name for p in (runs / "ppo").iterdir())
    seeds(argv)  # both runs are in the summary: nothing is trained again
    assert sorted(p.name for p in (runs / "ppo").iterdir()) == before
    assert "in " in capsys.readouterr().out
    # a fresh clone: seed 0's run folder is gone; a sweep of seed 2 keeps its curve (from the
    # curves file) and the summary's other runs, and draws all three
    curves = json.loads((out / "ppo_learning_curves.json").read_text())["curves"]
    gone = summary["runs"][0]["run_dir"]
    shutil.rmtree(gone)
    seeds([*argv[:2], "--seeds", "2", *argv[5:]])
    after = json.loads((out / "ppo_learning_curves.json").read_text())["curves"]
    assert [c["run"] for c in after][:2] == [c["run"] for c in curves] and len(after) == 3
    assert after[0] == next(c for c in curves if c["run"] == gone)
    assert [r["seed"] for r in json.loads((out / "ppo_summary.json").read_text())["runs"]] == [
        0, 1, 2,
    ]  # fmt: skip


def test_seeds_sweep_checks_its_output_paths_before_training(tmp_path):
    from wmr_gym.agents.seeds import main as seeds

    blocker = tmp_path / "file"
    blocker.write_text("")
    with pytest.raises(SystemExit) as e:
        seeds(["--env", P2P, "-f", str(tmp_path / "runs"), "--out", str(blocker)])
    assert e.value.code == 2 and not (tmp_path / "runs").exists()
    with pytest.raises(SystemExit):
        seeds(["--env", "CartPole-v1", "-f", str(tmp_path / "runs")])


def short_run(seed: int = 0, env_id: str = P2P) -> tuple[float, float]:
    """The deterministic policy's mean return on ten fixed episodes (seeds 5000-5009, 200
    steps), before and after 30,000 timesteps of PPO with ppo.yml's point-to-pose policy (its
    observation fields, initial std and gamma; smaller rollouts), the env and the model seeded
    with ``seed``. (``docs/experiments/ppo_from_scratch/learning_test_returns.py`` prints it
    for several seeds.)"""
    from stable_baselines3.common.vec_env import VecNormalize

    from wmr_gym.agents.common import load_hyperparams, parse_literal

    torch.set_num_threads(1)
    hp = load_hyperparams("ppo", env_id)
    kwargs = parse_literal(hp["policy_kwargs"])
    assert kwargs["features_extractor_class"] is ObservationFields
    short = {"max_episode_steps": 200}
    venv = VecNormalize(
        make_sb3_vec_env(env_id, 32, seed=seed, env_kwargs=short), gamma=hp["gamma"]
    )
    model = PPO(
        "MlpPolicy", venv, n_steps=64, batch_size=512, n_epochs=10, gamma=hp["gamma"],
        learning_rate=3e-4, seed=seed, device="cpu", policy_kwargs=kwargs,
    )  # fmt: skip

    def mean_return() -> float:
        venv.training = False
        total = 0.0
        for ep in range(5000, 5010):
            env = gym.make(env_id, **short)
            obs, _ = env.reset(seed=ep)
            done = False
            while not done:
                act = model.predict(venv.normalize_obs(obs), deterministic=True)[0]
                obs, r, term, trunc, _ = env.step(act)
                total, done = total + float(r), term or trunc
        venv.training = True
        return total / 10

    before = mean_return()
    model.learn(30_000)
    return before, mean_return()


def test_a_short_from_scratch_run_improves_the_policy_on_fixed_seeds():
    """A short from-scratch run (:func:`short_run`, training seed 0) raises the mean return by
    more than 1. Measured on -v3 (``learning_test_returns.py`` in docs/experiments/
    ppo_from_scratch, training seeds 0, 1, 2; ``logs/s7_learning_test_returns.txt``): from
    -1.09, -1.10, -0.98 to +1.41, +1.96, +1.60 (on -v2: -1.11, -1.08, -1.01 to +2.55, +2.61, +3.17); the approach potential alone is worth
    the start's distance, 3-8 m, and half its heading error."""
    before, after = short_run(0)
    assert after > before + 1.0, (before, after)


def test_package_ships_a_run_with_its_provenance_and_checks_before_copying(tmp_path):
    from wmr_gym.agents.package import main as package
    from wmr_gym.agents.train import main as train

    run = train(
        ["--env", P2P, "--n-envs", "2", "-n", "256", "-f", str(tmp_path / "runs"), "--seed", "4"]
        + ["--eval-freq", "128", "--eval-episodes", "1", "--no-progress"]
        + ["-params", "n_steps:64", "batch_size:64", "n_epochs:1"]
    )
    run_dir, dest = Path(run["run_dir"]), tmp_path / "pretrained"
    rec = package([str(run_dir), "--which", "best", "--episodes", "2", "--dest", str(dest)])
    command = (run_dir / P2P / "command.txt").read_text().strip()
    assert rec["command"] == command and "--seed 4" in command
    assert rec["demonstrations"] is False and rec["seed"] == 4
    assert rec["evaluation"]["episodes"] == 2 and rec["eval_seed"] == 1000
    assert json.loads((dest / f"{P2P}.json").read_text()) == json.loads(json.dumps(rec))
    assert {p.name for p in dest.iterdir()} == {
        f"{P2P}.json",
        f"{P2P}.zip",
        f"{P2P}.vecnormalize.npz",
        "README.md",
    }
    assert "PPO from scratch" in (dest / "README.md").read_text()
    # a run without its command is refused before anything is copied
    (run_dir / P2P / "command.txt").unlink()
    empty = tmp_path / "empty"
    with pytest.raises(SystemExit, match="command.txt"):
        package([str(run_dir), "--dest", str(empty)])
    assert not empty.exists()


def test_seeds_curves_match_runs_by_folder_and_arguments(tmp_path):
    """A run's curve is its folder's only if the folder holds that run (a fresh clone numbers
    runs from 1 again): otherwise the curve kept from the curves file, matched on the folder
    and the arguments, quoted as ``command.txt`` quotes them or not."""
    import shlex

    from wmr_gym.agents.seeds import _curves

    args = ["--env", P2P, "--seed", "0", "-params", "policy_kwargs:dict(net_arch=[64])"]
    run = str(tmp_path / "runs" / "ppo" / f"{P2P}_1")
    record = {"env": P2P, "seed": 0, "run_dir": run}
    record["command"] = "python -m agents.train " + shlex.join(args)
    curve = {
        "run": run,
        "label": P2P,
        "command": "python -m wmr_gym.agents.train " + shlex.join(args),
    }
    data = tmp_path / "curves.json"
    data.write_text(json.dumps({"curves": [curve]}))
    assert _curves({"runs": [record]}, data) == [curve]  # the folder is gone: the kept curve
    other = {**curve, "command": "python -m wmr_gym.agents.train --env X --seed 1"}
    data.write_text(json.dumps({"curves": [other]}))
    assert _curves({"runs": [record]}, data) == []  # same folder name, another run: not it
