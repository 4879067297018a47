"""WMRWallFollow-v0: keep a reference distance from the wall on the left and drive along it."""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import numpy as np
from gymnasium import spaces

from ..params import RobotParams
from ..sensors import SonarSpec, left_pair_specs, wall_geometry_from_pair
from ..world import PathTracker, World, offset_polyline, random_wall_follow_world, thesis_wall
from .base import WMRBaseEnv, _finite, wrap_angle

#: The thesis's wall-following cases (SPEC 7): the wall's surface on x = -1, reference line x = 0
#: (1 m from the wall) along +y. ``goal_y_m`` is where the thesis's goal pose lies on that line.
THESIS_CASES: dict[str, dict[str, Any]] = {
    "thesis_1": {"start": (1.5, 0.0, math.radians(90.0)), "goal_y_m": 5.0},
    "thesis_2": {"start": (5.0, 0.0, 0.0), "goal_y_m": 2.0},
}


class WMRWallFollowEnv(WMRBaseEnv):
    """Follow the wall on the robot's left at a reference distance (thesis ch. 4.2, 6).

    ## Description
    The thesis's 4-wheel, 2-DOF robot (two driven wheels, front and rear castors; 1.6 m square,
    123.6 kg, motor torque limited to +/-30 N m) in a world of walls, simulated by a pymunk plant
    driven by the thesis's Newton-Euler dynamics. Two ultrasonic sensors on the left side (as in
    the thesis) and one looking ahead (ours: without it no controller could see a room's corner
    coming) measure the walls. The task: drive forward along the wall on the left, keeping the
    centre of mass ``reference_distance_m`` from the wall's surface, until ``goal_progress_m`` of
    wall has been followed. By default every episode draws a room (rectangular or L-shaped,
    12-20 m by 10-18 m, followed clockwise with its concave and convex corners) and a start
    beside one of its walls; ``reset(options={"case": "thesis_1" | "thesis_2"})`` selects the
    thesis's cases along the single wall x = -1.

    ## Action Space
    ``Box(-1, 1, (2,), float32)``: left and right motor torque as a fraction of
    ``torque_limit_nm``. Values outside [-1, 1] are clipped.

    ## Observation Space
    ``Box(low, high, (11,), float32)``, all from the robot's own sensors (no true pose):

    | Num | Observation                                        | Min   | Max  | Unit  |
    |-----|----------------------------------------------------|-------|------|-------|
    | 0   | left-front sonar range                             | 0     | 8    | m     |
    | 1   | left-rear sonar range                              | 0     | 8    | m     |
    | 2   | front sonar range                                  | 0     | 8    | m     |
    | 3   | wall distance error (estimate - reference)         | -10   | 10   | m     |
    | 4   | signed wall angle psi (+: heading into the wall)   | -pi/2 | pi/2 | rad   |
    | 5   | wall seen by both left sonars (1) or not (0)       | 0     | 1    | -     |
    | 6   | speed v from the encoders                          | -40   | 40   | m/s   |
    | 7   | yaw rate w from the encoders                       | -40   | 40   | rad/s |
    | 8   | previous action, left                              | -1    | 1    | -     |
    | 9   | previous action, right                             | -1    | 1    | -     |
    | 10  | reference distance                                 | 0     | 5    | m     |

    Items 3-4 come from the left pair (:func:`wmr_gym.sensors.wall_geometry_from_pair`) and are
    0 when the wall is not seen.

    ## Rewards
    Per control step, the sum of named terms (``info["reward_terms"]``), computed from the true
    state:

    * ``progress``: metres of wall followed this step, capped at ``target_speed * control_dt``,
      times ``max(0, 1 - |distance error| / 0.5 m) * max(0, cos(heading error))`` (weight 2):
      progress counts only near the reference line and along the wall;
    * ``distance``: ``-|distance error| * control_dt`` (m s, weight 0.5);
    * ``heading``: ``-|heading error| * control_dt`` (rad s, weight 0.2);
    * ``overspeed``: ``-max(0, v - 1.5 target_speed) * control_dt`` (weight 1);
    * ``torque``: ``-mean(action^2) * control_dt`` (weight 0.1);
    * ``collision``: -10 on touching a wall (ends the episode);
    * ``success``: +10 when the goal is reached.

    ## Starting State
    Random: beside a wall of the room, at least 3 m from its corners, centre of mass
    ``reference_distance +/- 0.5 m`` from the surface, heading along the wall +/- 20 deg, at rest.
    Thesis cases: (1.5, 0, 90 deg) and (5, 0, 0 deg) (SPEC 7).

    ## Episode End
    Terminated on success (``goal_progress_m`` followed with |distance error| < 0.1 m and
    |heading error| < 5 deg; thesis cases: past the goal's y with the same tolerances) or on
    collision. Truncated by ``max_episode_steps`` (default 600 steps, 30 s).
    ``info["is_success"]`` reports success.

    ## Arguments
    ``reference_distance_m`` (1.5), ``target_speed_m_per_s`` (1.0), ``goal_progress_m`` (12.0),
    ``sonar_spacing_m`` (1.2), ``sonar`` (a dict of :class:`wmr_gym.sensors.SonarSpec` fields
    for all three sonars, e.g. ``{"noise_std_m": 0.02, "update_period_s": 0.05, "n_rays": 9}``;
    ``sensor_noise`` then scales its noise rates), plus the options of :mod:`wmr_gym.envs.base` (load, torque limit,
    wheel-radius mismatch, sensor noise, encoder resolution, latency, domain randomisation,
    rates).

    ## Version History
    * v0: initial release.
    """

    reset_option_names = frozenset({"case", "start_pose", "reference_distance_m"})

    def __init__(
        self,
        render_mode: str | None = None,
        *,
        reference_distance_m: float = 1.5,
        target_speed_m_per_s: float = 1.0,
        goal_progress_m: float = 12.0,
        sonar_spacing_m: float = 1.2,
        sonar: dict[str, Any] | None = None,
        **kwargs: Any,
    ) -> None:
        super().__init__(render_mode, **kwargs)
        # every sonar parameter (noise, dropouts, random readings, rays, ranges, incidence,
        # update period) can be set for all three sonars; checked here, once
        self.sonar_overrides = dict(sonar or {})
        allowed = {f.name for f in dataclasses.fields(SonarSpec)} - {
            "x_m",
            "y_m",
            "direction_rad",
            "name",
        }
        unknown = set(self.sonar_overrides) - allowed
        if unknown:
            raise ValueError(
                f"option sonar has unknown key(s) {sorted(unknown)}; known: {sorted(allowed)}"
            )
        SonarSpec(0.0, 0.0, 0.0, **self.sonar_overrides)  # validates the values
        self.default_reference_m = _finite("reference_distance_m", reference_distance_m, 0.9, 5.0)
        self.target_speed = _finite("target_speed_m_per_s", target_speed_m_per_s, 0.05, 10.0)
        self.goal_progress_m = _finite("goal_progress_m", goal_progress_m, 0.1, 1e4)
        self.sonar_spacing_m = _finite("sonar_spacing_m", sonar_spacing_m, 0.05, 1.6)
        left_pair_specs(self.base_params, self.sonar_spacing_m)  # validates the spacing
        high = np.array([8, 8, 8, 10, np.pi / 2, 1, 40, 40, 1, 1, 5], dtype=np.float32)
        low = np.array([0, 0, 0, -10, -np.pi / 2, 0, -40, -40, -1, -1, 0], dtype=np.float32)
        self.observation_space = spaces.Box(low, high, dtype=np.float32)
        self._obs_low, self._obs_high = low, high

    def _sonar_specs(self, params: RobotParams) -> tuple[SonarSpec, ...]:
        front, rear = left_pair_specs(params, self.sonar_spacing_m, **self.sonar_overrides)
        ahead = SonarSpec(params.half_length_m, 0.0, 0.0, name="front", **self.sonar_overrides)
        return (front, rear, ahead)

    # ------------------------------------------------------------------------------------------
    def _task_reset(self, options: dict[str, Any]):
        self.reference_m = self.default_reference_m
        case = options.get("case")
        self.case = case
        self.goal_y = None
        if case is not None:
            if case not in THESIS_CASES:
                raise ValueError(
                    f"reset option case must be one of {sorted(THESIS_CASES)}, got {case!r}"
                )
            world = thesis_wall()
            start = THESIS_CASES[case]["start"]
            self.goal_y = THESIS_CASES[case]["goal_y_m"]
            self.reference_m = 1.0
        else:
            world = random_wall_follow_world(self.np_random)
            start = self._random_start(world)
        if "reference_distance_m" in options:
            self.reference_m = _finite(
                "reference_distance_m", options["reference_distance_m"], 0.9, 5.0
            )
        if "start_pose" in options:
            sp = options["start_pose"]
            if len(sp) != 3:
                raise ValueError(f"reset option start_pose must be (x, y, theta), got {sp!r}")
            start = tuple(_finite("start_pose", v) for v in sp)
        # the reference line: the followed wall moved inwards by the reference distance (plus
        # half the wall's thickness: the path runs along the wall's centre line)
        ref_line = offset_polyline(
            world.follow_path, world.follow_closed, self.reference_m + 0.5 * world.wall_thickness_m
        )
        self.tracker = PathTracker(ref_line, world.follow_closed)
        return world, start, None, {"case": case, "reference_distance_m": self.reference_m}

    def _random_start(self, world: World) -> tuple[float, float, float]:
        rng = self.np_random
        tr = PathTracker(world.follow_path, world.follow_closed)  # along the wall itself
        usable = np.maximum(tr.length - 6.0, 0.0)
        i = int(rng.choice(len(usable), p=usable / usable.sum()))
        t = 3.0 + rng.uniform(0.0, usable[i])
        (ax, ay), (dx, dy) = tr.a[i], tr.d[i] / tr.length[i]
        # the wall is on the left: the robot stands to the right of the direction of travel
        off = 0.5 * world.wall_thickness_m + self.default_reference_m + rng.uniform(-0.5, 0.5)
        x, y = ax + t * dx + off * dy, ay + t * dy - off * dx
        th = math.atan2(dy, dx) + rng.uniform(-1, 1) * math.radians(20)
        return (float(x), float(y), float(th))

    def _after_reset(self) -> None:
        self._last_errors = None
        x, y, _ = self.plant.pose
        self.tracker.locate(x, y)
        self.s0 = self.tracker.update(x, y)[0]
        self.s_prev = self.s0

    # ------------------------------------------------------------------------------------------
    def true_errors(self) -> tuple[float, float, float]:
        """(progress m, distance error m, heading error rad) against the reference line.

        The reference line is the followed wall moved in by the reference distance; its corners
        are where the robot should turn. Distance error is positive away from the wall.
        """
        x, y, th = self.plant.pose
        s, direction, right = self.tracker.update(x, y)
        return s - self.s0, right, wrap_angle(th - direction)

    def wall_estimate(self) -> tuple[float, float, bool]:
        r = self.sonars.ranges_m
        valid = bool(
            r[0] < self.sonars.specs[0].max_range_m and r[1] < self.sonars.specs[1].max_range_m
        )
        if not valid:
            return 0.0, 0.0, False
        d, psi = wall_geometry_from_pair(r[0], r[1], self.sonar_spacing_m, self.params.half_track_m)
        return d - self.reference_m, psi, True

    def _observation(self) -> np.ndarray:
        r = self.sonars.ranges_m
        e, psi, valid = self.wall_estimate()
        v, w = self.encoders.body_rates()
        obs = np.array(
            [r[0], r[1], r[2], e, psi, float(valid), v, w, *self.last_action, self.reference_m],
            dtype=np.float32,
        )
        return np.clip(obs, self._obs_low, self._obs_high)

    def _task_step(self):
        dt = self.control_dt
        progress, e_d, e_th = self.true_errors()
        ds = progress - (self.s_prev - self.s0)
        self.s_prev = progress + self.s0
        v = self.plant.v_m_per_s
        a = self.last_action
        # progress counts in full only on the reference line, fading to nothing 0.5 m off it
        on_line = max(0.0, 1.0 - abs(e_d) / 0.5) * max(0.0, math.cos(e_th))
        terms = {
            "progress": 2.0 * min(ds, self.target_speed * dt) * on_line,
            "distance": -0.5 * abs(e_d) * dt,
            "heading": -0.2 * abs(e_th) * dt,
            "overspeed": -max(0.0, v - 1.5 * self.target_speed) * dt,
            "torque": -0.1 * float(np.mean(a * a)) * dt,
            "collision": 0.0,
            "success": 0.0,
        }
        x, y, _ = self.plant.pose
        reached = (
            (y >= self.goal_y) if self.goal_y is not None else progress >= self.goal_progress_m
        )
        success = bool(
            reached and abs(e_d) < 0.1 and abs(e_th) < math.radians(5) and not self.plant.in_contact
        )
        terminated = success
        if self.plant.in_contact:
            terms["collision"] = -10.0
            terminated = True
        if success:
            terms["success"] = 10.0
        self._last_errors = (progress, e_d, e_th)
        return sum(terms.values()), terms, terminated, success

    def _info(self, terms):
        info = super()._info(terms)
        if hasattr(self, "tracker") and self.plant is not None and hasattr(self, "s0"):
            prog, e_d, e_th = getattr(self, "_last_errors", None) or self.true_errors()
            info.update(progress_m=prog, distance_error_m=e_d, heading_error_rad=e_th)
        return info
