"""WMRPointToPose-v3: drive to a goal pose and stop there."""

from __future__ import annotations

import textwrap

from ..tasks.point_to_pose import THESIS_CASES, PointToPoseTask
from .base import WMREnv

__all__ = ["WMRPointToPoseEnv", "THESIS_CASES"]


class WMRPointToPoseEnv(WMREnv):
    """Reach a goal pose (x, y, theta) and stop (thesis ch. 5-6, point to pose).

    ## Description
    The thesis's torque-limited robot on an open floor (a 30 m square arena walled all round).
    The robot knows its pose only by dead reckoning from its wheel encoders (thesis ch. 4.1);
    the goal is given in the world frame. Success is being within ``position_tolerance_m`` and
    ``heading_tolerance_deg`` of the goal and (nearly) at rest. ``reset(options={{"case":
    "thesis"}})`` selects the thesis's case, (0, 0, 0 deg) to (1.5 m, 7 m, 90 deg), and
    ``"thesis_load"`` the same with the 20 kg load.

    ## Action Space
    ``Box(-1, 1, (2,), float32)``: left and right motor torque as a fraction of
    ``torque_limit_nm``. Values outside [-1, 1] are clipped.

    ## Observation Space
    ``Box(low, high, (16,), float32)``, from the dead-reckoned estimate (never the true pose):

    {obs_table}

    ## Rewards
    Per control step, the sum of named terms (``info["reward_terms"]``), from the true state:

    * ``approach``: potential-based shaping (Ng et al. 1999), the increase this step of
      ``Phi = -(d + 0.5 |heading error| + n(d) 0.2 |v|)`` with ``n(d) = clip(1 - d / 2 m, 0, 1)``:
      closing the distance and the heading error, and within 2 m of the goal slowing down
      (units: m, m/rad, m per m/s); it cannot change which policy is optimal. (-v1, -v2,
      option ``heading_radius_m=2``: the heading error counts only within that radius,
      ``clip(1 - d / heading_radius_m, 0, 1) 0.5 |heading error|``);
    * ``torque``: ``-mean(action^2) * control_dt`` (weight 0.05);
    * ``time``: ``-0.1 * control_dt``;
    * ``skid``: ``-skid_weight * control_dt`` on every step in which the robot skids sideways
      (``info["skidding"]``; ``skid_weight`` 5 per second, -v1: 0): a skid moves the robot
      where its encoders cannot see, so its dead reckoning and then its stop go wrong; the task
      bound (the benchmark) is a plan within the tyres' grip, so the fastest run needs none;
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
    ``position_tolerance_m``, ``heading_tolerance_deg``, ``skid_weight`` (reward per second
    of skid, >= 0), ``heading_radius_m`` (m, > 0: the distance within which the shaping counts the
    heading error, fading in linearly; ``inf``, the -v3 default, at every distance; 2 on -v1
    and -v2), plus the options of :mod:`wmr_gym.envs.base`.

    ## Version History
    * v3 (package 0.7.0): the shaping potential counts the heading error at every distance, not
      only within 2 m of the goal. PPO on -v2 reached goals behind the robot by turning round,
      driving there forwards and spinning on the spot at the goal (1.4-2.5x the task bound);
      the potential of -v2 did not see the turn until 2 m out. Observation, dynamics, episodes
      and success unchanged (a -v2 policy runs on -v3 as it did).
    * v2 (package 0.4.0): reward term ``skid`` (-5 per second of lateral skid). PPO from scratch
      on -v1 peaked at 92-96% success and lost 5-25 points after; among its failures, skids
      that corrupted dead reckoning (the others stopped just outside the tolerance); observation, dynamics, episodes and success unchanged (a -v1
      policy runs on -v2 as it did).
    * v1 (package 0.3.0): wall contacts resolved at the end of every physics step (a robot never
      ends one deeper than 5 mm in a wall; Chipmunk's bias velocity and warm-started impulses
      off); second-order integration (midpoint velocities, trapezoidal poses); a skidding
      robot no longer gains energy in a turn; speed and yaw-rate observation
      bounds +/-100 (were +/-40, which a crash could exceed).
    * v0: initial release.
    """

    task_class = PointToPoseTask


if WMRPointToPoseEnv.__doc__:  # (None under python -OO)
    WMRPointToPoseEnv.__doc__ = WMRPointToPoseEnv.__doc__.format(
        obs_table=textwrap.indent(PointToPoseTask.layout.table(), "    ").lstrip()
    )
