"""The thesis's baseline controllers, and a Kanayama tracker, as a user's controller would be.

They see only what an agent sees: the observation, and return an action in [-1, 1]^2 (left,
right), with ``predict(obs, state=None, episode_start=None, deterministic=True) -> (action,
state)`` like a stable-baselines3 model, so benchmarks treat both alike. The per-episode memory
(the planned reference, the step count) lives in the returned ``state``; pass it back, and pass
``state=None`` (or ``episode_start=True``) at an episode's start. What they know besides is the
robot model (``params``) and the control period, as any model-based controller does.

Point to pose (thesis ch. 5): on the first observation, plan a Hermite path from the
dead-reckoned pose to the goal with a trapezoidal speed profile, compute its torques by inverse
dynamics, time-scale it to the torque limit (``scaling``: ``"thesis"`` rule 5-7, ``"uniform"``
feasible, or ``"time_optimal"``), then track it: computed torque (inverse-dynamics feed-forward)
plus the PD law (5-8) on the error of the control point P, l_b ahead of the centre of mass,
through the invertible decoupling matrix (input-output linearisation, thesis 2.3). After the
reference ends, P is regulated to its goal.

Wall following (thesis ch. 4.2): distance and signed angle of the wall from the two left sonars;
the heading is steered to an approach angle proportional to the distance error (clamped), which
makes the distance error a second-order system with natural frequency ``sqrt(k_psi v / L)``;
speed and yaw-rate commands are tracked by computed torque. When the wall is not seen the robot
turns left to find it (thesis case 2 starts with the wall behind it); when the front sonar sees
a wall close ahead (a room's corner) it turns right; when the wall it followed ends (a convex
corner) it goes round the wall's end and onto the next wall by the left-front sonar alone.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..dynamics import inverse_dynamics
from ..params import THESIS_PARAMS, RobotParams
from ..tasks.point_to_pose import PointToPoseTask
from ..tasks.wall_follow import WallFollowTask
from ..trajectories import (
    HermitePath,
    Reference,
    ScalingResult,
    SpinPath,
    TrapezoidTiming,
    scale_reference,
)

__all__ = ["ThesisPointToPose", "KanayamaPointToPose", "PolarPointToPose", "ThesisWallFollow"]

#: observation indices by name (the tasks' layouts)
P2P = PointToPoseTask.layout


def estimated_pose(obs) -> tuple[float, float, float]:
    """The dead-reckoned pose (x m, y m, theta rad) in a point-to-pose observation."""
    return (
        float(obs[P2P["x_est"]]),
        float(obs[P2P["y_est"]]),
        math.atan2(obs[P2P["sin_theta_est"]], obs[P2P["cos_theta_est"]]),
    )


def goal_pose(obs) -> tuple[float, float, float]:
    """The goal pose (x m, y m, theta rad) in a point-to-pose observation."""
    return (float(obs[P2P["goal_x"]]), float(obs[P2P["goal_y"]]), float(obs[P2P["goal_theta"]]))


WF = WallFollowTask.layout


class _Controller:
    """``predict`` for one observation or a batch (then ``state`` is a list, one per env).

    Subclasses are dataclasses with ``params``, ``control_dt`` and ``torque_limit_nm`` fields.
    """

    params: RobotParams
    torque_limit_nm: float | None

    def __post_init__(self) -> None:
        if self.torque_limit_nm is None:
            self.torque_limit_nm = self.params.motor_torque_max_nm

    @classmethod
    def from_env(cls, env, **kwargs):
        """Built with the env's robot model, control period and action scale."""
        u = env.unwrapped
        kwargs.setdefault("params", u.base_params)
        kwargs.setdefault("control_dt", u.control_dt)
        kwargs.setdefault("torque_limit_nm", u.torque_limit_nm)
        return cls(**kwargs)

    def _initial_state(self, obs: np.ndarray) -> dict[str, Any]:
        raise NotImplementedError

    def _act(self, obs: np.ndarray, st: dict[str, Any]) -> np.ndarray:
        raise NotImplementedError

    def predict(self, observation, state=None, episode_start=None, deterministic: bool = True):
        obs = np.asarray(observation, dtype=np.float64)
        if not np.all(np.isfinite(obs)):
            raise ValueError(f"{type(self).__name__}.predict: observation is not finite: {obs!r}")
        if obs.ndim == 1:
            start = episode_start is not None and bool(np.asarray(episode_start).reshape(-1)[0])
            st = self._initial_state(obs) if state is None or start else state
            return self._act(obs, st).astype(np.float32), st
        n = obs.shape[0]
        states: list[Any] = list(state) if state is not None else [None] * n
        starts = np.zeros(n, bool) if episode_start is None else np.asarray(episode_start, bool)
        acts = []
        for i in range(n):
            st = self._initial_state(obs[i]) if states[i] is None or starts[i] else states[i]
            states[i] = st
            acts.append(self._act(obs[i], st))
        return np.stack(acts).astype(np.float32), states

    def __call__(self, observation):
        return self.predict(observation)[0]

    def _command(self, v, w, vdot, wdot) -> np.ndarray:
        """Computed torque: the inverse dynamics of (v', w') at (v, w), as an action in [-1, 1]."""
        sol = inverse_dynamics(self.params, float(v), float(w), float(vdot), float(wdot))
        limit = float(self.torque_limit_nm)  # type: ignore[arg-type]  # set in __post_init__
        a = np.array([sol.tau_left, sol.tau_right], dtype=np.float64) / limit
        return np.clip(a, -1.0, 1.0)


@dataclass
class ThesisPointToPose(_Controller):
    """Plan, time-scale, then computed torque + PD on the control point (thesis 5, 5-8).

    Parameters: ``params`` (robot model, incl. load), ``control_dt`` (s), ``scaling`` method,
    ``duration_s`` of the unscaled reference (default: from ``nominal_speed_m_per_s``),
    ``accel_time_s`` of its trapezoid (0.5 s as the thesis), ``omega_n`` (rad/s) and ``zeta``
    of the PD law, ``torque_fraction`` of the limit the scaled reference may use (1.0 as the
    thesis; less leaves room for the feedback), ``torque_limit_nm`` the env's action scale.
    """

    params: RobotParams = THESIS_PARAMS
    control_dt: float = 0.05
    scaling: str = "thesis"
    duration_s: float | None = None
    accel_time_s: float = 0.5
    nominal_speed_m_per_s: float = 0.5
    omega_n: float = 3.0
    zeta: float = 1.0
    torque_fraction: float = 1.0
    torque_limit_nm: float | None = None
    offset_m: float | None = None
    tangent_scale: float | None = None  # Hermite tangent length / chord; None: smoothest path
    kappa_max: float = 1.5  # 1/m: sharper plans start by turning on the spot to face the goal
    spin_rate_rad_per_s: float = 1.0
    spin_accel_time_s: float = 0.5
    last_plan: ScalingResult | None = field(default=None, repr=False)

    def __post_init__(self) -> None:
        if self.scaling not in ("thesis", "uniform", "time_optimal"):
            raise ValueError(
                f"scaling must be 'thesis', 'uniform' or 'time_optimal', got {self.scaling!r}"
            )
        if not 0 < self.torque_fraction <= 1:
            raise ValueError(f"torque_fraction must be in (0, 1], got {self.torque_fraction!r}")
        super().__post_init__()
        self.b = self.params.half_length_m if self.offset_m is None else self.offset_m
        if self.b <= 0:
            raise ValueError(
                f"offset_m must be > 0 (the decoupling matrix needs it), got {self.b!r}"
            )

    # -- planning ----------------------------------------------------------------------------
    def _path(self, start, goal) -> HermitePath:
        if self.tangent_scale is None:
            return HermitePath.smoothest(tuple(start), tuple(goal))
        return HermitePath(tuple(start), tuple(goal), tangent_scale=self.tangent_scale)

    @staticmethod
    def _peak_curvature(path: HermitePath) -> float:
        return float(np.max(np.abs(path.evaluate(np.linspace(0, path.length, 400))["kappa"])))

    def _spin(self, dth: float) -> TrapezoidTiming:
        ta = self.spin_accel_time_s
        dur = max(abs(dth) / self.spin_rate_rad_per_s + ta, 2 * ta)
        return TrapezoidTiming(max(abs(dth), 1e-9), dur, ta)

    def plan_spins(self, start, goal):
        """Turns on the spot around the path: ``(path start heading, path goal heading,
        first spin or None, last spin or None)``.

        A forward Hermite path to a goal behind the robot, or with an opposed heading, bends
        into a loop of a few cm radius that the thesis's scaling then crawls through. If the
        direct path's peak curvature exceeds ``kappa_max``, the robot first turns on the spot
        to face the goal (trapezoidal yaw profile); if the path from there is still sharper
        than ``kappa_max``, it drives straight to the goal and turns there to the goal heading
        (rotate, drive, rotate: always feasible for a differential drive).
        """
        x0, y0, th0 = start
        direct = self._peak_curvature(self._path(start, goal))
        if direct <= self.kappa_max:
            return th0, goal[2], None, None
        bearing = math.atan2(goal[1] - y0, goal[0] - x0)
        d1 = (bearing - th0 + math.pi) % (2 * math.pi) - math.pi
        turned = self._peak_curvature(self._path((x0, y0, th0 + d1), goal))
        if turned <= self.kappa_max:
            return th0 + d1, goal[2], self._spin(d1), None
        d2 = (goal[2] - (th0 + d1) + math.pi) % (2 * math.pi) - math.pi
        return th0 + d1, th0 + d1, self._spin(d1), self._spin(d2)

    def plan(self, start, goal) -> ScalingResult:
        path = self._path(start, goal)
        ta = self.accel_time_s
        dur = self.duration_s or (path.length / self.nominal_speed_m_per_s + ta)
        ref = Reference(path, TrapezoidTiming(path.length, max(dur, 2 * ta), ta))
        p = self.params
        if self.torque_fraction < 1.0:
            f = self.torque_fraction
            p = p.replace(
                motor_torque_max_nm=f * p.motor_torque_max_nm,
                motor_torque_min_nm=f * p.motor_torque_min_nm,
            )
        # the time-optimal plan also respects the tyres' lateral grip, or the plant skids
        extra = {"grip": True} if self.scaling == "time_optimal" else {}
        try:
            res = scale_reference(p, ref, self.scaling, **extra)
        except ValueError:
            # a path whose phase plane the grid cannot resolve (it would stop on it): fall back
            # to the feasible uniform scaling, then to the thesis rule, and say so on the plan
            for fallback in ("uniform", "thesis"):
                try:
                    res = scale_reference(p, ref, fallback)
                    break
                except ValueError:
                    continue
            else:
                raise
            res.method = f"{self.scaling}->{fallback}"
        self.last_plan = res
        return res

    def _initial_state(self, obs):
        start, goal = estimated_pose(obs), goal_pose(obs)
        h0, h1, spin, spin2 = self.plan_spins(start, goal)
        st = {"k": 0, "start": start, "spin": spin, "spin2": spin2}
        st["spin_sign"] = math.copysign(1.0, h0 - start[2])
        st["spin2_sign"] = math.copysign(1.0, (goal[2] - h1 + math.pi) % (2 * math.pi) - math.pi)
        st["plan"] = self.plan((start[0], start[1], h0), (goal[0], goal[1], h1))
        st["t_path"] = spin.duration if spin is not None else 0.0
        st["t_spin2"] = st["t_path"] + st["plan"].reference.duration
        return st

    # -- tracking ----------------------------------------------------------------------------
    def _reference_at(self, st, t: float):
        """(reference x, y, theta, v, w, v', w'; phase) at time t of the episode's plan."""
        spin = st.get("spin")
        if spin is not None and t < spin.duration:  # turning on the spot
            a, ad, add = (float(q) for q in spin.sample(t))
            sg = st["spin_sign"]
            x0, y0, th0 = st["start"]
            return (x0, y0, th0 + sg * a, 0.0, sg * ad, 0.0, sg * add), "spin"
        ref: Reference = st["plan"].reference
        spin2 = st.get("spin2")
        if spin2 is not None and t >= st["t_spin2"]:  # at the goal: turn to its heading
            r = ref.sample(ref.duration)
            a, ad, add = (float(q) for q in spin2.sample(t - st["t_spin2"]))
            sg = st["spin2_sign"]
            return (
                float(r["x"]),
                float(r["y"]),
                float(r["theta"]) + sg * a,
                0.0,
                sg * ad,
                0.0,
                sg * add,
            ), ("spin" if t < st["t_spin2"] + spin2.duration else "hold")
        t = t - st.get("t_path", 0.0)
        if t >= ref.duration:
            r = ref.sample(ref.duration)
            return (float(r["x"]), float(r["y"]), float(r["theta"]), 0.0, 0.0, 0.0, 0.0), "hold"
        r = ref.sample(t)
        return tuple(float(r[k]) for k in ("x", "y", "theta", "v", "w", "vdot", "wdot")), "path"

    def _act(self, obs, st):
        t = (st["k"] + 0.5) * self.control_dt  # torque held over the coming interval
        st["k"] += 1
        (xr, yr, thr, vr, wr, vdr, wdr), _ = self._reference_at(st, t)
        x, y, th = (
            obs[P2P["x_est"]],
            obs[P2P["y_est"]],
            math.atan2(obs[P2P["sin_theta_est"]], obs[P2P["cos_theta_est"]]),
        )
        v, w = obs[P2P["speed"]], obs[P2P["yaw_rate"]]
        return self._track(xr, yr, thr, vr, wr, vdr, wdr, x, y, th, v, w)

    def _track(self, xr, yr, thr, vr, wr, vdr, wdr, x, y, th, v, w):
        vdot, wdot = point_tracking_accel(
            self.b, self.omega_n, self.zeta, (xr, yr, thr, vr, wr, vdr, wdr), (x, y, th, v, w)
        )
        return self._command(v, w, vdot, wdot)

    def planned_paths(self, st) -> list:
        """The geometric plan this episode drove (turns on the spot and the Hermite path)."""
        out = []
        x0, y0, th0 = st["start"]
        if st.get("spin") is not None:
            out.append(SpinPath(x0, y0, th0, st["spin_sign"] * st["spin"].length))
        path = st["plan"].reference.path
        out.append(path)
        if st.get("spin2") is not None:
            x1, y1, th1 = path.goal
            out.append(SpinPath(x1, y1, th1, st["spin2_sign"] * st["spin2"].length))
        return out


def point_tracking_accel(b, omega_n, zeta, ref, est):
    """(v', w') of computed torque + PD (5-8) on the control point P, ``b`` ahead of the centre
    of mass (``b < 0``: behind it, for driving backwards), through the decoupling matrix.

    ``ref`` = (x, y, theta, v, w, v', w') of the reference, ``est`` = (x, y, theta, v, w).
    """
    xr, yr, thr, vr, wr, vdr, wdr = ref
    x, y, th, v, w = est
    cr, sr, c, s = math.cos(thr), math.sin(thr), math.cos(th), math.sin(th)
    # control point P and its rates, reference and estimate
    pr = (xr + b * cr, yr + b * sr)
    pdr = (vr * cr - b * wr * sr, vr * sr + b * wr * cr)
    pddr = (
        vdr * cr - b * wdr * sr - wr * (vr * sr + b * wr * cr),
        vdr * sr + b * wdr * cr + wr * (vr * cr - b * wr * sr),
    )
    p = (x + b * c, y + b * s)
    pd = (v * c - b * w * s, v * s + b * w * c)
    kp, kd = omega_n**2, 2 * zeta * omega_n
    ax = pddr[0] + kd * (pdr[0] - pd[0]) + kp * (pr[0] - p[0])
    ay = pddr[1] + kd * (pdr[1] - pd[1]) + kp * (pr[1] - p[1])
    # P'' = M(th) (v', w') + w (-v s - b w c, v c - b w s);  M = [[c, -b s], [s, b c]]
    ax -= w * (-v * s - b * w * c)
    ay -= w * (v * c - b * w * s)
    return c * ax + s * ay, (-s * ax + c * ay) / b


@dataclass
class KanayamaPointToPose(ThesisPointToPose):
    """Same plan and scaling; Kanayama's tracking law (1990) on the CoM pose error instead.

    ``v_c = v_r cos e_th + k_x e_x``, ``w_c = w_r + v_r (k_y e_y + k_th sin e_th)`` with the
    errors in the robot frame, then a computed-torque velocity loop with gain ``k_vel`` (1/s).
    A final P regulation on the control point takes over once the reference has ended, where
    Kanayama's law loses authority (v_r = 0).
    """

    k_x: float = 2.0
    k_y: float = 6.0
    k_th: float = 3.0
    k_vel: float = 8.0

    def _act(self, obs, st):
        t = (st["k"] + 0.5) * self.control_dt
        st["k"] += 1
        (xr, yr, thr, vr, wr, vdr, wdr), phase = self._reference_at(st, t)
        x, y, th = (
            obs[P2P["x_est"]],
            obs[P2P["y_est"]],
            math.atan2(obs[P2P["sin_theta_est"]], obs[P2P["cos_theta_est"]]),
        )
        v, w = obs[P2P["speed"]], obs[P2P["yaw_rate"]]
        if phase != "path":  # turning on the spot or holding the goal: P regulation
            return self._track(xr, yr, thr, vr, wr, vdr, wdr, x, y, th, v, w)
        c, s = math.cos(th), math.sin(th)
        ex = c * (xr - x) + s * (yr - y)
        ey = -s * (xr - x) + c * (yr - y)
        eth = (thr - th + math.pi) % (2 * math.pi) - math.pi
        vc = vr * math.cos(eth) + self.k_x * ex
        wc = wr + vr * (self.k_y * ey + self.k_th * math.sin(eth))
        vdot = vdr + self.k_vel * (vc - v)
        wdot = wdr + self.k_vel * (wc - w)
        return self._command(v, w, vdot, wdot)


@dataclass
class ThesisWallFollow(_Controller):
    """Sonar wall following: approach angle from the distance error, computed-torque loops.

    ``target_speed_m_per_s`` cruising speed; ``approach_length_m`` L (approach angle
    ``psi_des = clamp(e / L, +/- max_approach_rad)``); ``k_psi`` (1/s) heading gain;
    ``k_vel`` (1/s) velocity-loop gain; ``accel_limit`` (m/s^2) on the speed command;
    ``corner_turn_radius_m`` for the right turn at a wall ahead. ``filter_sonar`` (default on)
    carries the wall estimate through sonar hold, dropouts and outliers by odometry
    (``sonar_gain``, ``gate_m``, ``gate_rad``, ``gate_updates``, ``hold_lost_s``,
    ``max_error_m``, ``reacquire_m``, ``reacquire_rad``; see :meth:`_wall_estimate`); off, the
    raw pair geometry is used as the thesis does. Round a convex corner (the wall lost after it
    was followed) it turns on a circle about the wall's end until the left-front sonar sees the
    next wall, then steers on that one range (``corner_seen_m``, ``k_corner``; see
    :meth:`_round_corner`). ``sonar_spacing_m`` is the left pair's spacing (``from_env``: the
    env's).
    """

    params: RobotParams = THESIS_PARAMS
    control_dt: float = 0.05
    target_speed_m_per_s: float = 1.0
    approach_length_m: float = 1.0
    max_approach_rad: float = 0.6
    k_psi: float = 2.0
    k_vel: float = 6.0
    accel_limit: float = 1.0
    corner_turn_radius_m: float = 1.0
    search_speed_m_per_s: float = 0.4
    filter_sonar: bool = True
    sonar_gain: float = 0.5
    gate_m: float = 0.25
    gate_rad: float = 0.25
    gate_updates: int = 3
    hold_lost_s: float = 0.4
    max_wall_angle_rad: float = 1.0
    sonar_spacing_m: float = 1.2
    max_error_m: float = 1.0
    reacquire_m: float = 0.1
    reacquire_rad: float = 0.1
    corner_seen_m: float = 1.0
    k_corner: float = 3.0
    torque_limit_nm: float | None = None

    @classmethod
    def from_env(cls, env, **kwargs) -> ThesisWallFollow:
        """As for every controller, plus the env's target speed and sonar spacing."""
        u = env.unwrapped
        kwargs.setdefault(
            "target_speed_m_per_s", getattr(u, "target_speed", cls.target_speed_m_per_s)
        )
        task = getattr(u, "task", None)
        kwargs.setdefault("sonar_spacing_m", getattr(task, "sonar_spacing_m", cls.sonar_spacing_m))
        return super().from_env(env, **kwargs)

    def _initial_state(self, obs):
        return {
            "v_cmd": 0.0,
            "seen": False,
            "turning": False,
            "est": None,  # (e, psi) filtered, or None before the wall is first seen
            "last_raw": None,
            "since_valid_s": math.inf,
            "rejected": 0,
            "near": False,  # the estimate has been within max_error_m of the reference
            "cand": None,  # after a loss: the last fresh reading, carried by odometry
            "cand_n": 0,  # ... and how many fresh readings in a row agreed with it
        }

    def _wall_estimate(self, obs, st) -> tuple[float, float, bool]:
        """(distance error, wall angle, valid) from the sonars, cleaned up (``filter_sonar``).

        Between sonar updates (10 Hz, held in the observation) and through a dropout the
        estimate is carried forward by odometry, ``e' = -v sin(psi)``, ``psi' = w``. A fresh
        reading updates it with gain ``sonar_gain``; one that jumps from the prediction by
        more than ``gate_m`` / ``gate_rad`` is an outlier (a random echo) and is ignored unless
        ``gate_updates`` in a row agree (then the wall really changed: a corner). A pair
        reading steeper than ``max_wall_angle_rad`` is no wall (the front sonar looks past a
        convex corner), nor is one ``max_error_m`` off the reference once the wall has been
        held nearer (a wall seen past a convex corner's end). After ``hold_lost_s`` without a
        valid reading the wall counts as lost; it is found again on ``gate_updates`` fresh
        readings in a row that agree with each other (carried by odometry) within
        ``reacquire_m`` / ``reacquire_rad``, and not while the rear sonar still reads the lost
        wall and the front one another (:meth:`_straddles`).
        """
        e, psi, valid = (
            float(obs[WF["wall_distance_error"]]),
            float(obs[WF["wall_angle"]]),
            bool(obs[WF["wall_seen"]] > 0.5),
        )
        if not self.filter_sonar:
            return e, psi, valid
        v, w, dt = float(obs[WF["speed"]]), float(obs[WF["yaw_rate"]]), self.control_dt
        est = st["est"]
        if est is not None:  # predict by odometry
            est = (est[0] - v * math.sin(est[1]) * dt, est[1] + w * dt)
        raw = (float(obs[WF["sonar_left_front"]]), float(obs[WF["sonar_left_rear"]]))
        fresh = raw != st["last_raw"]
        st["last_raw"] = raw
        # a pair whose wall angle is steeper than max_wall_angle_rad does not see one wall: at a
        # convex corner the front sonar looks past the wall's end (go round it, as if lost)
        valid = valid and abs(psi) <= self.max_wall_angle_rad
        # once the wall has been held near the reference, a pair reading max_error_m or more
        # off it is not that wall (another wall seen past a convex corner's end)
        valid = valid and not (st["near"] and abs(e) > self.max_error_m)
        lost = st["since_valid_s"] > self.hold_lost_s
        if valid and est is not None and lost and self._straddles(obs, est, raw):
            valid = False  # going round a convex corner: the rear sonar still sees the last wall
        if valid and est is not None and lost:
            # re-acquire after a loss only on gate_updates fresh readings that agree with each
            # other (carried by odometry): a pair straddling a convex corner (front sonar on the
            # next wall, rear on the last) changes its angle faster than the robot turns
            cand = st["cand"]
            if cand is not None:
                cand = (cand[0] - v * math.sin(cand[1]) * dt, cand[1] + w * dt)
            if fresh:
                agree = (
                    cand is not None
                    and abs(e - cand[0]) <= self.reacquire_m
                    and abs(psi - cand[1]) <= self.reacquire_rad
                )
                st["cand_n"] = st["cand_n"] + 1 if agree else 1
                cand = (e, psi)
            st["cand"] = cand
            if st["cand_n"] < self.gate_updates:
                valid = False  # not yet: still lost
            else:
                est, st["cand"], st["cand_n"] = (e, psi), None, 0
                st["since_valid_s"], st["rejected"] = 0.0, 0
        elif valid:
            st["since_valid_s"] = 0.0
            st["cand"], st["cand_n"] = None, 0
            if est is None:
                est = (e, psi)
            elif fresh:
                de, dpsi = e - est[0], psi - est[1]
                if abs(de) <= self.gate_m and abs(dpsi) <= self.gate_rad:
                    g = self.sonar_gain
                    est = (est[0] + g * de, est[1] + g * dpsi)
                    st["rejected"] = 0
                else:
                    st["rejected"] += 1
                    if st["rejected"] >= self.gate_updates:
                        est, st["rejected"] = (e, psi), 0
        if not valid:
            st["since_valid_s"] += dt
        if est is not None and abs(est[0]) < self.max_error_m:
            st["near"] = True
        st["est"] = est
        if est is None or st["since_valid_s"] > self.hold_lost_s:
            return 0.0, 0.0, False
        return est[0], est[1], True

    def _straddles(self, obs, est, raw) -> bool:
        """Whether the pair straddles a corner: the rear sonar still reads the wall of the
        estimate (carried by odometry) while the front one reads another.

        Each sonar's range predicted from the estimate is its perpendicular distance to that
        wall, ``d_ref + e -/+ x_s sin(psi) - l_a cos(psi)`` (front / rear, ``x_s`` half the
        pair's spacing), the model :func:`wmr_gym.sensors.wall_geometry_from_pair` inverts.
        Past ``max_wall_angle_rad`` the old wall is out of the sonars' sight: no test.
        """
        e, psi = est
        if abs(psi) > self.max_wall_angle_rad:
            return False
        d = float(obs[WF["reference_distance"]]) + e
        xs, la = 0.5 * self.sonar_spacing_m, self.params.half_track_m
        front = d - xs * math.sin(psi) - la * math.cos(psi)
        rear = d + xs * math.sin(psi) - la * math.cos(psi)
        return abs(raw[1] - rear) <= self.gate_m < abs(raw[0] - front)

    def _round_corner(self, obs, v_des: float, d_ref: float) -> float:
        """Yaw rate going round a convex corner (the wall was followed, then lost).

        The robot turns left on a circle of radius ``d_ref`` about the wall's end, as long as
        the left-front sonar sees nothing within ``corner_seen_m`` of the range it reads on
        the reference line parallel to a wall, ``r_ref = d_ref - l_a``. Once it sees the next
        wall, it steers on that single range, ``w = k_corner (r - r_ref)`` (clamped to the
        circle's rate either way): on the circle about the corner, gamma short of parallel to
        the next wall, the sonar's axis meets that wall at ``r_ref + x_s tan(gamma)`` (``x_s``
        the sonar's mount ahead of the centre of mass), so the turn ends parallel to the next
        wall at the reference distance, whatever the corner's angle. After it the same law
        holds the line (``r - r_ref ~ e - x_s psi``, so ``e'' + k x_s e' + k v e = 0``, stable)
        until the rear sonar, ``x_s`` behind the centre of mass, has passed the corner and the
        pair takes over. An open-ended circle would turn on into the next wall before that.
        """
        w_circle = v_des / d_ref
        r = float(obs[WF["sonar_left_front"]])
        r_ref = d_ref - self.params.half_track_m
        if r >= r_ref + self.corner_seen_m:
            return w_circle
        return max(-w_circle, min(w_circle, self.k_corner * (r - r_ref)))

    def _act(self, obs, st):
        front = obs[WF["sonar_front"]]
        e, psi, valid = self._wall_estimate(obs, st)
        v, w = obs[WF["speed"]], obs[WF["yaw_rate"]]
        d_ref = obs[WF["reference_distance"]]
        st["seen"] = st["seen"] or valid
        f_turn = d_ref + self.corner_turn_radius_m - self.params.half_length_m + 0.3
        if front < f_turn or (st["turning"] and front < f_turn + 1.0):
            st["turning"] = True
            v_des = 0.6 * self.target_speed_m_per_s
            w_des = -v_des / self.corner_turn_radius_m
        elif valid:
            st["turning"] = False
            v_des = self.target_speed_m_per_s
            psi_des = max(
                -self.max_approach_rad, min(self.max_approach_rad, e / self.approach_length_m)
            )
            w_des = self.k_psi * (psi_des - psi)
        elif st["seen"]:
            st["turning"] = False
            v_des = self.target_speed_m_per_s * 0.6
            w_des = self._round_corner(obs, v_des, d_ref)
        else:
            st["turning"] = False
            # not seen yet: turn left on the spot-ish to find it
            v_des = self.search_speed_m_per_s
            w_des = v_des / 0.6
        dv = self.accel_limit * self.control_dt
        st["v_cmd"] = min(max(v_des, st["v_cmd"] - dv), st["v_cmd"] + dv)
        vdot = self.k_vel * (st["v_cmd"] - v)
        wdot = self.k_vel * (w_des - w)
        return self._command(v, w, vdot, wdot)


@dataclass
class PolarPointToPose(_Controller):
    """A pose regulator in polar coordinates (Aicardi et al. 1995; Siegwart & Nourbakhsh 3.6).

    ``rho`` the distance to the goal, ``alpha`` its bearing from the heading, ``beta`` the goal
    heading seen from the line of sight: ``v = k_rho rho cos(alpha)`` (driving backwards when
    the goal is behind), ``w = k_alpha alpha + k_beta beta``, speed capped at ``v_max``; a
    computed-torque loop (gain ``k_vel``) tracks (v, w). No plan and no memory: the action is a
    function of the observation alone (a Markov policy, unlike the thesis's time-indexed
    reference tracking), which is also what makes it a demonstrator for learning.
    """

    params: RobotParams = THESIS_PARAMS
    control_dt: float = 0.05
    k_rho: float = 0.8
    k_alpha: float = 2.5
    k_beta: float = -1.0
    v_max: float = 1.5
    w_max: float = 1.5
    k_vel: float = 5.0
    torque_limit_nm: float | None = None

    def _initial_state(self, obs):
        return {}

    def _act(self, obs, st):
        gx, gy = obs[P2P["goal_x_robot"]], obs[P2P["goal_y_robot"]]  # goal in the robot frame
        eth = math.atan2(
            obs[P2P["sin_heading_error"]], obs[P2P["cos_heading_error"]]
        )  # goal heading - heading
        v, w = obs[P2P["speed"]], obs[P2P["yaw_rate"]]
        rho = math.hypot(gx, gy)
        alpha = math.atan2(gy, gx)
        direction = 1.0
        if abs(alpha) > math.pi / 2:  # the goal is behind: drive backwards towards it
            direction = -1.0
            alpha -= math.copysign(math.pi, alpha)  # the bearing seen from the rear
        beta = (eth - alpha + math.pi) % (2 * math.pi) - math.pi
        v_des = direction * min(self.k_rho * rho, self.v_max) * abs(math.cos(alpha))
        w_des = max(-self.w_max, min(self.w_max, self.k_alpha * alpha + self.k_beta * beta))
        vdot = self.k_vel * (v_des - v)
        wdot = self.k_vel * (w_des - w)
        return self._command(v, w, vdot, wdot)
