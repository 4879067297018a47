"""Stable-Baselines3 on the native vector env: :class:`SB3VecEnv` (needs ``stable-baselines3``).

``make_sb3_vec_env("WMRWallFollow-v2", n_envs=64, seed=0)`` gives an SB3 ``VecEnv`` over one
:class:`~wmr_gym.envs.vector.WMRVectorEnv` of 64 robots, ready for ``VecNormalize``,
``VecMonitor`` and ``PPO``/``SAC``. It speaks SB3's dialect: ``reset()`` returns observations
only (the reset infos go to ``reset_infos``), sub-envs reset in the step that ends them (the
vector env runs with ``autoreset_mode=SameStep``) with ``info["terminal_observation"]`` and
``info["TimeLimit.truncated"]``, ``seed()`` / ``set_options()`` apply at the next reset, and
``get_attr`` / ``env_method`` reach the vector env (every sub-env shares its attributes).

Per-env ``infos`` are kept lean for speed: an empty dict each step, and on an episode's end the
terminal observation, ``TimeLimit.truncated``, ``is_success``, the final step's scalar ``info``
entries (``collision``, ``cost``, ``energy_j``, the task's errors, each reward term as
``reward/<name>``) and the episode's totals in ``info["episode_metrics"]``: every reward term
summed over the episode (``reward/<name>``), the fraction of steps with a motor at its torque
limit (``saturated_fraction``), the mean ``cost``, and whether it ever touched a wall
(``collided``). :class:`EnvMetricsCallback` logs them to TensorBoard.
``info_keys=("cost", ...)`` adds entries to every step's dicts.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Iterable, Sequence
from typing import Any

import gymnasium as gym
import numpy as np
import torch as th
from gymnasium.vector import AutoresetMode
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.torch_layers import BaseFeaturesExtractor
from stable_baselines3.common.vec_env.base_vec_env import VecEnv, VecEnvIndices, VecEnvStepReturn

from .envs.vector import WMRVectorEnv

__all__ = [
    "SB3VecEnv",
    "make_sb3_vec_env",
    "EnvMetricsCallback",
    "RewardCurriculum",
    "ObservationFields",
]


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
        self._sums: dict[str, np.ndarray] = {}
        self._steps = np.zeros(self.num_envs)

    # --- the VecEnv API -------------------------------------------------------------------------
    def reset(self) -> np.ndarray:
        seeds = self._seeds if self._seeds[0] is not None else None
        opts = self._options[0] if all(o == self._options[0] for o in self._options) else None
        if opts is None:
            raise ValueError("SB3VecEnv: per-sub-env reset options differ; pass one dict")
        obs, info = self.venv.reset(seed=seeds, options=opts or None)
        self._sums, self._steps = {}, np.zeros(self.num_envs)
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
        self._accumulate(info["final_info"] if "final_info" in info else info, dones)
        if self.info_keys:
            cols = {}
            for k in self.info_keys:
                if k not in info or not isinstance(info[k], np.ndarray) or info[k].ndim != 1:
                    raise ValueError(
                        f"SB3VecEnv: info_keys entry {k!r} is not a per-step scalar info entry "
                        f"(scalar ones: {sorted(x for x, v in info.items() if not x.startswith('_') and isinstance(v, np.ndarray) and v.ndim == 1)})"
                    )
                cols[k] = info[k]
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
                infos[i]["episode_metrics"] = self._episode_metrics(int(i))
            for v in self._sums.values():
                v[dones] = 0.0
            self._steps[dones] = 0.0
        return obs, reward.astype(np.float32), dones, infos

    def _accumulate(self, final: dict[str, Any], dones: np.ndarray) -> None:
        """Add this step to every sub-env's episode totals (ended sub-envs: from final_info)."""
        step_info = final
        rows = np.ones(self.num_envs, dtype=bool)
        sums = self._sums
        for k, v in step_info.get("reward_terms", {}).items():
            if not k.startswith("_"):
                sums.setdefault(f"reward/{k}", np.zeros(self.num_envs))[rows] += v[rows]
        sat = np.any(step_info["saturated"], axis=1) if "saturated" in step_info else None
        if sat is not None:
            sums.setdefault("saturated_steps", np.zeros(self.num_envs))[rows] += sat[rows]
        if "cost" in step_info:
            sums.setdefault("cost_sum", np.zeros(self.num_envs))[rows] += step_info["cost"][rows]
        if "collision" in step_info:
            hit = sums.setdefault("collided", np.zeros(self.num_envs))
            hit[rows] = np.maximum(hit[rows], step_info["collision"][rows])
        self._steps += 1

    def _episode_metrics(self, i: int) -> dict[str, float]:
        steps = max(float(self._steps[i]), 1.0)
        out = {k: float(v[i]) for k, v in self._sums.items() if k.startswith("reward/")}
        if "saturated_steps" in self._sums:
            out["saturated_fraction"] = float(self._sums["saturated_steps"][i]) / steps
        if "cost_sum" in self._sums:
            out["cost_per_step"] = float(self._sums["cost_sum"][i]) / steps
        if "collided" in self._sums:
            out["collided"] = float(self._sums["collided"][i])
        return out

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


class EnvMetricsCallback(BaseCallback):
    """Logs the env's own metrics to TensorBoard (and SB3's logger) after each rollout, as means
    over the last ``window`` finished episodes: ``env/success_rate``, ``env/collision_rate``,
    ``env/saturated_fraction`` (steps with a motor at its torque limit), ``env/cost_per_step``
    and ``env/reward/<term>`` (each reward term's episode sum). Reads the ``episode_metrics``
    that :class:`SB3VecEnv` puts in an ended episode's info."""

    def __init__(self, window: int = 100, verbose: int = 0) -> None:
        super().__init__(verbose)
        self.window = int(window)
        self.episodes: deque[dict[str, float]] = deque(maxlen=self.window)

    def _on_step(self) -> bool:
        for info in self.locals.get("infos", ()):
            metrics = info.get("episode_metrics")
            if metrics is not None:
                self.episodes.append(
                    {**metrics, "success": float(bool(info.get("is_success", False)))}
                )
        return True

    def _on_rollout_end(self) -> None:
        if not self.episodes:
            return
        keys = set().union(*self.episodes)
        for key in sorted(keys):
            vals = [e[key] for e in self.episodes if key in e]
            name = {"success": "success_rate", "collided": "collision_rate"}.get(key, key)
            self.logger.record(f"env/{name}", float(np.mean(vals)))


class RewardCurriculum(BaseCallback):
    """A reward curriculum: the training envs' reward terms named in ``hold`` are held at the
    given weights for the first ``until_fraction`` of the run's timesteps, then put back to the
    envs' own (their id's) weights for the rest. Evaluation envs are not touched, so the
    evaluations score the registered reward throughout.

    Wall following (``WMRWallFollow-v2``) holds its ``precision`` term at 0 for the first half:
    from scratch, PPO with the term on from the start learned to creep (the term makes moving
    while still far from the line worth less), while the same term switched on once the task is
    solved tightened the straight-wall error from ~6 to ~2 cm. In rl-zoo3's hyperparameter
    format (which rl-zoo3 and ``agents.train`` both read)::

        callback:
          - wmr_gym.sb3.RewardCurriculum:
              hold: {precision: 0.0}
              until_fraction: 0.5

    The weights are set through the envs' ``set_reward_weights`` (single envs, the native
    vector env, behind VecNormalize or not); ``curriculum/<term>`` logs the weight in use.
    """

    def __init__(
        self, hold: dict[str, float], until_fraction: float = 0.5, verbose: int = 0
    ) -> None:
        super().__init__(verbose)
        if not isinstance(hold, dict) or not hold:
            raise ValueError(f"RewardCurriculum: hold must be a dict term -> weight, got {hold!r}")
        f = until_fraction
        if isinstance(f, bool) or not isinstance(f, (int, float)) or not 0.0 < f <= 1.0:
            raise ValueError(f"RewardCurriculum: until_fraction must be in (0, 1], got {f!r}")
        self.hold = dict(hold)
        self.until_fraction = float(f)
        self.own: dict[str, float] = {}
        self.switch_at = 0
        self.holding = False

    def _set(self, weights: dict[str, float]) -> None:
        self.training_env.env_method("set_reward_weights", weights)
        for k, v in weights.items():
            self.logger.record(f"curriculum/{k}", float(v))

    def _on_training_start(self) -> None:
        current = self.training_env.env_method("set_reward_weights")[0]
        unknown = set(self.hold) - set(current)
        if unknown:
            raise ValueError(
                f"RewardCurriculum: unknown reward term(s) {sorted(unknown)}; the env's: "
                f"{sorted(current)}"
            )
        self.own = {k: current[k] for k in self.hold}
        start = self.model.num_timesteps
        total = self.model._total_timesteps  # this learn() call's end (SB3 sets it)
        self.switch_at = start + int(round(self.until_fraction * (total - start)))
        self._set(self.hold)
        self.holding = True

    def _on_step(self) -> bool:
        if self.holding and self.num_timesteps >= self.switch_at:
            self._set(self.own)
            self.holding = False
            if self.verbose:
                print(f"RewardCurriculum: {self.own} from {self.num_timesteps} timesteps")
        return True

    def _on_training_end(self) -> None:
        if self.holding:  # (a run stopped early leaves the envs as their id makes them)
            self._set(self.own)
            self.holding = False


class ObservationFields(BaseFeaturesExtractor):
    """A features extractor that gives the policy and value networks only the named fields of
    ``env_id``'s observation (its :class:`~wmr_gym.tasks.base.ObsLayout`), in the order given:
    observation content chosen on the policy side, the env's observation unchanged (the
    baseline controllers read the whole of it).

    It is saved inside the model (SB3 pickles ``policy_kwargs``), so a loaded model selects the
    same fields wherever it runs. In a hyperparameter yml (rl-zoo3 evaluates the string with no
    imports of ours, hence ``__import__``)::

        policy_kwargs: "dict(features_extractor_class=__import__('wmr_gym.sb3',
            fromlist=['ObservationFields']).ObservationFields,
            features_extractor_kwargs=dict(env_id='WMRPointToPose-v1',
            fields=['goal_x_robot', 'goal_y_robot', 'speed']))"
    """

    index: th.Tensor

    def __init__(self, observation_space: gym.spaces.Box, env_id: str, fields: Sequence[str]):
        import wmr_gym  # noqa: F401  (registers the ids)

        layout = _layout_of(env_id)
        names = [f.name for f in layout.fields]
        if not isinstance(fields, (list, tuple)) or not fields:
            raise ValueError(f"ObservationFields: fields must be a non-empty list, got {fields!r}")
        unknown = [f for f in fields if f not in names]
        if unknown:
            raise ValueError(
                f"ObservationFields: {env_id} has no observation field(s) {unknown}; "
                f"its fields: {names}"
            )
        if len(set(fields)) != len(fields):
            raise ValueError(f"ObservationFields: fields repeat: {list(fields)}")
        shape = getattr(observation_space, "shape", None)
        if shape != (len(names),):
            raise ValueError(
                f"ObservationFields: the observation space has shape {shape}, but {env_id}'s "
                f"layout has {len(names)} fields (is env_id the env this model runs on?)"
            )
        super().__init__(observation_space, len(fields))
        self.env_id, self.fields = env_id, tuple(fields)
        self.register_buffer("index", th.as_tensor([names.index(f) for f in fields]))

    def forward(self, observations: th.Tensor) -> th.Tensor:
        return observations.index_select(-1, self.index)


def _layout_of(env_id: str):
    """The observation layout of a registered wmr_gym id (makes one env, reads it, closes it)."""
    env = gym.make(env_id)
    try:
        layout = getattr(env.unwrapped, "observation_layout", None)
        if layout is None:
            raise ValueError(f"ObservationFields: {env_id!r} is not a wmr_gym env")
        return layout
    finally:
        env.close()
