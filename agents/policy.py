"""Load a saved SB3 model with its normalisation statistics as a plain ``predict`` object."""

from __future__ import annotations

import pickle
import zipfile
from pathlib import Path

import numpy as np

from .common import find_vecnormalize


class ModelLoadError(RuntimeError):
    """A model file is missing, unreadable, or not an SB3 model."""


class SB3Policy:
    """An SB3 model plus (optionally) VecNormalize observation statistics.

    ``predict`` takes the env's raw observation, normalises it as training did, and returns the
    model's action, exactly as the trained agent would act.
    """

    def __init__(self, model, obs_rms=None, clip_obs: float = 10.0, epsilon: float = 1e-8):
        self.model = model
        self.obs_rms = obs_rms
        self.clip_obs = clip_obs
        self.epsilon = epsilon

    def _normalize(self, obs: np.ndarray) -> np.ndarray:
        if self.obs_rms is None:
            return obs
        return np.clip(
            (obs - self.obs_rms.mean) / np.sqrt(self.obs_rms.var + self.epsilon),
            -self.clip_obs,
            self.clip_obs,
        ).astype(np.float32)

    def predict(self, observation, state=None, episode_start=None, deterministic: bool = True):
        obs = np.asarray(observation, dtype=np.float32)
        return self.model.predict(
            self._normalize(obs),
            state=state,
            episode_start=episode_start,
            deterministic=deterministic,
        )


def load_policy(path: str | Path, algo: str = "ppo", device: str = "cpu") -> SB3Policy:
    """Load ``path`` (an SB3 .zip) and the vecnormalize.pkl found beside it, if any.

    Raises :class:`ModelLoadError` with the path for a missing, corrupt or foreign file.
    """
    from stable_baselines3 import PPO

    path = Path(path)
    if not path.is_file():
        raise ModelLoadError(f"model file {path} does not exist")
    if not zipfile.is_zipfile(path):
        raise ModelLoadError(f"model file {path} is not an SB3 model (not a zip archive)")
    if algo != "ppo":
        raise ModelLoadError(f"unknown algo {algo!r} (only 'ppo')")
    try:
        model = PPO.load(str(path), device=device)
    except Exception as e:  # SB3 raises a variety of errors on damaged archives
        raise ModelLoadError(f"model file {path} could not be loaded: {e}") from e
    stats = find_vecnormalize(path)
    obs_rms, clip = None, 10.0
    if stats is not None:
        try:
            with open(stats, "rb") as f:
                vn = pickle.load(f)
        except Exception as e:
            raise ModelLoadError(
                f"normalisation statistics {stats} could not be loaded: {e}"
            ) from e
        if getattr(vn, "norm_obs", False):
            obs_rms, clip = vn.obs_rms, vn.clip_obs
    return SB3Policy(model, obs_rms, clip)
