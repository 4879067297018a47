"""Stable-Baselines3 on the native vector env: :class:`SB3VecEnv` (needs ``stable-baselines3``).

``make_sb3_vec_env("WMRWallFollow-v0", n_envs=64, seed=0)`` gives an SB3 ``VecEnv`` over one
:class:`~wmr_gym.envs.vector.WMRVectorEnv` of 64 robots, ready for ``VecNormalize``,
``VecMonitor`` and ``PPO``/``SAC``. It speaks SB3's dialect: ``reset()`` returns observations
only (the reset infos go to ``reset_infos``), sub-envs reset in the step that ends them (the
vector env runs with ``autoreset_mode=SameStep``) with ``info["terminal_observation"]`` and
``info["TimeLimit.truncated"]``, ``seed()`` / ``set_options()`` apply at the next reset, and
``get_attr`` / ``env_method`` reach the vector env (every sub-env shares its attributes).

Per-env ``infos`` are kept lean for speed: an empty dict each step, and on an episode's end the
terminal observation, ``TimeLimit.truncated``, ``is_success`` and the final step's scalar
``info`` entries (``collision``, ``cost``, ``energy_j``, the task's errors, each reward term as
``reward/<name>``). ``info_keys=("cost", ...)`` adds those entries to every step's dicts.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.vector import AutoresetMode
from stable_baselines3.common.vec_env.base_vec_env import VecEnv, VecEnvIndices, VecEnvStepReturn

from .envs.vector import WMRVectorEnv

__all__ = ["SB3VecEnv", "make_sb3_vec_env"]


def _scalars(info: dict[str, Any], i: int) -> dict[str, Any]:
    """Sub-env ``i``'s scalar entries of a vector ``info`` (reward terms as ``reward/<name>``)."""
    out: dict[str, Any] = {}
    for key, val in info.items():
        if key.startswith("_") or key in ("final_obs", "final_info"):
            continue
        if isinstance(val, dict):
            if key == "reward_terms":
                for k, v in val.items():
                    if not k.startswith("_"):
                        out[f"reward/{k}"] = float(v[i])
            continue
        if not info.get(f"_{key}", np.ones(len(val), bool))[i]:
            continue
        v = val[i]
        if isinstance(v, (np.bool_, bool)):
            out[key] = bool(v)
        elif isinstance(v, (np.floating, np.integer, float, int)):
            out[key] = float(v)
    return out


class SB3VecEnv(VecEnv):
    """An SB3 ``VecEnv`` over a :class:`WMRVectorEnv` (see the module docstring)."""

    def __init__(self, venv: WMRVectorEnv, info_keys: Iterable[str] = ()) -> None:
        if not isinstance(venv, WMRVectorEnv):
            raise TypeError(f"SB3VecEnv needs a WMRVectorEnv, got {type(venv).__name__}")
        if venv.autoreset_mode != AutoresetMode.SAME_STEP:
            raise ValueError(
                "SB3VecEnv needs the vector env made with autoreset_mode='SameStep' "
                "(SB3 expects a sub-env to reset in the step that ends it)"
            )
        self.venv = venv
        self.info_keys = tuple(info_keys)
        self.render_mode = venv.render_mode
        super().__init__(venv.num_envs, venv.single_observation_space, venv.single_action_space)
        self._actions: np.ndarray | None = None

    # --- the VecEnv API -------------------------------------------------------------------------
    def reset(self) -> np.ndarray:
        seeds = self._seeds if self._seeds[0] is not None else None
        opts = self._options[0] if all(o == self._options[0] for o in self._options) else None
        if opts is None:
            raise ValueError("SB3VecEnv: per-sub-env reset options differ; pass one dict")
        obs, info = self.venv.reset(seed=seeds, options=opts or None)
        self.reset_infos = [_scalars(info, i) for i in range(self.num_envs)]
        self._reset_seeds()
        self._reset_options()
        return obs

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = np.asarray(actions)

    def step_wait(self) -> VecEnvStepReturn:
        if self._actions is None:
            raise RuntimeError("SB3VecEnv: step_wait() without step_async()")
        obs, reward, terminated, truncated, info = self.venv.step(self._actions)
        self._actions = None
        dones = terminated | truncated
        n = self.num_envs
        if self.info_keys:
            cols = {k: info[k] for k in self.info_keys}
            infos: list[dict[str, Any]] = [
                {k: (v[i].item() if hasattr(v[i], "item") else v[i]) for k, v in cols.items()}
                for i in range(n)
            ]
        else:
            infos = [{} for _ in range(n)]
        if dones.any():
            final_obs, final = info["final_obs"], info["final_info"]
            for i in np.flatnonzero(dones):
                infos[i].update(_scalars(final, int(i)))
                infos[i]["terminal_observation"] = final_obs[i]
                infos[i]["TimeLimit.truncated"] = bool(truncated[i] and not terminated[i])
        return obs, reward.astype(np.float32), dones, infos

    def close(self) -> None:
        self.venv.close()

    def get_images(self) -> Sequence[np.ndarray | None]:
        frames = self.venv.render()
        return list(frames) if frames is not None else [None] * self.num_envs

    def get_attr(self, attr_name: str, indices: VecEnvIndices = None) -> list[Any]:
        """The vector env's attribute, once per requested sub-env (they share it)."""
        value = getattr(self.venv, attr_name)
        return [value] * len(self._get_indices(indices))

    def set_attr(self, attr_name: str, value: Any, indices: VecEnvIndices = None) -> None:
        if indices is not None and len(list(self._get_indices(indices))) != self.num_envs:
            raise ValueError("SB3VecEnv: attributes are shared by every sub-env; set all at once")
        setattr(self.venv, attr_name, value)

    def env_method(
        self, method_name: str, *method_args, indices: VecEnvIndices = None, **method_kwargs
    ) -> list[Any]:
        """Calls the vector env's method once and returns its result per requested sub-env."""
        result = getattr(self.venv, method_name)(*method_args, **method_kwargs)
        return [result] * len(self._get_indices(indices))

    def env_is_wrapped(
        self, wrapper_class: type[gym.Wrapper], indices: VecEnvIndices = None
    ) -> list[bool]:
        return [False] * len(self._get_indices(indices))

    def _get_indices(self, indices: VecEnvIndices) -> Sequence[int]:
        if indices is None:
            return range(self.num_envs)
        if isinstance(indices, int):
            return [indices]
        return list(indices)


def make_sb3_vec_env(
    env_id: str,
    n_envs: int,
    seed: int | None = None,
    env_kwargs: dict[str, Any] | None = None,
    info_keys: Iterable[str] = (),
) -> SB3VecEnv:
    """An :class:`SB3VecEnv` of ``n_envs`` robots of ``env_id``, seeded ``seed, seed + 1, ...``
    at the first reset (as SB3's ``make_vec_env`` seeds its copies)."""
    import wmr_gym  # noqa: F401  (registers the ids)

    venv = gym.make_vec(
        env_id,
        num_envs=n_envs,
        vectorization_mode="vector_entry_point",
        autoreset_mode=AutoresetMode.SAME_STEP,
        **(env_kwargs or {}),
    )
    if not isinstance(venv.unwrapped, WMRVectorEnv):
        raise ValueError(f"{env_id!r} has no native WMR vector env")
    out = SB3VecEnv(venv.unwrapped, info_keys)
    if seed is not None:
        out.seed(seed)
    return out
