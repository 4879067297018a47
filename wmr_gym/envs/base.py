"""The Gymnasium face shared by both tasks: plant + sensors + task, spaces, seeding, rates, render.

Rates. The plant integrates every ``physics_dt`` seconds (default 0.01 s); the agent acts every
``control_dt`` seconds (default 0.05 s, 20 Hz), holding its torques in between (zero-order hold).
``control_dt`` must be a whole multiple of ``physics_dt`` (else ``ValueError``). Both are in
``env.metadata`` (``physics_dt``, ``control_dt``; ``render_fps = 1 / control_dt``).

Actions. ``Box(-1, 1, (2,), float32)``: **left wheel, then right wheel**, scaled to motor torque
``a * torque_limit_nm`` (N m). Actions outside [-1, 1] are clipped (the Gymnasium convention for
Box actions; ``info["action_clipped"]`` says when); NaN or infinite actions raise ``ValueError``.

Options (keyword arguments of ``gym.make``), validated; an unknown one is a ``TypeError`` from
Python itself, a bad value a ``ValueError`` naming it:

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
=========================  =====================================================================

Randomness comes only from ``self.np_random`` (seeded by ``reset(seed=...)``): layouts, starts,
goals, sensor noise and domain randomisation, whose draw is reported in ``info`` at reset.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import replace
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from ..params import THESIS_PARAMS, RobotParams
from ..plant import PymunkPlant
from ..sensors import Encoders, SonarArray, SonarSpec

DEFAULT_RANDOMIZATION = {"mass": 0.1, "inertia": 0.1, "friction": 0.2, "wheel_radius": 0.005}


def _finite(name: str, value: Any, low: float | None = None, high: float | None = None) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"option {name} must be a number, got {value!r}") from None
    if not math.isfinite(v) or (low is not None and v < low) or (high is not None and v > high):
        rng = f" in [{low}, {high}]" if low is not None or high is not None else ""
        raise ValueError(f"option {name} must be finite{rng}, got {value!r}")
    return v


def wrap_angle(a: float) -> float:
    """Wrap to [-pi, pi)."""
    return (a + math.pi) % (2 * math.pi) - math.pi


class WMRBaseEnv(gym.Env):
    """Base class; see :class:`~wmr_gym.envs.wall_follow.WMRWallFollowEnv` and
    :class:`~wmr_gym.envs.point_to_pose.WMRPointToPoseEnv` for the documented tasks."""

    metadata: dict[str, Any] = {
        "render_modes": ["human", "rgb_array"],
        "render_fps": 20,
        "physics_dt": 0.01,
        "control_dt": 0.05,
    }
    #: Names accepted in ``reset(options=...)``; subclasses extend it.
    reset_option_names: frozenset[str] = frozenset({"case", "start_pose"})

    def __init__(
        self,
        render_mode: str | None = None,
        *,
        load_mass_kg: float = 0.0,
        torque_limit_nm: float = 30.0,
        wheel_radius_mismatch: float = 0.0,
        sensor_noise: float = 1.0,
        encoder_counts_per_rev: int = 2048,
        command_latency_steps: int = 0,
        domain_randomization: bool | dict[str, float] | None = None,
        physics_dt: float = 0.01,
        control_dt: float = 0.05,
        params: RobotParams | None = None,
    ) -> None:
        super().__init__()
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(
                f"render_mode must be one of {self.metadata['render_modes']} or None, "
                f"got {render_mode!r}"
            )
        self.render_mode = render_mode
        base = THESIS_PARAMS if params is None else params
        load = _finite("load_mass_kg", load_mass_kg, 0.0, 1000.0)
        tmax = base.motor_torque_max_nm
        lim = _finite("torque_limit_nm", torque_limit_nm, 0.0, tmax)
        if lim <= 0:
            raise ValueError(f"option torque_limit_nm must be > 0, got {torque_limit_nm!r}")
        self.base_params = base.replace(
            load_mass_kg=load, motor_torque_max_nm=lim, motor_torque_min_nm=-lim
        )
        self.torque_limit_nm = lim
        self.wheel_radius_mismatch = _finite(
            "wheel_radius_mismatch", wheel_radius_mismatch, -0.2, 0.2
        )
        self.sensor_noise = _finite("sensor_noise", sensor_noise, 0.0, 10.0)
        cpr = _finite("encoder_counts_per_rev", encoder_counts_per_rev, 1, 1e7)
        if cpr != int(cpr):
            raise ValueError(
                f"option encoder_counts_per_rev must be an integer, got {encoder_counts_per_rev!r}"
            )
        self.encoder_counts_per_rev = int(cpr)
        lat = _finite("command_latency_steps", command_latency_steps, 0, 100)
        if lat != int(lat):
            raise ValueError(
                f"option command_latency_steps must be an integer, got {command_latency_steps!r}"
            )
        self.command_latency_steps = int(lat)
        self.randomization = self._check_randomization(domain_randomization)
        pdt = _finite("physics_dt", physics_dt, 1e-5, 1.0)
        cdt = _finite("control_dt", control_dt, 1e-5, 10.0)
        n = round(cdt / pdt)
        if n < 1 or abs(n * pdt - cdt) > 1e-9 * max(1.0, cdt):
            raise ValueError(
                f"control_dt ({control_dt!r} s) must be a whole multiple of physics_dt "
                f"({physics_dt!r} s)"
            )
        self.physics_dt, self.control_dt, self.n_substeps = pdt, cdt, int(n)
        self.metadata = {
            **type(self).metadata,
            "render_fps": int(round(1.0 / cdt)),
            "physics_dt": pdt,
            "control_dt": cdt,
        }
        self.action_space = spaces.Box(-1.0, 1.0, shape=(2,), dtype=np.float32)
        # built on reset; Any keeps the type checker from demanding a None check on every use
        self.plant: Any = None
        self.sonars: Any = None
        self._renderer: Any = None
        self.trail_true: list[tuple[float, float]] = []
        self.trail_est: list[tuple[float, float]] = []

    # --- options --------------------------------------------------------------------------------
    @staticmethod
    def _check_randomization(dr: bool | dict[str, float] | None) -> dict[str, float]:
        if dr is None or dr is False:
            return {}
        if dr is True:
            return dict(DEFAULT_RANDOMIZATION)
        if not isinstance(dr, dict):
            raise ValueError(
                f"option domain_randomization must be None, a bool or a dict, got {dr!r}"
            )
        out = {}
        for key, val in dr.items():
            if key not in DEFAULT_RANDOMIZATION:
                raise ValueError(
                    f"option domain_randomization has unknown key {key!r}; "
                    f"known: {sorted(DEFAULT_RANDOMIZATION)}"
                )
            out[key] = _finite(f"domain_randomization[{key!r}]", val, 0.0, 0.9)
        return out

    def _check_reset_options(self, options: dict[str, Any] | None) -> dict[str, Any]:
        if options is None:
            return {}
        if not isinstance(options, dict):
            raise ValueError(f"reset options must be a dict, got {options!r}")
        unknown = set(options) - self.reset_option_names
        if unknown:
            raise ValueError(
                f"unknown reset option(s) {sorted(unknown)}; known: {sorted(self.reset_option_names)}"
            )
        return options

    # --- to be provided by the task subclasses -------------------------------------------------
    def _sonar_specs(self, params: RobotParams) -> tuple[SonarSpec, ...]:
        raise NotImplementedError

    def _task_reset(self, options: dict[str, Any]) -> tuple[Any, Any, float | None, dict[str, Any]]:
        """Choose world, start and goal; returns (world, start_pose, load_kg or None, info)."""
        raise NotImplementedError

    def _observation(self) -> np.ndarray:
        raise NotImplementedError

    def _task_step(self) -> tuple[float, dict[str, float], bool, bool]:
        """(reward, reward_terms, terminated, is_success) after a control step."""
        raise NotImplementedError

    # --- Gymnasium API -------------------------------------------------------------------------
    def _draw_params(self, load_override: float | None) -> tuple[RobotParams, dict[str, float]]:
        p = self.base_params
        if load_override is not None:
            p = p.replace(load_mass_kg=float(load_override))
        rnd = self.randomization
        drawn: dict[str, float] = {}
        rng = self.np_random
        if "mass" in rnd:
            drawn["body_mass_scale"] = float(1 + rng.uniform(-rnd["mass"], rnd["mass"]))
            p = p.replace(body_mass_kg=p.body_mass_kg * drawn["body_mass_scale"])
        if "inertia" in rnd:
            drawn["yaw_inertia_scale"] = float(1 + rng.uniform(-rnd["inertia"], rnd["inertia"]))
            p = p.replace(yaw_inertia_scale=drawn["yaw_inertia_scale"])
        if "friction" in rnd:
            f = float(1 + rng.uniform(-rnd["friction"], rnd["friction"]))
            drawn["friction_scale"] = f
            p = p.replace(
                viscous_friction_kg_per_s=p.viscous_friction_kg_per_s * f,
                coulomb_friction_coeff=p.coulomb_friction_coeff * f,
                rolling_friction_coeff=p.rolling_friction_coeff * f,
            )
        r = p.wheel_radius_m
        rr, rl = (
            r * (1 - 0.5 * self.wheel_radius_mismatch),
            r * (1 + 0.5 * self.wheel_radius_mismatch),
        )
        if "wheel_radius" in rnd:
            k = rnd["wheel_radius"]
            rr *= float(1 + rng.uniform(-k, k))
            rl *= float(1 + rng.uniform(-k, k))
        drawn["radius_right_m"], drawn["radius_left_m"] = rr, rl
        return p, drawn

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        opts = self._check_reset_options(options)
        world, start, load, task_info = self._task_reset(opts)
        params, drawn = self._draw_params(load)
        self.params = params
        self.plant = PymunkPlant(
            params,
            world,
            dt=self.physics_dt,
            radius_right_m=drawn["radius_right_m"],
            radius_left_m=drawn["radius_left_m"],
        )
        self.world = world
        self.plant.reset(*start)
        specs = self._sonar_specs(params)
        if self.sensor_noise != 1.0:
            specs = tuple(
                replace(
                    s,
                    noise_std_m=s.noise_std_m * self.sensor_noise,
                    dropout_prob=min(1.0, s.dropout_prob * self.sensor_noise),
                    random_reading_prob=min(1.0, s.random_reading_prob * self.sensor_noise),
                )
                for s in specs
            )
        self.sonars = SonarArray(specs)
        self.encoders = Encoders(params, self.encoder_counts_per_rev)
        self.encoders.reset(start, 0.0, 0.0)
        self.sonars.update(self.plant, self.plant.pose, 0.0, self.np_random)
        self._queue: deque[np.ndarray] = deque(
            [np.zeros(2)] * self.command_latency_steps, maxlen=self.command_latency_steps + 1
        )
        self.last_action = np.zeros(2)
        self.steps = 0
        self.collided = False
        self.energy_j = 0.0
        self.trail_true = [start[:2]]
        self.trail_est = [start[:2]]
        self._after_reset()
        info = self._info({})
        info["randomization"] = drawn
        info["params"] = {
            "load_mass_kg": params.load_mass_kg,
            "torque_limit_nm": self.torque_limit_nm,
        }
        info.update(task_info)
        if self.render_mode == "human":
            self.render()
        return self._observation(), info

    def _after_reset(self) -> None:
        pass

    def step(self, action):
        if self.plant is None:
            raise gym.error.ResetNeeded("call reset() before step()")
        a = np.asarray(action, dtype=np.float64).reshape(-1)
        if a.shape != (2,):
            raise ValueError(f"action must have shape (2,) (left, right), got shape {a.shape}")
        if not np.all(np.isfinite(a)):
            raise ValueError(f"action must be finite, got {np.asarray(action).tolist()!r}")
        clipped = bool(np.any(np.abs(a) > 1.0))
        a = np.clip(a, -1.0, 1.0)
        if self.command_latency_steps:
            self._queue.append(a)
            applied = self._queue.popleft()
        else:
            applied = a
        lim = self.torque_limit_nm
        plant = self.plant
        plant.step(applied[1] * lim, applied[0] * lim, self.n_substeps)
        self.steps += 1
        t = plant.time_s
        self.collided = self.collided or plant.in_contact
        w1, w2 = plant.wheel_rates()
        t1, t2 = plant.applied_torque_nm
        self.energy_j += (abs(t1 * w1) + abs(t2 * w2)) * self.params.gear_ratio * self.control_dt
        est = self.encoders.update(
            plant.wheel_angle_right_rad, plant.wheel_angle_left_rad, self.control_dt
        )
        pose = plant.pose
        self.sonars.update(plant, pose, t, self.np_random)
        self.trail_true.append(pose[:2])
        self.trail_est.append(est[:2])
        self.last_action = a
        reward, terms, terminated, success = self._task_step()
        info = self._info(terms)
        info["is_success"] = success
        info["action_clipped"] = clipped
        obs = self._observation()
        if self.render_mode == "human":
            self.render()
        return obs, float(reward), bool(terminated), False, info

    def _cost(self) -> float:
        """Safety signal in [0, 1]: 1 on contact, rising linearly inside 0.3 m of a wall."""
        plant = self.plant
        if plant.in_contact:
            return 1.0
        gap = plant.clearance(0.3)
        return float(max(0.0, 1.0 - gap / 0.3)) if gap < 0.3 else 0.0

    def _info(self, terms: dict[str, float]) -> dict[str, Any]:
        plant = self.plant
        t1, t2 = plant.applied_torque_nm
        # at (or, before the plant clipped it, beyond) the torque limit
        lim = self.torque_limit_nm * (1 - 1e-9)
        s1 = plant.saturated[0] or abs(t1) >= lim
        s2 = plant.saturated[1] or abs(t2) >= lim
        return {
            "pose": np.array(plant.pose),
            "pose_estimate": np.array(self.encoders.pose),
            "velocity": np.array([plant.v_m_per_s, plant.w_rad_per_s]),
            "motor_torque": np.array([t2, t1]),  # left, right (N m), as the action
            "saturated": np.array([s2, s1]),
            "reward_terms": dict(terms),
            "cost": self._cost(),
            "collision": bool(plant.in_contact),
            "skidding": bool(plant.skidding),
            "traction_exceeds_friction": bool(plant.traction_exceeds_friction),
            "is_success": False,
            "time_s": plant.time_s,
            "energy_j": self.energy_j,
        }

    # --- rendering -----------------------------------------------------------------------------
    def render(self):
        if self.render_mode is None:
            gym.logger.warn("render() called without a render_mode; pass render_mode to gym.make")
            return None
        if self._renderer is None:
            from ..rendering import Renderer

            self._renderer = Renderer(self.render_mode, self.metadata["render_fps"])
        return self._renderer.draw(self)

    def close(self):
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None

    # --- pickling: the pymunk space is rebuilt on reset, the renderer on demand ----------------
    def __getstate__(self):
        state = self.__dict__.copy()
        state["_renderer"] = None
        return state
