"""A point-to-pose baseline that tracks a time-optimal plan (``baseline:time_optimal``).

On the first observation it builds the plan families of :mod:`wmr_gym.trajectories.plans`
(forward or reverse Hermite paths, turns on the spot, straight lines) from the dead-reckoned
start to the goal, retimes each time-optimally within ``margin`` x the motor torque limits and
``margin`` x the tyres' lateral grip, with every normal load >= 0 (no castor lifts; the rest is
left to the feedback), and drives the fastest.
Tracking is the thesis's: inverse-dynamics feed-forward plus PD on the control point
(``b`` ahead of the centre of mass; ``b`` behind it while backing up, so the heading's internal
dynamics stay stable). After the plan, a **hold** regulates the remaining position error along
the heading and the heading itself (both second order, ``hold_omega_n``).

The thesis's own method (Hermite path, trapezoid, eta^2 rule or feasible uniform eta) is
:class:`~wmr_gym.controllers.baseline.ThesisPointToPose`, unchanged; this class is the
improvement beside it. ``margin`` was chosen by ``python -m benchmarks.margin_sweep``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..dynamics import inverse_dynamics
from ..params import THESIS_PARAMS, RobotParams
from ..tasks.point_to_pose import PointToPoseTask
from ..trajectories import FAMILIES, Plan, ReversedPath, SpinPath, task_bound
from .baseline import _Controller, estimated_pose, goal_pose, point_tracking_accel

__all__ = ["TimeOptimalPointToPose", "DEFAULT_MARGIN"]

#: observation indices by name (the tasks' layouts)
P2P = PointToPoseTask.layout

#: fraction of the torque limit and the tyre grip the plan may use (``benchmarks.margin_sweep``)
DEFAULT_MARGIN = 0.95


@dataclass
class TimeOptimalPointToPose(_Controller):
    """Track the fastest of the plan families, retimed within ``margin`` of the limits.

    Parameters: ``params`` (robot model), ``control_dt`` (s), ``margin`` in (0, 1] (torque and
    grip fraction for the plan), ``families`` to plan over, ``omega_n`` (rad/s) and ``zeta`` of
    the PD law on the control point, ``offset_m`` its distance from the centre of mass
    (default l_b), ``spin_omega_n`` (rad/s) of the heading PD while turning on the spot,
    ``hold_omega_n`` (rad/s) of the final hold, ``pose_delay_s`` how far the dead-reckoned
    pose lags the motion (half the plant's physics step, set by ``from_env``), ``torque_limit_nm`` the action
    scale.
    """

    params: RobotParams = THESIS_PARAMS
    control_dt: float = 0.05
    margin: float = DEFAULT_MARGIN
    families: tuple[str, ...] = FAMILIES
    omega_n: float = 4.0
    zeta: float = 1.0
    offset_m: float | None = None
    hold_omega_n: float = 4.0
    spin_omega_n: float = 6.0
    pose_delay_s: float = 0.005
    tangent_scale: float | None = None  # Hermite tangent length / chord; None: smoothest
    torque_limit_nm: float | None = None
    last_plan: Plan | None = field(default=None, repr=False)

    def __post_init__(self) -> None:
        if not 0 < self.margin <= 1:
            raise ValueError(f"margin must be in (0, 1], got {self.margin!r}")
        unknown = set(self.families) - set(FAMILIES)
        if unknown or not self.families:
            raise ValueError(f"families must be a non-empty subset of {FAMILIES}, got {unknown}")
        super().__post_init__()
        self.b = self.params.half_length_m if self.offset_m is None else self.offset_m
        if self.b <= 0:
            raise ValueError(f"offset_m must be > 0, got {self.b!r}")

    _n_avg = 5  # samples of the reference torque averaged over a control interval

    @classmethod
    def from_env(cls, env, **kwargs):
        """As every controller, plus the pose lag of the env's physics step."""
        kwargs.setdefault("pose_delay_s", 0.5 * float(env.unwrapped.physics_dt))
        return super().from_env(env, **kwargs)

    def _torque(self, v, w, vdot, wdot) -> np.ndarray:
        sol = inverse_dynamics(self.params, float(v), float(w), float(vdot), float(wdot))
        return np.array([sol.tau_left, sol.tau_right], dtype=np.float64)

    def _allocate(self, u: np.ndarray, yaw_first: bool) -> np.ndarray:
        """Torques (left, right; N m) to actions within the limit. Where they exceed it, the
        turning (differential) part is kept first when turning on the spot, else both parts
        are scaled back together (the direction of the command kept)."""
        lim = float(self.torque_limit_nm)  # type: ignore[arg-type]  # set in __post_init__
        a = u / lim
        peak = float(np.max(np.abs(a)))
        if peak <= 1.0:
            return a
        if yaw_first:
            d = float(np.clip(0.5 * (a[1] - a[0]), -1.0, 1.0))
            c = float(np.clip(0.5 * (a[1] + a[0]), -(1 - abs(d)), 1 - abs(d)))
            return np.array([c - d, c + d])
        return a / peak

    def plan(self, start, goal) -> Plan:
        """The fastest family's plan within the margin (torque and grip), with every normal
        load >= 0."""
        bound = task_bound(
            self.params,
            start,
            goal,
            families=self.families,
            margin=self.margin,
            grip_fraction=self.margin,
            tangent_scale=self.tangent_scale,
            support=True,  # every normal load >= 0: no castor lifts (issue 13)
        )
        assert bound.plan is not None
        self.last_plan = bound.plan
        return bound.plan

    def planned_paths(self, st) -> list:
        """The geometric plan this episode drove."""
        return st["plan"].paths

    def _initial_state(self, obs):
        start, goal = estimated_pose(obs), goal_pose(obs)
        return {"k": 0, "goal": goal, "plan": self.plan(start, goal)}

    def _act(self, obs, st):
        t = (st["k"] + 0.5) * self.control_dt  # torque held over the coming interval
        st["k"] += 1
        plan: Plan = st["plan"]
        x, y, th = (
            float(obs[P2P["x_est"]]),
            float(obs[P2P["y_est"]]),
            math.atan2(obs[P2P["sin_theta_est"]], obs[P2P["cos_theta_est"]]),
        )
        v, w = float(obs[P2P["speed"]]), float(obs[P2P["yaw_rate"]])
        t0 = t - 0.5 * self.control_dt  # now: the start of the coming interval
        if t0 < plan.duration:
            ref, k = plan.sample(t0)
            # the encoders' rates are means over the last interval (half a period old): bring
            # them forward by the reference's own change over that half period
            lag, _ = plan.sample(max(t0 - 0.5 * self.control_dt, 0.0))
            v, w = v + ref[3] - lag[3], w + ref[4] - lag[4]
            path = plan.paths[k]
            # the pose lags the motion by pose_delay_s (the plant moves, and the encoders count,
            # with each physics step's previous velocity): compare it with the reference as
            # it was that long ago, or the feedback pushes harder the faster the robot goes
            old, _ = plan.sample(max(t0 - self.pose_delay_s, 0.0))
            ref = (*old[:3], *ref[3:])
            if isinstance(path, SpinPath):
                # turning on the spot: heading PD (and the position along the heading held);
                # the control point, swinging round at b w, would couple the two
                xr, yr, thr, vr, wr, vdr, wdr = ref
                wn = self.spin_omega_n
                ex = math.cos(th) * (xr - x) + math.sin(th) * (yr - y)
                eth = (thr - th + math.pi) % (2 * math.pi) - math.pi
                vdot = vdr + 2 * wn * (vr - v) + wn * wn * ex
                wdot = wdr + 2 * wn * (wr - w) + wn * wn * eth
            else:
                b = -self.b if isinstance(path, ReversedPath) else self.b
                vdot, wdot = point_tracking_accel(b, self.omega_n, self.zeta, ref, (x, y, th, v, w))
            # feed-forward: the reference's torque averaged over the coming interval (the torque
            # is held for it, so a bang-bang switch inside it is fed forward in proportion),
            # plus the feedback's change of torque at the estimated state
            ff = np.zeros(2)
            for tq in t0 + self.control_dt * (np.arange(self._n_avg) + 0.5) / self._n_avg:
                r, _ = plan.sample(float(tq))
                ff += self._torque(*r[3:])
            ff /= self._n_avg
            u = ff + self._torque(v, w, vdot, wdot) - self._torque(*ref[3:])
            return self._allocate(u, yaw_first=isinstance(path, SpinPath))
        wn = self.hold_omega_n
        # hold: position error along the heading and the heading error, both to zero
        gx, gy, gth = st["goal"]
        ref, _ = plan.sample(plan.duration)
        thr = ref[2]  # the plan's final heading (= the goal's, on its own branch)
        ex = math.cos(th) * (gx - x) + math.sin(th) * (gy - y)
        eth = (thr - th + math.pi) % (2 * math.pi) - math.pi
        wn = self.hold_omega_n
        vdot = wn * wn * ex - 2 * wn * v
        wdot = wn * wn * eth - 2 * wn * w
        return self._command(v, w, vdot, wdot)
