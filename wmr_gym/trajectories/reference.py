"""Reference trajectories: a path from start pose to goal pose, and timings along it (thesis 5.1).

A reference is a **path** parameterised by arc length s (m), with heading theta(s), curvature
kappa(s) and its derivative, and a **timing** s(t) with its derivatives. Together they give the
reference pose, v = s', w = kappa s', v' = s'', w' = kappa' s'^2 + kappa s''; the inverse
dynamics turns those into the motor torques the reference needs (:func:`reference_torques`).

The thesis's path shape and its Fig. 6 speed profile are not in the text (SPEC 7); our
reconstruction is a cubic Hermite curve that leaves the start along its heading and arrives along
the goal's heading (tangent lengths ``tangent_scale`` times the chord), and a trapezoidal speed
profile with equal acceleration and deceleration times.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np
from numpy.typing import NDArray

from ..dynamics import ContactSolution, inverse_dynamics
from ..params import RobotParams

__all__ = [
    "HermitePath",
    "Timing",
    "TrapezoidTiming",
    "ScaledTiming",
    "PhaseTiming",
    "Reference",
    "reference_torques",
    "path_rates",
    "coeff_rates",
    "ReversedPath",
    "SpinPath",
]


def path_rates(kappa: Any, dkappa_ds: Any, sd: Any, sdd: Any):
    """Body rates of motion along a path: ``(v, w, v', w')`` from the curvature, its arc-length
    derivative and the path speed and acceleration: ``v = s'``, ``w = kappa s'``,
    ``v' = s''``, ``w' = kappa' s'^2 + kappa s''``."""
    return sd, kappa * sd, sdd, dkappa_ds * sd * sd + kappa * sdd


def coeff_rates(coeffs: Any, sd: Any, sdd: Any):
    """Body rates ``(v, w, v', w')`` of a path given by its rate coefficients.

    Every path here (forward or reverse Hermite, turn on the spot) maps the path speed s' and
    acceleration s'' linearly: ``v = a_v s'``, ``w = a_w s'``, ``v' = a_v s'' + a_v' s'^2``,
    ``w' = a_w s'' + a_w' s'^2``, with ``coeffs = (a_v, a_w, a_v', a_w')`` functions of s
    (``rate_coeffs``). A forward path has ``(1, kappa, 0, kappa')``, a reversed one
    ``(-1, kappa, 0, kappa')``, a turn on the spot ``(0, +/-1, 0, 0)`` (s is the angle turned).
    """
    av, aw, dav, daw = coeffs
    sd2 = sd * sd
    return av * sd, aw * sd, av * sdd + dav * sd2, aw * sdd + daw * sd2


class HermitePath:
    """Cubic Hermite path between two poses, re-parameterised by arc length.

    ``start`` and ``goal`` are (x m, y m, theta rad). Raises ``ValueError`` for coincident
    positions or a degenerate (cusped) curve.
    """

    def __init__(
        self,
        start: tuple[float, float, float],
        goal: tuple[float, float, float],
        tangent_scale: float = 1.0,
        n_table: int = 4001,
    ) -> None:
        vals = [*start, *goal, tangent_scale]
        if not all(math.isfinite(float(v)) for v in vals):
            raise ValueError(f"HermitePath needs finite poses, got start={start!r}, goal={goal!r}")
        if tangent_scale <= 0:
            raise ValueError(f"HermitePath tangent_scale must be > 0, got {tangent_scale!r}")
        p0, p1 = np.array(start[:2], float), np.array(goal[:2], float)
        chord = float(np.linalg.norm(p1 - p0))
        if chord < 1e-6:
            raise ValueError(
                f"HermitePath: start and goal positions coincide ({start!r}, {goal!r})"
            )
        k = tangent_scale * chord
        m0 = k * np.array([math.cos(start[2]), math.sin(start[2])])
        m1 = k * np.array([math.cos(goal[2]), math.sin(goal[2])])
        # r(u) = c0 + c1 u + c2 u^2 + c3 u^3
        self._c = np.stack([p0, m0, -3 * p0 - 2 * m0 + 3 * p1 - m1, 2 * p0 + m0 - 2 * p1 + m1])
        self.start, self.goal = tuple(map(float, start)), tuple(map(float, goal))
        self.tangent_scale = float(tangent_scale)
        u = np.linspace(0.0, 1.0, n_table)
        d1 = self._deriv(u, 1)
        speed = np.hypot(d1[:, 0], d1[:, 1])
        if speed.min() < 1e-3 * k:
            raise ValueError(f"HermitePath from {start!r} to {goal!r} has a cusp; move the goal")
        # arc length by the trapezoid rule on a fine table (error ~ 1e-8 relative)
        self._u = u
        self._s = np.concatenate([[0.0], np.cumsum(0.5 * (speed[1:] + speed[:-1]) * np.diff(u))])
        self.length = float(self._s[-1])
        raw = np.arctan2(d1[:, 1], d1[:, 0])
        th = np.unwrap(raw)
        th = th - (th[0] - start[2])  # keep the start heading's own branch
        self._theta = th

    @classmethod
    def smoothest(
        cls,
        start: tuple[float, float, float],
        goal: tuple[float, float, float],
        scales: tuple[float, ...] = (0.5, 0.75, 1.0, 1.5, 2.0, 3.0),
    ) -> HermitePath:
        """The Hermite path, over tangent scales, with the smallest peak curvature.

        With the goal behind the start, a fixed tangent scale can bend the cubic into a loop of
        a few cm radius (a near-cusp, where the robot must nearly stop and pivot); trying a few
        tangent lengths avoids that. (The thesis's case is smoothest at scale 1.5; the thesis
        reproduction keeps scale 1.)
        """
        best, best_k = None, math.inf
        for k in scales:
            try:
                p = cls(start, goal, tangent_scale=k)
            except ValueError:
                continue
            g = p.evaluate(np.linspace(0, p.length, 400))
            if not all(np.all(np.isfinite(v)) for v in g.values()):
                continue
            peak = float(np.max(np.abs(g["kappa"])))
            if peak < best_k:
                best, best_k = p, peak
        if best is None:
            raise ValueError(f"no Hermite path from {start!r} to {goal!r} without a cusp")
        return best

    direction = 1  # drives forward along its tangent

    @property
    def key(self) -> tuple:
        """What defines the path (for caching retimings of the same geometry)."""
        return ("hermite", self.start, self.goal, self.tangent_scale)

    def rate_coeffs(self, s: Any, g: dict | None = None):
        """``(a_v, a_w, a_v', a_w')`` at arc lengths ``s`` (see :func:`coeff_rates`)."""
        g = self.evaluate(s) if g is None else g
        one = np.ones_like(g["kappa"])
        return one, g["kappa"], 0.0 * one, g["dkappa_ds"]

    def _deriv(self, u: NDArray[np.float64], order: int) -> NDArray[np.float64]:
        c = self._c
        u = np.asarray(u, dtype=float)[..., None]
        if order == 0:
            return c[0] + u * (c[1] + u * (c[2] + u * c[3]))
        if order == 1:
            return c[1] + u * (2 * c[2] + 3 * u * c[3])
        if order == 2:
            return 2 * c[2] + 6 * u * c[3]
        return 6 * c[3] + 0 * u

    def _speed(self, u: NDArray[np.float64]) -> NDArray[np.float64]:
        d1 = self._deriv(u, 1)
        return np.hypot(d1[..., 0], d1[..., 1])

    def _u_of_s(self, s: Any) -> NDArray[np.float64]:
        """Invert the arc length: table interpolation, then two Newton steps on a Simpson
        estimate of the arc length from the nearest table point (error ~ 1e-12 m)."""
        s = np.clip(np.asarray(s, dtype=float), 0.0, self.length)
        u = np.interp(s, self._s, self._u)
        k = np.clip(np.searchsorted(self._u, u, side="right") - 1, 0, len(self._u) - 2)
        u0, s0 = self._u[k], self._s[k]
        sp0 = self._speed(u0)
        for _ in range(2):
            sp = self._speed(u)
            arc = s0 + (u - u0) * (sp0 + 4 * self._speed(0.5 * (u0 + u)) + sp) / 6
            u = np.clip(u + (s - arc) / sp, 0.0, 1.0)
        return u

    def evaluate(self, s: Any) -> dict[str, NDArray[np.float64]]:
        """At arc lengths ``s``: x, y, theta, kappa (1/m) and dkappa/ds (1/m^2)."""
        u = self._u_of_s(s)
        r = self._deriv(u, 0)
        d1, d2, d3 = self._deriv(u, 1), self._deriv(u, 2), self._deriv(u, 3)
        sp = np.hypot(d1[..., 0], d1[..., 1])
        cross = d1[..., 0] * d2[..., 1] - d1[..., 1] * d2[..., 0]
        dot = d1[..., 0] * d2[..., 0] + d1[..., 1] * d2[..., 1]
        kappa = cross / sp**3
        dcross = d1[..., 0] * d3[..., 1] - d1[..., 1] * d3[..., 0]
        dkappa_du = dcross / sp**3 - 3 * cross * dot / sp**5
        # the table's unwrapped heading, corrected to the exact tangent direction
        approx = np.interp(u, self._u, self._theta)
        exact = np.arctan2(d1[..., 1], d1[..., 0])
        theta = approx + (exact - approx + np.pi) % (2 * np.pi) - np.pi
        return {
            "x": r[..., 0],
            "y": r[..., 1],
            "theta": theta,
            "kappa": kappa,
            "dkappa_ds": dkappa_du / sp,
        }


class ReversedPath:
    """A Hermite path driven backwards: the robot's heading is the tangent's plus pi.

    ``start`` and ``goal`` are robot poses; the underlying tangent path runs from
    ``(x0, y0, th0 + pi)`` to ``(x1, y1, th1 + pi)`` (its smoothest tangent scale). The body
    speed is ``v = -s'`` and the yaw rate ``w = kappa s'`` (the tangent turns as the heading).
    """

    direction = -1

    def __init__(self, start, goal, tangent_scale: float | None = None) -> None:
        flip = (start[0], start[1], start[2] + math.pi), (goal[0], goal[1], goal[2] + math.pi)
        self.base = (
            HermitePath.smoothest(*flip)
            if tangent_scale is None
            else HermitePath(*flip, tangent_scale=tangent_scale)
        )
        self.start, self.goal = tuple(map(float, start)), tuple(map(float, goal))
        self.length = self.base.length

    @property
    def key(self) -> tuple:
        return ("reverse", *self.base.key)

    def evaluate(self, s: Any) -> dict[str, NDArray[np.float64]]:
        g = dict(self.base.evaluate(s))
        g["theta"] = g["theta"] - math.pi
        return g

    def rate_coeffs(self, s: Any, g: dict | None = None):
        g = self.base.evaluate(s) if g is None else g
        one = np.ones_like(g["kappa"])
        return -one, g["kappa"], 0.0 * one, g["dkappa_ds"]


class SpinPath:
    """A turn on the spot by ``angle`` rad (either sign) at ``(x, y)`` from heading ``theta0``.

    The path coordinate s is the angle turned so far (0 .. |angle|), so s' = |w|.
    """

    direction = 0

    def __init__(self, x: float, y: float, theta0: float, angle: float) -> None:
        if not (math.isfinite(angle) and abs(angle) > 0):
            raise ValueError(f"SpinPath needs a finite, non-zero angle, got {angle!r}")
        self.x, self.y, self.theta0, self.angle = float(x), float(y), float(theta0), float(angle)
        self.sign = math.copysign(1.0, angle)
        self.length = abs(self.angle)
        self.start = (self.x, self.y, self.theta0)
        self.goal = (self.x, self.y, self.theta0 + self.angle)

    @property
    def key(self) -> tuple:
        return ("spin", self.length)  # the retiming depends only on the angle turned

    def evaluate(self, s: Any) -> dict[str, NDArray[np.float64]]:
        s = np.clip(np.asarray(s, dtype=float), 0.0, self.length)
        z = 0.0 * s
        return {
            "x": z + self.x,
            "y": z + self.y,
            "theta": self.theta0 + self.sign * s,
            "kappa": z,
            "dkappa_ds": z,
        }

    def rate_coeffs(self, s: Any, g: dict | None = None):
        z = 0.0 * np.asarray(s, dtype=float)
        return z, z + self.sign, z, z


class Timing(Protocol):
    """A timing law s(t) on [0, duration]: ``sample(t) -> (s, s', s'')``."""

    duration: float
    length: float

    def sample(
        self, t: Any
    ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]: ...


@dataclass(frozen=True)
class TrapezoidTiming:
    """Trapezoidal speed profile: accelerate for ``accel_time_s``, cruise, decelerate as long.

    ``v_max = length / (duration - accel_time)``; thesis: 0.5 s ramps, 17 s in all.
    """

    length: float
    duration: float
    accel_time_s: float = 0.5

    def __post_init__(self) -> None:
        if not (self.length > 0 and math.isfinite(self.length)):
            raise ValueError(f"TrapezoidTiming length must be > 0, got {self.length!r}")
        if not (0 < self.accel_time_s <= 0.5 * self.duration) or not math.isfinite(self.duration):
            raise ValueError(
                f"TrapezoidTiming needs 0 < accel_time_s <= duration / 2, got "
                f"accel_time_s={self.accel_time_s!r}, duration={self.duration!r}"
            )

    @property
    def v_max(self) -> float:
        return self.length / (self.duration - self.accel_time_s)

    def sample(self, t: Any):
        t_in = t
        t = np.clip(np.asarray(t, dtype=float), 0.0, self.duration)
        ta, T, vm = self.accel_time_s, self.duration, self.v_max
        a = vm / ta
        s = np.where(
            t < ta,
            0.5 * a * t**2,
            np.where(
                t <= T - ta, 0.5 * vm * ta + vm * (t - ta), self.length - 0.5 * a * (T - t) ** 2
            ),
        )
        sd = np.where(t < ta, a * t, np.where(t <= T - ta, vm, a * (T - t)))
        sdd = np.where(t < ta, a, np.where(t <= T - ta, 0.0, -a))
        # at rest at and after the end (and before the start): no acceleration is fed forward
        t_raw = np.asarray(t_in, dtype=float)
        outside = (t_raw < 0.0) | (t_raw >= T)
        sd = np.where(outside, 0.0, sd)
        sdd = np.where(outside, 0.0, sdd)
        return s, sd, sdd


@dataclass(frozen=True)
class ScaledTiming:
    """Uniform time scaling (5-1..5-4): ``s~(t) = s(eta t)``, duration T / eta."""

    base: Any
    eta: float

    def __post_init__(self) -> None:
        if not (self.eta > 0 and math.isfinite(self.eta)):
            raise ValueError(f"ScaledTiming eta must be > 0, got {self.eta!r}")

    @property
    def duration(self) -> float:
        return self.base.duration / self.eta

    @property
    def length(self) -> float:
        return self.base.length

    def sample(self, t: Any):
        s, sd, sdd = self.base.sample(self.eta * np.asarray(t, dtype=float))
        return s, self.eta * sd, self.eta**2 * sdd


class PhaseTiming:
    """A timing given in the phase plane: speeds ``sd`` at grid points ``s`` (m, m/s).

    Between grid points the path acceleration is constant, ``(sd_{k+1}^2 - sd_k^2) / (2 ds)``, so
    s(t) is piecewise quadratic and exact to sample.
    """

    def __init__(self, s_grid: NDArray[np.float64], sd_grid: NDArray[np.float64]) -> None:
        s_grid = np.asarray(s_grid, dtype=float)
        sd_grid = np.maximum(np.asarray(sd_grid, dtype=float), 0.0)
        if s_grid.ndim != 1 or s_grid.shape != sd_grid.shape or len(s_grid) < 2:
            raise ValueError("PhaseTiming needs matching 1-D grids of at least two points")
        ds = np.diff(s_grid)
        if np.any(ds <= 0):
            raise ValueError("PhaseTiming s grid must increase strictly")
        self.s_grid, self.sd_grid = s_grid, sd_grid
        self.sdd = (sd_grid[1:] ** 2 - sd_grid[:-1] ** 2) / (2 * ds)
        dt = 2 * ds / np.maximum(sd_grid[1:] + sd_grid[:-1], 1e-12)
        self.t_grid = np.concatenate([[0.0], np.cumsum(dt)])
        self.duration = float(self.t_grid[-1])
        self.length = float(s_grid[-1])

    def sample(self, t: Any):
        t = np.clip(np.asarray(t, dtype=float), 0.0, self.duration)
        k = np.clip(np.searchsorted(self.t_grid, t, side="right") - 1, 0, len(self.sdd) - 1)
        tau = t - self.t_grid[k]
        a = self.sdd[k]
        sd = np.maximum(self.sd_grid[k] + a * tau, 0.0)
        s = np.minimum(self.s_grid[k] + self.sd_grid[k] * tau + 0.5 * a * tau**2, self.length)
        return s, sd, a


@dataclass
class Reference:
    """A path and a timing: the reference trajectory, sampled at times ``t``."""

    path: Any  # HermitePath, ReversedPath or SpinPath
    timing: Any

    @property
    def duration(self) -> float:
        return float(self.timing.duration)

    def sample(self, t: Any) -> dict[str, NDArray[np.float64]]:
        """Pose (x, y, theta), v, w, v', w' (SI units) at times ``t`` (s)."""
        s, sd, sdd = self.timing.sample(t)
        g = self.path.evaluate(s)
        v, w, vdot, wdot = coeff_rates(self.path.rate_coeffs(s, g), sd, sdd)
        return {
            "t": np.asarray(t, dtype=float),
            "s": s,
            "x": g["x"],
            "y": g["y"],
            "theta": g["theta"],
            "v": v,
            "w": w,
            "vdot": vdot,
            "wdot": wdot,
        }

    def grid(self, dt: float = 0.001) -> NDArray[np.float64]:
        """A fine time grid over the reference, both ends included."""
        n = max(2, int(math.ceil(self.duration / dt)) + 1)
        return np.linspace(0.0, self.duration, n)


def reference_torques(params: RobotParams, ref: dict[str, NDArray[np.float64]]) -> ContactSolution:
    """Motor torques (and contact forces) the sampled reference needs, by inverse dynamics."""
    return inverse_dynamics(params, ref["v"], ref["w"], ref["vdot"], ref["wdot"])
