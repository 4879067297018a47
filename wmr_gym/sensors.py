"""Sensors: ultrasonic range finders and wheel encoders with dead reckoning (thesis ch. 4).

Ultrasonic sensors. Each sonar sits at a point of the body frame and looks along a body-frame
direction; its beam is a cone of ``n_rays`` rays over ``+/- cone_half_angle_rad``. A ray echoes off
the first wall it meets only if it meets it within ``max_incidence_rad`` of the wall's normal
(specular walls send steeper pings away). The reading is the nearest echo of the cone, so when the
cone contains the wall's normal the sonar reads (close to) the *perpendicular* distance. Then, in
this order: Gaussian range noise; a dropout (reads ``max_range_m``) with ``dropout_prob``; a
random reading uniform in the range with ``random_reading_prob``; clipping to
``[min_range_m, max_range_m]``. A sonar updates every ``update_period_s`` and holds its value in
between. All randomness comes from the Generator passed in (the env's ``np_random``).

Wall geometry from the left pair (4-5, 4-6). Front and rear left sonars a distance L apart along
the body, both looking left from the body side (offset l_a from the centre line), parallel to a
wall at distance D (centre of mass to wall surface) read ``D - l_a``. Turned by e towards the
wall, with perpendicular readings: ``d_front - d_rear = -L sin e``. So the **signed** wall angle
is ``psi = asin((d_rear - d_front) / L)`` (positive: heading into the wall) and the distance of the
centre of mass to the wall surface is ``(d_front + d_rear) / 2 + l_a cos psi``. (The thesis's
single-ray form ``atan(|d1 - d2| / L)`` holds for readings along the sensor axis and throws the
sign away; we keep the sign, or a controller cannot tell which way to turn.)

Encoders count ``counts_per_rev`` ticks per wheel revolution; dead reckoning (4-1..4-3) integrates
the tick increments with the radii the estimator believes.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from . import _kernels
from .kinematics import dead_reckoning_step
from .params import RobotParams
from .robot import RobotModel

__all__ = ["SonarSpec", "SonarBatch", "EncoderBatch", "wall_geometry_from_pair", "left_pair_specs"]


@dataclass(frozen=True)
class SonarSpec:
    """One ultrasonic sensor: mount (body frame, m) and look direction (rad from body x)."""

    x_m: float
    y_m: float
    direction_rad: float
    name: str = "sonar"
    cone_half_angle_rad: float = math.radians(12.5)
    n_rays: int = 5
    min_range_m: float = 0.05
    max_range_m: float = 8.0
    max_incidence_rad: float = math.radians(45.0)
    noise_std_m: float = 0.01
    dropout_prob: float = 0.01
    random_reading_prob: float = 0.005
    update_period_s: float = 0.1  # 10 Hz: an 8 m echo alone takes 47 ms

    def __post_init__(self) -> None:
        for name in ("x_m", "y_m", "direction_rad"):
            if not math.isfinite(getattr(self, name)):
                raise ValueError(f"SonarSpec.{name} must be finite, got {getattr(self, name)!r}")
        if self.n_rays < 1:
            raise ValueError(f"SonarSpec.n_rays must be >= 1, got {self.n_rays!r}")
        if not 0 <= self.cone_half_angle_rad < math.pi / 2:
            raise ValueError(
                f"SonarSpec.cone_half_angle_rad must be in [0, pi/2), got {self.cone_half_angle_rad!r}"
            )
        if not 0 <= self.min_range_m < self.max_range_m:
            raise ValueError(
                f"SonarSpec needs 0 <= min_range_m < max_range_m, got {self.min_range_m!r}, "
                f"{self.max_range_m!r}"
            )
        for name in ("noise_std_m", "update_period_s"):
            if not getattr(self, name) >= 0:
                raise ValueError(f"SonarSpec.{name} must be >= 0, got {getattr(self, name)!r}")
        for name in ("dropout_prob", "random_reading_prob"):
            if not 0 <= getattr(self, name) <= 1:
                raise ValueError(f"SonarSpec.{name} must be in [0, 1], got {getattr(self, name)!r}")

    def noiseless(self) -> SonarSpec:
        """The same sonar without noise, dropouts or random readings."""
        from dataclasses import replace

        return replace(self, noise_std_m=0.0, dropout_prob=0.0, random_reading_prob=0.0)


def left_pair_specs(
    params: RobotParams, spacing_m: float = 1.2, **kwargs: float
) -> tuple[SonarSpec, SonarSpec]:
    """The thesis's two left-side sonars, ``spacing_m`` apart, centred on the axle, looking left."""
    if not 0 < spacing_m <= 2 * params.half_length_m:
        raise ValueError(
            f"left sonar spacing_m must be in (0, {2 * params.half_length_m}], got {spacing_m!r}"
        )
    la = params.half_track_m
    half = 0.5 * spacing_m
    return (
        SonarSpec(half, la, math.pi / 2, name="left_front", **kwargs),  # type: ignore[arg-type]
        SonarSpec(-half, la, math.pi / 2, name="left_rear", **kwargs),  # type: ignore[arg-type]
    )


def wall_geometry_from_pair(d_front_m: Any, d_rear_m: Any, spacing_m: Any, half_track_m: Any):
    """(distance of the centre of mass to the wall surface in m, signed wall angle psi in rad).

    psi > 0 means the robot is heading into the wall (the front sonar reads less). See the module
    docstring for the geometry. Floats in, floats out; arrays broadcast.
    """
    if isinstance(d_front_m, np.ndarray) or isinstance(d_rear_m, np.ndarray):
        psi = np.arcsin(np.clip((d_rear_m - d_front_m) / spacing_m, -1.0, 1.0))
        return 0.5 * (d_front_m + d_rear_m) + half_track_m * np.cos(psi), psi
    psi = math.asin(max(-1.0, min(1.0, (d_rear_m - d_front_m) / spacing_m)))
    return 0.5 * (d_front_m + d_rear_m) + half_track_m * math.cos(psi), psi


class SonarBatch:
    """A set of K sonars on each of N robots, read against their worlds' walls (``walls``: a
    :class:`~wmr_gym.world.WallBatch` or anything with its ``raycast``, e.g. the plant).

    ``ranges_m`` (N, K) holds the current readings, ``echo`` (N, K, 2) the echo points in the
    world (NaN where a sonar heard no echo). The rays of all sonars are cast at once with
    :meth:`~wmr_gym.world.WallBatch.raycast`.
    """

    def __init__(self, specs: tuple[SonarSpec, ...], n: int) -> None:
        self.specs = tuple(specs)
        self.n = n
        k = len(self.specs)
        owner, angle, mx, my = [], [], [], []
        for i, sp in enumerate(self.specs):
            offs = (
                np.linspace(-sp.cone_half_angle_rad, sp.cone_half_angle_rad, sp.n_rays)
                if sp.n_rays > 1
                else np.zeros(1)
            )
            owner += [i] * len(offs)
            angle += list(sp.direction_rad + offs)
            mx += [sp.x_m] * len(offs)
            my += [sp.y_m] * len(offs)
        self._owner = np.array(owner, dtype=int)
        self._angle = np.array(angle)
        self._mx, self._my = np.array(mx), np.array(my)
        self._first = np.searchsorted(self._owner, np.arange(k))  # rays of sonar i are contiguous
        col = lambda name: np.array([getattr(sp, name) for sp in self.specs], dtype=float)  # noqa: E731
        self.max_range_m, self.min_range_m = col("max_range_m"), col("min_range_m")
        self._cos_inc = np.cos(col("max_incidence_rad"))[self._owner]
        self._ray_max = self.max_range_m[self._owner]
        self._bounds = np.append(self._first, len(self._owner)).astype(np.int64)
        self.noise_std_m, self.period_s = col("noise_std_m"), col("update_period_s")
        self.dropout_prob, self.random_prob = col("dropout_prob"), col("random_reading_prob")
        # the same numbers as plain lists, for the one-robot path
        self._lists = (self.min_range_m.tolist(), self.max_range_m.tolist())
        self._std_list, self._period_list = self.noise_std_m.tolist(), self.period_s.tolist()
        self._drop_list, self._rand_list = self.dropout_prob.tolist(), self.random_prob.tolist()
        self._noisy = bool(np.any(self.noise_std_m > 0))
        self._dropouts = bool(np.any(self.dropout_prob > 0) or np.any(self.random_prob > 0))
        self.ranges_m = np.tile(self.max_range_m, (n, 1))
        self.echo = np.full((n, k, 2), np.nan)
        self.next_update_s = np.zeros((n, k))

    def reset(self, i: int) -> None:
        self.ranges_m[i] = self.max_range_m
        self.echo[i] = np.nan
        self.next_update_s[i] = 0.0

    def true_ranges(
        self, poses: np.ndarray, walls: Any, rows: np.ndarray | None = None
    ) -> tuple[np.ndarray, np.ndarray]:
        """Noise-free ranges (M, K) in m (max range where no echo) and echo points (M, K, 2) of
        the robots ``rows`` (indices, default all) at ``poses`` (M, 3)."""
        if _kernels.NUMBA and hasattr(walls, "_arrays"):  # one compiled loop (wmr_gym._kernels)
            return _kernels.sonar_ranges(
                np.ascontiguousarray(poses, dtype=float),
                walls._rows(rows),
                self._mx,
                self._my,
                self._angle,
                self._ray_max,
                self._cos_inc,
                self._bounds,
                self.max_range_m,
                *walls._arrays,
            )
        x, y, th = poses[:, 0:1], poses[:, 1:2], poses[:, 2:3]
        c, s = np.cos(th), np.sin(th)
        origin = np.stack([x + c * self._mx - s * self._my, y + s * self._mx + c * self._my], -1)
        a = th + self._angle
        direction = np.stack([np.cos(a), np.sin(a)], axis=-1)
        dist, cos_inc = walls.raycast(origin, direction, self._ray_max, rows)
        dist = np.where(cos_inc < self._cos_inc, np.inf, dist)  # too oblique: echo goes elsewhere
        m, k = len(poses), len(self.specs)
        ranges = np.empty((m, k))
        echo = np.full((m, k, 2), np.nan)
        bounds = list(self._first) + [len(self._owner)]
        at = np.arange(m)
        for i in range(k):
            d = dist[:, bounds[i] : bounds[i + 1]]
            j = np.argmin(d, axis=1)
            best = d[at, j]
            heard = np.isfinite(best)
            ranges[:, i] = np.where(heard, best, self.max_range_m[i])
            ray = bounds[i] + j
            pts = origin[at, ray] + np.where(heard, best, 0.0)[:, None] * direction[at, ray]
            echo[:, i] = np.where(heard[:, None], pts, np.nan)
        return ranges, echo

    def update(
        self,
        time_s: np.ndarray,
        poses: np.ndarray,
        walls: Any,
        rng: np.random.Generator,
        rows: np.ndarray | None = None,
    ) -> np.ndarray:
        """Read every sonar whose update is due (of the robots in ``rows``, a mask, default all),
        with noise, dropouts and random readings drawn from ``rng``; returns all ranges (N, K)."""
        if self.n == 1 and (hasattr(walls, "segment_query") or _kernels.NUMBA):
            return self._update_one(float(time_s[0]), poses[0], walls, rng, rows)
        due = time_s[:, None] + 1e-9 >= self.next_update_s
        if rows is not None:
            due &= rows[:, None]
        idx = np.flatnonzero(due.any(axis=1))
        if len(idx) == 0:
            return self.ranges_m
        due = due[idx]
        self.next_update_s[idx] = np.where(
            due, time_s[idx, None] + self.period_s, self.next_update_s[idx]
        )
        r, echo = self.true_ranges(poses[idx], walls, None if len(idx) == self.n else idx)
        shape = r.shape
        if self._noisy:
            r = r + self.noise_std_m * rng.standard_normal(shape)
        if self._dropouts:
            u = rng.random((3,) + shape)
            drop = u[0] < self.dropout_prob
            rand = ~drop & (u[1] < self.random_prob)
            r = np.where(drop, self.max_range_m, r)
            echo = np.where(drop[..., None], np.nan, echo)
            r = np.where(rand, self.min_range_m + u[2] * (self.max_range_m - self.min_range_m), r)
        r = np.clip(r, self.min_range_m, self.max_range_m)
        self.ranges_m[idx] = np.where(due, r, self.ranges_m[idx])
        self.echo[idx] = np.where(due[..., None], echo, self.echo[idx])
        return self.ranges_m

    def _cast_one(
        self, pose: np.ndarray, plant: Any
    ) -> tuple[list[float], list[tuple[float, float] | None]]:
        """Robot 0's noise-free ranges and echo points by the plant's pymunk ray queries."""
        k_n = len(self.specs)
        ranges: list[float] = [0.0] * k_n
        echo: list[tuple[float, float] | None] = [None] * k_n
        x, y, th = (float(c) for c in pose)
        c, s = math.cos(th), math.sin(th)
        bounds = list(self._first) + [len(self._owner)]
        for k in range(k_n):
            best, point = math.inf, None
            for j in range(bounds[k], bounds[k + 1]):
                mx, my = self._mx[j], self._my[j]
                ox, oy = x + c * mx - s * my, y + s * mx + c * my
                a = th + self._angle[j]
                dx, dy = math.cos(a), math.sin(a)
                hit = plant.segment_query(0, ox, oy, dx, dy, float(self._ray_max[j]))
                if hit is None or hit[1] < self._cos_inc[j]:  # no echo, or too oblique
                    continue
                if hit[0] < best:
                    best, point = hit[0], (ox + dx * hit[0], oy + dy * hit[0])
            heard = best < math.inf
            ranges[k] = best if heard else float(self.max_range_m[k])
            echo[k] = point
        return ranges, echo

    def _update_one(self, t: float, pose: np.ndarray, plant: Any, rng, rows) -> np.ndarray:
        """:meth:`update` for one robot on plain numbers, with the plant's pymunk queries or
        the compiled loop (the same rays, echoes and random draws as the batched path; tested
        equal)."""
        if rows is not None and not rows[0]:
            return self.ranges_m
        nxt = self.next_update_s[0]
        due = [t + 1e-9 >= float(nxt[k]) for k in range(len(self.specs))]
        if not any(due):
            return self.ranges_m
        k_n = len(self.specs)
        if hasattr(plant, "segment_query"):
            ranges, echo = self._cast_one(pose, plant)
        else:  # a WallBatch: the compiled loop
            rk, ek = self.true_ranges(pose[None], plant)
            ranges = rk[0].tolist()
            echo = [None if math.isnan(p[0]) else (p[0], p[1]) for p in ek[0].tolist()]
        shape = (1, k_n)
        noise = rng.standard_normal(shape)[0].tolist() if self._noisy else None
        u = rng.random((3,) + shape)[:, 0].tolist() if self._dropouts else None
        lo, hi = self._lists
        for k in range(k_n):
            r = ranges[k]
            if noise is not None:
                r = r + self._std_list[k] * noise[k]
            if u is not None:
                if u[0][k] < self._drop_list[k]:
                    r, echo[k] = hi[k], None
                elif u[1][k] < self._rand_list[k]:
                    r = lo[k] + u[2][k] * (hi[k] - lo[k])
            if due[k]:
                self.next_update_s[0, k] = t + self._period_list[k]
                self.ranges_m[0, k] = min(max(r, lo[k]), hi[k])
                self.echo[0, k] = echo[k] if echo[k] is not None else (math.nan, math.nan)
        return self.ranges_m


class EncoderBatch:
    """Quantised wheel encoders feeding a dead-reckoning estimate (4-1..4-3), for N robots.

    ``radius_right_m`` / ``radius_left_m`` are the radii the *estimator* believes (nominal by
    default: a plant radius mismatch then goes unseen, SPEC 6). ``pose`` (N, 3) is the estimate,
    ``counts`` (N, 2: right, left) the tick counters, ``rates`` (N, 2) the last tick rates.
    """

    def __init__(
        self,
        params: RobotParams,
        n: int,
        counts_per_rev: int = 2048,
        radius_right_m: float | None = None,
        radius_left_m: float | None = None,
    ) -> None:
        if int(counts_per_rev) != counts_per_rev or counts_per_rev < 1:
            raise ValueError(
                f"encoder counts_per_rev must be a positive integer, got {counts_per_rev!r}"
            )
        self.params = params
        self.n = n
        self.counts_per_rev = int(counts_per_rev)
        self.rad_per_count = 2 * math.pi / self.counts_per_rev
        self.radius_right_m = params.wheel_radius_m if radius_right_m is None else radius_right_m
        self.radius_left_m = params.wheel_radius_m if radius_left_m is None else radius_left_m
        #: the estimator's model of the robot: the radii it believes
        self.model = RobotModel(params, None, self.radius_right_m, self.radius_left_m)
        self.pose: np.ndarray = np.zeros((n, 3))
        self.counts: np.ndarray = np.zeros((n, 2), dtype=np.int64)
        self.rates: np.ndarray = np.zeros((n, 2))

    def reset(self, i: int, pose: Any, wheel_angles_rad: Any = (0.0, 0.0)) -> None:
        self.pose[i] = pose
        self.counts[i] = np.floor(np.asarray(wheel_angles_rad) / self.rad_per_count)
        self.rates[i] = 0.0

    def update(self, wheel_angles_rad: np.ndarray, dt: float) -> np.ndarray:
        """Read the wheel angles (N, 2, rad), integrate the tick increments; returns the pose
        estimates (N, 3)."""
        if self.n == 1:  # plain numbers: the same arithmetic without NumPy's per-call cost
            rpc = self.rad_per_count
            (a1, a2), (k1, k2) = wheel_angles_rad[0].tolist(), self.counts[0].tolist()
            c1, c2 = math.floor(a1 / rpc), math.floor(a2 / rpc)
            d1, d2 = (c1 - k1) * rpc, (c2 - k2) * rpc
            self.counts[0] = (c1, c2)
            self.rates[0] = (d1 / dt, d2 / dt)
            x, y, th = self.pose[0].tolist()
            self.pose[0] = dead_reckoning_step((x, y, th), d1, d2, self.model)
            return self.pose
        c = np.floor(wheel_angles_rad / self.rad_per_count).astype(np.int64)
        d = (c - self.counts) * self.rad_per_count
        self.counts = c
        self.rates = d / dt
        x, y, th = dead_reckoning_step(
            (self.pose[:, 0], self.pose[:, 1], self.pose[:, 2]), d[:, 0], d[:, 1], self.model
        )
        self.pose = np.stack([x, y, th], axis=-1)
        return self.pose

    def body_rates(self) -> tuple[np.ndarray, np.ndarray]:
        """(v m/s, w rad/s), each (N,), from the last tick increments (what the robot senses)."""
        s1, s2 = self.radius_right_m * self.rates[:, 0], self.radius_left_m * self.rates[:, 1]
        return 0.5 * (s1 + s2), (s1 - s2) / (2 * self.params.half_track_m)
