"""Load a saved SB3 model with its normalisation statistics as a plain ``predict`` object."""

from __future__ import annotations

import json
import sys
import zipfile
from pathlib import Path
from typing import Any

import numpy as np

from .common import check_wmr_env
from .normalization import NormStats, StatisticsError, describe_candidates, find_stats, load_stats


class ModelLoadError(RuntimeError):
    """A model file is missing, unreadable, not an SB3 model, or lacks its statistics."""


class SpaceMismatchError(ModelLoadError):
    """A model whose observation or action space is not the env's."""


class SB3Policy:
    """An SB3 model plus (optionally) its VecNormalize observation statistics.

    ``predict`` takes the env's raw observation, normalises it as training did, and returns the
    model's action, exactly as the trained agent would act. ``stats`` is ``None`` only when the
    caller asked for no normalisation (``load_policy(..., normalize=False)``).
    """

    def __init__(self, model, stats: NormStats | None = None, path: str | Path = ""):
        self.model = model
        self.stats = stats
        self.path = str(path)

    def _normalize(self, obs: np.ndarray) -> np.ndarray:
        return obs if self.stats is None else self.stats.normalize(obs)

    def predict(self, observation, state=None, episode_start=None, deterministic: bool = True):
        if isinstance(observation, dict):  # a goal-conditioned env's observation
            obs: Any = {k: np.asarray(v, dtype=np.float32) for k, v in observation.items()}
        else:
            obs = np.asarray(observation, dtype=np.float32)
        return self.model.predict(
            self._normalize(obs),
            state=state,
            episode_start=episode_start,
            deterministic=deterministic,
        )


class GoalPolicyOnFlatEnv:
    """A goal-conditioned policy (trained on a goal id, e.g. ``WMRPointToPoseGoal-v1``) acting in
    the flat env of the same task (``WMRPointToPose-v1``): the two draw the same episode for the
    same seed, so the policy runs on the flat env's seeded episodes, judged by the flat env's
    success, contact and metrics, beside the flat env's controllers (``wmr-gym benchmark``).

    ``predict`` builds the goal id's observation from the flat one, field by field by name:
    ``observation`` is the goal layout's fields (all in the flat layout), ``achieved_goal`` the
    dead-reckoned ``(x_est, y_est, cos_theta_est, sin_theta_est)`` and ``desired_goal``
    ``(goal_x, goal_y, cos goal_theta, sin goal_theta)``, clipped to the goal layout's bounds.
    They equal the goal env's own observation except for the cos and sin of the goal heading,
    which are taken of the flat observation's float32 ``goal_theta`` (a difference of float32
    rounding, below 1e-6).
    """

    ACHIEVED = ("x_est", "y_est", "cos_theta_est", "sin_theta_est")
    DESIRED = ("goal_x", "goal_y", "goal_theta")

    def __init__(self, policy: SB3Policy, flat_layout: Any, goal_task: type, goal_id: str):
        self.policy, self.goal_id = policy, goal_id
        self.stats, self.path, self.model = policy.stats, policy.path, policy.model
        try:
            self.obs_idx = [flat_layout[n] for n in goal_task.layout.names]  # type: ignore[attr-defined]
            self.achieved_idx = [flat_layout[n] for n in self.ACHIEVED]
            self.desired_idx = [flat_layout[n] for n in self.DESIRED]
        except KeyError as e:
            raise ModelLoadError(
                f"goal policy {policy.path}: the flat observation lacks a field of {goal_id}'s "
                f"({e.args[0] if e.args else e})"
            ) from None
        goal_layout = goal_task.goal_layout  # type: ignore[attr-defined]
        self.low, self.high = goal_layout.low, goal_layout.high

    def goal_observation(self, flat: Any) -> dict[str, np.ndarray]:
        """The goal id's observation from the flat env's observation (see the class)."""
        o = np.asarray(flat, dtype=np.float32)
        gx, gy, gth = (o[..., i] for i in self.desired_idx)
        desired = np.stack([gx, gy, np.cos(gth), np.sin(gth)], axis=-1)
        return {
            "observation": o[..., self.obs_idx],
            "achieved_goal": np.clip(o[..., self.achieved_idx], self.low, self.high),
            "desired_goal": np.clip(desired, self.low, self.high).astype(np.float32),
        }

    def predict(self, observation, state=None, episode_start=None, deterministic: bool = True):
        return self.policy.predict(
            self.goal_observation(observation),
            state=state,
            episode_start=episode_start,
            deterministic=deterministic,
        )


def goal_counterpart(env: Any) -> tuple[str, type] | None:
    """``(goal id, its task class)`` for a made flat env whose task a registered goal id runs
    as a goal-conditioned task (its goal task subclasses the env's task), else ``None``."""
    import gymnasium as gym

    import wmr_gym
    from wmr_gym.envs.base import resolve_task
    from wmr_gym.tasks.base import GoalTask

    task = getattr(env.unwrapped, "task", None)
    if task is None or isinstance(task, GoalTask):
        return None
    for goal_id in wmr_gym.GOAL_ENV_IDS:
        goal_task = resolve_task(gym.spec(goal_id).kwargs["task"])
        if issubclass(goal_task, type(task)):
            return goal_id, goal_task
    return None


def space_str(space: Any) -> str:
    """A one-line description of a gymnasium space (Box: shape, dtype and bounds)."""
    low, high = getattr(space, "low", None), getattr(space, "high", None)
    if low is None or high is None:
        return " ".join(repr(space).split())

    def bound(a: np.ndarray) -> str:
        a = np.asarray(a)
        if a.size and np.all(a == a.flat[0]):
            return f"{a.flat[0]:g}"
        return "[" + ", ".join(f"{v:g}" for v in a.ravel()) + "]"

    return f"Box(shape={tuple(space.shape)}, {space.dtype}, low={bound(low)}, high={bound(high)})"


def check_spaces(model: Any, env: Any, model_name: str, env_id: str) -> str | None:
    """``None`` if ``model`` can act in ``env``; raises :class:`SpaceMismatchError` if not.

    The action space must be the env's (the model clips its actions to its own bounds), and the
    observation space must have the env's type, shape and dtype. Observation *bounds* that
    differ alone are returned as a warning: SB3's MLP policies never read them.
    """
    mo, eo = model.observation_space, env.observation_space
    ma, ea = model.action_space, env.action_space
    # a Dict observation (goal-conditioned ids): every key, each a Box as above
    pairs = _subspaces(mo, eo)
    same_obs_kind = pairs is not None and all(
        type(m) is type(e)
        and getattr(m, "shape", None) == getattr(e, "shape", None)
        and getattr(m, "dtype", None) == getattr(e, "dtype", None)
        for _, m, e in pairs
    )
    if not same_obs_kind or ma != ea:
        raise SpaceMismatchError(
            f"model {model_name} does not fit env {env_id}: model observation space "
            f"{space_str(mo)}, action space {space_str(ma)}; env observation space "
            f"{space_str(eo)}, action space {space_str(ea)}"
        )
    assert pairs is not None
    for key, m, e in pairs:
        if m != e:
            idx = np.flatnonzero((np.asarray(m.low) != e.low) | (np.asarray(m.high) != e.high))
            where = f"{key!r} " if key else ""
            return (
                f"model {model_name} was trained with observation bounds that differ from "
                f"{env_id}'s at {where}indices {idx.tolist()} (model {space_str(m)}, env "
                f"{space_str(e)}); the policy does not read the bounds, so it runs unchanged"
            )
    return None


def _subspaces(mo: Any, eo: Any) -> list[tuple[str, Any, Any]] | None:
    """``[(key, model's, env's)]`` of two observation spaces (one pair, key ``""``, for two
    non-Dict spaces); ``None`` if one is a Dict and the other not, or their keys differ."""
    ms, es = getattr(mo, "spaces", None), getattr(eo, "spaces", None)
    if not isinstance(ms, dict) and not isinstance(es, dict):
        return [("", mo, eo)]
    if not (isinstance(ms, dict) and isinstance(es, dict)) or set(ms) != set(es):
        return None
    return [(k, ms[k], es[k]) for k in sorted(ms)]


#: the algorithms :func:`load_policy` loads (``algo="auto"`` reads which one from the file)
ALGOS = ("ppo", "sac")


def load_model(algo: str, path: str | Path, device: str = "cpu") -> Any:
    """An SB3 model of ``algo`` (one of :data:`ALGOS`) from ``path``, to act (not to train: an
    off-policy model gets a one-transition plain replay buffer, since SB3 builds one on load and
    a ``HerReplayBuffer`` would need the env)."""
    try:
        from stable_baselines3 import PPO, SAC
    except ImportError as e:
        raise ImportError(
            f'loading a model needs stable-baselines3 and torch ({e}): pip install "wmr-gym[train]"'
        ) from e

    if algo == "sac":
        custom: dict[str, Any] = {
            "replay_buffer_class": None,
            "replay_buffer_kwargs": {},
            "buffer_size": 1,
        }
        return SAC.load(str(path), device=device, custom_objects=custom)
    return PPO.load(str(path), device=device)


def saved_algo(path: str | Path) -> str:
    """The algorithm (one of :data:`ALGOS`) of an SB3 model archive, read from its ``data``
    (the policy class's module: ``stable_baselines3.sac.policies`` is SAC's; PPO's is
    ``stable_baselines3.common.policies``, with PPO's ``clip_range``)."""
    try:
        with zipfile.ZipFile(path) as z:
            data = json.loads(z.read("data"))
        module = data["policy_class"]["__module__"]
    except (KeyError, ValueError, TypeError, zipfile.BadZipFile) as e:
        raise ModelLoadError(f"model file {path} could not be loaded: no SB3 data ({e})") from e
    if module == "stable_baselines3.sac.policies":
        return "sac"
    if module == "stable_baselines3.common.policies" and "clip_range" in data:
        return "ppo"
    raise ModelLoadError(
        f"model file {path} holds a policy of {module} (not PPO's or SAC's); "
        f"load_policy loads {', '.join(ALGOS)} models"
    )


def load_policy(
    path: str | Path,
    algo: str = "auto",
    device: str = "cpu",
    *,
    env: Any = None,
    normalize: bool = True,
) -> SB3Policy:
    """Load ``path`` (an SB3 .zip of PPO or SAC; ``algo="auto"`` reads which from the file) and
    its VecNormalize statistics.

    The statistics are looked up in every layout that ``agents.train``, SB3's
    ``CheckpointCallback`` and rl-zoo3 write (:mod:`agents.normalization`; ``best_model.zip``
    and checkpoints included); missing or unreadable statistics are a :class:`ModelLoadError`
    naming the files looked for, unless ``normalize=False`` (the model then sees the raw
    observations, which is right only for a model trained without VecNormalize).

    ``env`` (an env id or a made env): check that the model's observation and action spaces are
    the env's (:func:`check_spaces`), and look for rl-zoo3's ``<run>/<env>/vecnormalize.pkl``
    beside ``best_model.zip`` and checkpoints. A non-wmr_gym env id is an error.

    **Trusted files only.** Loading an SB3 ``.zip`` unpickles the objects saved in it, and a
    ``.pkl`` is a pickle: both run code named in the file. Load such files only from a source
    you trust. Our own statistics (``*.vecnormalize.npz``, written by ``agents.train`` and
    shipped in ``wmr_gym/pretrained``) are plain arrays, read without unpickling; a ``.pkl`` is
    read only when no ``.npz`` is found for the model (rl-zoo3's runs).

    Raises :class:`ModelLoadError` (:class:`SpaceMismatchError` for a model that does not fit
    the env) with the path for a missing, corrupt or foreign file.
    """
    path = Path(path)
    if algo != "auto" and algo not in ALGOS:
        raise ModelLoadError(f"unknown algo {algo!r}: use 'auto' or one of {ALGOS}")
    if not path.is_file():
        raise ModelLoadError(f"model file {path} does not exist")
    if not zipfile.is_zipfile(path):
        raise ModelLoadError(f"model file {path} is not an SB3 model (not a zip archive)")
    if algo == "auto":
        algo = saved_algo(path)
    env_id = None
    if env is not None:
        spec = None if isinstance(env, str) else getattr(env, "spec", None)
        env_id = env if isinstance(env, str) else spec.id if spec else type(env.unwrapped).__name__
        problem = check_wmr_env(env_id) if isinstance(env, str) or spec else None
        if problem:
            raise ModelLoadError(problem)
    try:
        model = load_model(algo, path, device)
    except Exception as e:  # SB3 raises a variety of errors on damaged archives
        raise ModelLoadError(f"model file {path} could not be loaded: {e}") from e
    on_flat: tuple[Any, str, type] | None = None  # (flat layout, goal id, goal task)
    if env is not None:
        import gymnasium as gym

        made = gym.make(env) if isinstance(env, str) else env
        try:
            counterpart = goal_counterpart(made)
            check_env, check_id = made, str(env_id)
            goal_model = isinstance(getattr(model.observation_space, "spaces", None), dict)
            if counterpart is not None and goal_model:
                # a goal-conditioned model on the flat env of its task: it runs there through
                # GoalPolicyOnFlatEnv, so its spaces must be the goal id's
                flat: Any = made.unwrapped
                on_flat = (flat.observation_layout, *counterpart)
                check_id = counterpart[0]
                check_env = gym.make(check_id)
            try:
                warning = check_spaces(model, check_env, str(path), check_id)
            finally:
                if check_env is not made:
                    check_env.close()
        finally:
            if isinstance(env, str):
                made.close()
        if warning:
            print(f"warning: {warning}", file=sys.stderr)
    if not normalize:
        return _wrap(SB3Policy(model, None, path), on_flat)
    stats_path = find_stats(path, on_flat[1] if on_flat else env_id)
    if stats_path is None:
        raise ModelLoadError(
            f"no normalisation statistics for model {path}: looked for "
            f"{describe_candidates(path, env_id)}; pass --no-normalize "
            "(normalize=False) only for a model trained without VecNormalize"
        )
    try:
        stats = load_stats(stats_path)
    except StatisticsError as e:
        raise ModelLoadError(str(e)) from None
    problem = stats.mismatch(model.observation_space)
    if problem:
        raise ModelLoadError(
            f"normalisation statistics {stats_path} {problem} (model {path}'s observations)"
        )
    return _wrap(SB3Policy(model, stats, path), on_flat)


def _wrap(policy: SB3Policy, on_flat: tuple[Any, str, type] | None) -> Any:
    if on_flat is None:
        return policy
    layout, goal_id, goal_task = on_flat
    return GoalPolicyOnFlatEnv(policy, layout, goal_task, goal_id)
