"""The Gymnasium face shared by every task: plant + sensors + task, spaces, seeding, rates, render.

Rates. The plant integrates every ``physics_dt`` seconds (default 0.01 s); the agent acts every
``control_dt`` seconds (default 0.05 s, 20 Hz), holding its torques in between (zero-order hold).
``control_dt`` must be a whole multiple of ``physics_dt`` (else ``ValueError``). Both are in
``env.metadata`` (``physics_dt``, ``control_dt``; ``render_fps = 1 / control_dt``).
``physics_dt`` is bounded by what the wall contacts resolve: at the robot's top speed (33.3 m/s
at full torque for Table 1, more with lighter friction or smaller wheels from the options) it
may move at most 0.45 m per physics step (:func:`wmr_gym.plant.check_physics_dt`: 0.0135 s at
the defaults); a longer step is a ``ValueError`` that gives the reason and the longest step
allowed. A robot never ends a physics step deeper than 5 mm in a wall.

Actions. ``Box(-1, 1, (2,), float32)``: **left wheel, then right wheel**, scaled to motor torque
``a * torque_limit_nm`` (N m). Actions outside [-1, 1] are clipped (the Gymnasium convention for
Box actions; ``info["action_clipped"]`` says when). One rule for what is accepted: an array of
real numbers (ints or floats) of exactly shape (2,) (the vector env: (N, 2)); other shapes such
as (1, 2), bools, complex numbers, strings, masked arrays, NaN or infinities raise
``ValueError``.

Options (keyword arguments of ``gym.make`` and ``gym.make_vec``), validated; an unknown one is a
``TypeError`` from Python itself, a bad value a ``ValueError`` naming it. Numbers are real
numbers (Python or NumPy ints and floats): bools, strings and complex numbers are refused.
Options that would let the robot's speed or yaw rate exceed the observation's bounds
(+/-100 m/s, +/-100 rad/s) are refused too, so no reading is ever clipped:

=========================  =====================================================================
``load_mass_kg``           load on the body, kg (thesis: 0 or 20)
``torque_limit_nm``        motor torque limit, N m, <= 30 (Table 1); actions scale to it
``wheel_radius_mismatch``  (R_left - R_right) / R, the plant's true radii; the estimator assumes R
``sensor_noise``           scale of every sonar noise, dropout and random-reading rate (0 = off)
``encoder_counts_per_rev`` encoder resolution, counts per wheel revolution
``command_latency_steps``  actions reach the motors this many control steps late
``domain_randomization``   ``None``/``False`` (off), ``True`` (defaults) or a dict of relative
                           half-ranges: ``mass``, ``inertia``, ``friction``, ``wheel_radius``
``physics_dt``, ``control_dt``  seconds, see Rates
``params``                 a :class:`~wmr_gym.params.RobotParams` (default: Table 1)
``traction``               ``"no_slip"`` (default: the thesis's rolling wheels, whatever the
                           torque) or ``"friction_circle"`` (each driven wheel's floor force
                           within mu N; beyond it the wheel spins or locks and the encoders
                           count its spin: see :mod:`wmr_gym.plant`)
``motor_no_load_speed_rad_per_s``  DC motor torque-speed line (stall torque = the torque
                           limit), motor rad/s; ``None`` (default): off, nothing but viscous
                           friction limits speed (see :mod:`wmr_gym.params`)
=========================  =====================================================================

Randomness comes only from ``self.np_random`` (seeded by ``reset(seed=...)``): layouts, starts,
goals, sensor noise and domain randomisation, whose draw is reported in ``info`` at reset.

The env runs its task (:mod:`wmr_gym.tasks`) on a :class:`~wmr_gym.envs.core.Sim` of one robot;
the vector env (:mod:`wmr_gym.envs.vector`) runs the same task code on N robots.
"""

from __future__ import annotations

from importlib import import_module
from typing import Any, ClassVar

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from ..rendering import RENDER_MODES
from ..tasks.base import GoalTask, Task
from .core import (
    COMMON_OPTIONS,
    DEFAULT_CONTROL_DT,
    DEFAULT_PHYSICS_DT,
    EnvConfig,
    RendererOwner,
    Sim,
    real_array,
)

__all__ = [
    "WMREnv",
    "WMRGoalEnv",
    "WMRBaseEnv",
    "GoalMethods",
    "resolve_task",
    "split_options",
    "make_task",
    "TASK_OPTIONS",
    "observation_row",
]


def resolve_task(task: type[Task] | str) -> type[Task]:
    """A :class:`Task` subclass, or its ``"module:Class"`` path."""
    if isinstance(task, str):
        mod, _, name = task.partition(":")
        try:
            cls = getattr(import_module(mod), name)
        except (ImportError, AttributeError, ValueError) as e:
            raise ValueError(f"task {task!r} is not an importable 'module:Class': {e}") from None
    else:
        cls = task
    if not (isinstance(cls, type) and issubclass(cls, Task)):
        raise ValueError(f"task must be a wmr_gym.tasks.Task subclass, got {task!r}")
    return cls


#: options every task takes: ``reward_weights``, a dict term -> weight over the id's own
#: (``info["reward_terms"]`` names the terms), for reward ablations
TASK_OPTIONS = frozenset({"reward_weights"})


def make_task(task_cls: type[Task], n: int, own: dict[str, Any]) -> Task:
    """``task_cls(n, **own)``, then option ``reward_weights`` (if given) over its weights."""
    own = dict(own)
    weights = own.pop("reward_weights", None)
    task = task_cls(n, **own)
    if weights is not None:
        if not isinstance(weights, dict):
            raise ValueError(
                f"option reward_weights must be a dict term -> weight, got {weights!r}"
            )
        task.set_reward_weights(weights)  # (its errors name option reward_weights)
    return task


def split_options(options: dict[str, Any]) -> tuple[dict[str, Any], dict[str, Any]]:
    """(the options every env has, the task's own options)."""
    common = {k: v for k, v in options.items() if k in COMMON_OPTIONS}
    return common, {k: v for k, v in options.items() if k not in COMMON_OPTIONS}


def row_info(arrays: dict[str, Any], i: int) -> dict[str, Any]:
    """Robot ``i``'s entries of :meth:`Sim.info_arrays` as one env's ``info``: arrays for
    vector-valued entries, plain floats and bools for scalars."""
    out: dict[str, Any] = {}
    for key, val in arrays.items():
        v = val[i]
        if isinstance(v, np.ndarray):
            out[key] = v.copy()
        elif isinstance(v, np.bool_):
            out[key] = bool(v)
        else:
            out[key] = float(v)
    return out


def observation_row(obs: Any, i: int) -> Any:
    """Robot ``i``'s observation from a task's ``observe`` (an (N, D) array, or a dict of them)."""
    if isinstance(obs, dict):
        return {k: v[i] for k, v in obs.items()}
    return obs[i]


def _plain(x: Any) -> Any:
    return x


def _first(x: Any) -> Any:
    return x[0]


class WMREnv(RendererOwner, gym.Env):
    """One robot on a task. ``task`` (a :class:`~wmr_gym.tasks.base.Task` subclass or its
    ``"module:Class"`` path) defaults to the subclass's ``task_class``; the other keyword
    arguments are the options above and the task's own."""

    metadata: dict[str, Any] = {
        "render_modes": RENDER_MODES,  # human only with pygame
        "render_fps": int(round(1.0 / DEFAULT_CONTROL_DT)),
        "physics_dt": DEFAULT_PHYSICS_DT,
        "control_dt": DEFAULT_CONTROL_DT,
    }
    task_class: ClassVar[type[Task] | None] = None

    def __init__(
        self, render_mode: str | None = None, *, task: type[Task] | str | None = None, **options
    ) -> None:
        super().__init__()
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(
                f"render_mode must be one of {self.metadata['render_modes']} or None, "
                f"got {render_mode!r}"
            )
        self.render_mode = render_mode
        if task is None and self.task_class is None:
            raise ValueError("WMREnv needs a task (a Task subclass or 'module:Class')")
        task_cls = resolve_task(task if task is not None else self.task_class)  # type: ignore[arg-type]
        common, own = split_options(options)
        self.config = EnvConfig.from_options(**common)
        self.task = make_task(task_cls, 1, own)
        self.sim = Sim(self.task, self.config, scalar=task_cls.scalar_ok)
        cfg = self.config
        self.metadata = {
            **type(self).metadata,
            "render_fps": int(round(1.0 / cfg.control_dt)),
            "physics_dt": cfg.physics_dt,
            "control_dt": cfg.control_dt,
        }
        self.observation_space = self.task.observation_space()
        self.action_space = spaces.Box(-1.0, 1.0, shape=(2,), dtype=np.float32)
        self._started = False

    # --- read-only views, for controllers and tools ---------------------------------------------
    physics_dt = property(lambda self: self.config.physics_dt)
    control_dt = property(lambda self: self.config.control_dt)
    n_substeps = property(lambda self: self.config.n_substeps)
    torque_limit_nm = property(lambda self: self.config.torque_limit_nm)
    base_params = property(lambda self: self.config.base_params, doc="the robot before draws")
    params = property(lambda self: self.sim.params[0], doc="this episode's robot parameters")
    world = property(lambda self: self.sim.worlds[0], doc="this episode's walls")
    sonars = property(lambda self: self.sim.sonars, doc="the sonars (specs, ranges)")
    observation_layout = property(lambda self: self.task.layout)

    # --- Gymnasium API -------------------------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        sim = self.sim
        ep = sim.reset_robot(0, self.np_random, options)
        sim.read_sonars(self.np_random)
        self._started = True
        info = self._info()
        info.update(sim.reset_info(0, ep))
        if self.render_mode == "human":
            self.render()
        return observation_row(self.task.observe(sim), 0), info

    def step(self, action):
        if not self._started:
            raise gym.error.ResetNeeded("call reset() before step()")
        a = real_array(action, (2,), "action", "(2,) (left, right)")
        if not np.all(np.isfinite(a)):
            raise ValueError(f"action must be finite, got {np.asarray(action).tolist()!r}")
        sim = self.sim
        clipped = bool(abs(a[0]) > 1.0 or abs(a[1]) > 1.0)
        res = sim.step(np.clip(a, -1.0, 1.0)[None], self.np_random)
        info = self._info()
        one = _plain if sim.scalar else _first
        info["reward_terms"] = {k: float(one(v)) for k, v in res.terms.items()}
        info["is_success"] = bool(one(res.success))
        info["action_clipped"] = clipped
        obs = observation_row(self.task.observe(sim), 0)
        if self.render_mode == "human":
            self.render()
        return obs, float(one(res.reward)), bool(one(res.terminated)), False, info

    def _info(self) -> dict[str, Any]:
        info = self.sim.info_row(0)
        info.setdefault("reward_terms", {})
        info["is_success"] = False
        return info

    # --- rendering -----------------------------------------------------------------------------
    def render(self):
        if self.render_mode is None:
            gym.logger.warn("render() called without a render_mode; pass render_mode to gym.make")
            return None
        if not self._started:
            raise gym.error.ResetNeeded("call reset() before render()")
        return self._frame(0)

    def close(self):
        self._close_renderer()


class GoalMethods:
    """Gymnasium-Robotics' ``compute_reward`` / ``compute_terminated`` / ``compute_truncated``
    (what SB3's ``HerReplayBuffer`` calls), from the env's :class:`GoalTask` ``goal_task``."""

    goal_task: GoalTask

    def _check_goal_task(self, task: Task) -> None:
        if not isinstance(task, GoalTask):
            raise ValueError(f"{type(self).__name__} needs a GoalTask, got {type(task).__name__}")
        self.goal_task = task

    def compute_reward(self, achieved_goal, desired_goal, info):
        return self.goal_task.compute_reward(achieved_goal, desired_goal, info)

    def compute_terminated(self, achieved_goal, desired_goal, info):
        return self.goal_task.compute_terminated(achieved_goal, desired_goal, info)

    def compute_truncated(self, achieved_goal, desired_goal, info):
        return self.goal_task.compute_truncated(achieved_goal, desired_goal, info)


class WMRGoalEnv(GoalMethods, WMREnv):
    """One robot on a goal-conditioned task (a :class:`~wmr_gym.tasks.base.GoalTask`): ``Dict``
    observations and :class:`GoalMethods`; the task's docstring (``help(env.unwrapped.task)``)
    documents the observation and the rewards."""

    def __init__(
        self, render_mode: str | None = None, *, task: type[Task] | str | None = None, **options
    ) -> None:
        super().__init__(render_mode, task=task, **options)
        self._check_goal_task(self.task)


#: The name of the first version; kept for code that subclassed it.
WMRBaseEnv = WMREnv
