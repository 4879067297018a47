"""Train PPO on Ray RLlib (new API stack), with env runners as Ray actors, on one machine or a
Ray cluster of many, unchanged:

    python -m agents.train_rllib --env WMRWallFollow-v2 [--num-env-runners 2]
        [--num-envs-per-env-runner 64] [--iterations K | -n TIMESTEPS] [--address auto]
        [--seed S] [-f logs] [--env-kwargs KEY:VALUE ...]

Each env runner is a Ray actor (1 CPU by default) that makes its envs with
``gym.make_vec("wmr_gym:<id>", num_envs=N, vectorization_mode="vector_entry_point")``: the
``wmr_gym:`` prefix makes the actor's process import ``wmr_gym`` (which registers the ids), and
``vector_entry_point`` gives the package's native vector env (N robots in one process and one
pymunk Space) instead of N single envs (``--vectorize-mode sync`` or ``async`` for those). The
learner is the driver process (RLlib's ``num_learners=0``).

Where it runs: ``--address`` is passed to ``ray.init``. Without it, Ray connects to the cluster in
``RAY_ADDRESS`` or the one ``ray start`` last started on this machine, else it starts a local Ray
instance (``--num-cpus`` sizes that one); ``--address auto`` insists on an existing cluster, and
``--address local`` on a new local instance. On a cluster (``ray start --head`` on one node,
``ray start --address=HEAD:6379`` on the others, agents/README.md) the env runners are placed on
any node with a free CPU; every node needs ``wmr-gym[ray]`` installed in the same Python
environment.

Hyperparameters come from ``wmr_gym/agents/hyperparams/ppo.yml`` (the SB3 entry of the env, one source
of truth) translated to RLlib's names: ``n_steps * n_envs`` samples per iteration
(``train_batch_size_per_learner``), ``batch_size`` (minibatch), ``n_epochs``, ``gamma``,
``gae_lambda``, ``learning_rate`` (a ``lin_<rate>`` schedule runs at its initial rate, with a
note), ``clip_range``, ``ent_coef``, ``vf_coef``, ``max_grad_norm``
(global norm), ``net_arch`` (separate policy and value MLPs of that size, tanh) and
``log_std_init`` (a state-independent log std, as SB3's). ``norm_obs`` becomes RLlib's
``MeanStdFilter`` (running mean / std of the observations, merged across env runners);
``norm_reward`` has no RLlib counterpart and is ignored (the script says so). No KL penalty
(SB3's PPO has none).

Each run writes, in ``<log-folder>/ppo_rllib/<env>_<k>/``: ``config.json`` (the translated
hyperparameters and the run's settings), ``command.txt``, ``progress.jsonl`` (one line per
iteration: env steps, time, timesteps/s, episode return and length, success rate, collision rate,
fraction of steps at the torque limit), TensorBoard scalars of the same (when ``tensorboardX`` or
``torch.utils.tensorboard`` is installed) and RLlib checkpoints in ``checkpoint/`` (every
``--checkpoint-freq`` iterations and at the end; ``Algorithm.from_checkpoint`` restores one).
Timesteps/s is the env steps sampled in an iteration over its wall time (sampling and the PPO
update together). Ctrl-C saves the checkpoint and exits with 130. Every argument, the log folder
and the env options (an env is made with them) are checked before Ray starts (a bad one: a
one-line error, exit code 2).
"""

from __future__ import annotations

import argparse
import json
import math
import shlex
import sys
import time
from pathlib import Path
from typing import Any

from .common import (
    check_output_dir,
    check_wmr_env,
    fail,
    finite_at_least,
    int_at_least,
    load_hyperparams,
    parse_literal,
)

VECTORIZE_MODES = ("vector_entry_point", "sync", "async")
#: Keys of ``ppo.yml`` this script translates (others are reported and ignored).
USED_KEYS = {
    "n_envs",
    "n_timesteps",
    "policy",
    "normalize",
    "n_steps",
    "batch_size",
    "n_epochs",
    "gamma",
    "gae_lambda",
    "learning_rate",
    "ent_coef",
    "clip_range",
    "max_grad_norm",
    "vf_coef",
    "policy_kwargs",
    "env_kwargs",
}


def rllib_id(env_id: str) -> str:
    """``wmr_gym:<id>``: the form that makes a Ray worker import ``wmr_gym`` before ``make``."""
    return env_id if env_id.startswith("wmr_gym:") else f"wmr_gym:{env_id}"


def _number(hp: dict[str, Any], key: str, default: float | None = None) -> float:
    value = hp.get(key, default)
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise ValueError(f"hyperparameter {key} must be a finite number here, got {value!r}")
    return float(value)


def _learning_rate(hp: dict[str, Any]) -> float:
    """The rate, or the initial rate of rl-zoo3's ``lin_<rate>`` (RLlib runs it constant; the
    script says so)."""
    value = hp.get("learning_rate", 3e-4)
    if isinstance(value, str) and value.startswith("lin_"):
        try:
            value = float(value[4:])
        except ValueError:
            pass  # _number names the text
    return _number({"learning_rate": value}, "learning_rate")


def translate_hyperparams(hp: dict[str, Any]) -> dict[str, Any]:
    """The SB3 PPO entry ``hp`` (``ppo.yml``) in RLlib's terms (see the module docstring).
    Raises ValueError naming a key whose value RLlib cannot take (a schedule, two net sizes)."""
    # SB3's classes (ObservationFields) by name only: the Ray venv has no SB3
    policy_kwargs = parse_literal(hp.get("policy_kwargs", {}), classes=False) or {}
    arch = policy_kwargs.get("net_arch", [64, 64])
    if isinstance(arch, dict):
        pi, vf = list(arch.get("pi", [64, 64])), list(arch.get("vf", [64, 64]))
        if pi != vf:
            raise ValueError(
                f"policy_kwargs net_arch: RLlib's default module takes one size for the policy "
                f"and value nets, got pi={pi} vf={vf}"
            )
        arch = pi
    normalize = parse_literal(hp.get("normalize", False))
    if isinstance(normalize, bool):
        normalize = {"norm_obs": normalize, "norm_reward": normalize}
    n_steps, n_envs = int(hp.get("n_steps", 2048)), int(hp.get("n_envs", 1))
    return {
        "train_batch_size_per_learner": n_steps * n_envs,
        "minibatch_size": int(hp.get("batch_size", 64)),
        "num_epochs": int(hp.get("n_epochs", 10)),
        "gamma": _number(hp, "gamma", 0.99),
        "lambda_": _number(hp, "gae_lambda", 0.95),
        "lr": _learning_rate(hp),
        "lr_schedule_dropped": isinstance(hp.get("learning_rate"), str),
        "policy_kwargs_dropped": sorted(set(policy_kwargs) - {"net_arch", "log_std_init"}),
        "clip_param": _number(hp, "clip_range", 0.2),
        "entropy_coeff": _number(hp, "ent_coef", 0.0),
        "vf_loss_coeff": _number(hp, "vf_coef", 0.5),
        "grad_clip": _number(hp, "max_grad_norm", 0.5),
        "fcnet_hiddens": [int(n) for n in arch],
        "log_std_init": float(policy_kwargs.get("log_std_init", 0.0)),
        "norm_obs": bool(normalize.get("norm_obs", True)),
        "norm_reward": bool(normalize.get("norm_reward", False)),
        "n_envs": n_envs,
        "n_timesteps": int(_number(hp, "n_timesteps", 1e6)),
    }


def _episode_infos(episode: Any, prev_chunks: list | None) -> list[dict]:
    infos: list[dict] = []
    for chunk in [*(prev_chunks or []), episode]:
        infos.extend(chunk.get_infos())
    return infos


def make_callbacks_class() -> type:
    """An ``RLlibCallback`` that logs each finished episode's success, collision and fraction
    of steps with a wheel at the torque limit (from the env's ``info``)."""
    from ray.rllib.callbacks.callbacks import RLlibCallback

    class WMRMetrics(RLlibCallback):
        def on_episode_end(self, *, episode, prev_episode_chunks=None, metrics_logger=None, **kw):
            if metrics_logger is None:
                return
            infos = [i for i in _episode_infos(episode, prev_episode_chunks) if "saturated" in i]
            if not infos:
                return
            saturated = [bool(max(bool(s) for s in i["saturated"])) for i in infos]
            metrics_logger.log_value("success", float(bool(infos[-1].get("is_success"))))
            metrics_logger.log_value("collision", float(any(bool(i["collision"]) for i in infos)))
            metrics_logger.log_value("at_torque_limit", sum(saturated) / len(saturated))

    return WMRMetrics


def build_config(
    env_id: str,
    hp: dict[str, Any],
    *,
    num_env_runners: int,
    num_envs_per_env_runner: int,
    vectorize_mode: str = "vector_entry_point",
    num_cpus_per_env_runner: float = 1.0,
    seed: int = 0,
    env_kwargs: dict[str, Any] | None = None,
):
    """The ``PPOConfig`` of a run: ``hp`` from :func:`translate_hyperparams`."""
    from ray.rllib.algorithms.ppo import PPOConfig
    from ray.rllib.core.rl_module.default_model_config import DefaultModelConfig

    if vectorize_mode not in VECTORIZE_MODES:
        raise ValueError(f"vectorize_mode must be one of {VECTORIZE_MODES}, got {vectorize_mode!r}")
    connector = None
    if hp["norm_obs"]:
        from ray.rllib.connectors.env_to_module import MeanStdFilter

        def connector(env, spaces=None, device=None):
            return MeanStdFilter()

    config = (
        PPOConfig()
        .environment(rllib_id(env_id), env_config=dict(env_kwargs or {}))
        .env_runners(
            num_env_runners=num_env_runners,
            num_envs_per_env_runner=num_envs_per_env_runner,
            gym_env_vectorize_mode=vectorize_mode,
            num_cpus_per_env_runner=num_cpus_per_env_runner,
            env_to_module_connector=connector,
            rollout_fragment_length="auto",
        )
        .learners(num_learners=0)
        .training(
            train_batch_size_per_learner=hp["train_batch_size_per_learner"],
            minibatch_size=hp["minibatch_size"],
            num_epochs=hp["num_epochs"],
            gamma=hp["gamma"],
            lambda_=hp["lambda_"],
            lr=hp["lr"],
            clip_param=hp["clip_param"],
            entropy_coeff=hp["entropy_coeff"],
            vf_loss_coeff=hp["vf_loss_coeff"],
            grad_clip=hp["grad_clip"],
            grad_clip_by="global_norm",
            use_kl_loss=False,
        )
        .rl_module(
            model_config=DefaultModelConfig(
                fcnet_hiddens=hp["fcnet_hiddens"],
                fcnet_activation="tanh",
                vf_share_layers=False,
                free_log_std=True,
            )
        )
        .callbacks(make_callbacks_class())
        .debugging(seed=seed)
    )
    return config


def set_log_std(algo: Any, value: float) -> None:
    """Set the policy's free log std to ``value`` on the learner, then on the env runners
    (waiting for them: RLlib's default sync returns before they have the weights)."""
    import torch
    from ray.rllib.core import DEFAULT_MODULE_ID

    def fill(learner: Any) -> None:
        with torch.no_grad():
            learner.module[DEFAULT_MODULE_ID].pi.log_std.fill_(value)

    algo.learner_group.foreach_learner(fill)
    algo.env_runner_group.sync_weights(
        from_worker_or_learner_group=algo.learner_group, inference_only=True, timeout_seconds=60.0
    )


def iteration_row(result: dict[str, Any], wall_s: float) -> dict[str, Any]:
    """One ``progress.jsonl`` line from ``Algorithm.train()``'s result."""
    runners = result.get("env_runners", {})
    steps = int(runners.get("num_env_steps_sampled", 0))

    def metric(key: str) -> float | None:
        value = runners.get(key)
        return None if value is None or not math.isfinite(float(value)) else float(value)

    return {
        "iteration": int(result["training_iteration"]),
        "env_steps": steps,
        "env_steps_total": int(result.get("num_env_steps_sampled_lifetime", 0)),
        "time_s": wall_s,
        "timesteps_per_s": steps / wall_s if wall_s > 0 else None,
        "episodes": int(runners.get("num_episodes", 0)),
        "episode_return_mean": metric("episode_return_mean"),
        "episode_len_mean": metric("episode_len_mean"),
        "success_rate": metric("success"),
        "collision_rate": metric("collision"),
        "at_torque_limit": metric("at_torque_limit"),
    }


def _fmt(value: float | None, spec: str) -> str:
    return "-" if value is None else format(value, spec)


def print_row(row: dict[str, Any]) -> None:
    print(
        f"iter {row['iteration']:4d}  steps {row['env_steps_total']:9d}  "
        f"{_fmt(row['timesteps_per_s'], '7.0f')} steps/s  "
        f"return {_fmt(row['episode_return_mean'], '8.2f')}  "
        f"len {_fmt(row['episode_len_mean'], '5.0f')}  "
        f"success {_fmt(row['success_rate'], '4.2f')}  "
        f"collision {_fmt(row['collision_rate'], '4.2f')}",
        flush=True,
    )


def init_ray(address: str | None, num_cpus: int | None) -> None:
    """Connect to (or start) Ray; see the module docstring. Already connected: nothing."""
    import ray

    if ray.is_initialized():
        return
    kwargs: dict[str, Any] = {"include_dashboard": False}
    if num_cpus is not None:
        kwargs["num_cpus"] = num_cpus
    if address is not None:
        kwargs["address"] = address
    ray.init(**kwargs)


class _StoreDict(argparse.Action):
    """``KEY:VALUE ...`` (rl-zoo3's ``--env-kwargs``), each value a Python literal."""

    def __call__(self, parser, namespace, values, option_string=None):
        out: dict[str, Any] = {}
        for item in values:
            key, sep, text = item.partition(":")
            if not sep or not key:
                parser.error(f"{option_string}: expected KEY:VALUE, got {item!r}")
            try:
                out[key] = parse_literal(text)
            except (ValueError, SyntaxError):
                parser.error(f"{option_string}: {key}: not a Python literal: {text!r}")
        setattr(namespace, self.dest, out)


def parse_args(argv: list[str] | None) -> argparse.Namespace:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--env", required=True, help="a wmr_gym env id, e.g. WMRWallFollow-v2")
    ap.add_argument(
        "-n",
        "--n-timesteps",
        type=int_at_least(1),
        default=None,
        help="train until this many env steps (default: ppo.yml's n_timesteps)",
    )
    ap.add_argument(
        "--iterations", type=int_at_least(1), default=None, help="exactly this many iterations"
    )
    ap.add_argument("--num-env-runners", type=int_at_least(1), default=2)
    ap.add_argument(
        "--num-envs-per-env-runner",
        type=int_at_least(1),
        default=None,
        help="robots per env runner (default: ppo.yml's n_envs over the runners)",
    )
    ap.add_argument("--vectorize-mode", choices=VECTORIZE_MODES, default="vector_entry_point")
    ap.add_argument(
        "--num-cpus-per-env-runner", type=finite_at_least(0.0, strict=True), default=1.0
    )
    ap.add_argument(
        "--train-batch-size",
        type=int_at_least(1),
        default=None,
        help="env steps per iteration (default: ppo.yml's n_steps * n_envs)",
    )
    ap.add_argument("--minibatch-size", type=int_at_least(1), default=None)
    ap.add_argument("--num-epochs", type=int_at_least(1), default=None)
    ap.add_argument("--address", default=None, help="Ray address (auto, local, HOST:PORT)")
    ap.add_argument("--num-cpus", type=int_at_least(1), default=None, help="for a new local Ray")
    ap.add_argument("--seed", type=int_at_least(0), default=0)
    ap.add_argument("-f", "--log-folder", default="logs")
    ap.add_argument("-conf", "--conf-file", default=None, help="hyperparameter yml (default ours)")
    ap.add_argument("--env-kwargs", nargs="+", action=_StoreDict, default={}, metavar="KEY:VALUE")
    ap.add_argument(
        "--num-threads", type=int_at_least(1), default=None, help="torch threads of the learner"
    )
    ap.add_argument("--checkpoint-freq", type=int_at_least(1), default=10, help="iterations")
    return ap.parse_args(argv)


def _run_dir(log_folder: Path, env_id: str) -> Path:
    base = log_folder / "ppo_rllib"
    k = 1
    while (base / f"{env_id}_{k}").exists():
        k += 1
    return base / f"{env_id}_{k}"


def _tensorboard(path: Path) -> Any:
    try:
        from tensorboardX import SummaryWriter
    except ImportError:
        try:
            from torch.utils.tensorboard import SummaryWriter
        except ImportError:
            return None
    return SummaryWriter(str(path))


def main(argv: list[str] | None = None) -> list[dict[str, Any]]:
    """Run the training; returns the ``progress.jsonl`` rows."""
    args = parse_args(argv)
    env_id = args.env.removeprefix("wmr_gym:")
    if (err := check_wmr_env(env_id)) is not None:
        fail(err)
    if (err := check_output_dir(args.log_folder, "--log-folder")) is not None:
        fail(err)
    try:
        raw = load_hyperparams("ppo", env_id, args.conf_file)
        hp = translate_hyperparams(raw)
    except (FileNotFoundError, KeyError, ValueError) as e:
        fail(str(e.args[0] if isinstance(e, KeyError) else e))
    ignored = sorted(set(raw) - USED_KEYS)
    if ignored:
        print(f"note: ppo.yml keys with no RLlib translation, ignored: {', '.join(ignored)}")
    if "callback" in raw:
        print(
            "note: callback names SB3 callbacks (e.g. wmr_gym.sb3.RewardCurriculum), which RLlib "
            "does not run: the env's own reward weights apply from the start"
        )
    if hp["norm_reward"]:
        print("note: norm_reward has no RLlib counterpart; rewards are not normalised")
    if hp.pop("lr_schedule_dropped"):
        print(
            f"note: learning_rate {raw['learning_rate']!r} is a schedule; RLlib runs its "
            f"initial rate {hp['lr']} constant"
        )
    dropped = hp.pop("policy_kwargs_dropped")
    if dropped:
        print(
            f"note: policy_kwargs {', '.join(dropped)} are SB3's (e.g. ObservationFields); "
            "RLlib's default module ignores them and sees the whole observation"
        )
    for key, flag in (
        ("train_batch_size_per_learner", args.train_batch_size),
        ("minibatch_size", args.minibatch_size),
        ("num_epochs", args.num_epochs),
    ):
        if flag is not None:
            hp[key] = flag
    if hp["minibatch_size"] > hp["train_batch_size_per_learner"]:
        fail(
            f"minibatch size {hp['minibatch_size']} exceeds the train batch size "
            f"{hp['train_batch_size_per_learner']}"
        )
    runners = args.num_env_runners
    per_runner = args.num_envs_per_env_runner or max(1, hp["n_envs"] // runners)
    env_kwargs = {**(parse_literal(raw.get("env_kwargs", {})) or {}), **args.env_kwargs}
    try:  # a bad env kwarg fails here, with the env's own message, not inside a Ray actor
        import gymnasium as gym

        gym.make(env_id, **env_kwargs).close()
    except (TypeError, ValueError) as e:
        fail(f"--env-kwargs {env_kwargs}: {e}")
    total = args.n_timesteps or hp["n_timesteps"]
    iterations = args.iterations or math.ceil(total / hp["train_batch_size_per_learner"])

    if args.num_threads is not None:
        import torch

        torch.set_num_threads(args.num_threads)
    init_ray(args.address, args.num_cpus)
    config = build_config(
        env_id,
        hp,
        num_env_runners=runners,
        num_envs_per_env_runner=per_runner,
        vectorize_mode=args.vectorize_mode,
        num_cpus_per_env_runner=args.num_cpus_per_env_runner,
        seed=args.seed,
        env_kwargs=env_kwargs,
    )
    algo = config.build_algo()
    set_log_std(algo, hp["log_std_init"])

    run = _run_dir(Path(args.log_folder), env_id)
    run.mkdir(parents=True)
    settings = {
        "env": env_id,
        "hyperparams": hp,
        "env_kwargs": env_kwargs,
        "num_env_runners": runners,
        "num_envs_per_env_runner": per_runner,
        "vectorize_mode": args.vectorize_mode,
        "iterations": iterations,
        "seed": args.seed,
    }
    (run / "config.json").write_text(json.dumps(settings, indent=2) + "\n")
    (run / "command.txt").write_text(
        shlex.join(
            [
                sys.executable,
                "-m",
                "wmr_gym.agents.train_rllib",
                *(sys.argv[1:] if argv is None else argv),
            ]
        )
        + "\n"
    )
    print(
        f"training PPO (RLlib) on {env_id}: {runners} env runner(s) x {per_runner} env(s) "
        f"({args.vectorize_mode}), {hp['train_batch_size_per_learner']} steps x {iterations} "
        f"iterations -> {run}"
    )
    writer = _tensorboard(run / "tb")
    rows: list[dict[str, Any]] = []
    try:
        with open(run / "progress.jsonl", "w") as progress:
            for it in range(1, iterations + 1):
                t0 = time.perf_counter()
                result = algo.train()
                row = iteration_row(result, time.perf_counter() - t0)
                rows.append(row)
                progress.write(json.dumps(row) + "\n")
                progress.flush()
                print_row(row)
                if writer is not None:
                    for key, value in row.items():
                        if key not in ("iteration", "env_steps_total") and value is not None:
                            writer.add_scalar(f"wmr/{key}", value, row["env_steps_total"])
                if it % args.checkpoint_freq == 0 and it < iterations:
                    algo.save_to_path(str((run / "checkpoint").resolve()))
    except KeyboardInterrupt:
        interrupted = True
    else:
        interrupted = False
    finally:
        algo.save_to_path(str((run / "checkpoint").resolve()))
        if writer is not None:
            writer.close()
        algo.stop()
    steps = sum(r["env_steps"] for r in rows)
    wall = sum(r["time_s"] for r in rows)
    rate = f"{steps / wall:.0f} timesteps/s" if wall > 0 else "no iteration finished"
    print(f"{steps} env steps in {wall:.1f} s: {rate}; saved {run}")
    if interrupted:
        print(f"interrupted after {len(rows)} iterations; the checkpoint is saved", file=sys.stderr)
        raise SystemExit(130)
    return rows


if __name__ == "__main__":
    main()
