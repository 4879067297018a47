"""Train a PPO or SAC agent on a wmr_gym env (rl-zoo3 conventions, our own thin script).

    python -m agents.train --env WMRWallFollow-v2 --algo ppo [--n-timesteps N] [--seed S]
        [--log-folder logs] [--vec-env native|dummy|subproc] [--trained-agent PATH]
    python -m agents.train --env WMRPointToPoseGoal-v1 --algo sac   # SAC + HER
        [-P/--progress | --no-progress] [-tb DIR] [--num-threads N] [--env-kwargs KEY:VALUE ...]

Flags shared with rl-zoo3's ``train.py`` mean the same (``-n``, ``-params``, ``-f``, ``-conf``,
``-i``, ``-P``, ``-tb``, ``--num-threads``, ``--env-kwargs`` in rl-zoo3's ``KEY:VALUE`` syntax,
over the file's ``env_kwargs`` key by key; an unknown option is an error naming it).

SAC on the goal-conditioned id uses SB3's ``HerReplayBuffer`` (``replay_buffer_class`` and
``replay_buffer_kwargs`` in ``wmr_gym/agents/hyperparams/sac.yml``, rl-zoo3's format) with the
``MultiInputPolicy``; the run checks that HER can work before it starts (a goal-conditioned
env, ``copy_info_dict`` when ``compute_reward`` reads ``info``, ``learning_starts`` past the
first episode), and over the native vector env it passes the info entries that
``compute_reward`` reads (``info_keys``). Dict observations are normalised per key
(``VecNormalize``; ``norm_obs_keys``); the replay buffer keeps the raw observations and HER
relabels raw goals, normalising when it samples. A resumed SAC run (``--trained-agent``) starts
with an empty replay buffer (SB3 saves none with the model): it refills it for
``learning_starts`` timesteps of random actions (SB3's warm-up) before updating again.

Hyperparameters come from ``wmr_gym/agents/hyperparams/<algo>.yml`` keyed by env id (rl-zoo3's format);
the command line overrides ``n_timesteps``, ``n_envs`` and, with ``-params KEY:VALUE``, any
other. Every argument and hyperparameter is checked before anything is written (a bad one is a
one-line error naming it, exit code 2), and so are the log folder's writability and, with
``--trained-agent``, the model's spaces and statistics. Each run writes, in
``<log-folder>/<algo>/<env>_<k>/`` (rl-zoo3's layout): ``<env>/config.yml`` (the hyperparameters
used), ``<env>/args.yml`` (the command-line arguments, ``env_kwargs`` as used),
``<env>/command.txt``, TensorBoard logs (``tb/``, or ``-tb DIR``: ``DIR/<env>/``), checkpoints in
``checkpoints/``
(``model_<n>_steps.zip`` with ``model_vecnormalize_<n>_steps.npz``) every ``--save-freq``
timesteps and at least every ``--checkpoint-minutes`` of wall time, ``best_model.zip`` (with
``best_model.vecnormalize.npz``) from the evaluation callback, and the final ``<env>.zip`` with
``<env>/vecnormalize.npz``. The statistics are plain arrays (``agents.normalization``); the one
pickle, ``<env>/vecnormalize.pkl`` (an SB3 ``VecNormalize.save``), is written only for
``rl_zoo3.enjoy``, which reads nothing else, and is never read by our loader. Ctrl-C (or SIGTERM) saves the model and the statistics, then exits with 130 (143). A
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
from typing import Any, cast

import yaml

from .common import (
    VEC_ENV_KINDS,
    add_env_kwargs_argument,
    check_env_kwargs,
    check_output_dir,
    check_wmr_env,
    class_text,
    env_kwargs_of,
    fail,
    finite_at_least,
    int_at_least,
    load_hyperparams,
    make_vec_env,
    parse_literal,
    write_whole,
)
from .normalization import (
    NormStats,
    StatisticsError,
    describe_candidates,
    find_stats,
    load_stats,
    save_npz,
)

VEC_NORMALIZE_KEYS = {
    "norm_obs",
    "norm_reward",
    "clip_obs",
    "clip_reward",
    "gamma",
    "epsilon",
    "norm_obs_keys",
}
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
POLICIES = {
    "MlpPolicy",
    "CnnPolicy",
    "MultiInputPolicy",
}  # stable_baselines3 PPO.policy_aliases and SAC.policy_aliases
PPO_POLICIES = POLICIES


def _ent_coef(v: Any) -> bool:
    """A number >= 0, ``auto`` or rl-zoo3's ``auto_<initial>`` (learned, from that value)."""
    if v == "auto":
        return True
    if isinstance(v, str) and v.startswith("auto_"):
        try:
            return _num(float(v[5:]), 0.0, strict=True)
        except ValueError:
            return False
    return _num(v, 0.0)


def _train_freq(v: Any) -> bool:
    """An integer >= 1 (steps), or ``(n, "step")`` / ``(n, "episode")``."""
    if isinstance(v, (list, tuple)):
        return len(v) == 2 and _int(v[0], 1) and v[1] in ("step", "episode")
    return _int(v, 1)


#: HerReplayBuffer keyword -> (check, what it must be)
HER_CHECKS: dict[str, tuple[Any, str]] = {
    "n_sampled_goal": (lambda v: _int(v, 1), "an integer >= 1"),
    "goal_selection_strategy": (
        lambda v: v in ("future", "final", "episode"),
        "one of 'future', 'final', 'episode'",
    ),
    "copy_info_dict": (lambda v: isinstance(v, bool), "True or False"),
    "handle_timeout_termination": (lambda v: isinstance(v, bool), "True or False"),
}
#: replay_buffer_class names (rl-zoo3 writes the bare class name)
REPLAY_BUFFERS = ("HerReplayBuffer",)

# SAC keyword -> (check, what it must be)
SAC_CHECKS: dict[str, tuple[Any, str]] = {
    "buffer_size": (lambda v: _int(v, 1), "an integer >= 1"),
    "batch_size": (lambda v: _int(v, 1), "an integer >= 1"),
    "learning_rate": (_schedule, "a number > 0 or lin_<number>"),
    "gamma": (lambda v: _num(v, 0.0, 1.0), "a number in [0, 1]"),
    "tau": (lambda v: _num(v, 0.0, 1.0, strict=True), "a number in (0, 1]"),
    "ent_coef": (_ent_coef, "a number >= 0, 'auto' or 'auto_<initial>'"),
    "target_entropy": (lambda v: v == "auto" or _num(v, -math.inf), "'auto' or a number"),
    "target_update_interval": (lambda v: _int(v, 1), "an integer >= 1"),
    "train_freq": (_train_freq, "an integer >= 1 or [n, 'step'|'episode']"),
    "gradient_steps": (lambda v: _int(v, 1) or v == -1, "an integer >= 1, or -1"),
    "learning_starts": (lambda v: _int(v, 0), "an integer >= 0"),
    "policy_kwargs": (lambda v: isinstance(v, dict), "a dict, e.g. dict(net_arch=[256, 256])"),
    "use_sde": (lambda v: isinstance(v, bool), "True or False"),
    "sde_sample_freq": (lambda v: _int(v, -1), "an integer >= -1"),
    "use_sde_at_warmup": (lambda v: isinstance(v, bool), "True or False"),
    "optimize_memory_usage": (lambda v: isinstance(v, bool), "True or False"),
    "replay_buffer_class": (
        lambda v: v is None or v in REPLAY_BUFFERS,
        f"None or one of {list(REPLAY_BUFFERS)}",
    ),
    "replay_buffer_kwargs": (
        lambda v: v is None or isinstance(v, dict),
        "a dict, e.g. dict(n_sampled_goal=4, goal_selection_strategy='future')",
    ),
}
ALGO_CHECKS = {"ppo": PPO_CHECKS, "sac": SAC_CHECKS}


def check_hyperparams(
    hp: dict[str, Any], origin: dict[str, str], algo: str = "ppo"
) -> tuple[int, int, dict, Any, dict[str, Any]]:
    """``(n_envs, n_timesteps, env_kwargs, normalize, algo_kwargs)``, or a HyperparameterError.

    ``origin[key]`` says where a value came from (``-params n_steps:abc``, the yml file), and
    every error names it with the value. ``algo`` is ``ppo`` or ``sac`` (:data:`ALGO_CHECKS`).
    """
    checks = ALGO_CHECKS[algo]

    def bad(key: str, what: str) -> HyperparameterError:
        return HyperparameterError(f"{origin.get(key, key)}: {key} must be {what}, got {hp[key]!r}")

    unknown = set(hp) - set(checks) - RUN_KEYS - {"callback"}
    if unknown:
        return_keys = ", ".join(sorted(set(checks) | RUN_KEYS | {"callback"}))
        key = sorted(unknown)[0]
        raise HyperparameterError(
            f"{origin.get(key, key)}: unknown {algo} hyperparameter(s) {sorted(unknown)}; "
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
    if policy not in POLICIES:
        raise bad("policy", f"one of {sorted(POLICIES)}")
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
    kwargs = {}
    for key, (ok, what) in checks.items():
        if key in hp:
            for k in ("buffer_size", "learning_starts"):  # yml's 1e6 is a float
                if key == k and isinstance(hp[k], float) and hp[k].is_integer():
                    hp[k] = int(hp[k])
            if not ok(hp[key]):
                raise bad(key, what)
            kwargs[key] = hp[key]
    if algo == "ppo":
        n_steps = kwargs.get("n_steps", 2048)
        if n_steps * hp["n_envs"] < 2:
            raise bad("n_steps", f"such that n_steps * n_envs > 1 (n_envs is {hp['n_envs']})")
        if kwargs.get("normalize_advantage", True) and kwargs.get("batch_size", 64) < 2:
            raise bad("batch_size", "> 1 when advantages are normalised")
        schedules: tuple[str, ...] = ("learning_rate", "clip_range")
    else:
        _check_replay_buffer(kwargs, bad)
        schedules = ("learning_rate",)
        if isinstance(kwargs.get("train_freq"), list):
            kwargs["train_freq"] = tuple(kwargs["train_freq"])
    for key in schedules:
        v = kwargs.get(key)
        if isinstance(v, str):  # rl-zoo3's lin_<x>: from x down to 0 over the run
            kwargs[key] = _linear(float(v[4:]))
    return hp["n_envs"], nt, env_kwargs, normalize, kwargs


#: modules whose callbacks a hyperparameter file may name (rl-zoo3 imports any; we import
#: only these)
CALLBACK_MODULES = ("wmr_gym.", "stable_baselines3.")


def make_callbacks(value: Any, where: str) -> list[Any]:
    """The ``callback`` hyperparameter in rl-zoo3's format (a class path, or a list of class
    paths and ``{class path: keyword arguments}``) as callback instances, or a
    HyperparameterError naming ``where`` and the bad entry. Only classes of
    :data:`CALLBACK_MODULES` are imported."""
    import importlib

    from stable_baselines3.common.callbacks import BaseCallback

    if value is None:
        return []
    entries = value if isinstance(value, list) else [value]
    made = []
    for entry in entries:
        kwargs: Any = {}
        name = entry
        if isinstance(entry, dict):
            if len(entry) != 1:
                raise HyperparameterError(
                    f"{where}: a callback entry must be one class path with its keyword "
                    f"arguments, got {entry!r}"
                )
            ((name, kwargs),) = entry.items()
            kwargs = {} if kwargs is None else kwargs
        if not isinstance(name, str) or not name.startswith(CALLBACK_MODULES) or "." not in name:
            raise HyperparameterError(
                f"{where}: callback must name a class of {' or '.join(CALLBACK_MODULES)}, "
                f"e.g. wmr_gym.sb3.RewardCurriculum, got {name!r}"
            )
        if not isinstance(kwargs, dict):
            raise HyperparameterError(
                f"{where}: callback {name}'s arguments must be a dict, got {kwargs!r}"
            )
        module, _, cls_name = name.rpartition(".")
        try:
            cls = getattr(importlib.import_module(module), cls_name)
        except (ImportError, AttributeError) as e:
            raise HyperparameterError(f"{where}: cannot find callback {name}: {e}") from None
        if not (isinstance(cls, type) and issubclass(cls, BaseCallback)):
            raise HyperparameterError(f"{where}: {name} is not an SB3 callback class")
        try:
            made.append(cls(**kwargs))
        except (TypeError, ValueError) as e:
            raise HyperparameterError(f"{where}: callback {name}({kwargs!r}): {e}") from None
    return made


def _check_replay_buffer(kwargs: dict, bad: Any) -> None:
    """SAC's replay buffer options (HerReplayBuffer's keywords; its needs that the file shows)."""
    her = kwargs.get("replay_buffer_class") == "HerReplayBuffer"
    rb_kwargs = kwargs.get("replay_buffer_kwargs") or {}
    if rb_kwargs and not her:
        raise bad("replay_buffer_kwargs", "empty unless replay_buffer_class is HerReplayBuffer")
    for key, value in rb_kwargs.items():
        if key not in HER_CHECKS:
            raise bad("replay_buffer_kwargs", f"a dict of {sorted(HER_CHECKS)} (not {key!r})")
        ok, what = HER_CHECKS[key]
        if not ok(value):
            raise bad("replay_buffer_kwargs", f"a dict whose {key} is {what}")
    if her and kwargs.get("optimize_memory_usage"):
        raise bad("optimize_memory_usage", "False with HerReplayBuffer (SB3 does not support it)")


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
    # one past the highest number there, as rl-zoo3 numbers its runs (a deleted run's number is
    # not reused unless it was the highest); mkdir claims it atomically, so runs started
    # together get their own
    used = [p.name[len(env_id) + 1 :] for p in base.glob(f"{env_id}_*")]
    k = max((int(u) for u in used if u.isascii() and u.isdigit()), default=0) + 1
    while True:
        path = base / f"{env_id}_{k}"
        try:
            path.mkdir()
            return path
        except FileExistsError:
            k += 1


def build_parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(
        prog="python -m wmr_gym.agents.train",
        description=__doc__,
        formatter_class=argparse.RawTextHelpFormatter,
    )
    ap.add_argument("--env", required=True, help="a wmr_gym env id, e.g. WMRWallFollow-v2")
    ap.add_argument(
        "--algo",
        default="ppo",
        choices=list(ALGO_CHECKS),
        help="ppo, or sac (with HerReplayBuffer on the goal-conditioned ids: wmr_gym/agents/hyperparams/"
        "sac.yml)",
    )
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
    ap.add_argument(
        "-P",
        "--progress",
        action="store_true",
        help="show the progress bar (rl-zoo3's flag; here the bar is on by default)",
    )
    ap.add_argument("--no-progress", action="store_true", help="no progress bar")
    ap.add_argument(
        "-tb",
        "--tensorboard-log",
        default="",
        metavar="DIR",
        help="TensorBoard logs in DIR/<env>/ (rl-zoo3's layout); default <run>/tb/",
    )
    ap.add_argument(
        "--num-threads",
        type=_num_threads,
        default=1,
        help="PyTorch threads (default 1; -1: PyTorch's default, as rl-zoo3's -1)",
    )
    add_env_kwargs_argument(ap)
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


def _num_threads(text: str) -> int:
    """An argparse ``type``: -1 (PyTorch's default) or an integer >= 1."""
    value = int_at_least(-1)(text)
    if value == 0:
        raise argparse.ArgumentTypeError("must be -1 (PyTorch's default) or >= 1, got 0")
    return value


def save_model(model: Any, path: Path) -> None:
    """``model.save`` through a temporary file: a kill mid-save leaves the old file whole."""
    buf = io.BytesIO()
    model.save(buf)
    write_whole(path, buf.getvalue())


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
    algo_kwargs: dict[str, Any]
    info_keys: tuple[str, ...] = ()
    callbacks: tuple[Any, ...] = ()  # the hyperparameters' own (rl-zoo3's callback key)


def _algo_class(algo: str) -> Any:
    from stable_baselines3 import PPO, SAC

    return {"ppo": PPO, "sac": SAC}[algo]


def _sb3_kwargs(algo_kwargs: dict[str, Any]) -> dict[str, Any]:
    """The checked hyperparameters as SB3 takes them (the replay buffer's name as its class)."""
    out = dict(algo_kwargs)
    if out.get("replay_buffer_class") == "HerReplayBuffer":
        from stable_baselines3 import HerReplayBuffer

        out["replay_buffer_class"] = HerReplayBuffer
    return out


def check_env_fit(
    env: Any, env_id: str, policy: str, n_envs: int, algo_kwargs: dict[str, Any]
) -> str | None:
    """``None`` if the policy and the replay buffer fit ``env`` (a made env), else the error.

    A Dict observation (the goal-conditioned ids) needs ``MultiInputPolicy`` and a Box one the
    others. ``HerReplayBuffer`` needs a goal-conditioned env, ``copy_info_dict=True`` if the
    env's ``compute_reward`` reads ``info`` (tried here with empty infos, as HER would pass), and
    ``learning_starts`` >= ``n_envs * max_episode_steps``: it cannot sample before an episode
    has ended, and an episode may run to its time limit.
    """
    from gymnasium import spaces

    is_dict = isinstance(env.observation_space, spaces.Dict)
    if is_dict != (policy == "MultiInputPolicy"):
        kind = "a Dict" if is_dict else "a Box"
        want = "MultiInputPolicy" if is_dict else "MlpPolicy"
        return f"policy {policy} does not fit {env_id}, whose observation is {kind}: use {want}"
    if algo_kwargs.get("replay_buffer_class") != "HerReplayBuffer":
        return None
    goal_keys = {"observation", "achieved_goal", "desired_goal"}
    compute = getattr(env.unwrapped, "compute_reward", None)
    if not is_dict or set(env.observation_space.spaces) != goal_keys or compute is None:
        return (
            f"replay_buffer_class HerReplayBuffer needs a goal-conditioned env (Dict observation "
            f"{sorted(goal_keys)} and compute_reward); {env_id} is not one "
            f"(the goal-conditioned ids: WMRPointToPoseGoal-v1)"
        )
    rb = algo_kwargs.get("replay_buffer_kwargs") or {}
    if not rb.get("copy_info_dict", False):
        goal = env.observation_space["achieved_goal"].sample()[None]
        try:
            compute(goal, goal, [{}])
        except (KeyError, ValueError, TypeError) as e:
            return (
                f"replay_buffer_kwargs: {env_id}'s compute_reward reads info, which "
                f"HerReplayBuffer passes only with copy_info_dict=True ({e})"
            )
    steps = env.spec.max_episode_steps if env.spec is not None else None
    starts = algo_kwargs.get("learning_starts", 100)
    if steps is not None and starts < n_envs * steps:
        return (
            f"learning_starts must be >= n_envs x max_episode_steps = {n_envs} x {steps} = "
            f"{n_envs * steps} with HerReplayBuffer (it cannot sample before an episode has "
            f"ended), got {starts}"
        )
    return None


def _her_info_keys(env: Any, algo_kwargs: dict[str, Any]) -> tuple[str, ...]:
    """The per-step ``info`` entries that the native vector env must give HER to copy (with
    ``copy_info_dict``): those the goal task's ``compute_reward`` reads."""
    rb = algo_kwargs.get("replay_buffer_kwargs") or {}
    if algo_kwargs.get("replay_buffer_class") != "HerReplayBuffer" or not rb.get("copy_info_dict"):
        return ()
    from wmr_gym.tasks.point_to_pose_goal import GOAL_INFO_KEYS, PointToPoseGoalTask

    if isinstance(getattr(env.unwrapped, "task", None), PointToPoseGoalTask):
        return GOAL_INFO_KEYS
    return ()


def main(argv: list[str] | None = None) -> dict[str, Any]:
    ap = build_parser()
    args = ap.parse_args(argv)
    problem = check_wmr_env(args.env)
    if problem:
        ap.error(f"--env: {problem}")
    for flag, folder in (("--log-folder", args.log_folder), ("-tb", args.tensorboard_log)):
        problem = check_output_dir(folder, flag) if folder else None
        if problem:
            ap.error(problem)
    if args.progress and args.no_progress:
        ap.error("-P/--progress and --no-progress contradict each other")
    try:
        hp = load_hyperparams(args.algo, args.env, args.conf_file)
    except (FileNotFoundError, KeyError, yaml.YAMLError) as e:
        ap.error(f"-conf {args.conf_file or 'default'}: {e.args[0] if e.args else e}")
    conf = args.conf_file or f"wmr_gym/agents/hyperparams/{args.algo}.yml"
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
    cli_env_kwargs = env_kwargs_of(args)
    if cli_env_kwargs:  # rl-zoo3's --env-kwargs: over the file's env_kwargs, key by key
        file_kwargs = parse_literal_or_keep(hp.get("env_kwargs")) or {}
        if not isinstance(file_kwargs, dict):
            ap.error(f"{origin.get('env_kwargs')}: env_kwargs must be a dict, got {file_kwargs!r}")
        hp["env_kwargs"] = {**file_kwargs, **cli_env_kwargs}
        origin["env_kwargs"] = "--env-kwargs"
    try:
        n_envs, n_timesteps, env_kwargs, normalize, algo_kwargs = check_hyperparams(
            hp, origin, args.algo
        )
    except HyperparameterError as e:
        ap.error(str(e))
    try:  # rl-zoo3's callback key: made now, so that a bad one fails before any run exists
        hp_callbacks = make_callbacks(
            parse_literal_or_keep(hp.get("callback")), origin.get("callback", "callback")
        )
    except HyperparameterError as e:
        ap.error(str(e))
    if args.algo != "ppo":
        for flag, used in (
            ("--bc-transitions", args.bc_transitions > 0),
            ("--freeze-normalization", args.freeze_normalization),
        ):
            if used:
                ap.error(f"{flag} is for --algo ppo (behaviour cloning warm-starts PPO's actor)")
    hp = {k: parse_literal_or_keep(v) for k, v in hp.items()}

    import gymnasium as gym
    import torch

    from .policy import ModelLoadError, SpaceMismatchError, check_spaces, load_model

    # the env options are the env's to check; here so that they fail early, named
    problem = check_env_kwargs(args.env, env_kwargs, origin.get("env_kwargs", "env_kwargs"))
    if problem:
        fail(problem)
    args.env_kwargs = env_kwargs  # (args.yml: what rl-zoo3's enjoy makes its env with)
    entry = args.env if ":" in args.env else f"wmr_gym:{args.env}"
    probe = gym.make(entry, **env_kwargs)
    problem = check_env_fit(probe, args.env, hp.get("policy", "MlpPolicy"), n_envs, algo_kwargs)
    if problem:
        fail(problem)
    info_keys = _her_info_keys(probe, algo_kwargs) if args.vec_env == "native" else ()
    resume_stats: NormStats | None = None
    if args.trained_agent:
        path = Path(args.trained_agent)
        if not path.is_file():
            fail(f"--trained-agent {path} does not exist")
        try:
            loaded = load_model(args.algo, path, device=args.device)
        except Exception as e:  # damaged or foreign archives raise nearly anything
            fail(f"--trained-agent {path} could not be loaded as a {args.algo.upper()} model: {e}")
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
            problem = resume_stats.mismatch(probe.observation_space)
            if problem:
                fail(f"--trained-agent: statistics {stats_path} {problem} ({args.env}'s)")
    probe.close()

    if args.num_threads > 0:
        torch.set_num_threads(args.num_threads)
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
            Plan(
                args,
                argv,
                hp,
                n_envs,
                n_timesteps,
                env_kwargs,
                normalize,
                algo_kwargs,
                info_keys,
                tuple(hp_callbacks),
            ),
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
    from stable_baselines3.common.callbacks import BaseCallback, CallbackList, EvalCallback
    from stable_baselines3.common.vec_env import VecNormalize

    args, argv, hp, n_envs = plan.args, plan.argv, plan.hp, plan.n_envs
    env_kwargs, normalize, algo_kwargs = plan.env_kwargs, plan.normalize, plan.algo_kwargs
    algo_cls = _algo_class(args.algo)

    # rl-zoo3's layout: <run>/<env>/{config.yml, args.yml, command.txt, vecnormalize.pkl}, read
    # by rl_zoo3.enjoy (get_saved_hyperparams: normalize, env_kwargs; args.yml: env_kwargs)
    params = run / args.env
    params.mkdir(exist_ok=True)
    config = {k: v for k, v in hp.items() if not (k == "replay_buffer_class" and v is None)}
    (params / "config.yml").write_text(yaml.safe_dump(_plain(config), sort_keys=True))
    (params / "args.yml").write_text(yaml.safe_dump(_plain(vars(args)), sort_keys=True))
    (params / "command.txt").write_text(
        " ".join(
            shlex.quote(a)
            for a in [
                "python",
                "-m",
                "wmr_gym.agents.train",
                *(argv if argv is not None else sys.argv[1:]),
            ]
        )
        + "\n"
    )

    venv = make_vec_env(
        args.env, n_envs, args.seed, env_kwargs, kind=args.vec_env, info_keys=plan.info_keys
    )
    # the same wrapper chain as the training env (SB3 syncs the statistics along it)
    eval_kind = "native" if args.vec_env == "native" else "dummy"
    # several robots at once for the evaluation episodes (SB3 spreads the episodes over them)
    n_eval = min(20, args.eval_episodes) if eval_kind == "native" else 1
    eval_env = make_vec_env(args.env, n_eval, args.seed + 10_000, env_kwargs, kind=eval_kind)
    if normalize:
        norm = normalize if isinstance(normalize, dict) else {}
        if resume_stats is not None:
            venv = resume_stats.to_vecnormalize(venv)
            norm = {**norm, "norm_obs_keys": resume_stats.keys}
        else:
            venv = VecNormalize(venv, **norm)
        eval_env = VecNormalize(
            eval_env,
            training=False,
            norm_reward=False,
            **{k: v for k, v in norm.items() if k != "norm_reward"},
        )

    tb_log = str(Path(args.tensorboard_log) / args.env) if args.tensorboard_log else str(run / "tb")
    if args.trained_agent:
        model = algo_cls.load(
            str(args.trained_agent),
            env=venv,
            device=args.device,
            tensorboard_log=tb_log,
            # check_spaces (in main) passed: shapes and dtypes match, bounds may differ (a v0
            # model on a v1 id), which the policy does not read; SB3 would refuse them
            custom_objects={
                "observation_space": venv.observation_space,
                "action_space": venv.action_space,
            },
        )
        if args.algo == "sac":  # the replay buffer is not saved: refill it before updating
            model.learning_starts = model.num_timesteps + int(
                algo_kwargs.get("learning_starts", 100)
            )
    else:
        model = algo_cls(
            hp.get("policy", "MlpPolicy"),
            venv,
            seed=args.seed,
            device=args.device,
            tensorboard_log=tb_log,
            verbose=0,
            **_sb3_kwargs(algo_kwargs),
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
                # normalize: eval_env is the VecNormalize made above
                cast(VecNormalize, self.eval_env).obs_rms = venv.obs_rms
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
    callbacks.extend(plan.callbacks)
    final = run / f"{args.env}.zip"

    def save() -> None:
        save_model(model, final)
        if normalize:
            save_stats(params / "vecnormalize.npz")
            # rl-zoo3 reads only an SB3 pickle (VecNormalize.load); ours read the npz above
            tmp = params / "vecnormalize.pkl.tmp"
            venv.save(str(tmp))
            tmp.replace(params / "vecnormalize.pkl")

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
            tb_log_name=args.algo.upper(),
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
    if isinstance(value, type):  # as the hyperparameter files name a class (common._literal)
        return class_text(value)
    return str(value)


if __name__ == "__main__":
    main()
