"""Train a PPO agent on a wmr_gym env (rl-zoo3 conventions, our own thin script).

    python -m agents.train --env WMRWallFollow-v0 --algo ppo [--n-timesteps N] [--seed S]
        [--log-folder logs] [--vec-env native|dummy|subproc] [--trained-agent PATH]

Hyperparameters come from ``agents/hyperparams/<algo>.yml`` keyed by env id (rl-zoo3's format);
the command line overrides ``n_timesteps`` and ``n_envs``. Each run writes, in
``<log-folder>/<algo>/<env>_<k>/``: ``config.yml`` (the hyperparameters used), ``args.yml`` (the
command-line arguments), ``command.txt``, TensorBoard logs, periodic checkpoints with their
normalisation statistics, ``best_model.zip`` from the evaluation callback, and the final
``<env>.zip`` with ``<env>/vecnormalize.pkl``. Ctrl-C saves the model and the statistics
before exiting. ``--trained-agent`` resumes from a saved model (its statistics are loaded from
beside it). The envs' native vector env is the default (``--vec-env native``: N robots in one
process and one pymunk Space); ``--vec-env dummy`` / ``subproc`` use SB3's vector envs of single
envs (in process / in worker processes).
The script prints the training throughput, timesteps/s from ``model.num_timesteps``.
"""

from __future__ import annotations

import argparse
import json
import shlex
import signal
import sys
import time
from pathlib import Path
from typing import Any

import yaml

from .common import (
    VEC_ENV_KINDS,
    find_vecnormalize,
    load_hyperparams,
    make_vec_env,
    parse_literal,
)

PPO_KEYS = {
    "n_steps",
    "batch_size",
    "n_epochs",
    "gamma",
    "gae_lambda",
    "learning_rate",
    "ent_coef",
    "vf_coef",
    "clip_range",
    "max_grad_norm",
    "policy_kwargs",
    "target_kl",
    "use_sde",
    "sde_sample_freq",
    "normalize_advantage",
}


def next_run_dir(log_folder: Path, algo: str, env_id: str) -> Path:
    base = log_folder / algo
    base.mkdir(parents=True, exist_ok=True)
    k = 1
    while (base / f"{env_id}_{k}").exists():
        k += 1
    path = base / f"{env_id}_{k}"
    path.mkdir()
    return path


def build_parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--env", required=True, help="a registered env id, e.g. WMRWallFollow-v0")
    ap.add_argument("--algo", default="ppo", choices=["ppo"])
    ap.add_argument("-n", "--n-timesteps", type=int, default=None, help="override n_timesteps")
    ap.add_argument("--n-envs", type=int, default=None, help="override n_envs")
    ap.add_argument(
        "-params",
        "--hyperparams",
        nargs="+",
        default=[],
        metavar="KEY:VALUE",
        help="override hyperparameters, rl-zoo3 style (e.g. learning_rate:1e-4)",
    )
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("-f", "--log-folder", default="logs")
    ap.add_argument("-conf", "--conf-file", default=None, help="hyperparameter yml (default ours)")
    ap.add_argument(
        "--vec-env",
        choices=list(VEC_ENV_KINDS),
        default="native",
        help="native: the envs' own vector env (default, fastest); dummy/subproc: SB3's",
    )
    ap.add_argument("-i", "--trained-agent", default=None, help="resume from this model .zip")
    ap.add_argument("--eval-freq", type=int, default=25_000, help="timesteps between evaluations")
    ap.add_argument("--eval-episodes", type=int, default=20)
    ap.add_argument("--save-freq", type=int, default=100_000, help="timesteps between checkpoints")
    ap.add_argument("--no-progress", action="store_true", help="no progress bar")
    ap.add_argument("--device", default="cpu")
    ap.add_argument(
        "--bc-transitions",
        type=int,
        default=0,
        help="warm start: imitate the env's classical controller on this many "
        "transitions before PPO (0: off; see agents/bc.py)",
    )
    ap.add_argument("--bc-epochs", type=int, default=10)
    ap.add_argument(
        "--bc-noise",
        type=float,
        default=0.1,
        help="std of the noise added to the demonstrator's executed actions",
    )
    ap.add_argument(
        "--actor-warmup",
        type=int,
        default=50_000,
        help="with --bc-transitions: timesteps of PPO with the actor frozen",
    )
    ap.add_argument(
        "--freeze-normalization",
        action="store_true",
        help="with --bc-transitions: keep the VecNormalize statistics set from the "
        "demonstrations fixed during PPO (the cloned policy's inputs stay put)",
    )
    return ap


def main(argv: list[str] | None = None) -> dict[str, Any]:
    args = build_parser().parse_args(argv)
    import gymnasium as gym
    import torch
    from stable_baselines3 import PPO
    from stable_baselines3.common.callbacks import (
        BaseCallback,
        CallbackList,
        CheckpointCallback,
        EvalCallback,
    )
    from stable_baselines3.common.vec_env import VecNormalize

    import wmr_gym  # noqa: F401

    if args.env not in gym.registry:
        raise SystemExit(f"unknown env id {args.env!r}; registered wmr_gym ids: {wmr_gym.ENV_IDS}")
    hp = load_hyperparams(args.algo, args.env, args.conf_file)
    if args.n_timesteps is not None:
        if args.n_timesteps < 1:
            raise SystemExit(f"--n-timesteps must be >= 1, got {args.n_timesteps}")
        hp["n_timesteps"] = args.n_timesteps
    if args.n_envs is not None:
        hp["n_envs"] = args.n_envs
    for item in args.hyperparams:
        key, sep, value = item.partition(":")
        if not sep:
            raise SystemExit(f"--hyperparams takes KEY:VALUE, got {item!r}")
        try:
            hp[key] = parse_literal(value)
        except (ValueError, SyntaxError):
            hp[key] = value
    n_envs, n_timesteps = int(hp["n_envs"]), int(float(hp["n_timesteps"]))
    env_kwargs = parse_literal(hp.get("env_kwargs", {})) or {}
    normalize = parse_literal(hp.get("normalize", False))
    ppo_kwargs = {k: parse_literal(v) for k, v in hp.items() if k in PPO_KEYS}
    unknown = set(hp) - PPO_KEYS - {"n_envs", "n_timesteps", "policy", "normalize", "env_kwargs"}
    if unknown:
        raise SystemExit(f"unknown hyperparameters for {args.env}: {sorted(unknown)}")

    run = next_run_dir(Path(args.log_folder), args.algo, args.env)
    (run / "config.yml").write_text(yaml.safe_dump(hp, sort_keys=True))
    (run / "args.yml").write_text(yaml.safe_dump(vars(args), sort_keys=True))
    (run / "command.txt").write_text(
        " ".join(
            shlex.quote(a)
            for a in [
                "python",
                "-m",
                "agents.train",
                *(argv if argv is not None else sys.argv[1:]),
            ]
        )
        + "\n"
    )
    torch.set_num_threads(1)

    venv = make_vec_env(args.env, n_envs, args.seed, env_kwargs, kind=args.vec_env)
    # the same wrapper chain as the training env (SB3 syncs the statistics along it)
    eval_kind = "native" if args.vec_env == "native" else "dummy"
    eval_env = make_vec_env(args.env, 1, args.seed + 10_000, env_kwargs, kind=eval_kind)
    if normalize:
        norm = normalize if isinstance(normalize, dict) else {}
        if args.trained_agent:
            stats = find_vecnormalize(Path(args.trained_agent))
            if stats is None:
                raise SystemExit(f"no vecnormalize.pkl found beside {args.trained_agent}")
            venv = VecNormalize.load(str(stats), venv)
        else:
            venv = VecNormalize(venv, **norm)
        eval_env = VecNormalize(
            eval_env,
            training=False,
            norm_reward=False,
            **{k: v for k, v in norm.items() if k != "norm_reward"},
        )

    if args.trained_agent:
        path = Path(args.trained_agent)
        if not path.is_file():
            raise SystemExit(f"--trained-agent {path} does not exist")
        model = PPO.load(str(path), env=venv, device=args.device, tensorboard_log=str(run / "tb"))
    else:
        model = PPO(
            hp.get("policy", "MlpPolicy"),
            venv,
            seed=args.seed,
            device=args.device,
            tensorboard_log=str(run / "tb"),
            verbose=0,
            **ppo_kwargs,
        )

    bc_info: dict[str, Any] = {}
    if args.bc_transitions > 0 and not args.trained_agent:
        from .bc import collect, make_actor_warmup, pretrain

        obs_d, act_d, bc_info = collect(
            args.env, args.bc_transitions, env_kwargs, noise=args.bc_noise
        )
        bc_info["mse"] = pretrain(model, venv, obs_d, act_d, epochs=args.bc_epochs, seed=args.seed)
        bc_info["transitions"] = int(len(obs_d))
        if args.freeze_normalization and normalize:
            venv.training = False  # obs statistics fixed; rewards scaled by the initial ones
        print(f"behaviour cloning: {bc_info}", file=sys.stderr)
        (run / "bc.json").write_text(json.dumps(bc_info, indent=2))

    class SyncNorm(EvalCallback):
        """Evaluation with the training env's current normalisation statistics."""

        def _on_step(self) -> bool:
            if normalize and self.eval_freq > 0 and self.n_calls % self.eval_freq == 0:
                self.eval_env.obs_rms = venv.obs_rms
            return super()._on_step()

    class SaveBestNorm(BaseCallback):
        """On a new best evaluation, save the statistics the best model was evaluated with."""

        def _on_step(self) -> bool:
            if normalize:
                venv.save(str(run / "best_model.vecnormalize.pkl"))
            return True

    per_env = max(1, args.eval_freq // n_envs)
    callbacks = [
        CheckpointCallback(
            max(1, args.save_freq // n_envs),
            str(run / "checkpoints"),
            name_prefix="model",
            save_vecnormalize=bool(normalize),
        ),
        SyncNorm(
            eval_env,
            best_model_save_path=str(run),
            log_path=str(run / "eval"),
            eval_freq=per_env,
            n_eval_episodes=args.eval_episodes,
            deterministic=True,
            callback_on_new_best=SaveBestNorm(),
        ),
    ]
    if bc_info:
        callbacks.append(make_actor_warmup(args.actor_warmup))
    final = run / f"{args.env}.zip"

    def save() -> None:
        model.save(str(final))
        if normalize:
            (run / args.env).mkdir(exist_ok=True)
            venv.save(str(run / args.env / "vecnormalize.pkl"))

    # Ctrl-C: a KeyboardInterrupt raised inside pymunk's C callbacks would be swallowed there,
    # so the handler only raises a flag, and a callback stops training at the next step
    stop = {"requested": False}

    def on_sigint(signum, frame):
        stop["requested"] = True

    class StopOnSignal(BaseCallback):
        def _on_step(self) -> bool:
            return not stop["requested"]

    callbacks.append(StopOnSignal())
    previous_handler = signal.signal(signal.SIGINT, on_sigint)
    t0, start_steps = time.perf_counter(), model.num_timesteps
    interrupted = False
    try:
        model.learn(
            n_timesteps,
            callback=CallbackList(callbacks),
            progress_bar=not args.no_progress,
            reset_num_timesteps=not args.trained_agent,
            tb_log_name="PPO",
        )
    except KeyboardInterrupt:
        interrupted = True
    finally:
        signal.signal(signal.SIGINT, previous_handler)
        interrupted = interrupted or stop["requested"]
        if interrupted:
            print("interrupted: saving the model and normalisation statistics", file=sys.stderr)
        save()
    wall = time.perf_counter() - t0
    done = model.num_timesteps - start_steps
    summary = {
        "env": args.env,
        "run_dir": str(run),
        "model": str(final),
        "seed": args.seed,
        "num_timesteps": int(model.num_timesteps),
        "wall_time_s": wall,
        "timesteps_per_s": done / wall if wall > 0 else 0.0,
        "interrupted": interrupted,
        "n_envs": n_envs,
        "vec_env": args.vec_env,
        "behaviour_cloning": bc_info,
    }
    (run / "train_summary.json").write_text(json.dumps(summary, indent=2))
    print(
        f"trained {done} timesteps in {wall:.1f} s: {summary['timesteps_per_s']:.0f} timesteps/s "
        f"({n_envs} {args.vec_env} envs); model at {final}"
    )
    venv.close()
    eval_env.close()
    return summary


if __name__ == "__main__":
    main()
