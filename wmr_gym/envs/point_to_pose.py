"""WMRPointToPose-v0: drive to a goal pose and stop there."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from gymnasium import spaces

from ..params import RobotParams
from ..sensors import SonarSpec
from ..world import open_floor
from .base import WMRBaseEnv, _finite, wrap_angle

#: The thesis's point-to-pose cases (SPEC 7).
THESIS_CASES: dict[str, dict[str, Any]] = {
    "thesis": {"start": (0.0, 0.0, 0.0), "goal": (1.5, 7.0, math.radians(90.0)), "load_kg": 0.0},
    "thesis_load": {
        "start": (0.0, 0.0, 0.0),
        "goal": (1.5, 7.0, math.radians(90.0)),
        "load_kg": 20.0,
    },
}

ARENA_HALF_SIZE_M = 15.0


class WMRPointToPoseEnv(WMRBaseEnv):
    """Reach a goal pose (x, y, theta) and stop (thesis ch. 5-6, point to pose).

    ## Description
    The thesis's torque-limited robot on an open floor (a 30 m square arena walled all round).
    The robot knows its pose only by dead reckoning from its wheel encoders (thesis ch. 4.1);
    the goal is given in the world frame. Success is being within ``position_tolerance_m`` and
    ``heading_tolerance_deg`` of the goal and (nearly) at rest. ``reset(options={"case":
    "thesis"})`` selects the thesis's case, (0, 0, 0 deg) to (1.5 m, 7 m, 90 deg), and
    ``"thesis_load"`` the same with the 20 kg load.

    ## Action Space
    ``Box(-1, 1, (2,), float32)``: left and right motor torque as a fraction of
    ``torque_limit_nm``. Values outside [-1, 1] are clipped.

    ## Observation Space
    ``Box(low, high, (16,), float32)``, from the dead-reckoned estimate (never the true pose):

    | Num | Observation                                    | Min | Max | Unit  |
    |-----|------------------------------------------------|-----|-----|-------|
    | 0   | goal x in the robot frame (ahead)              | -40 | 40  | m     |
    | 1   | goal y in the robot frame (left)               | -40 | 40  | m     |
    | 2   | cos of the heading error (goal - estimate)     | -1  | 1   | -     |
    | 3   | sin of the heading error                       | -1  | 1   | -     |
    | 4   | distance to the goal                           | 0   | 60  | m     |
    | 5   | speed v from the encoders                      | -40 | 40  | m/s   |
    | 6   | yaw rate w from the encoders                   | -40 | 40  | rad/s |
    | 7   | estimated x                                    | -20 | 20  | m     |
    | 8   | estimated y                                    | -20 | 20  | m     |
    | 9   | cos of the estimated heading                   | -1  | 1   | -     |
    | 10  | sin of the estimated heading                   | -1  | 1   | -     |
    | 11  | goal x                                         | -20 | 20  | m     |
    | 12  | goal y                                         | -20 | 20  | m     |
    | 13  | goal heading                                   | -pi | pi  | rad   |
    | 14  | previous action, left                          | -1  | 1   | -     |
    | 15  | previous action, right                         | -1  | 1   | -     |

    ## Rewards
    Per control step, the sum of named terms (``info["reward_terms"]``), from the true state:

    * ``approach``: potential-based shaping (Ng et al. 1999), the increase this step of
      ``Phi = -(d + n(d) (0.5 |heading error| + 0.2 |v|))`` with ``n(d) = clip(1 - d / 2 m, 0, 1)``:
      closing the distance, and within 2 m of the goal turning to its heading and slowing down
      (units: m, m/rad, m per m/s); it cannot change which policy is optimal;
    * ``torque``: ``-mean(action^2) * control_dt`` (weight 0.05);
    * ``time``: ``-0.1 * control_dt``;
    * ``collision``: -10 on touching a wall (ends the episode);
    * ``success``: +10 on success (ends the episode).

    ## Starting State
    Random: start uniform in [-3, 3] m squared with uniform heading, at rest; goal 3-8 m away in
    a uniform direction with uniform heading. Thesis cases as in SPEC 7.

    ## Episode End
    Terminated on success (position error < ``position_tolerance_m``, default 0.15 m; heading
    error < ``heading_tolerance_deg``, default 10 deg; |v| < 0.1 m/s and |w| < 0.2 rad/s) or on
    collision. Truncated by ``max_episode_steps`` (default 600 steps, 30 s).

    ## Arguments
    ``position_tolerance_m``, ``heading_tolerance_deg``, plus the options of
    :mod:`wmr_gym.envs.base`.

    ## Version History
    * v0: initial release.
    """

    reset_option_names = frozenset({"case", "start_pose", "goal_pose"})

    def __init__(
        self,
        render_mode: str | None = None,
        *,
        position_tolerance_m: float = 0.15,
        heading_tolerance_deg: float = 10.0,
        **kwargs: Any,
    ) -> None:
        super().__init__(render_mode, **kwargs)
        self.position_tolerance_m = _finite("position_tolerance_m", position_tolerance_m, 1e-3, 5.0)
        self.heading_tolerance_rad = math.radians(
            _finite("heading_tolerance_deg", heading_tolerance_deg, 0.01, 180.0)
        )
        high = np.array(
            [40, 40, 1, 1, 60, 40, 40, 20, 20, 1, 1, 20, 20, np.pi, 1, 1], dtype=np.float32
        )
        low = -high
        low[4] = 0.0
        self.observation_space = spaces.Box(low, high, dtype=np.float32)
        self._obs_low, self._obs_high = low, high

    def _sonar_specs(self, params: RobotParams) -> tuple[SonarSpec, ...]:
        return ()

    def _task_reset(self, options: dict[str, Any]):
        rng = self.np_random
        case = options.get("case")
        load = None
        if case is not None:
            if case not in THESIS_CASES:
                raise ValueError(
                    f"reset option case must be one of {sorted(THESIS_CASES)}, got {case!r}"
                )
            start, goal = THESIS_CASES[case]["start"], THESIS_CASES[case]["goal"]
            load = THESIS_CASES[case]["load_kg"]
        else:
            sx, sy = rng.uniform(-3.0, 3.0, size=2)
            sth = rng.uniform(-math.pi, math.pi)
            r, phi = rng.uniform(3.0, 8.0), rng.uniform(-math.pi, math.pi)
            start = (float(sx), float(sy), float(sth))
            goal = (
                float(sx + r * math.cos(phi)),
                float(sy + r * math.sin(phi)),
                float(rng.uniform(-math.pi, math.pi)),
            )
        for key in ("start_pose", "goal_pose"):
            if key in options:
                val = options[key]
                if len(val) != 3:
                    raise ValueError(f"reset option {key} must be (x, y, theta), got {val!r}")
                val = tuple(
                    _finite(key, v, -ARENA_HALF_SIZE_M + 1, ARENA_HALF_SIZE_M - 1) for v in val[:2]
                ) + (_finite(key, val[2]),)
                if key == "start_pose":
                    start = val
                else:
                    goal = val
        self.goal = tuple(float(g) for g in goal)
        return (
            open_floor(ARENA_HALF_SIZE_M),
            start,
            load,
            {"case": case, "goal": np.array(self.goal)},
        )

    def _after_reset(self) -> None:
        d, eth = self._errors()
        self.phi_prev = self._potential(d, eth, self.plant.v_m_per_s)

    def _errors(self) -> tuple[float, float]:
        """(position error m, heading error rad) from the true pose."""
        x, y, th = self.plant.pose
        gx, gy, gth = self.goal
        return math.hypot(gx - x, gy - y), wrap_angle(gth - th)

    def _observation(self) -> np.ndarray:
        x, y, th = self.encoders.pose
        gx, gy, gth = self.goal
        c, s = math.cos(th), math.sin(th)
        dx, dy = gx - x, gy - y
        eth = wrap_angle(gth - th)
        v, w = self.encoders.body_rates()
        obs = np.array(
            [
                c * dx + s * dy,
                -s * dx + c * dy,
                math.cos(eth),
                math.sin(eth),
                math.hypot(dx, dy),
                v,
                w,
                x,
                y,
                c,
                s,
                gx,
                gy,
                wrap_angle(gth),
                *self.last_action,
            ],
            dtype=np.float32,
        )
        return np.clip(obs, self._obs_low, self._obs_high)

    def _potential(self, d: float, eth: float, v: float) -> float:
        """Shaping potential: distance, and within 2 m heading error and speed (m-equivalents)."""
        near = min(max(1.0 - d / 2.0, 0.0), 1.0)
        return -(d + near * (0.5 * abs(eth) + 0.2 * abs(v)))

    def _task_step(self):
        dt = self.control_dt
        d, eth = self._errors()
        v, w = self.plant.v_m_per_s, self.plant.w_rad_per_s
        a = self.last_action
        phi = self._potential(d, eth, v)
        terms = {
            "approach": phi - self.phi_prev,
            "torque": -0.05 * float(np.mean(a * a)) * dt,
            "time": -0.1 * dt,
            "collision": 0.0,
            "success": 0.0,
        }
        self.phi_prev = phi
        success = bool(
            d < self.position_tolerance_m
            and abs(eth) < self.heading_tolerance_rad
            and abs(v) < 0.1
            and abs(w) < 0.2
            and not self.plant.in_contact
        )
        terminated = success
        if self.plant.in_contact:
            terms["collision"] = -10.0
            terminated = True
        if success:
            terms["success"] = 10.0
        return sum(terms.values()), terms, terminated, success

    def _info(self, terms):
        info = super()._info(terms)
        if self.plant is not None and hasattr(self, "goal"):
            d, eth = self._errors()
            info.update(position_error_m=d, heading_error_rad=eth, goal=np.array(self.goal))
        return info
