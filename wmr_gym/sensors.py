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
from dataclasses import dataclass, field

import numpy as np

from .kinematics import dead_reckoning_step
from .params import RobotParams

__all__ = ["SonarSpec", "SonarArray", "Encoders", "wall_geometry_from_pair", "left_pair_specs"]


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


def wall_geometry_from_pair(
    d_front_m: float, d_rear_m: float, spacing_m: float, half_track_m: float
) -> tuple[float, float]:
    """(distance of the centre of mass to the wall surface in m, signed wall angle psi in rad).

    psi > 0 means the robot is heading into the wall (the front sonar reads less). See the module
    docstring for the geometry.
    """
    s = max(-1.0, min(1.0, (d_rear_m - d_front_m) / spacing_m))
    psi = math.asin(s)
    dist = 0.5 * (d_front_m + d_rear_m) + half_track_m * math.cos(psi)
    return dist, psi


@dataclass
class SonarArray:
    """A set of sonars read against a plant's walls (``plant.raycast``)."""

    specs: tuple[SonarSpec, ...]
    ranges_m: np.ndarray = field(init=False)
    echo: list[tuple[float, float] | None] = field(init=False)
    _next_update_s: list[float] = field(init=False)

    def __post_init__(self) -> None:
        self._ray_offsets = [
            np.linspace(-s.cone_half_angle_rad, s.cone_half_angle_rad, s.n_rays)
            if s.n_rays > 1
            else np.zeros(1)
            for s in self.specs
        ]
        self.reset()

    def reset(self) -> None:
        self.ranges_m = np.array([s.max_range_m for s in self.specs], dtype=np.float64)
        self.echo = [None] * len(self.specs)
        self._next_update_s = [0.0] * len(self.specs)

    def true_range(self, plant, pose, i: int) -> tuple[float, tuple[float, float] | None]:
        """Noise-free range of sonar ``i`` (m) and its echo point in the world, or max range."""
        s = self.specs[i]
        x, y, th = pose
        c, sn = math.cos(th), math.sin(th)
        ox, oy = x + c * s.x_m - sn * s.y_m, y + sn * s.x_m + c * s.y_m
        best, point = s.max_range_m, None
        cos_inc = math.cos(s.max_incidence_rad)
        for off in self._ray_offsets[i]:
            a = th + s.direction_rad + off
            dx, dy = math.cos(a), math.sin(a)
            hit = plant.raycast((ox, oy), (ox + dx * s.max_range_m, oy + dy * s.max_range_m))
            if hit is None:
                continue
            dist, nx, ny = hit
            if -(dx * nx + dy * ny) < cos_inc:  # too oblique: the echo goes elsewhere
                continue
            if dist < best:
                best, point = dist, (ox + dx * dist, oy + dy * dist)
        return best, point

    def update(self, plant, pose, time_s: float, rng: np.random.Generator) -> np.ndarray:
        """Read every sonar whose update is due; returns all current ranges (m)."""
        for i, s in enumerate(self.specs):
            if time_s + 1e-9 < self._next_update_s[i]:
                continue
            self._next_update_s[i] = time_s + s.update_period_s
            r, point = self.true_range(plant, pose, i)
            if s.noise_std_m > 0:
                r += s.noise_std_m * rng.standard_normal()
            if s.dropout_prob > 0 and rng.random() < s.dropout_prob:
                r, point = s.max_range_m, None
            elif s.random_reading_prob > 0 and rng.random() < s.random_reading_prob:
                r = rng.uniform(s.min_range_m, s.max_range_m)
            self.ranges_m[i] = min(max(r, s.min_range_m), s.max_range_m)
            self.echo[i] = point
        return self.ranges_m


class Encoders:
    """Quantised wheel encoders feeding a dead-reckoning estimate (4-1..4-3).

    ``radius_right_m`` / ``radius_left_m`` are the radii the *estimator* believes (nominal by
    default: a plant radius mismatch then goes unseen, SPEC 6).
    """

    def __init__(
        self,
        params: RobotParams,
        counts_per_rev: int = 2048,
        radius_right_m: float | None = None,
        radius_left_m: float | None = None,
    ) -> None:
        if int(counts_per_rev) != counts_per_rev or counts_per_rev < 1:
            raise ValueError(
                f"encoder counts_per_rev must be a positive integer, got {counts_per_rev!r}"
            )
        self.params = params
        self.counts_per_rev = int(counts_per_rev)
        self.rad_per_count = 2 * math.pi / self.counts_per_rev
        self.radius_right_m = radius_right_m
        self.radius_left_m = radius_left_m
        self.reset((0.0, 0.0, 0.0), 0.0, 0.0)

    def reset(
        self, pose: tuple[float, float, float], angle_right: float, angle_left: float
    ) -> None:
        self.pose = (float(pose[0]), float(pose[1]), float(pose[2]))
        self.counts = (self._count(angle_right), self._count(angle_left))
        self.rates = (0.0, 0.0)

    def _count(self, angle: float) -> int:
        return math.floor(angle / self.rad_per_count)

    def update(
        self, angle_right: float, angle_left: float, dt: float
    ) -> tuple[float, float, float]:
        """Read the wheel angles (rad), integrate the tick increments; returns the pose estimate."""
        c1, c2 = self._count(angle_right), self._count(angle_left)
        d1 = (c1 - self.counts[0]) * self.rad_per_count
        d2 = (c2 - self.counts[1]) * self.rad_per_count
        self.counts = (c1, c2)
        self.rates = (d1 / dt, d2 / dt)
        self.pose = dead_reckoning_step(
            self.pose, d1, d2, self.params, self.radius_right_m, self.radius_left_m
        )
        return self.pose

    def body_rates(self) -> tuple[float, float]:
        """(v m/s, w rad/s) from the last tick increments (what the robot can sense)."""
        p = self.params
        r1 = p.wheel_radius_m if self.radius_right_m is None else self.radius_right_m
        r2 = p.wheel_radius_m if self.radius_left_m is None else self.radius_left_m
        s1, s2 = r1 * self.rates[0], r2 * self.rates[1]
        return 0.5 * (s1 + s2), (s1 - s2) / (2 * p.half_track_m)
