"""The simulation behind both the single env and the vector env: N robots, sensors, one task.

:class:`EnvConfig` checks the options every env shares (once, for ``gym.make`` and
``gym.make_vec`` alike); :class:`Sim` holds N robots in a :class:`~wmr_gym.plant.BatchPlant`,
their encoders and sonars, the latency queues and bookkeeping, and runs a
:class:`~wmr_gym.tasks.base.Task` on them. Episodes are drawn from a generator per robot (the
sub-env's own ``np_random``); per-step sensor noise from one generator passed to :meth:`Sim.step`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from ..params import THESIS_PARAMS, RobotParams
from ..plant import BatchPlant, action_order, wheels_from_action
from ..sensors import EncoderBatch, SonarBatch
from ..tasks.base import Episode, StepResult, Task, finite_option
from ..world import WallBatch, World

__all__ = ["EnvConfig", "Sim", "DEFAULT_RANDOMIZATION", "COMMON_OPTIONS"]

DEFAULT_RANDOMIZATION = {"mass": 0.1, "inertia": 0.1, "friction": 0.2, "wheel_radius": 0.005}
#: Default rates (s): one source of truth for the envs' defaults and their metadata.
DEFAULT_PHYSICS_DT = 0.01
DEFAULT_CONTROL_DT = 0.05

COMMON_OPTIONS = frozenset(
    {
        "load_mass_kg",
        "torque_limit_nm",
        "wheel_radius_mismatch",
        "sensor_noise",
        "encoder_counts_per_rev",
        "command_latency_steps",
        "domain_randomization",
        "physics_dt",
        "control_dt",
        "params",
    }
)


def _integer_option(name: str, value: Any, low: int, high: int) -> int:
    v = finite_option(name, value, low, high)
    if v != int(v):
        raise ValueError(f"option {name} must be an integer, got {value!r}")
    return int(v)


@dataclass(frozen=True)
class EnvConfig:
    """The options of every WMR env, checked (see :mod:`wmr_gym.envs.base` for the table)."""

    base_params: RobotParams
    torque_limit_nm: float
    wheel_radius_mismatch: float = 0.0
    sensor_noise: float = 1.0
    encoder_counts_per_rev: int = 2048
    command_latency_steps: int = 0
    randomization: dict[str, float] = field(default_factory=dict)
    physics_dt: float = DEFAULT_PHYSICS_DT
    control_dt: float = DEFAULT_CONTROL_DT
    n_substeps: int = 5

    @classmethod
    def from_options(
        cls,
        *,
        load_mass_kg: float = 0.0,
        torque_limit_nm: float = THESIS_PARAMS.motor_torque_max_nm,
        wheel_radius_mismatch: float = 0.0,
        sensor_noise: float = 1.0,
        encoder_counts_per_rev: int = 2048,
        command_latency_steps: int = 0,
        domain_randomization: bool | dict[str, float] | None = None,
        physics_dt: float = DEFAULT_PHYSICS_DT,
        control_dt: float = DEFAULT_CONTROL_DT,
        params: RobotParams | None = None,
    ) -> EnvConfig:
        if params is not None and not isinstance(params, RobotParams):
            raise ValueError(f"option params must be a RobotParams, got {params!r}")
        base = THESIS_PARAMS if params is None else params
        load = finite_option("load_mass_kg", load_mass_kg, 0.0, 1000.0)
        lim = finite_option("torque_limit_nm", torque_limit_nm, 0.0, base.motor_torque_max_nm)
        if lim <= 0:
            raise ValueError(f"option torque_limit_nm must be > 0, got {torque_limit_nm!r}")
        pdt = finite_option("physics_dt", physics_dt, 1e-5, 1.0)
        cdt = finite_option("control_dt", control_dt, 1e-5, 10.0)
        n = round(cdt / pdt)
        if n < 1 or abs(n * pdt - cdt) > 1e-9 * max(1.0, cdt):
            raise ValueError(
                f"control_dt ({control_dt!r} s) must be a whole multiple of physics_dt "
                f"({physics_dt!r} s)"
            )
        return cls(
            base_params=base.replace(
                load_mass_kg=load, motor_torque_max_nm=lim, motor_torque_min_nm=-lim
            ),
            torque_limit_nm=lim,
            wheel_radius_mismatch=finite_option(
                "wheel_radius_mismatch", wheel_radius_mismatch, -0.2, 0.2
            ),
            sensor_noise=finite_option("sensor_noise", sensor_noise, 0.0, 10.0),
            encoder_counts_per_rev=_integer_option(
                "encoder_counts_per_rev", encoder_counts_per_rev, 1, 10**7
            ),
            command_latency_steps=_integer_option(
                "command_latency_steps", command_latency_steps, 0, 100
            ),
            randomization=cls._check_randomization(domain_randomization),
            physics_dt=pdt,
            control_dt=cdt,
            n_substeps=int(n),
        )

    @staticmethod
    def _check_randomization(dr: Any) -> dict[str, float]:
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
            out[key] = finite_option(f"domain_randomization[{key!r}]", val, 0.0, 0.9)
        return out

    def draw_params(
        self, rng: np.random.Generator, load_override: float | None
    ) -> tuple[RobotParams, dict[str, float]]:
        """One episode's robot: the load, and the domain randomisation drawn from ``rng``."""
        p = self.base_params
        if load_override is not None:
            p = p.replace(load_mass_kg=float(load_override))
        rnd = self.randomization
        drawn: dict[str, float] = {}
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


class Sim:
    """N robots, their sensors and one task (see the module docstring).

    Arrays of length N: ``steps``, ``collided``, ``energy_j``, ``last_action`` (N, 2, the
    action's left/right order), and the components ``plant``, ``walls``, ``encoders``,
    ``sonars`` (``None`` for a task without sonars). ``worlds``, ``params`` and ``drawn`` are
    lists of each robot's current episode's world, parameters and randomisation draw.
    """

    def __init__(self, task: Task, config: EnvConfig, record_trails: bool = True) -> None:
        self.task = task
        self.config = config
        n = self.n = task.n
        base = config.base_params
        self.plant = BatchPlant(n, base, config.physics_dt)
        self.walls = WallBatch(n)
        specs = task.sonar_specs(base)
        k = config.sensor_noise
        if k != 1.0:
            specs = tuple(
                replace(
                    s,
                    noise_std_m=s.noise_std_m * k,
                    dropout_prob=min(1.0, s.dropout_prob * k),
                    random_reading_prob=min(1.0, s.random_reading_prob * k),
                )
                for s in specs
            )
        self.sonars = SonarBatch(specs, n) if specs else None
        self.encoders = EncoderBatch(base, n, config.encoder_counts_per_rev)
        lat = config.command_latency_steps
        self._queue = np.zeros((n, lat, 2))
        self.last_action = np.zeros((n, 2))
        self.steps = np.zeros(n, dtype=np.int64)
        self.collided = np.zeros(n, dtype=bool)
        self.energy_j = np.zeros(n)
        self.worlds: list[World | None] = [None] * n
        self.params: list[RobotParams] = [base] * n
        self.drawn: list[dict[str, float]] = [{} for _ in range(n)]
        self.record_trails = record_trails
        self.trail_true: list[list[tuple[float, float]]] = [[] for _ in range(n)]
        self.trail_est: list[list[tuple[float, float]]] = [[] for _ in range(n)]
        self._all = np.ones(n, dtype=bool)

    # ------------------------------------------------------------------------------------------
    def reset_robot(
        self, i: int, rng: np.random.Generator, options: dict[str, Any] | None
    ) -> Episode:
        """Start robot ``i``'s next episode, drawn from ``rng``. Call :meth:`read_sonars` after
        the robots of this reset are placed."""
        opts = self.task.check_reset_options(options)
        ep = self.task.draw_episode(i, rng, opts)
        params, drawn = self.config.draw_params(rng, ep.load_kg)
        self.plant.place(
            i, params, ep.world, ep.start, 0.0, drawn["radius_right_m"], drawn["radius_left_m"]
        )
        self.walls.set(i, ep.world)
        self.worlds[i], self.params[i], self.drawn[i] = ep.world, params, drawn
        self.encoders.reset(i, ep.start)
        if self.sonars is not None:
            self.sonars.reset(i)
        self._queue[i] = 0.0
        self.last_action[i] = 0.0
        self.steps[i] = 0
        self.collided[i] = False
        self.energy_j[i] = 0.0
        if self.record_trails:
            self.trail_true[i] = [(float(ep.start[0]), float(ep.start[1]))]
            self.trail_est[i] = [(float(ep.start[0]), float(ep.start[1]))]
        self.task.begin(i, ep, self)
        return ep

    def read_sonars(self, rng: np.random.Generator, rows: np.ndarray | None = None) -> None:
        if self.sonars is not None:
            self.sonars.update(self.plant.time_s, self.plant.pose, self.walls, rng, rows)

    def check_actions(self, actions: Any) -> tuple[np.ndarray, np.ndarray]:
        """Actions (N, 2) as float64 clipped to [-1, 1], and which were clipped (N,). Non-finite
        actions raise ``ValueError``."""
        a = np.asarray(actions, dtype=np.float64)
        if a.shape != (self.n, 2):
            raise ValueError(
                f"actions must have shape ({self.n}, 2) (left, right per robot), got {a.shape}"
            )
        if not np.all(np.isfinite(a)):
            bad = int(np.argwhere(~np.all(np.isfinite(a), axis=1))[0, 0])
            raise ValueError(f"action of robot {bad} must be finite, got {a[bad].tolist()!r}")
        clipped = np.any(np.abs(a) > 1.0, axis=1)
        return np.clip(a, -1.0, 1.0), clipped

    def step(self, a: np.ndarray, noise_rng: np.random.Generator) -> StepResult:
        """One control step of every robot with checked actions ``a`` (N, 2, left/right)."""
        cfg = self.config
        if cfg.command_latency_steps:
            applied = self._queue[:, 0].copy()
            self._queue = np.concatenate([self._queue[:, 1:], a[:, None]], axis=1)
        else:
            applied = a
        right, left = wheels_from_action(applied)
        lim = cfg.torque_limit_nm
        plant = self.plant
        plant.step(right * lim, left * lim, cfg.n_substeps)
        self.steps += 1
        self.collided |= plant.in_contact
        wheel_power = np.abs(plant.applied_torque_nm * plant.wheel_rates()).sum(axis=1)
        self.energy_j += wheel_power * plant.params.gear_ratio * cfg.control_dt
        est = self.encoders.update(plant.wheel_angle_rad, cfg.control_dt)
        self.read_sonars(noise_rng)
        if self.record_trails:
            for i in range(self.n):
                self.trail_true[i].append((float(plant.pose[i, 0]), float(plant.pose[i, 1])))
                self.trail_est[i].append((float(est[i, 0]), float(est[i, 1])))
        self.last_action = a.copy()
        return self.task.evaluate(self)

    # ------------------------------------------------------------------------------------------
    def cost(self) -> np.ndarray:
        """Safety signal in [0, 1] per robot: 1 on contact, rising linearly inside 0.3 m of a
        wall."""
        gap = self.walls.clearance(self.plant.outline_points(), 0.3)
        return np.where(self.plant.in_contact, 1.0, np.maximum(0.0, 1.0 - gap / 0.3))

    def info_arrays(self) -> dict[str, np.ndarray]:
        """The per-step ``info`` entries shared by every task, as arrays over the robots."""
        plant = self.plant
        tau = plant.applied_torque_nm
        lim = self.config.torque_limit_nm * (1 - 1e-9)
        sat = plant.saturated | (np.abs(tau) >= lim)
        return {
            "pose": plant.pose.copy(),
            "pose_estimate": self.encoders.pose.copy(),
            "velocity": np.column_stack([plant.v_m_per_s, plant.w_rad_per_s]),
            "motor_torque": action_order(tau),  # left, right (N m)
            "saturated": action_order(sat),
            "cost": self.cost(),
            "collision": plant.in_contact.copy(),
            "skidding": plant.skidding.copy(),
            "traction_exceeds_friction": plant.traction_exceeds_friction.copy(),
            "time_s": plant.time_s.copy(),
            "energy_j": self.energy_j.copy(),
            **self.task.info(self),
        }

    def reset_info(self, i: int, ep: Episode) -> dict[str, Any]:
        """The reset-only ``info`` entries of robot ``i``."""
        return {
            "randomization": dict(self.drawn[i]),
            "params": {
                "load_mass_kg": self.params[i].load_mass_kg,
                "torque_limit_nm": self.config.torque_limit_nm,
            },
            **ep.info,
        }

    def scene(self, i: int):
        """What the renderer draws of robot ``i`` (see :mod:`wmr_gym.rendering`)."""
        from ..rendering import Scene

        sonars: tuple[Any, ...] = ()
        if self.sonars is not None:
            sonars = tuple(
                (
                    spec,
                    float(self.sonars.ranges_m[i, k]),
                    None
                    if math.isnan(self.sonars.echo[i, k, 0])
                    else tuple(map(float, self.sonars.echo[i, k])),
                )
                for k, spec in enumerate(self.sonars.specs)
            )
        x, y, th = self.plant.pose[i]
        return Scene(
            world=self.worlds[i],
            params=self.params[i],
            pose=(float(x), float(y), float(th)),
            trail_true=self.trail_true[i],
            trail_est=self.trail_est[i],
            sonars=sonars,
            overlay=self.task.overlay(i, self),
        )
