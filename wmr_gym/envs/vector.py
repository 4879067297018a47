"""Native vector envs: N robots stepped together, on the same task code as the single env.

``gym.make_vec("WMRWallFollow-v2", num_envs=256, vectorization_mode="vector_entry_point")``
(or ``"WMRPointToPose-v3"``) returns a :class:`WMRVectorEnv`: a
``gymnasium.vector.VectorEnv`` whose N sub-envs live in one pymunk ``Space``
(:class:`~wmr_gym.plant.BatchPlant`), with dynamics, sensors, rewards and resets computed for
all of them at once in NumPy. It follows Gymnasium 1.x's conventions:

* ``single_observation_space`` / ``single_action_space`` are the single env's spaces;
  ``observation_space`` / ``action_space`` their batched forms;
* **next-step autoreset** (``metadata["autoreset_mode"] = AutoresetMode.NEXT_STEP``, as the
  built-in vector envs): when sub-env i ends at step t, step t + 1 ignores its action and returns
  its first observation of a new episode, reward 0, ``terminated = truncated = False``.
  ``autoreset_mode="SameStep"`` (``AutoresetMode.SAME_STEP``) resets a sub-env in the step
  that ends it instead: that step returns the new episode's first observation, with the last
  one in ``info["final_obs"]`` and that step's info in ``info["final_info"]`` (masked), as
  Gymnasium specifies (the mode :mod:`wmr_gym.sb3`'s adapter uses, as SB3 expects);
* ``info`` is a dict of arrays over the sub-envs, each key ``k`` with a boolean mask ``_k``
  (nested for ``reward_terms``); reset-only entries (``randomization``, ``params``, the task's
  ``case`` ...) appear, masked, for the sub-envs that were reset;
* ``reset(seed=s)`` seeds sub-env i's episode generator with ``s + i``, so sub-env i's first
  episode is exactly ``gym.make(id).reset(seed=s + i)``'s (rooms, starts, goals, randomisation);
  per-step sensor noise comes from the vector env's own ``np_random`` (seeded with ``s``), so a
  sonar task's observations and its later episodes differ from the single env's;
* episodes are truncated after ``max_episode_steps`` (from the registration, 600);
* ``render()`` (``render_mode="rgb_array"``) returns a tuple of one frame per sub-env.

Every option of ``gym.make`` is accepted, with the same validation. ``reset(options=...)``
takes the single env's reset options, applied to every sub-env reset, plus ``reset_mask`` (a
bool array: reset only those sub-envs).
"""

from __future__ import annotations

from typing import Any, ClassVar

import numpy as np
from gymnasium import spaces
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from ..tasks.base import Episode, Task
from ..tasks.point_to_pose import PointToPoseTask
from ..tasks.wall_follow import WallFollowTask
from .base import GoalMethods, make_task, observation_row, resolve_task, split_options
from .core import DEFAULT_CONTROL_DT, DEFAULT_PHYSICS_DT, EnvConfig, RendererOwner, Sim

__all__ = [
    "WMRVectorEnv",
    "WMRGoalVectorEnv",
    "WMRWallFollowVectorEnv",
    "WMRPointToPoseVectorEnv",
    "vector_info",
]


def vector_info(arrays: dict[str, Any], n: int, mask: np.ndarray | None = None) -> dict[str, Any]:
    """Gymnasium's vector ``info`` layout: each entry with its ``_key`` mask (all True unless
    ``mask`` is given); nested dicts get their own masks."""
    full = np.ones(n, dtype=bool) if mask is None else mask
    out: dict[str, Any] = {}
    for key, val in arrays.items():
        if isinstance(val, dict):
            out[key] = vector_info(val, n, mask)
        else:
            out[key] = val
        out[f"_{key}"] = full.copy()
    return out


def _stack_rows(rows: dict[int, dict[str, Any]], n: int) -> dict[str, Any]:
    """Per-sub-env dicts (only some sub-envs) -> arrays over all sub-envs with masks."""
    out: dict[str, Any] = {}
    keys: list[str] = []
    for d in rows.values():
        keys += [k for k in d if k not in keys]
    for key in keys:
        present = {i: d[key] for i, d in rows.items() if key in d}
        mask = np.zeros(n, dtype=bool)
        mask[list(present)] = True
        first = next(iter(present.values()))
        if isinstance(first, dict):
            out[key] = _stack_rows(present, n)
        else:
            if isinstance(first, np.ndarray):
                arr = np.zeros((n, *first.shape), dtype=first.dtype)
            elif isinstance(first, (bool, np.bool_)):
                arr = np.zeros(n, dtype=bool)
            elif isinstance(first, (int, float, np.number)):
                arr = np.zeros(n, dtype=type(first))
            else:
                arr = np.full(n, None, dtype=object)
            for i, v in present.items():
                arr[i] = v
            out[key] = arr
        out[f"_{key}"] = mask
    return out


def _merge_rows(info: dict[str, Any], rows: dict[str, Any]) -> None:
    """Add some sub-envs' reset entries to a vector ``info``: an entry the step already has
    keeps its other rows (only the masked rows are written), a new one comes with its mask."""
    for key, val in rows.items():
        if key.startswith("_"):
            continue
        mask = rows[f"_{key}"]
        have = info.get(key)
        if isinstance(val, dict) or not isinstance(have, np.ndarray) or have.shape != val.shape:
            info[key], info[f"_{key}"] = val, mask
        else:
            have[mask] = val[mask]
            info[f"_{key}"] = info[f"_{key}"] | mask


class WMRVectorEnv(RendererOwner, VectorEnv):
    """N robots on one task (see the module docstring). ``task``: a
    :class:`~wmr_gym.tasks.base.Task` subclass or ``"module:Class"`` (default: the subclass's
    ``task_class``); the other keyword arguments are the single env's options."""

    metadata: dict[str, Any] = {
        "render_modes": ["rgb_array"],
        "render_fps": int(round(1.0 / DEFAULT_CONTROL_DT)),
        "physics_dt": DEFAULT_PHYSICS_DT,
        "control_dt": DEFAULT_CONTROL_DT,
        "autoreset_mode": AutoresetMode.NEXT_STEP,
    }
    task_class: ClassVar[type[Task] | None] = None

    def __init__(
        self,
        num_envs: int = 1,
        max_episode_steps: int | None = 600,
        render_mode: str | None = None,
        *,
        task: type[Task] | str | None = None,
        autoreset_mode: AutoresetMode | str = AutoresetMode.NEXT_STEP,
        **options: Any,
    ) -> None:
        try:
            mode = AutoresetMode(autoreset_mode)
        except ValueError:
            mode = None
        if mode not in (AutoresetMode.NEXT_STEP, AutoresetMode.SAME_STEP):
            raise ValueError(
                f"autoreset_mode must be 'NextStep' or 'SameStep' (AutoresetMode), "
                f"got {autoreset_mode!r}"
            )
        assert mode is not None
        self.autoreset_mode = mode
        if (
            isinstance(num_envs, bool)
            or not isinstance(num_envs, (int, np.integer))
            or num_envs < 1
        ):
            raise ValueError(f"num_envs must be a positive integer, got {num_envs!r}")
        if max_episode_steps is not None and (
            isinstance(max_episode_steps, bool)
            or not isinstance(max_episode_steps, (int, np.integer))
            or max_episode_steps < 1
        ):
            raise ValueError(
                f"max_episode_steps must be a positive integer or None, got {max_episode_steps!r}"
            )
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(
                f"render_mode must be one of {self.metadata['render_modes']} or None, "
                f"got {render_mode!r}"
            )
        if task is None and self.task_class is None:
            raise ValueError("WMRVectorEnv needs a task (a Task subclass or 'module:Class')")
        task_cls = resolve_task(task if task is not None else self.task_class)  # type: ignore[arg-type]
        self.num_envs = int(num_envs)
        self.max_episode_steps = None if max_episode_steps is None else int(max_episode_steps)
        self.render_mode = render_mode
        common, own = split_options(options)
        self.config = cfg = EnvConfig.from_options(**common)
        self.task = make_task(task_cls, self.num_envs, own)
        self.sim = Sim(self.task, cfg, record_trails=render_mode is not None)
        self.metadata = {
            **type(self).metadata,
            "render_fps": int(round(1.0 / cfg.control_dt)),
            "physics_dt": cfg.physics_dt,
            "control_dt": cfg.control_dt,
            "autoreset_mode": mode,
        }
        self.single_observation_space = self.task.observation_space()
        self.single_action_space = spaces.Box(-1.0, 1.0, shape=(2,), dtype=np.float32)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self._rngs: list[np.random.Generator] | None = None
        self._elapsed = np.zeros(self.num_envs, dtype=np.int64)
        self._prev_done = np.zeros(self.num_envs, dtype=bool)
        self._started = np.zeros(self.num_envs, dtype=bool)

    # --- read-only views ------------------------------------------------------------------------
    physics_dt = property(lambda self: self.config.physics_dt)
    control_dt = property(lambda self: self.config.control_dt)
    torque_limit_nm = property(lambda self: self.config.torque_limit_nm)
    observation_layout = property(lambda self: self.task.layout)

    # --- Gymnasium API --------------------------------------------------------------------------
    def reset(
        self, *, seed: int | list[int | None] | None = None, options: dict[str, Any] | None = None
    ):
        n = self.num_envs
        opts = dict(options or {})
        mask = opts.pop("reset_mask", None)
        if mask is None:
            rows = np.ones(n, dtype=bool)
        else:
            rows = np.asarray(mask)
            if rows.dtype != bool or rows.shape != (n,):
                raise ValueError(
                    f"reset option reset_mask must be a bool array of shape ({n},), got {mask!r}"
                )
        if not (self._started | rows).all():
            raise ValueError(
                "reset option reset_mask: the first reset must reset every sub-env "
                f"(sub-envs {np.flatnonzero(~(self._started | rows)).tolist()} never were)"
            )
        if isinstance(seed, (list, tuple)):
            if len(seed) != n:
                raise ValueError(f"reset: {len(seed)} seeds for {n} sub-envs")
            seeds: list[int | None] = list(seed)
            noise_seed = None if seeds[0] is None else [int(seeds[0]), n, 1]
        else:
            seeds = [None if seed is None else int(seed) + i for i in range(n)]
            noise_seed = None if seed is None else [int(seed), n, 1]
        if seed is not None or self._rngs is None:
            # sub-env i's episodes from seed + i (a None seed draws fresh entropy, as
            # gym.Env.reset(seed=None) does); only the sub-envs being reset are reseeded.
            # Per-step sensor noise from its own stream, not sub-env 0's
            super().reset(seed=None)
            if noise_seed is not None:
                self._np_random = np.random.Generator(
                    np.random.PCG64(np.random.SeedSequence(noise_seed))
                )
                self._np_random_seed = int(noise_seed[0])
            if self._rngs is None:
                self._rngs = [seeding.np_random(s)[0] for s in seeds]
            else:
                for i in np.flatnonzero(rows):
                    self._rngs[i] = seeding.np_random(seeds[i])[0]
        extras = self._reset_rows(rows, opts or None)
        self._started |= rows
        self._elapsed[rows] = 0
        self._prev_done[rows] = False
        info = self._info(None, None)
        _merge_rows(info, _stack_rows(extras, n))
        return self.task.observe(self.sim), info

    def _reset_rows(self, rows: np.ndarray, options: dict[str, Any] | None) -> dict[int, dict]:
        assert self._rngs is not None
        sim = self.sim
        extras: dict[int, dict] = {}
        for i in np.flatnonzero(rows):
            ep: Episode = sim.reset_robot(int(i), self._rngs[i], options)
            extras[int(i)] = sim.reset_info(int(i), ep)
        sim.read_sonars(self.np_random, rows)
        return extras

    def step(self, actions):
        if self._rngs is None:
            raise RuntimeError("WMRVectorEnv: call reset() before step()")
        sim = self.sim
        a, clipped = sim.check_actions(actions)
        res = sim.step(a, self.np_random)
        self._elapsed += 1
        reward = np.asarray(res.reward, dtype=np.float64).copy()
        terminated = res.terminated.copy()
        if self.max_episode_steps is None:
            truncated = np.zeros(self.num_envs, dtype=bool)
        else:
            truncated = self._elapsed >= self.max_episode_steps
        success = res.success.copy()
        terms = {k: v.copy() for k, v in res.terms.items()}
        extras: dict[int, dict] = {}
        if self.autoreset_mode == AutoresetMode.SAME_STEP:
            done = terminated | truncated
            final: dict[str, Any] | None = None
            if done.any():
                final_obs = self.task.observe(sim)
                final = self._info(terms, success, done)
                final["action_clipped"] = clipped
                final["_action_clipped"] = done.copy()
                extras = self._reset_rows(done, None)
                self._elapsed[done] = 0
            info = self._info(terms, success)
            if final is not None:
                obs_arr = np.full(self.num_envs, None, dtype=object)
                for i in np.flatnonzero(done):
                    obs_arr[i] = observation_row(final_obs, i)
                info["final_obs"], info["_final_obs"] = obs_arr, done.copy()
                info["final_info"], info["_final_info"] = final, done.copy()
        else:
            done_prev = self._prev_done
            if done_prev.any():  # next-step autoreset
                extras = self._reset_rows(done_prev, None)
                self._elapsed[done_prev] = 0
                reward[done_prev] = 0.0
                terminated[done_prev] = False
                truncated[done_prev] = False
                success[done_prev] = False
                for v in terms.values():
                    v[done_prev] = 0.0
            self._prev_done = terminated | truncated
            info = self._info(terms, success)
        info["action_clipped"] = clipped
        info["_action_clipped"] = np.ones(self.num_envs, dtype=bool)
        if extras and self.autoreset_mode == AutoresetMode.SAME_STEP:
            # the reset sub-envs' step entries are in final_info; here only their new episode
            for key in ("reward_terms", "is_success", "action_clipped"):
                info[f"_{key}"] = info[f"_{key}"] & ~done
        if extras:
            _merge_rows(info, _stack_rows(extras, self.num_envs))
        return self.task.observe(sim), reward, terminated, truncated, info

    def _info(
        self,
        terms: dict[str, np.ndarray] | None,
        success: np.ndarray | None,
        mask: np.ndarray | None = None,
    ):
        n = self.num_envs
        arrays: dict[str, Any] = self.sim.info_arrays()
        arrays["reward_terms"] = terms if terms is not None else {}
        arrays["is_success"] = success if success is not None else np.zeros(n, dtype=bool)
        return vector_info(arrays, n, mask)

    # --- rendering ------------------------------------------------------------------------------
    def render(self):
        if self.render_mode is None:
            from gymnasium import logger

            logger.warn("render() called without a render_mode; pass render_mode to make_vec")
            return None
        if self._rngs is None:
            raise RuntimeError("WMRVectorEnv: call reset() before render()")
        return tuple(self._frame(i) for i in range(self.num_envs))

    def close_extras(self, **kwargs: Any) -> None:
        self._close_renderer()


class WMRGoalVectorEnv(GoalMethods, WMRVectorEnv):
    """N robots on a goal-conditioned task (see :class:`~wmr_gym.envs.base.WMRGoalEnv`):
    observations are dicts of (N, ...) arrays; ``compute_reward`` and the others take a batch
    of goals with this env's ``info`` (a dict of arrays) or a sequence of per-env dicts."""

    def __init__(self, num_envs: int = 1, *args: Any, **kwargs: Any) -> None:
        super().__init__(num_envs, *args, **kwargs)
        self._check_goal_task(self.task)


class WMRWallFollowVectorEnv(WMRVectorEnv):
    """``WMRWallFollow-v1``, ``-v2`` for N robots (see :class:`~wmr_gym.envs.wall_follow.WMRWallFollowEnv`)."""

    task_class = WallFollowTask


class WMRPointToPoseVectorEnv(WMRVectorEnv):
    """``WMRPointToPose-v1``, ``-v2``, ``-v3`` for N robots (see :class:`~wmr_gym.envs.point_to_pose.WMRPointToPoseEnv`)."""

    task_class = PointToPoseTask
