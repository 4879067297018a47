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

from .. import _kernels
from ..params import THESIS_PARAMS, RobotParams
from ..plant import (
    TRACTION_MODES,
    BatchPlant,
    action_order,
    check_physics_dt,
    reachable_rates,
    top_speed_m_per_s,
    wheels_from_action,
)
from ..sensors import EncoderBatch, SonarBatch
from ..tasks.base import (
    Episode,
    ScalarMath,
    StepResult,
    Task,
    finite_option,
    integer_option,
    pose_clear_of_walls,
)
from ..world import WallBatch, World

__all__ = ["EnvConfig", "Sim", "DEFAULT_RANDOMIZATION", "COMMON_OPTIONS"]

DEFAULT_RANDOMIZATION = {"mass": 0.1, "inertia": 0.1, "friction": 0.2, "wheel_radius": 0.005}
#: Default rates (s): one source of truth for the envs' defaults and their metadata.
DEFAULT_PHYSICS_DT = 0.01
DEFAULT_CONTROL_DT = 0.05

#: The walls' thickness in the tasks' worlds (m), for the physics-step check at ``gym.make``
#: (:meth:`~wmr_gym.plant.BatchPlant.place` checks each episode's own world again).
TASK_WALL_THICKNESS_M: float = World(walls=()).wall_thickness_m

#: Up to this many robots, geometry queries go through pymunk; beyond, through NumPy (whose
#: queries see each robot's own walls only; pymunk's would see every world in the Space).
PYMUNK_QUERIES_UP_TO = 1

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
        "traction",
        "motor_no_load_speed_rad_per_s",
    }
)


def real_array(value: Any, shape: tuple[int, ...], name: str, what: str) -> np.ndarray:
    """The one rule for actions: an array of real numbers (ints or floats; not bools, complex
    numbers, strings or masked arrays) of exactly ``shape``, as float64."""
    if isinstance(value, np.ma.MaskedArray):
        raise ValueError(f"{name} must be a plain array of real numbers, got a masked array")
    a = np.asarray(value)
    if a.shape != shape:
        raise ValueError(f"{name} must have shape {what}, got shape {a.shape}")
    if a.dtype.kind not in "iuf":
        raise ValueError(f"{name} must hold real numbers, got dtype {a.dtype}")
    return a.astype(np.float64)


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
    traction: str = "no_slip"
    #: the fastest wheel rim speed (m/s) any episode's robot reaches at full torque
    top_speed_m_per_s: float = math.inf
    #: the smallest and largest true wheel radius (m) an episode can draw
    wheel_radius_range_m: tuple[float, float] = (0.0, math.inf)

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
        traction: str = "no_slip",
        motor_no_load_speed_rad_per_s: float | None = None,
    ) -> EnvConfig:
        if params is not None and not isinstance(params, RobotParams):
            raise ValueError(f"option params must be a RobotParams, got {params!r}")
        base = THESIS_PARAMS if params is None else params
        load = finite_option("load_mass_kg", load_mass_kg, 0.0, 1000.0)
        lim = finite_option("torque_limit_nm", torque_limit_nm, 0.0, base.motor_torque_max_nm)
        if lim <= 0:
            raise ValueError(f"option torque_limit_nm must be > 0, got {torque_limit_nm!r}")
        if not (isinstance(traction, str) and traction in TRACTION_MODES):
            raise ValueError(f"option traction must be one of {TRACTION_MODES}, got {traction!r}")
        if motor_no_load_speed_rad_per_s is not None:
            w0 = finite_option(
                "motor_no_load_speed_rad_per_s", motor_no_load_speed_rad_per_s, 0, 1e6
            )
            if w0 <= 0:
                raise ValueError(
                    "option motor_no_load_speed_rad_per_s must be > 0 (None: off), got "
                    f"{motor_no_load_speed_rad_per_s!r}"
                )
            base = base.replace(motor_no_load_speed_rad_per_s=w0)
        pdt = finite_option("physics_dt", physics_dt, 1e-5, 1.0)
        cdt = finite_option("control_dt", control_dt, 1e-5, 10.0)
        n = round(cdt / pdt)
        if n < 1 or abs(n * pdt - cdt) > 1e-9 * max(1.0, cdt):
            raise ValueError(
                f"control_dt ({control_dt!r} s) must be a whole multiple of physics_dt "
                f"({physics_dt!r} s)"
            )
        mismatch = finite_option("wheel_radius_mismatch", wheel_radius_mismatch, -0.2, 0.2)
        randomization = cls._check_randomization(domain_randomization)
        robot = base.replace(load_mass_kg=load, motor_torque_max_nm=lim, motor_torque_min_nm=-lim)
        # the fastest robot an episode can draw: smallest wheel, least viscous friction
        k_r = randomization.get("wheel_radius", 0.0)
        r_min = robot.wheel_radius_m * (1 - 0.5 * abs(mismatch)) * (1 - k_r)
        r_max = robot.wheel_radius_m * (1 + 0.5 * abs(mismatch)) * (1 + k_r)
        slowest = robot.replace(
            viscous_friction_kg_per_s=robot.viscous_friction_kg_per_s
            * (1 - randomization.get("friction", 0.0))
        )
        # the centre's top speed: the mean of the two wheels' top rim speeds (the smaller
        # wheel alone turns faster, but carries only half the body)
        r_lo, r_hi = (robot.wheel_radius_m * (1 + sign * 0.5 * abs(mismatch)) for sign in (-1, 1))
        centre = 0.5 * sum(top_speed_m_per_s(slowest, r * (1 - k_r)) for r in (r_lo, r_hi))
        check_physics_dt(pdt, centre, robot, TASK_WALL_THICKNESS_M, "physics_dt")
        top = top_speed_m_per_s(slowest, r_min)
        return cls(
            base_params=robot,
            torque_limit_nm=lim,
            wheel_radius_mismatch=mismatch,
            sensor_noise=finite_option("sensor_noise", sensor_noise, 0.0, 10.0),
            encoder_counts_per_rev=integer_option(
                "encoder_counts_per_rev", encoder_counts_per_rev, 1, 10**7
            ),
            command_latency_steps=integer_option(
                "command_latency_steps", command_latency_steps, 0, 100
            ),
            randomization=randomization,
            physics_dt=pdt,
            control_dt=cdt,
            n_substeps=int(n),
            traction=traction,
            top_speed_m_per_s=top,
            wheel_radius_range_m=(r_min, r_max),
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

    def reachable_rates(self, loads: tuple[float, ...] = ()) -> tuple[float, float]:
        """Bounds (|v| m/s, |w| rad/s) on the speed and yaw rate of any robot an episode can
        draw (:func:`~wmr_gym.plant.reachable_rates` at the extremes of the mass and inertia
        randomisation, with the env's load or any of ``loads``)."""
        rnd, p = self.randomization, self.base_params
        km, ki = rnd.get("mass", 0.0), rnd.get("inertia", 0.0)
        v_max = w_max = 0.0
        for load in (p.load_mass_kg, *loads):
            for m in (1 - km, 1 + km):
                for i in (1 - ki, 1 + ki):
                    q = p.replace(
                        load_mass_kg=load, body_mass_kg=p.body_mass_kg * m, yaw_inertia_scale=i
                    )
                    v, w = reachable_rates(q, self.top_speed_m_per_s)
                    v_max, w_max = max(v_max, v), max(w_max, w)
        return v_max, w_max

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


#: The observation fields that carry the encoders' speed and yaw rate, whose declared bounds
#: must hold for every robot the options allow (:func:`check_rate_bounds`).
RATE_FIELDS = ("speed", "yaw_rate")


def check_rate_bounds(task: Task, config: EnvConfig) -> None:
    """``ValueError`` unless the task's ``speed`` and ``yaw_rate`` observation bounds (if it has
    them) hold for every state the configured robot can reach (:meth:`EnvConfig.reachable_rates`,
    with the loads of the task's named cases), so that no reading is clipped."""
    layout = task.layout
    present = [name for name in RATE_FIELDS if name in layout.names]
    if not present:
        return
    loads = tuple(float(c["load_kg"]) for c in task.cases.values() if c.get("load_kg") is not None)
    v_b, w_b = config.reachable_rates(loads)
    p = config.base_params
    la = p.half_track_m
    # the encoders read a control step's mean wheel rates with the nominal radius R: a true
    # radius R_i scales wheel i's reading by k_i = R / R_i, and one tick of quantisation adds
    # at most R 2 pi / counts / control_dt per wheel
    r_min, r_max = config.wheel_radius_range_m
    k_hi, k_lo = p.wheel_radius_m / r_min, p.wheel_radius_m / r_max
    half_spread = 0.5 * (k_hi - k_lo)
    tick = 2 * math.pi / config.encoder_counts_per_rev * p.wheel_radius_m / config.control_dt
    reach = {
        "speed": k_hi * v_b + half_spread * la * w_b + tick,
        "yaw_rate": k_hi * w_b + half_spread * v_b / la + tick / la,
    }
    for name in present:
        k = layout[name]
        bound = min(-float(layout.low[k]), float(layout.high[k]))
        if reach[name] > bound:
            raise ValueError(
                f"options params / torque_limit_nm / domain_randomization / "
                f"encoder_counts_per_rev: the robot they allow can reach a {name} reading of "
                f"{reach[name]:.3g} (energy bound at full torque, see "
                f"wmr_gym.plant.reachable_rates), beyond the observation's bound of {bound:g}; "
                "a faster robot would have its readings clipped"
            )


class RendererOwner:
    """What the single and the vector env share: for rendering, a pygame renderer made on
    demand, closed on close, and left out of pickles (rebuilt after); and
    :meth:`set_reward_weights`."""

    _renderer: Any = None
    render_mode: str | None
    metadata: dict[str, Any]
    sim: Sim

    def _frame(self, i: int):
        if self._renderer is None:
            from ..rendering import Renderer

            assert self.render_mode is not None  # the envs check before calling
            self._renderer = Renderer(self.render_mode, self.metadata["render_fps"])
        return self._renderer.draw(self.sim.scene(i))

    def _close_renderer(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None

    def __getstate__(self):
        state = self.__dict__.copy()
        state["_renderer"] = None
        return state

    def set_reward_weights(
        self, weights: dict[str, float] | None = None, /, **more: float
    ) -> dict[str, float]:
        """Set the named reward terms' weights for every robot of this env, and return all the
        weights (with no arguments, only return them): :meth:`wmr_gym.tasks.base.Task.set_reward_weights`.
        ``info["reward_terms"]`` names the terms. For curricula; the registered ids' weights
        are their constructor's."""
        return self.sim.task.set_reward_weights(weights, **more)


class Sim:
    """N robots, their sensors and one task (see the module docstring).

    Arrays of length N: ``steps``, ``collided``, ``energy_j``, ``last_action`` (N, 2, the
    action's left/right order), and the components ``plant``, ``walls``, ``encoders``,
    ``sonars`` (``None`` for a task without sonars). ``worlds``, ``params`` and ``drawn`` are
    lists of each robot's current episode's world, parameters and randomisation draw.
    """

    def __init__(
        self, task: Task, config: EnvConfig, record_trails: bool = True, scalar: bool = False
    ) -> None:
        self.task = task
        self.config = config
        n = self.n = task.n
        check_rate_bounds(task, config)
        if scalar and n != 1:
            raise ValueError(f"Sim: scalar mode is for one robot, got {n}")
        #: one robot on plain numbers (the single env) or N on arrays: see tasks.base.ScalarMath
        self.scalar = scalar
        self.r: Any = 0 if scalar else slice(None)
        base = config.base_params
        self.plant = BatchPlant(n, base, config.physics_dt, traction=config.traction)
        self.walls = WallBatch(n)
        # ray casts and clearances: compiled loops over the wall arrays when numba is installed
        # (wmr_gym._kernels); else pymunk's queries for a few robots (C, one call per ray) and
        # NumPy over all robots at once for many; all are tested equal
        self.geometry: BatchPlant | WallBatch = (
            self.plant if n <= PYMUNK_QUERIES_UP_TO and not _kernels.NUMBA else self.walls
        )
        task.bind_robot(base)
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

    @property
    def xp(self) -> Any:
        """NumPy for N robots, :class:`~wmr_gym.tasks.base.ScalarMath` in scalar mode."""
        return ScalarMath if self.scalar else np

    # ------------------------------------------------------------------------------------------
    def reset_robot(
        self, i: int, rng: np.random.Generator, options: dict[str, Any] | None
    ) -> Episode:
        """Start robot ``i``'s next episode, drawn from ``rng``. Call :meth:`read_sonars` after
        the robots of this reset are placed."""
        opts = self.task.check_reset_options(options)
        ep = self.task.draw_episode(i, rng, opts)
        # a pose asked for must leave the body in the world's free space
        base = self.config.base_params
        if "start_pose" in opts:
            pose_clear_of_walls("start_pose", ep.start, ep.world, base)
        if "goal_pose" in opts and "goal" in ep.data:
            pose_clear_of_walls("goal_pose", tuple(ep.data["goal"]), ep.world, base)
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
            self.sonars.update(self.plant.time_s, self.plant.pose, self.geometry, rng, rows)

    def check_actions(self, actions: Any) -> tuple[np.ndarray, np.ndarray]:
        """Actions (N, 2) as float64 clipped to [-1, 1], and which were clipped (N,). Non-finite
        actions raise ``ValueError``."""
        a = real_array(actions, (self.n, 2), "actions", f"({self.n}, 2) (left, right per robot)")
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
        if self.scalar:
            (t1, t2), (w1, w2) = (
                plant.applied_torque_nm[0].tolist(),
                plant.wheel_rates()[0].tolist(),
            )
            power = abs(t1 * w1) + abs(t2 * w2)
            self.energy_j[0] += power * self.params[0].gear_ratio * cfg.control_dt
        else:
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
        gap = self.plant.clearance_bounded(self.geometry, 0.3)
        if self.scalar:
            g = float(gap[0])
            return np.array([1.0 if self.plant.in_contact[0] else max(0.0, 1.0 - g / 0.3)])
        return np.where(self.plant.in_contact, 1.0, np.maximum(0.0, 1.0 - gap / 0.3))

    def info_arrays(self, copy: bool = True) -> dict[str, np.ndarray]:
        """The per-step ``info`` entries shared by every task, as arrays over the robots
        (``copy=False``: views of the live state, for a caller that copies what it keeps)."""
        plant = self.plant
        tau = plant.applied_torque_nm
        lim = self.config.torque_limit_nm * (1 - 1e-9)
        sat = plant.saturated | (np.abs(tau) >= lim)
        cp = (lambda a: a.copy()) if copy else (lambda a: a)  # noqa: E731
        return {
            "pose": cp(plant.pose),
            "pose_estimate": cp(self.encoders.pose),
            "velocity": np.column_stack([plant.v_m_per_s, plant.w_rad_per_s]),
            "motor_torque": action_order(tau),  # left, right (N m)
            "saturated": action_order(sat),
            "cost": self.cost(),
            "collision": cp(plant.in_contact),
            "skidding": cp(plant.skidding),
            "traction_exceeds_friction": cp(plant.traction_exceeds_friction),
            "castor_lifted": cp(plant.castor_lifted),
            "wheel_speed_rad_per_s": action_order(plant.wheel_rates()),  # left, right
            "time_s": cp(plant.time_s),
            "energy_j": cp(self.energy_j),
            **{
                k: (np.asarray(v)[None] if self.scalar else v)
                for k, v in self.task.info(self).items()
            },
        }

    def info_row(self, i: int) -> dict[str, Any]:
        """Robot ``i``'s entries of :meth:`info_arrays`, as one env's ``info`` (arrays for
        vectors, plain floats and bools for scalars), computed for that robot alone."""
        plant = self.plant
        t1, t2 = plant.applied_torque_nm[i].tolist()
        s1, s2 = plant.saturated[i].tolist()
        lim = self.config.torque_limit_nm * (1 - 1e-9)
        info: dict[str, Any] = {
            "pose": plant.pose[i].copy(),
            "pose_estimate": self.encoders.pose[i].copy(),
            "velocity": np.array([plant.v_m_per_s[i], plant.w_rad_per_s[i]]),
            "motor_torque": np.array([t2, t1]),  # left, right (N m), as the action
            "saturated": np.array([s2 or abs(t2) >= lim, s1 or abs(t1) >= lim]),
            "cost": float(self.cost()[i]),
            "collision": bool(plant.in_contact[i]),
            "skidding": bool(plant.skidding[i]),
            "traction_exceeds_friction": bool(plant.traction_exceeds_friction[i]),
            "castor_lifted": bool(plant.castor_lifted[i]),
            "wheel_speed_rad_per_s": plant.wheel_rates()[i, ::-1].copy(),  # left, right
            "time_s": float(plant.time_s[i]),
            "energy_j": float(self.energy_j[i]),
        }
        for key, val in self.task.info(self).items():
            v = val if self.scalar else val[i]
            info[key] = v.copy() if isinstance(v, np.ndarray) else float(v)
        return info

    def row(self, values: Any, i: int) -> Any:
        """Robot ``i``'s entry of a per-step quantity (a plain number in scalar mode)."""
        return values if self.scalar else values[i]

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
        left, right = action_order(self.plant.applied_torque_nm[i])
        return Scene(
            world=self.worlds[i],
            params=self.params[i],
            pose=(float(x), float(y), float(th)),
            trail_true=self.trail_true[i],
            trail_est=self.trail_est[i],
            sonars=sonars,
            overlay=self.task.overlay(i, self),
            time_s=float(self.plant.time_s[i]),
            torque_nm=(float(left), float(right)),
            torque_limit_nm=self.config.torque_limit_nm,
        )
