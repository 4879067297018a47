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

__all__ = ["EpisodeRecord", "run_episode", "summarize", "time_optimal_bound", "BadActionError"]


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
    time_optimal_s: float  # point to pose: the time-optimal bound for this episode's path
    time_ratio: float  # time_to_goal / time_optimal (nan unless both are known)
    final_position_error_m: float
    final_heading_error_deg: float
    tracking_error_rms_m: float  # wall following: RMS wall-distance error; nan otherwise
    peak_torque_nm: float
    saturated_fraction: float
    energy_j: float
    collision: bool
    trajectory: list[tuple[float, ...]] = field(default_factory=list, repr=False)

    def as_dict(self, with_trajectory: bool = False) -> dict[str, Any]:
        d = asdict(self)
        if not with_trajectory:
            d.pop("trajectory")
        return d


def time_optimal_bound(params, start, goal) -> float:
    """Time-optimal travel time (s) along the (smoothest) Hermite path from ``start`` to
    ``goal`` that the baselines plan, rest to rest, within the torque limit and the tyres' grip
    (the plant skids beyond it); nan where the grid cannot resolve the path."""
    from .trajectories import HermitePath, Reference, TrapezoidTiming, time_optimal_scaling

    path = HermitePath.smoothest(tuple(start), tuple(goal))
    ref = Reference(path, TrapezoidTiming(path.length, 10.0, 0.5))
    try:
        return time_optimal_scaling(params, ref, n_grid=300, grip=True).travel_time_s
    except ValueError:  # a path the phase-plane grid cannot resolve: no bound for it
        return math.nan


def run_episode(
    env,
    controller,
    seed: int,
    *,
    name: str = "controller",
    options: dict[str, Any] | None = None,
    record_trajectory: bool = False,
    time_optimal_s: float = math.nan,
    deterministic: bool = True,
) -> EpisodeRecord:
    """One seeded episode of ``controller`` on ``env`` (a ``gym.make`` env with a time limit)."""
    obs, info = env.reset(seed=seed, options=options)
    state, start = None, True
    u = env.unwrapped
    traj = [tuple(map(float, info["pose"]))] if record_trajectory else []
    steps, peak, sat, dist_sq, n_dist = 0, 0.0, 0, 0.0, 0
    collision = False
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
        collision = collision or bool(info["collision"])
        if "distance_error_m" in info:
            dist_sq += info["distance_error_m"] ** 2
            n_dist += 1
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
    return EpisodeRecord(
        env=env.spec.id if env.spec else type(u).__name__,
        controller=name,
        seed=int(seed),
        success=success,
        steps=steps,
        time_s=t,
        time_to_goal_s=ttg,
        time_optimal_s=time_optimal_s,
        time_ratio=ttg / time_optimal_s if success and time_optimal_s > 0 else math.nan,
        final_position_error_m=float(pos_err),
        final_heading_error_deg=math.degrees(float(head_err)),
        tracking_error_rms_m=math.sqrt(dist_sq / n_dist) if n_dist else math.nan,
        peak_torque_nm=peak,
        saturated_fraction=sat / steps,
        energy_j=float(info["energy_j"]),
        collision=collision,
        trajectory=traj,
    )


METRICS = (
    "success_rate",
    "time_to_goal_s",
    "time_ratio",
    "final_position_error_m",
    "final_heading_error_deg",
    "tracking_error_rms_m",
    "peak_torque_nm",
    "saturated_fraction",
    "energy_j",
    "collision_rate",
)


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
    """Mean and 95% CI of every metric over episodes (``success_rate`` and ``collision_rate``
    as fractions; time metrics over successful episodes only)."""
    out: dict[str, Any] = {"episodes": len(records)}
    cols = {
        "success_rate": [float(r.success) for r in records],
        "collision_rate": [float(r.collision) for r in records],
    }
    for key in METRICS:
        if key in cols:
            vals = cols[key]
        else:
            vals = [getattr(r, key) for r in records]
            if key in ("final_position_error_m", "final_heading_error_deg"):
                vals = [abs(v) for v in vals]
        m, ci, n = _mean_ci(vals)
        out[key] = m
        out[f"{key}_ci95"] = ci
        out[f"{key}_n"] = n
    return out
