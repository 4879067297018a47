"""A point-to-pose baseline that tracks a time-optimal plan (``baseline:time_optimal``).

On the first observation it builds the plan families of :mod:`wmr_gym.trajectories.plans`
(forward or reverse Hermite paths, turns on the spot, straight lines) from the dead-reckoned
start to the goal, retimes each time-optimally within ``margin`` x the motor torque limits and
``margin`` x the tyres' lateral grip (the rest is left to the feedback), and drives the fastest.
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
from ..trajectories import FAMILIES, Plan, ReversedPath, task_bound
from .baseline import _Controller, point_tracking_accel

__all__ = ["TimeOptimalPointToPose", "DEFAULT_MARGIN"]

#: fraction of the torque limit and the tyre grip the plan may use (``benchmarks.margin_sweep``)
DEFAULT_MARGIN = 0.85


@dataclass
class TimeOptimalPointToPose(_Controller):
    """Track the fastest of the plan families, retimed within ``margin`` of the limits.

    Parameters: ``params`` (robot model), ``control_dt`` (s), ``margin`` in (0, 1] (torque and
    grip fraction for the plan), ``families`` to plan over, ``omega_n`` (rad/s) and ``zeta`` of
    the PD law on the control point, ``offset_m`` its distance from the centre of mass
    (default l_b), ``hold_omega_n`` (rad/s) of the final hold, ``torque_limit_nm`` the action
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

    def _torque(self, v, w, vdot, wdot) -> np.ndarray:
        sol = inverse_dynamics(self.params, float(v), float(w), float(vdot), float(wdot))
        return np.array([sol.tau_left, sol.tau_right], dtype=np.float64)

    def plan(self, start, goal) -> Plan:
        """The fastest family's plan within the margin (torque and grip)."""
        bound = task_bound(
            self.params,
            start,
            goal,
            families=self.families,
            margin=self.margin,
            grip_fraction=self.margin,
        )
        assert bound.plan is not None
        self.last_plan = bound.plan
        return bound.plan

    def planned_paths(self, st) -> list:
        """The geometric plan this episode drove."""
        return st["plan"].paths

    def _initial_state(self, obs):
        start = (float(obs[7]), float(obs[8]), math.atan2(obs[10], obs[9]))
        goal = (float(obs[11]), float(obs[12]), float(obs[13]))
        return {"k": 0, "goal": goal, "plan": self.plan(start, goal)}

    def _act(self, obs, st):
        t = (st["k"] + 0.5) * self.control_dt  # torque held over the coming interval
        st["k"] += 1
        plan: Plan = st["plan"]
        x, y, th = float(obs[7]), float(obs[8]), math.atan2(obs[10], obs[9])
        v, w = float(obs[5]), float(obs[6])
        t0 = t - 0.5 * self.control_dt  # now: the start of the coming interval
        if t0 < plan.duration:
            ref, k = plan.sample(t0)
            # the encoders' rates are means over the last interval (half a period old): bring
            # them forward by the reference's own change over that half period
            lag, _ = plan.sample(max(t0 - 0.5 * self.control_dt, 0.0))
            v, w = v + ref[3] - lag[3], w + ref[4] - lag[4]
            b = -self.b if isinstance(plan.paths[k], ReversedPath) else self.b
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
            return np.clip(u / float(self.torque_limit_nm), -1.0, 1.0)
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
