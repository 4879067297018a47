"""Train a PPO agent on a wmr_gym env (rl-zoo3 conventions, our own thin script).

    python -m agents.train --env WMRWallFollow-v0 --algo ppo [--n-timesteps N] [--seed S]
        [--log-folder logs] [--vec-env native|dummy|subproc] [--trained-agent PATH]

Hyperparameters come from ``agents/hyperparams/<algo>.yml`` keyed by env id (rl-zoo3's format);
the command line overrides ``n_timesteps``, ``n_envs`` and, with ``-params KEY:VALUE``, any
other. Every argument and hyperparameter is checked before anything is written (a bad one is a
one-line error naming it, exit code 2), and so are the log folder's writability and, with
``--trained-agent``, the model's spaces and statistics. Each run writes, in
``<log-folder>/<algo>/<env>_<k>/``: ``config.yml`` (the hyperparameters used), ``args.yml`` (the
command-line arguments), ``command.txt``, TensorBoard logs, checkpoints in ``checkpoints/``
(``model_<n>_steps.zip`` with ``model_vecnormalize_<n>_steps.npz``) every ``--save-freq``
timesteps and at least every ``--checkpoint-minutes`` of wall time, ``best_model.zip`` (with
``best_model.vecnormalize.npz``) from the evaluation callback, and the final ``<env>.zip`` with
``<env>/vecnormalize.npz``. The statistics are plain arrays (``agents.normalization``), never
pickles. Ctrl-C (or SIGTERM) saves the model and the statistics, then exits with 130 (143). A
run that fails before its first training step leaves no folder behind. ``--trained-agent``
resumes from a saved model (its statistics are found as ``agents.evaluate`` finds them).
The envs' native vector env is the default (``--vec-env native``: N robots in one process and one
pymunk Space); ``--vec-env dummy`` / ``subproc`` use SB3's vector envs of single envs (in process /
in worker processes). The script prints the training throughput, timesteps/s from
``model.num_timesteps``.
"""

from __future__ import annotations

import argparse
import io
import json
import math
import shlex
import shutil
import signal
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

from .common import (
    VEC_ENV_KINDS,
    check_output_dir,
    check_wmr_env,
    fail,
    finite_at_least,
    int_at_least,
    load_hyperparams,
    make_vec_env,
    parse_literal,
)
from .normalization import (
    NormStats,
    StatisticsError,
    describe_candidates,
    find_stats,
    load_stats,
    save_npz,
)

VEC_NORMALIZE_KEYS = {"norm_obs", "norm_reward", "clip_obs", "clip_reward", "gamma", "epsilon"}
RUN_KEYS = {"n_envs", "n_timesteps", "policy", "normalize", "env_kwargs"}


class HyperparameterError(ValueError):
    """A hyperparameter of the wrong type or out of range, named with where it came from."""


def _int(v: Any, lo: int) -> bool:
    return isinstance(v, int) and not isinstance(v, bool) and v >= lo


def _num(v: Any, lo: float, hi: float = math.inf, strict: bool = False) -> bool:
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        return False
    return (v > lo if strict else v >= lo) and v <= hi


def _schedule(v: Any) -> bool:
    """A positive number, or rl-zoo3's ``lin_<initial>`` linear schedule."""
    if isinstance(v, str) and v.startswith("lin_"):
        try:
            return _num(float(v[4:]), 0.0, strict=True)
        except ValueError:
            return False
    return _num(v, 0.0, strict=True)


# PPO keyword -> (check, what it must be)
PPO_CHECKS: dict[str, tuple[Any, str]] = {
    "n_steps": (lambda v: _int(v, 1), "an integer >= 1"),
    "batch_size": (lambda v: _int(v, 1), "an integer >= 1"),
    "n_epochs": (lambda v: _int(v, 1), "an integer >= 1"),
    "gamma": (lambda v: _num(v, 0.0, 1.0), "a number in [0, 1]"),
    "gae_lambda": (lambda v: _num(v, 0.0, 1.0), "a number in [0, 1]"),
    "learning_rate": (_schedule, "a number > 0 or lin_<number>"),
    "ent_coef": (lambda v: _num(v, 0.0), "a number >= 0"),
    "vf_coef": (lambda v: _num(v, 0.0), "a number >= 0"),
    "clip_range": (_schedule, "a number > 0 or lin_<number>"),
    "max_grad_norm": (lambda v: _num(v, 0.0, strict=True), "a number > 0"),
    "policy_kwargs": (lambda v: isinstance(v, dict), "a dict, e.g. dict(net_arch=[64, 64])"),
    "target_kl": (lambda v: v is None or _num(v, 0.0, strict=True), "None or a number > 0"),
    "use_sde": (lambda v: isinstance(v, bool), "True or False"),
    "sde_sample_freq": (lambda v: _int(v, -1), "an integer >= -1"),
    "normalize_advantage": (lambda v: isinstance(v, bool), "True or False"),
}
PPO_KEYS = set(PPO_CHECKS)
PPO_POLICIES = {
    "MlpPolicy",
    "CnnPolicy",
    "MultiInputPolicy",
}  # stable_baselines3 PPO.policy_aliases


def check_hyperparams(
    hp: dict[str, Any], origin: dict[str, str]
) -> tuple[int, int, dict, Any, dict[str, Any]]:
    """``(n_envs, n_timesteps, env_kwargs, normalize, ppo_kwargs)``, or a HyperparameterError.

    ``origin[key]`` says where a value came from (``-params n_steps:abc``, the yml file), and
    every error names it with the value.
    """

    def bad(key: str, what: str) -> HyperparameterError:
        return HyperparameterError(f"{origin.get(key, key)}: {key} must be {what}, got {hp[key]!r}")

    unknown = set(hp) - PPO_KEYS - RUN_KEYS
    if unknown:
        return_keys = ", ".join(sorted(PPO_KEYS | RUN_KEYS))
        key = sorted(unknown)[0]
        raise HyperparameterError(
            f"{origin.get(key, key)}: unknown hyperparameter(s) {sorted(unknown)}; "
            f"known: {return_keys}"
        )
    for key in RUN_KEYS - {"policy"}:
        if key not in hp:
            raise HyperparameterError(f"hyperparameters lack {key!r}")
    values = {k: parse_literal_or_keep(v) for k, v in hp.items()}
    hp = {**hp, **values}
    if not _int(hp["n_envs"], 1):
        raise bad("n_envs", "an integer >= 1")
    nt = hp["n_timesteps"]
    if isinstance(nt, float) and math.isfinite(nt) and nt.is_integer():
        nt = int(nt)
    if not _int(nt, 1):
        raise bad("n_timesteps", "an integer >= 1")
    policy = hp.get("policy", "MlpPolicy")
    if policy not in PPO_POLICIES:
        raise bad("policy", f"one of {sorted(PPO_POLICIES)}")
    env_kwargs = hp["env_kwargs"] if hp["env_kwargs"] is not None else {}
    if not isinstance(env_kwargs, dict):
        raise bad("env_kwargs", "a dict of env options")
    normalize = hp["normalize"]
    if isinstance(normalize, dict):
        extra = set(normalize) - VEC_NORMALIZE_KEYS
        if extra:
            raise bad("normalize", f"True, False or a dict of {sorted(VEC_NORMALIZE_KEYS)}")
    elif not isinstance(normalize, bool):
        raise bad("normalize", "True, False or a dict of VecNormalize arguments")
    ppo_kwargs = {}
    for key, (ok, what) in PPO_CHECKS.items():
        if key in hp:
            if not ok(hp[key]):
                raise bad(key, what)
            ppo_kwargs[key] = hp[key]
    n_steps = ppo_kwargs.get("n_steps", 2048)
    if n_steps * hp["n_envs"] < 2:
        raise bad("n_steps", f"such that n_steps * n_envs > 1 (n_envs is {hp['n_envs']})")
    if ppo_kwargs.get("normalize_advantage", True) and ppo_kwargs.get("batch_size", 64) < 2:
        raise bad("batch_size", "> 1 when advantages are normalised")
    for key in ("learning_rate", "clip_range"):
        v = ppo_kwargs.get(key)
        if isinstance(v, str):  # rl-zoo3's lin_<x>: from x down to 0 over the run
            ppo_kwargs[key] = _linear(float(v[4:]))
    return hp["n_envs"], nt, env_kwargs, normalize, ppo_kwargs


class _linear:
    """A picklable linear schedule (SB3 saves schedules with the model)."""

    def __init__(self, initial: float):
        self.initial = initial

    def __call__(self, progress_remaining: float) -> float:
        return progress_remaining * self.initial


def parse_literal_or_keep(value: Any) -> Any:
    """:func:`parse_literal` where it parses; the text itself where it does not."""
    try:
        return parse_literal(value)
    except (ValueError, SyntaxError, TypeError):
        return value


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
    ap = argparse.ArgumentParser(
        prog="python -m agents.train",
        description=__doc__,
        formatter_class=argparse.RawTextHelpFormatter,
    )
    ap.add_argument("--env", required=True, help="a wmr_gym env id, e.g. WMRWallFollow-v0")
    ap.add_argument("--algo", default="ppo", choices=["ppo"])
    ap.add_argument(
        "-n", "--n-timesteps", type=int_at_least(1), default=None, help="override n_timesteps"
    )
    ap.add_argument("--n-envs", type=int_at_least(1), default=None, help="override n_envs")
    ap.add_argument(
        "-params",
        "--hyperparams",
        nargs="+",
        default=[],
        metavar="KEY:VALUE",
        help="override hyperparameters, rl-zoo3 style (e.g. learning_rate:1e-4)",
    )
    ap.add_argument("--seed", type=int_at_least(0), default=0)
    ap.add_argument("-f", "--log-folder", default="logs")
    ap.add_argument("-conf", "--conf-file", default=None, help="hyperparameter yml (default ours)")
    ap.add_argument(
        "--vec-env",
        choices=list(VEC_ENV_KINDS),
        default="native",
        help="native: the envs' own vector env (default, fastest); dummy/subproc: SB3's",
    )
    ap.add_argument("-i", "--trained-agent", default=None, help="resume from this model .zip")
    ap.add_argument(
        "--eval-freq", type=int_at_least(1), default=25_000, help="timesteps between evaluations"
    )
    ap.add_argument("--eval-episodes", type=int_at_least(1), default=20)
    ap.add_argument(
        "--save-freq", type=int_at_least(1), default=100_000, help="timesteps between checkpoints"
    )
    ap.add_argument(
        "--checkpoint-minutes",
        type=finite_at_least(0.0, strict=True),
        default=2.0,
        help="also checkpoint when this much wall time has passed since the last checkpoint "
        "(a killed run loses at most this much)",
    )
    ap.add_argument("--no-progress", action="store_true", help="no progress bar")
    ap.add_argument("--device", default="cpu")
    ap.add_argument(
        "--bc-transitions",
        type=int_at_least(0),
        default=0,
        help="warm start: imitate the env's classical controller on this many "
        "transitions before PPO (0: off; see agents/bc.py)",
    )
    ap.add_argument("--bc-epochs", type=int_at_least(1), default=10)
    ap.add_argument(
        "--bc-noise",
        type=finite_at_least(0.0),
        default=0.1,
        help="std of the noise added to the demonstrator's executed actions",
    )
    ap.add_argument(
        "--actor-warmup",
        type=int_at_least(0),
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


def save_model(model: Any, path: Path) -> None:
    """``model.save`` through a temporary file: a kill mid-save leaves the old file whole."""
    buf = io.BytesIO()
    model.save(buf)
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_bytes(buf.getvalue())
    tmp.replace(path)


@dataclass
class Plan:
    """A run's checked arguments and hyperparameters."""

    args: argparse.Namespace
    argv: list[str] | None
    hp: dict[str, Any]
    n_envs: int
    n_timesteps: int
    env_kwargs: dict
    normalize: Any
    ppo_kwargs: dict[str, Any]


def main(argv: list[str] | None = None) -> dict[str, Any]:
    ap = build_parser()
    args = ap.parse_args(argv)
    problem = check_wmr_env(args.env)
    if problem:
        ap.error(f"--env: {problem}")
    problem = check_output_dir(args.log_folder, "--log-folder")
    if problem:
        ap.error(problem)
    try:
        hp = load_hyperparams(args.algo, args.env, args.conf_file)
    except (FileNotFoundError, KeyError, yaml.YAMLError) as e:
        ap.error(f"-conf {args.conf_file or 'default'}: {e.args[0] if e.args else e}")
    conf = args.conf_file or f"agents/hyperparams/{args.algo}.yml"
    origin = {k: f"{conf} ({args.env})" for k in hp}
    if args.n_timesteps is not None:
        hp["n_timesteps"], origin["n_timesteps"] = args.n_timesteps, "--n-timesteps"
    if args.n_envs is not None:
        hp["n_envs"], origin["n_envs"] = args.n_envs, "--n-envs"
    for item in args.hyperparams:
        key, sep, value = item.partition(":")
        if not sep or not key:
            ap.error(f"-params takes KEY:VALUE, got {item!r}")
        hp[key], origin[key] = value, f"-params {item}"
    try:
        n_envs, n_timesteps, env_kwargs, normalize, ppo_kwargs = check_hyperparams(hp, origin)
    except HyperparameterError as e:
        ap.error(str(e))
    hp = {k: parse_literal_or_keep(v) for k, v in hp.items()}

    import gymnasium as gym
    import torch
    from stable_baselines3 import PPO

    from .policy import ModelLoadError, SpaceMismatchError, check_spaces

    entry = args.env if ":" in args.env else f"wmr_gym:{args.env}"
    try:  # the env options are the env's to check; here only so that they fail early
        probe = gym.make(entry, **env_kwargs)
    except (TypeError, ValueError) as e:
        fail(f"env_kwargs {env_kwargs!r} for {args.env}: {e}")
    resume_stats: NormStats | None = None
    if args.trained_agent:
        path = Path(args.trained_agent)
        if not path.is_file():
            fail(f"--trained-agent {path} does not exist")
        try:
            loaded = PPO.load(str(path), device=args.device)
        except Exception as e:  # damaged or foreign archives raise nearly anything
            fail(f"--trained-agent {path} could not be loaded as a PPO model: {e}")
        try:
            warning = check_spaces(loaded, probe, str(path), args.env)
        except SpaceMismatchError as e:
            fail(f"--trained-agent: {e}")
        if warning:
            print(f"warning: {warning}", file=sys.stderr)
        del loaded
        if normalize:
            stats_path = find_stats(path, args.env)
            if stats_path is None:
                fail(
                    f"--trained-agent {path}: no normalisation statistics; looked for "
                    f"{describe_candidates(path, args.env)}"
                )
            try:
                resume_stats = load_stats(stats_path)
            except (StatisticsError, ModelLoadError) as e:
                fail(f"--trained-agent: {e}")
            want = tuple(probe.observation_space.shape or ())
            if resume_stats.obs_mean.shape != want:
                fail(
                    f"--trained-agent: statistics {stats_path} are for observations of shape "
                    f"{resume_stats.obs_mean.shape}, {args.env}'s are {want}"
                )
    probe.close()

    torch.set_num_threads(1)
    log_folder = Path(args.log_folder)
    created: list[Path] = []  # the folders this run makes, deepest last
    d = log_folder / args.algo
    while not d.exists():
        created.insert(0, d)
        d = d.parent
    run = next_run_dir(log_folder, args.algo, args.env)
    started = {"learning": False}

    def discard_run() -> None:
        """A run that never trained is no run: remove it and the folders made for it."""
        shutil.rmtree(run, ignore_errors=True)
        for d in reversed(created):
            try:
                d.rmdir()  # only if empty: another run may have started there meanwhile
            except OSError:
                pass

    try:
        return _train(
            Plan(args, argv, hp, n_envs, n_timesteps, env_kwargs, normalize, ppo_kwargs),
            run,
            started,
            resume_stats,
        )
    except KeyboardInterrupt:
        if started["learning"]:
            raise
        discard_run()
        print(f"interrupted before training started; removed {run}", file=sys.stderr)
        raise SystemExit(130) from None
    except BaseException:
        if not started["learning"]:
            discard_run()
        raise


def _train(
    plan: Plan, run: Path, started: dict[str, bool], resume_stats: NormStats | None
) -> dict[str, Any]:
    from stable_baselines3 import PPO
    from stable_baselines3.common.callbacks import BaseCallback, CallbackList, EvalCallback
    from stable_baselines3.common.vec_env import VecNormalize

    args, argv, hp, n_envs = plan.args, plan.argv, plan.hp, plan.n_envs
    env_kwargs, normalize, ppo_kwargs = plan.env_kwargs, plan.normalize, plan.ppo_kwargs

    (run / "config.yml").write_text(yaml.safe_dump(_plain(hp), sort_keys=True))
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

    venv = make_vec_env(args.env, n_envs, args.seed, env_kwargs, kind=args.vec_env)
    # the same wrapper chain as the training env (SB3 syncs the statistics along it)
    eval_kind = "native" if args.vec_env == "native" else "dummy"
    # several robots at once for the evaluation episodes (SB3 spreads the episodes over them)
    n_eval = min(20, args.eval_episodes) if eval_kind == "native" else 1
    eval_env = make_vec_env(args.env, n_eval, args.seed + 10_000, env_kwargs, kind=eval_kind)
    if normalize:
        norm = normalize if isinstance(normalize, dict) else {}
        if resume_stats is not None:
            venv = resume_stats.to_vecnormalize(venv)
        else:
            venv = VecNormalize(venv, **norm)
        eval_env = VecNormalize(
            eval_env,
            training=False,
            norm_reward=False,
            **{k: v for k, v in norm.items() if k != "norm_reward"},
        )

    if args.trained_agent:
        model = PPO.load(
            str(args.trained_agent),
            env=venv,
            device=args.device,
            tensorboard_log=str(run / "tb"),
        )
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

    def save_stats(path: Path) -> None:
        if normalize:
            save_npz(NormStats.from_vecnormalize(venv, source=str(path)), path)

    class SyncNorm(EvalCallback):
        """Evaluation with the training env's current normalisation statistics."""

        def _on_step(self) -> bool:
            if normalize and self.eval_freq > 0 and self.n_calls % self.eval_freq == 0:
                self.eval_env.obs_rms = venv.obs_rms
            return super()._on_step()

    class SaveBestNorm(BaseCallback):
        """On a new best evaluation, save the statistics the best model was evaluated with."""

        def _on_step(self) -> bool:
            save_stats(run / "best_model.vecnormalize.npz")
            return True

    class Checkpoints(BaseCallback):
        """Model and statistics every ``save_freq`` timesteps and every ``minutes`` of wall time."""

        def __init__(self, save_freq: int, minutes: float):
            super().__init__()
            self.save_freq, self.seconds = save_freq, 60.0 * minutes
            self.folder = run / "checkpoints"

        def _on_training_start(self) -> None:
            self.last_steps, self.last_time = self.num_timesteps, time.monotonic()

        def _on_step(self) -> bool:
            now = time.monotonic()
            if (
                self.num_timesteps - self.last_steps >= self.save_freq
                or now - self.last_time >= self.seconds
            ):
                self.folder.mkdir(exist_ok=True)
                n = self.num_timesteps
                save_model(self.model, self.folder / f"model_{n}_steps.zip")
                save_stats(self.folder / f"model_vecnormalize_{n}_steps.npz")
                self.last_steps, self.last_time = n, now
            return True

    class Started(BaseCallback):
        def _on_step(self) -> bool:
            started["learning"] = True
            return True

    per_env = max(1, args.eval_freq // n_envs)
    callbacks: list[Any] = [
        Started(),
        Checkpoints(args.save_freq, args.checkpoint_minutes),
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
    if args.vec_env == "native":  # the env's own metrics (success, collisions, torque limit,
        from wmr_gym.sb3 import EnvMetricsCallback  # cost, reward terms) in TensorBoard

        callbacks.append(EnvMetricsCallback())
    if bc_info:
        callbacks.append(make_actor_warmup(args.actor_warmup))
    final = run / f"{args.env}.zip"

    def save() -> None:
        save_model(model, final)
        if normalize:
            (run / args.env).mkdir(exist_ok=True)
            save_stats(run / args.env / "vecnormalize.npz")

    # Ctrl-C / SIGTERM: a KeyboardInterrupt raised inside pymunk's C callbacks would be swallowed
    # there, so the handler only raises a flag, and a callback stops training at the next step
    stop: dict[str, int | None] = {"signal": None}

    def on_signal(signum, frame):
        stop["signal"] = signum

    class StopOnSignal(BaseCallback):
        def _on_step(self) -> bool:
            return stop["signal"] is None

    callbacks.append(StopOnSignal())
    previous = {s: signal.signal(s, on_signal) for s in (signal.SIGINT, signal.SIGTERM)}
    t0, start_steps = time.perf_counter(), model.num_timesteps
    interrupted = False
    try:
        model.learn(
            plan.n_timesteps,
            callback=CallbackList(callbacks),
            progress_bar=not args.no_progress,
            reset_num_timesteps=not args.trained_agent,
            tb_log_name="PPO",
        )
    except KeyboardInterrupt:
        interrupted = True
        stop["signal"] = stop["signal"] or signal.SIGINT
    finally:
        for s, h in previous.items():
            signal.signal(s, h)
        interrupted = interrupted or stop["signal"] is not None
        if started["learning"]:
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
    if interrupted:
        code = 128 + int(stop["signal"] or signal.SIGINT)
        print(f"interrupted: model and statistics saved in {run}; exit {code}", file=sys.stderr)
        raise SystemExit(code)
    return summary


def _plain(value: Any) -> Any:
    """``value`` with schedules and other objects as text, for ``yaml.safe_dump``."""
    if isinstance(value, dict):
        return {k: _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    if value is None or isinstance(value, (bool, int, float, str)):
        return value
    return str(value)


if __name__ == "__main__":
    main()
