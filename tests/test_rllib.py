"""agents.train_rllib: PPO on Ray RLlib (new API stack), env runners as Ray actors.

The Ray tests start a local Ray instance of 2 CPUs (one per env runner) and skip only when Ray
RLlib is not installed (it lives in its own venv in CI: it pins an older gymnasium)."""

from __future__ import annotations

import json
import os

import numpy as np
import pytest

from wmr_gym.agents import train_rllib
from wmr_gym.agents.common import load_hyperparams, parse_literal

SMALL = ["--train-batch-size", "256", "--minibatch-size", "128", "--num-epochs", "1"]


def test_hyperparams_translate_from_the_sb3_entry():
    hp = train_rllib.translate_hyperparams(load_hyperparams("ppo", "WMRWallFollow-v2"))
    raw = load_hyperparams("ppo", "WMRWallFollow-v2")
    assert hp["train_batch_size_per_learner"] == raw["n_steps"] * raw["n_envs"]
    assert hp["minibatch_size"] == raw["batch_size"]
    assert hp["gamma"] == raw["gamma"] and hp["lambda_"] == raw["gae_lambda"]
    kwargs = parse_literal(raw["policy_kwargs"], classes=False)
    assert hp["fcnet_hiddens"] == [64, 64] and hp["log_std_init"] == kwargs["log_std_init"]
    assert hp["norm_obs"] is True
    # rl-zoo3's linear schedule: RLlib gets its initial rate, and the script says so
    assert raw["learning_rate"] == "lin_3e-4" and hp["lr"] == 3e-4 and hp["lr_schedule_dropped"]
    p2p = train_rllib.translate_hyperparams(load_hyperparams("ppo", "WMRPointToPose-v2"))
    assert p2p["policy_kwargs_dropped"] == ["features_extractor_class", "features_extractor_kwargs"]


def test_hyperparams_rllib_cannot_take_are_named():
    with pytest.raises(ValueError, match="learning_rate"):
        train_rllib.translate_hyperparams({"learning_rate": "cos_3e-4"})
    with pytest.raises(ValueError, match="net_arch"):
        train_rllib.translate_hyperparams(
            {"policy_kwargs": "dict(net_arch=dict(pi=[64], vf=[128]))"}
        )


def test_rllib_id_makes_workers_import_the_package():
    assert train_rllib.rllib_id("WMRWallFollow-v2") == "wmr_gym:WMRWallFollow-v2"
    assert train_rllib.rllib_id("wmr_gym:WMRPointToPose-v2") == "wmr_gym:WMRPointToPose-v2"


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--env", "CartPole-v1"], "not a wmr_gym env"),
        (["--env", "WMRWallFollow-v2", "--env-kwargs", "no_such_option:1"], "no_such_option"),
        (
            ["--env", "WMRWallFollow-v2", "--minibatch-size", "999", "--train-batch-size", "8"],
            "minibatch",
        ),
    ],
)
def test_bad_input_fails_before_ray_starts(argv, message, tmp_path, capsys):
    with pytest.raises(SystemExit) as e:
        train_rllib.main([*argv, "-f", str(tmp_path)])
    assert e.value.code == 2
    assert message in capsys.readouterr().err
    assert not any(tmp_path.iterdir())


def _import_ray():
    """Ray, or a skip; with WMR_REQUIRE_RAY=1 (CI's Ray venv) a missing Ray is an error."""
    if os.environ.get("WMR_REQUIRE_RAY") == "1":
        import ray
        import ray.rllib  # noqa: F401

        return ray
    ray = pytest.importorskip("ray")
    pytest.importorskip("ray.rllib")
    return ray


@pytest.fixture(scope="module")
def local_ray():
    ray = _import_ray()
    if ray.is_initialized():
        ray.shutdown()
    ray.init(address="local", num_cpus=2, include_dashboard=False, log_to_driver=False)
    yield ray
    ray.shutdown()


@pytest.mark.slow
def test_one_iteration_with_two_env_runners_as_a_user_runs_it(local_ray, tmp_path):
    rows = train_rllib.main(
        ["--env", "WMRWallFollow-v2", "--iterations", "1", "--num-env-runners", "2"]
        + ["--num-envs-per-env-runner", "2", "-f", str(tmp_path), *SMALL]
    )
    run = tmp_path / "ppo_rllib" / "WMRWallFollow-v2_1"
    assert len(rows) == 1 and rows[0]["iteration"] == 1
    assert rows[0]["env_steps"] >= 256 and rows[0]["timesteps_per_s"] > 0
    lines = (run / "progress.jsonl").read_text().splitlines()
    assert [json.loads(line) for line in lines] == rows
    config = json.loads((run / "config.json").read_text())
    assert config["num_env_runners"] == 2 and config["vectorize_mode"] == "vector_entry_point"
    assert (run / "checkpoint" / "rllib_checkpoint.json").is_file()


@pytest.mark.slow
def test_env_runners_are_actors_on_the_native_vector_env_and_ppo_learns(local_ray):
    """Both ids' envs are made in the actors (their own processes) as the package's native
    vector env; the free log std reaches them; one iteration samples the batch from both
    actors and changes the policy's weights."""
    from ray.rllib.core import DEFAULT_MODULE_ID

    raw = load_hyperparams("ppo", "WMRPointToPose-v2")
    want_log_std = parse_literal(raw["policy_kwargs"], classes=False)["log_std_init"]
    hp = train_rllib.translate_hyperparams(raw)
    hp.update(train_batch_size_per_learner=256, minibatch_size=128, num_epochs=1)
    algo = train_rllib.build_config(
        "WMRPointToPose-v2", hp, num_env_runners=2, num_envs_per_env_runner=3, seed=1
    ).build_algo()
    try:
        train_rllib.set_log_std(algo, hp["log_std_init"])

        def describe(runner):
            log_std = runner.module.pi.log_std.detach().numpy().copy()
            return os.getpid(), type(runner.env.unwrapped).__name__, runner.num_envs, log_std

        seen = algo.env_runner_group.foreach_env_runner(describe, local_env_runner=False)
        assert len({pid for pid, *_ in seen}) == 2 and os.getpid() not in {s[0] for s in seen}
        for _, cls, n, log_std in seen:
            assert cls == "WMRPointToPoseVectorEnv" and n == 3
            np.testing.assert_allclose(log_std, want_log_std, rtol=1e-6)

        def weights():
            module = algo.learner_group._learner.module[DEFAULT_MODULE_ID]
            return {k: v.detach().clone().numpy() for k, v in module.state_dict().items()}

        before = weights()
        result = algo.train()
        after = weights()
        stepped = algo.env_runner_group.foreach_env_runner(  # steps into each robot's episode
            lambda r: int(r.env.unwrapped._elapsed.sum()), local_env_runner=False
        )
        assert len(stepped) == 2 and all(s > 0 for s in stepped), stepped
        assert result["env_runners"]["num_env_steps_sampled"] >= 256
        assert any(not np.array_equal(before[k], after[k]) for k in before)
    finally:
        algo.stop()


@pytest.mark.slow
def test_the_script_runs_unchanged_on_a_two_node_cluster(tmp_path, monkeypatch):
    """Two Ray nodes (one CPU each) on this machine: the script, given the cluster's address,
    places its two env runners on different nodes and trains."""
    ray = _import_ray()
    from ray.cluster_utils import Cluster
    from ray.rllib.algorithms.algorithm import Algorithm

    if ray.is_initialized():
        ray.shutdown()
    cluster = Cluster(initialize_head=True, head_node_args={"num_cpus": 1})
    try:
        cluster.add_node(num_cpus=1)
        cluster.wait_for_nodes()
        nodes: list[str] = []
        train = Algorithm.train

        def train_and_look(self):
            result = train(self)
            nodes.extend(
                self.env_runner_group.foreach_env_runner(
                    lambda r: ray.get_runtime_context().get_node_id(), local_env_runner=False
                )
            )
            return result

        monkeypatch.setattr(Algorithm, "train", train_and_look)
        rows = train_rllib.main(
            ["--env", "WMRPointToPose-v2", "--iterations", "1", "--num-env-runners", "2"]
            + ["--num-envs-per-env-runner", "2", "-f", str(tmp_path), "--address", cluster.address]
            + SMALL
        )
        assert rows[0]["env_steps"] >= 256
        alive = {n["NodeID"] for n in ray.nodes() if n["Alive"]}
        assert len(alive) == 2 and len(nodes) == 2 and set(nodes) == alive
    finally:
        ray.shutdown()
        cluster.shutdown()
