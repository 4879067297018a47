"""Wall following: keep a reference distance from the wall on the left and drive along it."""

from __future__ import annotations

import dataclasses
import math
from typing import TYPE_CHECKING, Any

import numpy as np

from ..params import THESIS_PARAMS, RobotParams
from ..sensors import SonarSpec, left_pair_specs, wall_geometry_from_pair
from ..world import (
    PathTracker,
    TrackerBatch,
    World,
    offset_polyline,
    random_wall_follow_world,
    thesis_wall,
)
from .base import (
    RATE_BOUND,
    Episode,
    ObsField,
    ObsLayout,
    Overlay,
    StepResult,
    Task,
    finite_option,
    integer_option,
)
from .point_to_pose import wrap_angle

if TYPE_CHECKING:
    from ..envs.core import Sim

__all__ = ["WallFollowTask", "THESIS_CASES"]

#: The thesis's wall-following cases (SPEC 7): the wall's surface on x = -1, reference line x = 0
#: (1 m from the wall) along +y. ``goal_y_m`` is where the thesis's goal pose lies on that line.
THESIS_CASES: dict[str, dict[str, Any]] = {
    "thesis_1": {"start": (1.5, 0.0, math.radians(90.0)), "goal_y_m": 5.0},
    "thesis_2": {"start": (5.0, 0.0, 0.0), "goal_y_m": 2.0},
}

#: SonarSpec fields that the ``sonar`` option may set (the mounts belong to the task).
SONAR_OPTION_FIELDS = frozenset(f.name for f in dataclasses.fields(SonarSpec)) - {
    "x_m",
    "y_m",
    "direction_rad",
    "name",
}


#: The most rays a sonar's cone may cast (each is a ray cast per reading).
MAX_SONAR_RAYS = 64
#: Gap (m) a random start leaves at least between the body and the followed wall (v1; v0 could
#: start touching it, e.g. seed 197).
START_CLEARANCE_M = 0.05
#: the ``precision`` term's weight: reward per metre of wall followed (counted up to the target
#: speed) per metre of distance error, the error capped at PRECISION_CAP_M (the -v2 default of
#: option ``precision_weight``; -v1 has 0). With the ``distance`` term alone, PPO from scratch
#: settles back to the line slowly after a corner (straight-wall RMS 3-6 cm). Charged per
#: metre, not per second, so that neither driving faster nor creeping lowers it
PRECISION_WEIGHT = 10.0
#: the distance error (m) beyond which the ``precision`` term stops growing
PRECISION_CAP_M = 0.1


def check_sonar_option(values: dict[str, Any]) -> dict[str, Any]:
    """The ``sonar`` option's values, each checked (a ``ValueError`` names ``sonar[key]``):
    ``n_rays`` an integer in [1, 64]; angles, ranges, noise and period finite numbers in their
    ranges; ``max_range_m`` at most 8 m, the observation's bound for the ranges."""
    obs_max = float(WallFollowTask.layout.high[WallFollowTask.layout["sonar_left_front"]])
    limits: dict[str, tuple[float, float]] = {
        "cone_half_angle_rad": (0.0, math.pi / 2 - 1e-6),
        "min_range_m": (0.0, obs_max),
        "max_range_m": (0.0, obs_max),
        "max_incidence_rad": (1e-6, math.pi / 2),
        "noise_std_m": (0.0, 10.0),
        "dropout_prob": (0.0, 1.0),
        "random_reading_prob": (0.0, 1.0),
        "update_period_s": (0.0, 10.0),
    }
    out: dict[str, Any] = {}
    for key, value in values.items():
        name = f"sonar[{key!r}]"
        if key == "n_rays":
            out[key] = integer_option(name, value, 1, MAX_SONAR_RAYS)
        else:
            out[key] = finite_option(name, value, *limits[key])
    defaults = SonarSpec(0.0, 0.0, 0.0)
    lo = out.get("min_range_m", defaults.min_range_m)
    hi = out.get("max_range_m", defaults.max_range_m)
    if not lo < hi:
        raise ValueError(
            f"option sonar needs min_range_m < max_range_m, got min_range_m={lo!r}, "
            f"max_range_m={hi!r}"
        )
    SonarSpec(0.0, 0.0, 0.0, **out)  # and the spec's own checks
    return out


class WallFollowTask(Task):
    """Follow the wall on the robot's left at a reference distance, for ``goal_progress_m``."""

    layout = ObsLayout(
        (
            ObsField("sonar_left_front", "left-front sonar range", 0, 8, "m"),
            ObsField("sonar_left_rear", "left-rear sonar range", 0, 8, "m"),
            ObsField("sonar_front", "front sonar range", 0, 8, "m"),
            ObsField(
                "wall_distance_error", "wall distance error (estimate - reference)", -10, 10, "m"
            ),
            ObsField(
                "wall_angle",
                "signed wall angle psi (+: heading into the wall)",
                -math.pi / 2,
                math.pi / 2,
                "rad",
            ),
            ObsField("wall_seen", "wall seen by both left sonars (1) or not (0)", 0, 1),
            # bounds that every accepted robot respects (envs.core.check_rate_bounds)
            ObsField("speed", "speed v from the encoders", -RATE_BOUND, RATE_BOUND, "m/s"),
            ObsField("yaw_rate", "yaw rate w from the encoders", -RATE_BOUND, RATE_BOUND, "rad/s"),
            ObsField("last_action_left", "previous action, left", -1, 1),
            ObsField("last_action_right", "previous action, right", -1, 1),
            ObsField("reference_distance", "reference distance", 0, 5, "m"),
        )
    )
    REWARD_WEIGHTS = {
        "progress": 2.0,
        "distance": 0.5,
        "heading": 0.2,
        "overspeed": 1.0,
        "torque": 0.1,
        "precision": PRECISION_WEIGHT,  # -v2 (option precision_weight; -v1: 0)
        "collision": 10.0,
        "success": 10.0,
    }
    reset_option_names = frozenset({"case", "start_pose", "reference_distance_m"})
    cases = THESIS_CASES
    metric_keys = ("distance_error_m", "heading_error_rad", "distance_error_m")
    scalar_ok = True

    def __init__(
        self,
        n: int = 1,
        *,
        reference_distance_m: float = 1.5,
        target_speed_m_per_s: float = 1.0,
        goal_progress_m: float = 12.0,
        sonar_spacing_m: float = 1.2,
        sonar: dict[str, Any] | None = None,
        precision_weight: float = PRECISION_WEIGHT,
    ) -> None:
        super().__init__(n)
        self.reward_weights["precision"] = finite_option(
            "precision_weight", precision_weight, 0.0, 1e3
        )
        # every sonar parameter (noise, dropouts, random readings, rays, ranges, incidence,
        # update period) can be set for all three sonars; checked here, once
        if sonar is not None and not isinstance(sonar, dict):
            raise ValueError(f"option sonar must be a dict of SonarSpec fields, got {sonar!r}")
        self.sonar_overrides = dict(sonar or {})
        unknown = set(self.sonar_overrides) - SONAR_OPTION_FIELDS
        if unknown:
            raise ValueError(
                f"option sonar has unknown key(s) {sorted(unknown)}; "
                f"known: {sorted(SONAR_OPTION_FIELDS)}"
            )
        self.sonar_overrides = check_sonar_option(self.sonar_overrides)
        self.default_reference_m = finite_option(
            "reference_distance_m", reference_distance_m, 0.9, 5.0
        )
        self.target_speed = finite_option("target_speed_m_per_s", target_speed_m_per_s, 0.05, 10.0)
        self.goal_progress_m = finite_option("goal_progress_m", goal_progress_m, 0.1, 1e4)
        self.sonar_spacing_m = finite_option("sonar_spacing_m", sonar_spacing_m, 0.05, 1.6)
        self.tracker = TrackerBatch(n)
        #: the body's half length and half width (m), from bind_robot (Table 1's until then)
        self.body_half_m = (THESIS_PARAMS.half_length_m, THESIS_PARAMS.half_track_m)
        self.reference_m = np.full(n, self.default_reference_m)
        self.goal_y = np.full(n, np.nan)  # thesis cases: the goal's y on the reference line
        self.s0 = np.zeros(n)
        self.s_prev = np.zeros(n)
        self.case: list[str | None] = [None] * n
        # the true errors of the last step (info reports them), and which rows they are valid for
        self._errors: tuple[Any, Any, Any] = (np.zeros(n), np.zeros(n), np.zeros(n))
        self._fresh = np.zeros(n, dtype=bool)

    def sonar_specs(self, params: RobotParams) -> tuple[SonarSpec, ...]:
        front, rear = left_pair_specs(params, self.sonar_spacing_m, **self.sonar_overrides)
        ahead = SonarSpec(params.half_length_m, 0.0, 0.0, name="front", **self.sonar_overrides)
        return (front, rear, ahead)

    # --- episode --------------------------------------------------------------------------------
    def draw_episode(self, i: int, rng: np.random.Generator, options: dict[str, Any]) -> Episode:
        # options first: a random start is placed at the reference distance it will be held to
        reference = self.default_reference_m
        if "reference_distance_m" in options:
            reference = finite_option(
                "reference_distance_m", options["reference_distance_m"], 0.9, 5.0
            )
        case = options.get("case")
        goal_y = math.nan
        if case is not None:
            world = thesis_wall()
            start = THESIS_CASES[case]["start"]
            goal_y = THESIS_CASES[case]["goal_y_m"]
            if "reference_distance_m" not in options:
                reference = 1.0
        else:
            world = random_wall_follow_world(rng)
            start = self._random_start(world, rng, reference)
        if "start_pose" in options:
            start = self.pose_option("start_pose", options["start_pose"])
        return Episode(
            world=world,
            start=(float(start[0]), float(start[1]), float(start[2])),
            data={"reference_m": reference, "goal_y": goal_y, "case": case},
            info={"case": case, "reference_distance_m": reference},
        )

    def _random_start(
        self, world: World, rng: np.random.Generator, reference_m: float
    ) -> tuple[float, float, float]:
        tr = PathTracker(world.follow_path, world.follow_closed)  # along the wall itself
        usable = np.maximum(tr.length - 6.0, 0.0)
        i = int(rng.choice(len(usable), p=usable / usable.sum()))
        t = 3.0 + rng.uniform(0.0, usable[i])
        (ax, ay), (dx, dy) = tr.a[i], tr.d[i] / tr.length[i]
        # the wall is on the left: the robot stands to the right of the direction of travel
        off = 0.5 * world.wall_thickness_m + reference_m + rng.uniform(-0.5, 0.5)
        tilt = rng.uniform(-1, 1) * math.radians(20)
        # never touching the wall at the start (v1): the body's half-extent towards the wall
        # at this tilt, plus START_CLEARANCE_M
        hl, hw = self.body_half_m
        reach = hw * math.cos(tilt) + hl * abs(math.sin(tilt))
        off = max(off, 0.5 * world.wall_thickness_m + reach + START_CLEARANCE_M)
        x, y = ax + t * dx + off * dy, ay + t * dy - off * dx
        th = math.atan2(dy, dx) + tilt
        return (float(x), float(y), float(th))

    def bind_robot(self, params: RobotParams) -> None:
        self.body_half_m = (params.half_length_m, params.half_track_m)

    def begin(self, i: int, episode: Episode, sim: Sim) -> None:
        world = episode.world
        self.reference_m[i] = episode.data["reference_m"]
        self.goal_y[i] = episode.data["goal_y"]
        self.case[i] = episode.data["case"]
        # the reference line: the followed wall moved inwards by the reference distance (plus
        # half the wall's thickness: the path runs along the wall's centre line)
        ref_line = offset_polyline(
            world.follow_path,
            world.follow_closed,
            self.reference_m[i] + 0.5 * world.wall_thickness_m,
        )
        x, y = (float(c) for c in sim.plant.pose[i, :2])
        self.tracker.set(i, ref_line, world.follow_closed, x, y)
        commit = True if sim.scalar else np.arange(self.n) == i
        pose, r = sim.plant.pose, sim.r
        s, _, _ = self.tracker.update(pose[r, 0], pose[r, 1], commit=commit)
        self.s0[i] = self.s_prev[i] = sim.row(s, i)
        self._fresh[i] = False  # the errors of the last step are not this episode's

    # --- every step (arrays over the robots, or plain numbers: see tasks.base.ScalarMath) -----
    def true_errors(self, sim: Sim, commit: bool = True):
        """(progress m, distance error m, heading error rad) against the reference line. The
        reference line is the followed wall moved in by the reference distance; its corners are
        where the robot should turn. Distance error is positive away from the wall."""
        pose, r = sim.plant.pose, sim.r
        s, direction, right = self.tracker.update(pose[r, 0], pose[r, 1], commit)
        return s - self.s0[r], right, wrap_angle(pose[r, 2] - direction)

    def wall_estimate(self, sim: Sim):
        """(distance error m, signed angle rad, seen) from the left pair of sonars."""
        xp, r = sim.xp, sim.r
        sonars = sim.sonars
        assert sonars is not None  # the task's sonar_specs give three
        front, rear = sonars.ranges_m[r, 0], sonars.ranges_m[r, 1]
        seen = (front < sonars.max_range_m[0]) & (rear < sonars.max_range_m[1])
        d, psi = wall_geometry_from_pair(
            front, rear, self.sonar_spacing_m, sim.plant.params.half_track_m[r]
        )
        return xp.where(seen, d - self.reference_m[r], 0.0), xp.where(seen, psi, 0.0), seen

    def observe(self, sim: Sim) -> np.ndarray:
        assert sim.sonars is not None
        r = sim.r
        ranges, a = sim.sonars.ranges_m, sim.last_action
        e, psi, seen = self.wall_estimate(sim)
        v, w = sim.encoders.body_rates()
        return self.observation(
            [
                ranges[r, 0],
                ranges[r, 1],
                ranges[r, 2],
                e,
                psi,
                seen,
                v[r],
                w[r],
                a[r, 0],
                a[r, 1],
                self.reference_m[r],
            ]
        )

    def evaluate(self, sim: Sim) -> StepResult:
        xp, r = sim.xp, sim.r
        dt = sim.config.control_dt
        wt = self.reward_weights
        progress, e_d, e_th = self.true_errors(sim)
        s0 = self.s0[r]
        ds = progress - (self.s_prev[r] - s0)
        self.s_prev[r] = progress + s0
        plant = sim.plant
        v = plant.v_m_per_s[r]
        a0, a1 = sim.last_action[r, 0], sim.last_action[r, 1]
        contact = plant.in_contact[r]
        # progress counts in full only on the reference line, fading to nothing 0.5 m off it
        on_line = xp.maximum(0.0, 1.0 - abs(e_d) / 0.5) * xp.maximum(0.0, xp.cos(e_th))
        y, goal_y = plant.pose[r, 1], self.goal_y[r]
        thesis = goal_y == goal_y  # not NaN: a thesis case, done at the goal's y
        with np.errstate(invalid="ignore"):
            reached = xp.where(thesis, y >= goal_y, progress >= self.goal_progress_m)
        success = reached & (abs(e_d) < 0.1) & (abs(e_th) < math.radians(5)) & ~contact
        followed = xp.minimum(ds, self.target_speed * dt)  # metres followed, up to the target speed
        terms = {
            "progress": wt["progress"] * followed * on_line,
            "distance": -wt["distance"] * abs(e_d) * dt,
            "heading": -wt["heading"] * abs(e_th) * dt,
            "overspeed": -wt["overspeed"] * xp.maximum(0.0, v - 1.5 * self.target_speed) * dt,
            "torque": -wt["torque"] * ((a0 * a0 + a1 * a1) / 2) * dt,
            "precision": -wt["precision"]
            * xp.minimum(abs(e_d), PRECISION_CAP_M)
            * xp.maximum(followed, 0.0),
            "collision": xp.where(contact, -wt["collision"], 0.0),
            "success": xp.where(success, wt["success"], 0.0),
        }
        self._errors = (progress, e_d, e_th)
        self._fresh[:] = True
        reward = sum(terms.values())
        return StepResult(reward, terms, success | contact, success)

    def info(self, sim: Sim) -> dict[str, Any]:
        prog, e_d, e_th = self._errors
        if not self._fresh.all():
            p_prog, p_d, p_th = self.true_errors(sim, commit=False)
            if sim.scalar:
                prog, e_d, e_th = p_prog, p_d, p_th
            else:
                f = self._fresh
                prog, e_d, e_th = (
                    np.where(f, prog, p_prog),
                    np.where(f, e_d, p_d),
                    np.where(f, e_th, p_th),
                )
        return {"progress_m": prog, "distance_error_m": e_d, "heading_error_rad": e_th}

    def overlay(self, i: int, sim: Sim) -> Overlay:
        world = sim.worlds[i]
        assert world is not None
        if self.case[i] is not None:  # an endless wall: frame the action instead
            frame = (-3.0, -2.0, 8.0, 12.0)
        else:
            frame = world.bounds()
        line = self.tracker.polylines[i]
        if self.tracker.closed[i]:
            line = line + line[:1]
        return Overlay(frame=frame, polyline=line)
