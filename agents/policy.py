"""Load a saved SB3 model with its normalisation statistics as a plain ``predict`` object."""

from __future__ import annotations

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
        obs = np.asarray(observation, dtype=np.float32)
        return self.model.predict(
            self._normalize(obs),
            state=state,
            episode_start=episode_start,
            deterministic=deterministic,
        )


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
    same_obs_kind = (
        type(mo) is type(eo)
        and getattr(mo, "shape", None) == getattr(eo, "shape", None)
        and getattr(mo, "dtype", None) == getattr(eo, "dtype", None)
    )
    if not same_obs_kind or ma != ea:
        raise SpaceMismatchError(
            f"model {model_name} does not fit env {env_id}: model observation space "
            f"{space_str(mo)}, action space {space_str(ma)}; env observation space "
            f"{space_str(eo)}, action space {space_str(ea)}"
        )
    if mo != eo:
        idx = np.flatnonzero((np.asarray(mo.low) != eo.low) | (np.asarray(mo.high) != eo.high))
        return (
            f"model {model_name} was trained with observation bounds that differ from {env_id}'s "
            f"at indices {idx.tolist()} (model {space_str(mo)}, env {space_str(eo)}); the policy "
            "does not read the bounds, so it runs unchanged"
        )
    return None


def load_policy(
    path: str | Path,
    algo: str = "ppo",
    device: str = "cpu",
    *,
    env: Any = None,
    normalize: bool = True,
) -> SB3Policy:
    """Load ``path`` (an SB3 .zip) and its VecNormalize statistics.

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
    shipped in ``agents/pretrained``) are plain arrays, read without unpickling; a ``.pkl`` is
    read only when no ``.npz`` is found for the model (rl-zoo3's runs).

    Raises :class:`ModelLoadError` (:class:`SpaceMismatchError` for a model that does not fit
    the env) with the path for a missing, corrupt or foreign file.
    """
    from stable_baselines3 import PPO

    path = Path(path)
    if not path.is_file():
        raise ModelLoadError(f"model file {path} does not exist")
    if not zipfile.is_zipfile(path):
        raise ModelLoadError(f"model file {path} is not an SB3 model (not a zip archive)")
    if algo != "ppo":
        raise ModelLoadError(f"unknown algo {algo!r} (only 'ppo')")
    env_id = None
    if env is not None:
        spec = None if isinstance(env, str) else getattr(env, "spec", None)
        env_id = env if isinstance(env, str) else spec.id if spec else type(env.unwrapped).__name__
        problem = check_wmr_env(env_id) if isinstance(env, str) or spec else None
        if problem:
            raise ModelLoadError(problem)
    try:
        model = PPO.load(str(path), device=device)
    except Exception as e:  # SB3 raises a variety of errors on damaged archives
        raise ModelLoadError(f"model file {path} could not be loaded: {e}") from e
    if env is not None:
        import gymnasium as gym

        made = gym.make(env) if isinstance(env, str) else env
        try:
            warning = check_spaces(model, made, str(path), str(env_id))
        finally:
            if isinstance(env, str):
                made.close()
        if warning:
            print(f"warning: {warning}", file=sys.stderr)
    if not normalize:
        return SB3Policy(model, None, path)
    stats_path = find_stats(path, env_id)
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
    shape = tuple(model.observation_space.shape or ())
    if stats.norm_obs and stats.obs_mean.shape != shape:
        raise ModelLoadError(
            f"normalisation statistics {stats_path} are for observations of shape "
            f"{stats.obs_mean.shape}, model {path} takes {shape}"
        )
    return SB3Policy(model, stats, path)
