"""Run a controller on an env for seeded episodes and measure it (shared by agents and benchmarks).

A controller is anything with ``predict(obs, state=None, episode_start=None, deterministic=True)
-> (action, state)``: an SB3 model, the baselines of :mod:`wmr_gym.controllers`, a user's class.
Nothing here imports stable-baselines3.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np

__all__ = [
    "EpisodeRecord",
    "run_episode",
    "summarize",
    "task_bound_for",
    "plan_time_optimal_s",
    "wilson_interval",
    "corner_zone",
    "BadActionError",
]


class BadActionError(ValueError):
    """A controller returned an action the env cannot take (wrong shape, NaN, ...)."""


@dataclass
class EpisodeRecord:
    """What one episode measured. Times in s, distances in m, angles in deg, energy in J."""

    env: str
    controller: str
    seed: int
    success: bool
    steps: int
    time_s: float
    time_to_goal_s: float  # nan unless successful
    task_bound_s: float  # point to pose: fastest time-optimal plan over the families (nan: n/a)
    task_bound_family: str  # the family that gave it ("" where n/a)
    bound_fallback: bool  # a family's retiming failed even refined and was left out of the bound
    time_ratio_task_bound: float  # time_to_goal / task_bound (nan unless successful)
    plan_time_optimal_s: float  # time-optimal time of the plan the controller drove (planners)
    time_ratio_plan: float  # time_to_goal / plan_time_optimal (nan unless both are known)
    final_position_error_m: float
    final_heading_error_deg: float
    tracking_error_rms_m: float  # wall following: RMS wall-distance error, all steps
    tracking_error_rms_straight_m: float  # ... on straight walls, after first reaching the line
    tracking_error_rms_corner_m: float  # ... within CORNER_ZONE_M of a reference-line corner
    peak_torque_nm: float
    saturated_fraction: float
    energy_j: float
    collision: bool
    collision_at_corner: bool  # wall following: the collision was within the corner zone
    #: fraction of control steps with a driven wheel's floor force beyond mu N (no_slip: the
    #: rolling the model assumes would need more than the tyre holds; friction_circle: sliding)
    beyond_grip_fraction: float = 0.0
    #: fraction of control steps with a castor's normal load below zero (the robot would tip)
    castor_lifted_fraction: float = 0.0
    trajectory: list[tuple[float, ...]] = field(default_factory=list, repr=False)

    def as_dict(self, with_trajectory: bool = False) -> dict[str, Any]:
        d = asdict(self)
        if not with_trajectory:
            d.pop("trajectory")
        return d


def task_bound_for(params, start, goal, tolerance=None):
    """The task bound of a point-to-pose episode (:func:`wmr_gym.trajectories.task_bound`):
    the fastest of the plan families, each retimed time-optimally within the torque limits and
    the tyres' grip, every path rest to rest; to the goal pose exactly, or, with ``tolerance``
    (a :class:`~wmr_gym.trajectories.SuccessTolerance`, e.g. ``SuccessTolerance.from_task(
    env.unwrapped.task)``), to the best of a sampled search of the poses and end speeds the
    success test accepts. Never NaN: failed families are counted in ``fallback``/``failed`` on
    the result."""
    from .trajectories import task_bound

    return task_bound(
        params,
        tuple(map(float, start)),
        tuple(map(float, goal)),
        grip=True,
        tolerance=tolerance,
    )


def plan_time_optimal_s(params, paths, cache: dict | None = None) -> tuple[float, bool]:
    """Time-optimal time (s) of a plan given as its paths (each from rest to rest, torque
    limits and grip): ``(time, fell_back)``; nan and True if a path cannot be retimed."""
    from .trajectories import retime_path

    total, failed = 0.0, False
    for p in paths:
        key = (p.key, id(params))
        if cache is not None and key in cache:
            t = cache[key]
        else:
            res, _ = retime_path(params, p, grip=True)
            t = res.travel_time_s if res is not None else math.nan
            if cache is not None:
                cache[key] = t
        if not math.isfinite(t):
            failed = True
        total += t
    return total, failed


#: wall following: steps within this distance of a reference-line corner count as "corner"
CORNER_ZONE_M = 2.5
#: wall following: "straight" steps start once the robot has first come this close to the line
ACQUIRED_M = 0.05


def corner_zone(world, reference_m: float, zone_m: float = CORNER_ZONE_M):
    """The reference line's corners (the followed wall moved in by the reference distance, as
    the env measures against it) and a test ``near(x, y) -> bool`` for the corner zone."""
    from .world import offset_polyline

    if not world.follow_path:
        return [], lambda x, y: False
    line = offset_polyline(
        world.follow_path, world.follow_closed, reference_m + 0.5 * world.wall_thickness_m
    )
    pts = np.asarray(line, dtype=float)
    n = len(pts)
    corners = []
    for k in range(n):
        if not world.follow_closed and k in (0, n - 1):
            continue
        a, b, c = pts[(k - 1) % n], pts[k], pts[(k + 1) % n]
        u, w = b - a, c - b
        if abs(u[0] * w[1] - u[1] * w[0]) > 1e-9 * np.linalg.norm(u) * np.linalg.norm(w):
            corners.append(b)
    cs = np.asarray(corners, dtype=float).reshape(-1, 2)

    def near(x: float, y: float) -> bool:
        if not len(cs):
            return False
        return bool(np.min(np.hypot(cs[:, 0] - x, cs[:, 1] - y)) < zone_m)

    return corners, near


def run_episode(
    env,
    controller,
    seed: int,
    *,
    name: str = "controller",
    options: dict[str, Any] | None = None,
    record_trajectory: bool = False,
    task_bound=None,
    plan_time=None,
    deterministic: bool = True,
) -> EpisodeRecord:
    """One seeded episode of ``controller`` on ``env`` (a ``gym.make`` env with a time limit).

    ``task_bound`` (a :class:`~wmr_gym.trajectories.TaskBound` for this seed's start and goal)
    gives ``time_ratio_task_bound``; ``plan_time(paths) -> (s, fell_back)`` times the plan a
    planning controller drove (one with ``planned_paths(state)``) for ``time_ratio_plan``.
    """
    obs, info = env.reset(seed=seed, options=options)
    state, start = None, True
    u = env.unwrapped
    traj = [tuple(map(float, info["pose"]))] if record_trajectory else []
    steps, peak, sat, grip, lift = 0, 0.0, 0, 0, 0
    sq = {"all": [0.0, 0], "straight": [0.0, 0], "corner": [0.0, 0]}
    acquired = False
    near = None
    if "reference_distance_m" in info and getattr(u, "world", None) is not None:
        near = corner_zone(u.world, float(info["reference_distance_m"]))[1]
    collision = collision_at_corner = False
    while True:
        action, state = controller.predict(
            obs, state=state, episode_start=np.array([start]), deterministic=deterministic
        )
        start = False
        a = np.asarray(action, dtype=np.float64)
        if a.shape != (2,) or not np.all(np.isfinite(a)):
            raise BadActionError(
                f"controller {name!r} returned a bad action {np.asarray(action).tolist()!r} "
                f"(need 2 finite numbers, left and right) at step {steps} of seed {seed}"
            )
        obs, reward, terminated, truncated, info = env.step(a.astype(np.float32))
        steps += 1
        peak = max(peak, float(np.max(np.abs(info["motor_torque"]))))
        sat += bool(np.any(info["saturated"]))
        grip += bool(info["traction_exceeds_friction"])
        lift += bool(info["castor_lifted"])
        at_corner = near is not None and near(float(info["pose"][0]), float(info["pose"][1]))
        if info["collision"] and not collision:
            collision_at_corner = at_corner
        collision = collision or bool(info["collision"])
        if "distance_error_m" in info:
            e2 = float(info["distance_error_m"]) ** 2
            sq["all"][0] += e2
            sq["all"][1] += 1
            if at_corner:
                sq["corner"][0] += e2
                sq["corner"][1] += 1
            else:
                acquired = acquired or e2 < ACQUIRED_M**2
                if acquired:
                    sq["straight"][0] += e2
                    sq["straight"][1] += 1
        if record_trajectory:
            traj.append(tuple(map(float, info["pose"])))
        if terminated or truncated:
            break
    success = bool(info["is_success"])
    t = steps * u.control_dt
    if "position_error_m" in info:
        pos_err, head_err = info["position_error_m"], info["heading_error_rad"]
    else:
        pos_err, head_err = (
            abs(info.get("distance_error_m", math.nan)),
            info.get("heading_error_rad", math.nan),
        )
    ttg = t if success else math.nan
    tb = task_bound.time_s if task_bound is not None else math.nan
    plan_t = math.nan
    paths_of = getattr(controller, "planned_paths", None)
    if plan_time is not None and callable(paths_of) and isinstance(state, dict):
        plan_t = plan_time(paths_of(state))[0]

    def rms(k):
        total, n = sq[k]
        return math.sqrt(total / n) if n else math.nan

    return EpisodeRecord(
        env=env.spec.id if env.spec else type(u).__name__,
        controller=name,
        seed=int(seed),
        success=success,
        steps=steps,
        time_s=t,
        time_to_goal_s=ttg,
        task_bound_s=tb,
        task_bound_family=task_bound.family if task_bound is not None else "",
        bound_fallback=bool(task_bound.fallback) if task_bound is not None else False,
        time_ratio_task_bound=ttg / tb if success and tb > 0 else math.nan,
        plan_time_optimal_s=plan_t,
        time_ratio_plan=ttg / plan_t if success and plan_t > 0 else math.nan,
        final_position_error_m=float(pos_err),
        final_heading_error_deg=math.degrees(float(head_err)),
        tracking_error_rms_m=rms("all"),
        tracking_error_rms_straight_m=rms("straight"),
        tracking_error_rms_corner_m=rms("corner"),
        peak_torque_nm=peak,
        saturated_fraction=sat / steps,
        energy_j=float(info["energy_j"]),
        collision=collision,
        collision_at_corner=collision_at_corner,
        beyond_grip_fraction=grip / steps,
        castor_lifted_fraction=lift / steps,
        trajectory=traj,
    )


METRICS = (
    "success_rate",
    "time_to_goal_s",
    "task_bound_s",
    "time_ratio_task_bound",
    "time_ratio_plan",
    "final_position_error_m",
    "final_heading_error_deg",
    "tracking_error_rms_m",
    "tracking_error_rms_straight_m",
    "tracking_error_rms_corner_m",
    "peak_torque_nm",
    "saturated_fraction",
    "beyond_grip_fraction",
    "castor_lifted_fraction",
    "energy_j",
    "collision_rate",
    "corner_collision_rate",
)

#: rates (Wilson score intervals) and every metric's physical range (interval ends clipped to it)
RATES = ("success_rate", "collision_rate", "corner_collision_rate")
PHYSICAL_RANGE = {
    "success_rate": (0.0, 1.0),
    "collision_rate": (0.0, 1.0),
    "corner_collision_rate": (0.0, 1.0),
    "saturated_fraction": (0.0, 1.0),
    "beyond_grip_fraction": (0.0, 1.0),
    "castor_lifted_fraction": (0.0, 1.0),
}  # every other metric: [0, inf)

#: which episodes each mean is over (the rest are counted in ``<metric>_excluded``)
OVER = {
    "time_to_goal_s": "successful episodes",
    "time_ratio_task_bound": "successful episodes",
    "time_ratio_plan": "successful episodes of planning controllers",
    "tracking_error_rms_m": "wall-following episodes",
    "tracking_error_rms_straight_m": "wall-following episodes with straight-wall steps",
    "tracking_error_rms_corner_m": "wall-following episodes with corner steps",
    "task_bound_s": "point-to-pose episodes",
}


# two-sided 95% quantiles of Student's t for 1..30 degrees of freedom
_T975 = (
    12.706,
    4.303,
    3.182,
    2.776,
    2.571,
    2.447,
    2.365,
    2.306,
    2.262,
    2.228,
    2.201,
    2.179,
    2.160,
    2.145,
    2.131,
    2.120,
    2.110,
    2.101,
    2.093,
    2.086,
    2.080,
    2.074,
    2.069,
    2.064,
    2.060,
    2.056,
    2.052,
    2.048,
    2.045,
    2.042,
)


def wilson_interval(k: int, n: int, z: float = 1.959964) -> tuple[float, float]:
    """Wilson score interval (95% by default) of a binomial proportion k / n; (nan, nan) if
    n = 0. Unlike the normal approximation it stays inside [0, 1] and is not empty at 0 or n."""
    if n <= 0:
        return math.nan, math.nan
    p = k / n
    den = 1 + z * z / n
    centre = (p + z * z / (2 * n)) / den
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / den
    return max(0.0, centre - half), min(1.0, centre + half)


def _mean_ci(values: list[float]) -> tuple[float, float, int]:
    """Mean and the half-width of its 95% confidence interval (t distribution), over finite values."""
    x = np.asarray([v for v in values if v is not None and math.isfinite(v)], dtype=float)
    n = len(x)
    if n == 0:
        return math.nan, math.nan, 0
    if n == 1:
        return float(x[0]), math.nan, 1
    df = n - 1
    q = _T975[df - 1] if df <= len(_T975) else 1.96 + 2.4 / df  # close to the t quantile
    return float(x.mean()), float(q * x.std(ddof=1) / math.sqrt(n)), n


def summarize(records: list[EpisodeRecord]) -> dict[str, Any]:
    """Mean and 95% interval of every metric over episodes.

    Rates (``success_rate``, ``collision_rate``, ``corner_collision_rate``) are fractions with
    Wilson score intervals; other metrics have t-intervals. ``<m>_low`` / ``<m>_high`` are the
    interval's ends, clipped to the metric's physical range; ``<m>_ci95`` the larger distance
    from the mean to an end (a half-width for the t-interval). ``<m>_n`` counts the episodes in
    the mean, ``<m>_excluded`` the others (time metrics are over successful episodes: see
    :data:`OVER`); none is dropped unreported. ``bound_fallbacks`` counts episodes whose task
    bound left a failed family out.
    """
    out: dict[str, Any] = {"episodes": len(records)}
    n_all = len(records)
    for key in METRICS:
        lo_phys, hi_phys = PHYSICAL_RANGE.get(key, (0.0, math.inf))
        if key in RATES:
            flag = {
                "success_rate": lambda r: r.success,
                "collision_rate": lambda r: r.collision,
                "corner_collision_rate": lambda r: r.collision_at_corner,
            }[key]
            k = sum(bool(flag(r)) for r in records)
            m = k / n_all if n_all else math.nan
            low, high = wilson_interval(k, n_all)
            n = n_all
        else:
            vals = [getattr(r, key) for r in records]
            if key in ("final_position_error_m", "final_heading_error_deg"):
                vals = [abs(v) for v in vals]
            m, half, n = _mean_ci(vals)
            low, high = (m - half, m + half) if math.isfinite(half) else (math.nan, math.nan)
            if math.isfinite(low):
                low, high = max(low, lo_phys), min(high, hi_phys)
        ci = max(m - low, high - m) if math.isfinite(low) else math.nan
        out[key] = m
        out[f"{key}_ci95"] = ci
        out[f"{key}_low"] = low
        out[f"{key}_high"] = high
        out[f"{key}_n"] = n
        out[f"{key}_excluded"] = n_all - n
    out["bound_fallbacks"] = sum(bool(r.bound_fallback) for r in records)
    return out
