"""WMRWallFollow-v2: keep a reference distance from the wall on the left and drive along it."""

from __future__ import annotations

import textwrap

from ..tasks.wall_follow import THESIS_CASES, WallFollowTask
from .base import WMREnv

__all__ = ["WMRWallFollowEnv", "THESIS_CASES"]


class WMRWallFollowEnv(WMREnv):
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
    beside one of its walls; ``reset(options={{"case": "thesis_1" | "thesis_2"}})`` selects the
    thesis's cases along the single wall x = -1.

    ## Action Space
    ``Box(-1, 1, (2,), float32)``: left and right motor torque as a fraction of
    ``torque_limit_nm``. Values outside [-1, 1] are clipped.

    ## Observation Space
    ``Box(low, high, (11,), float32)``, all from the robot's own sensors (no true pose):

    {obs_table}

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
    * ``precision``: ``-min(|distance error|, 0.1 m)`` per metre of wall followed this step
      (counted up to ``target_speed * control_dt``; weight ``precision_weight``, 10 per metre;
      -v1: 0): charged per metre, not per second, so neither driving faster nor creeping
      lowers it; it is what holds the line to a few cm on straight walls;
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
    for all three sonars, e.g. ``{{"noise_std_m": 0.02, "update_period_s": 0.05, "n_rays": 9}}``;
    ``sensor_noise`` then scales its noise rates), ``precision_weight`` (10; >= 0), plus the options of :mod:`wmr_gym.envs.base` (load, torque limit,
    wheel-radius mismatch, sensor noise, encoder resolution, latency, domain randomisation,
    rates).

    ## Version History
    * v2 (package 0.5.0): reward term ``precision`` (above). PPO from scratch on -v1 settled
      back to the line slowly after corners (straight-wall RMS 3.3-5.8 cm over three seeds);
      ``agents/hyperparams/ppo.yml`` trains -v2 with the term held at 0 for the first half
      (:class:`wmr_gym.sb3.RewardCurriculum`: on from the start, PPO learned to creep).
      Observation, dynamics, episodes and success as v1.
    * v1 (package 0.3.0): wall contacts resolved at the end of every physics step (a robot never
      ends one deeper than 5 mm in a wall; Chipmunk's bias velocity and warm-started impulses
      off); second-order integration (midpoint velocities, trapezoidal poses); a skidding
      robot no longer gains energy in a turn; speed and yaw-rate observation
      bounds +/-100 (were +/-40, which a crash could exceed). Random starts keep
      the body at least 5 cm off the wall (v0 could start touching it).
    * v0: initial release.
    """

    task_class = WallFollowTask
    task: WallFollowTask

    @property
    def target_speed(self) -> float:
        """The task's target speed (m/s)."""
        return self.task.target_speed


if WMRWallFollowEnv.__doc__:  # (None under python -OO)
    WMRWallFollowEnv.__doc__ = WMRWallFollowEnv.__doc__.format(
        obs_table=textwrap.indent(WallFollowTask.layout.table(), "    ").lstrip()
    )
