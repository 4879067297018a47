"""Point to pose: drive to a goal pose (x, y, theta) and stop there (thesis ch. 5-6)."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

import numpy as np

from ..world import open_floor
from .base import (
    RATE_BOUND,
    Episode,
    ObsField,
    ObsLayout,
    Overlay,
    StepResult,
    Task,
    finite_option,
)

if TYPE_CHECKING:
    from ..envs.core import Sim

__all__ = [
    "PointToPoseTask",
    "THESIS_CASES",
    "ARENA_HALF_SIZE_M",
    "SKID_WEIGHT",
    "HEADING_RADIUS_V2_M",
]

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
#: reward per second of lateral skid (the -v2 default of option ``skid_weight``; -v1 has 0): a
#: skid moves the robot where its encoders cannot see, so dead reckoning goes wrong
SKID_WEIGHT = 5.0
#: option ``heading_radius_m`` of -v1 and -v2: their shaping counts the heading error only
#: within 2 m of the goal (-v3: at every distance, ``inf``)
HEADING_RADIUS_V2_M = 2.0


def wrap_angle(a):
    """Wrap to [-pi, pi) (floats or arrays)."""
    return (a + math.pi) % (2 * math.pi) - math.pi


class PointToPoseTask(Task):
    """Reach a goal pose within ``position_tolerance_m`` and ``heading_tolerance_deg`` and stop
    (|v| < 0.1 m/s, |w| < 0.2 rad/s); the robot knows its pose by dead reckoning only."""

    layout = ObsLayout(
        (
            ObsField("goal_x_robot", "goal x in the robot frame (ahead)", -40, 40, "m"),
            ObsField("goal_y_robot", "goal y in the robot frame (left)", -40, 40, "m"),
            ObsField("cos_heading_error", "cos of the heading error (goal - estimate)", -1, 1),
            ObsField("sin_heading_error", "sin of the heading error", -1, 1),
            ObsField("goal_distance", "distance to the goal", 0, 60, "m"),
            # bounds that every accepted robot respects (envs.core.check_rate_bounds)
            ObsField("speed", "speed v from the encoders", -RATE_BOUND, RATE_BOUND, "m/s"),
            ObsField("yaw_rate", "yaw rate w from the encoders", -RATE_BOUND, RATE_BOUND, "rad/s"),
            ObsField("x_est", "estimated x", -20, 20, "m"),
            ObsField("y_est", "estimated y", -20, 20, "m"),
            ObsField("cos_theta_est", "cos of the estimated heading", -1, 1),
            ObsField("sin_theta_est", "sin of the estimated heading", -1, 1),
            ObsField("goal_x", "goal x", -20, 20, "m"),
            ObsField("goal_y", "goal y", -20, 20, "m"),
            ObsField("goal_theta", "goal heading", -math.pi, math.pi, "rad"),
            ObsField("last_action_left", "previous action, left", -1, 1),
            ObsField("last_action_right", "previous action, right", -1, 1),
        )
    )
    REWARD_WEIGHTS = {
        "approach": 1.0,
        "torque": 0.05,
        "time": 0.1,
        "skid": SKID_WEIGHT,  # -v2 (option skid_weight; -v1: 0)
        "collision": 10.0,
        "success": 10.0,
    }
    reset_option_names = frozenset({"case", "start_pose", "goal_pose"})
    cases = THESIS_CASES
    metric_keys = ("position_error_m", "heading_error_rad", None)
    scalar_ok = True

    def __init__(
        self,
        n: int = 1,
        *,
        position_tolerance_m: float = 0.15,
        heading_tolerance_deg: float = 10.0,
        skid_weight: float = SKID_WEIGHT,
        heading_radius_m: float = math.inf,
    ) -> None:
        super().__init__(n)
        self.heading_radius_m = (
            math.inf
            if heading_radius_m == math.inf and not isinstance(heading_radius_m, bool)
            else finite_option("heading_radius_m", heading_radius_m, 0.1, 1e3)
        )
        if "skid" in self.reward_weights:  # (the goal-conditioned task has its own rewards)
            self.reward_weights["skid"] = finite_option("skid_weight", skid_weight, 0.0, 1e3)
        self.position_tolerance_m = finite_option(
            "position_tolerance_m", position_tolerance_m, 1e-3, 5.0
        )
        self.heading_tolerance_rad = math.radians(
            finite_option("heading_tolerance_deg", heading_tolerance_deg, 0.01, 180.0)
        )
        self.goal = np.zeros((n, 3))
        self.phi_prev = np.zeros(n)
        self.case: list[str | None] = [None] * n

    # --- episode --------------------------------------------------------------------------------
    def draw_episode(self, i: int, rng: np.random.Generator, options: dict[str, Any]) -> Episode:
        case = options.get("case")
        load = None
        if case is not None:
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
        bound = ARENA_HALF_SIZE_M - 1
        if "start_pose" in options:
            start = self.pose_option("start_pose", options["start_pose"], bound)
        if "goal_pose" in options:
            goal = self.pose_option("goal_pose", options["goal_pose"], bound)
        goal = tuple(float(g) for g in goal)
        return Episode(
            world=open_floor(ARENA_HALF_SIZE_M),
            start=(float(start[0]), float(start[1]), float(start[2])),
            load_kg=load,
            data={"goal": goal, "case": case},
            info={"case": case, "goal": np.array(goal)},
        )

    def begin(self, i: int, episode: Episode, sim: Sim) -> None:
        self.goal[i] = episode.data["goal"]
        self.case[i] = episode.data["case"]
        d, eth = self.errors(sim)
        v = sim.plant.v_m_per_s[sim.r]
        self.phi_prev[i] = sim.row(self.shaping(sim, d, eth, v), i)

    # --- every step (arrays over the robots, or plain numbers: see tasks.base.ScalarMath) -----
    def errors(self, sim: Sim):
        """(position error m, heading error rad) from the true pose."""
        r, pose, g = sim.r, sim.plant.pose, self.goal
        return (
            sim.xp.hypot(g[r, 0] - pose[r, 0], g[r, 1] - pose[r, 1]),
            wrap_angle(g[r, 2] - pose[r, 2]),
        )

    @staticmethod
    def potential(d, eth, v, xp: Any = np):
        """Shaping potential: distance, and within 2 m heading error and speed (m-equivalents)."""
        near = xp.clip(1.0 - d / 2.0, 0.0, 1.0)
        return -(d + near * (0.5 * abs(eth) + 0.2 * abs(v)))

    def shaping(self, sim: Sim, d, eth, v):
        """The shaping potential with this task's ``heading_radius_m``: the heading error
        (0.5 m per rad) counts at every distance (``inf``, -v3), or only within that radius of
        the goal, fading in linearly (-v1, -v2: 2 m, :meth:`potential`)."""
        xp, radius = sim.xp, self.heading_radius_m
        if radius == HEADING_RADIUS_V2_M:  # (-v1, -v2: the same arithmetic as ever)
            return self.potential(d, eth, v, xp)
        near = xp.clip(1.0 - d / 2.0, 0.0, 1.0)
        heading = 1.0 if radius == math.inf else xp.clip(1.0 - d / radius, 0.0, 1.0)
        return -(d + heading * (0.5 * abs(eth)) + near * 0.2 * abs(v))

    def observe(self, sim: Sim) -> np.ndarray:
        xp, r = sim.xp, sim.r
        est, g, a = sim.encoders.pose, self.goal, sim.last_action
        x, y, th = est[r, 0], est[r, 1], est[r, 2]
        c, s = xp.cos(th), xp.sin(th)
        dx, dy = g[r, 0] - x, g[r, 1] - y
        eth = wrap_angle(g[r, 2] - th)
        v, w = sim.encoders.body_rates()
        return self.observation(
            [
                c * dx + s * dy,
                -s * dx + c * dy,
                xp.cos(eth),
                xp.sin(eth),
                xp.hypot(dx, dy),
                v[r],
                w[r],
                x,
                y,
                c,
                s,
                g[r, 0],
                g[r, 1],
                wrap_angle(g[r, 2]),
                a[r, 0],
                a[r, 1],
            ]
        )

    def evaluate(self, sim: Sim) -> StepResult:
        xp, r = sim.xp, sim.r
        dt = sim.config.control_dt
        wt = self.reward_weights
        d, eth = self.errors(sim)
        plant = sim.plant
        v, w = plant.v_m_per_s[r], plant.w_rad_per_s[r]
        a0, a1 = sim.last_action[r, 0], sim.last_action[r, 1]
        phi = self.shaping(sim, d, eth, v)
        contact = plant.in_contact[r]
        success = (
            (d < self.position_tolerance_m)
            & (abs(eth) < self.heading_tolerance_rad)
            & (abs(v) < 0.1)
            & (abs(w) < 0.2)
            & ~contact
        )
        terms = {
            "approach": wt["approach"] * (phi - self.phi_prev[r]),
            "torque": -wt["torque"] * ((a0 * a0 + a1 * a1) / 2) * dt,
            "time": xp.full(self.n, -wt["time"] * dt),
            # (+0.0 at weight 0: -v1's reward sums the same, bit for bit)
            "skid": xp.where(plant.skidding[r], -wt["skid"] * dt, 0.0),
            "collision": xp.where(contact, -wt["collision"], 0.0),
            "success": xp.where(success, wt["success"], 0.0),
        }
        self.phi_prev[r] = phi
        reward = sum(terms.values())
        return StepResult(reward, terms, success | contact, success)

    def info(self, sim: Sim) -> dict[str, Any]:
        d, eth = self.errors(sim)
        return {"position_error_m": d, "heading_error_rad": eth, "goal": self.goal[sim.r].copy()}

    def overlay(self, i: int, sim: Sim) -> Overlay:
        sx, sy = sim.trail_true[i][0] if sim.trail_true[i] else sim.plant.pose[i, :2]
        gx, gy, gth = (float(g) for g in self.goal[i])
        frame = (min(sx, gx) - 3.0, min(sy, gy) - 3.0, max(sx, gx) + 3.0, max(sy, gy) + 3.0)
        return Overlay(frame=frame, goal=(gx, gy, gth))
