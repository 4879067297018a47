"""Point to pose as a goal-conditioned task: ``WMRPointToPoseGoal-v1`` (see
:class:`PointToPoseGoalTask`)."""

from __future__ import annotations

import math
import textwrap
from collections.abc import Mapping
from typing import TYPE_CHECKING, Any

import numpy as np

from .base import Episode, GoalTask, ObsField, ObsLayout, StepResult
from .point_to_pose import PointToPoseTask

if TYPE_CHECKING:
    from ..envs.core import Sim

__all__ = ["PointToPoseGoalTask", "GOAL_INFO_KEYS", "REWARD_TYPES"]

#: ``info`` entries that ``compute_reward`` needs (scalars per transition)
GOAL_INFO_KEYS = ("v_m_per_s", "w_rad_per_s", "collision")
REWARD_TYPES = ("sparse", "dense")
#: the flat task's stop condition (``PointToPoseTask.evaluate``)
STOP_SPEED_M_PER_S = 0.1
STOP_YAW_RATE_RAD_PER_S = 0.2

_DOC = """Point to pose as a goal-conditioned task: ``WMRPointToPoseGoal-v1`` (Gymnasium-Robotics'
``GoalEnv`` convention, for SB3's ``HerReplayBuffer``).

Same episodes as ``WMRPointToPose-v1`` (the flat task's :meth:`draw_episode`: same seed, same
start, goal, load and domain randomisation), same plant and options; what differs is the
observation, the reward and the episode end.

## Observation Space
``Dict`` of float32 ``Box``es. ``observation`` is what the robot senses, without the goal:

{obs_table}

``achieved_goal`` (from the dead-reckoned estimate, as the flat observation's pose) and
``desired_goal`` (the goal pose), each:

{goal_table}

## Success
``achieved_goal`` within ``position_tolerance_m`` (default 0.15 m) and
``heading_tolerance_deg`` (default 10 deg) of ``desired_goal``, **and stopped**
(|v| < 0.1 m/s, |w| < 0.2 rad/s, the flat task's stop condition on the true body rates), and not
touching a wall. The stop condition is part of success so that the goal env asks the same of the
robot as the flat one (reach the pose *and stop*); a pose-only success would count driving
through the goal. The goals cannot show velocities, so ``compute_reward`` reads them from
``info``: the scalar entries ``v_m_per_s``, ``w_rad_per_s`` (true, as ``info["velocity"]``) and
``collision`` (:data:`GOAL_INFO_KEYS`). For SB3's ``HerReplayBuffer`` pass
``replay_buffer_kwargs=dict(copy_info_dict=True)`` (else it hands ``compute_reward`` empty
dicts, which is an error); with :mod:`wmr_gym.sb3`'s adapter also
``info_keys=GOAL_INFO_KEYS``. Relabelling keeps the stored velocities, which is right: they
are the state's, not the goal's. The pose part differs from the flat env's ``is_success``
(true pose) only by the dead-reckoning error; the true errors stay in ``info``
(``position_error_m``, ``heading_error_rad``).

## Rewards
Per control step, computed from ``(achieved_goal, desired_goal, info)`` only, so
``compute_reward`` returns exactly what ``step`` returned, for one transition or a batch. Option
``reward_type``:

* ``"sparse"`` (default): 0 on success, else -1 (Gymnasium-Robotics' and HER's convention);
  term ``sparse``;
* ``"dense"``: ``-(d + 0.5 m * c)``, with ``d`` the distance (m) between the achieved and the
  desired position and ``c = |(cos, sin)_achieved - (cos, sin)_desired| = 2 |sin(e / 2)|``
  the chord between the headings (dimensionless: about the heading error ``e`` in rad when
  small, 2 when opposite), weighted 0.5 m: terms ``distance`` (m) and ``heading`` (m).
  Highest (near 0) at the goal; success still ends the episode.

The reward uses only additions, products and square roots (no trigonometry): they round the same
in any NumPy loop, so the batch and the step agree to the bit. (In the vector env's next-step
autoreset, the step that restarts a sub-env is no transition: its reward is 0.)

## Episode End
Terminated on success (``compute_terminated``). A collision does **not** end the episode (it is
in ``info["collision"]`` and ``info["cost"]``, and success needs no contact): with -1 per step,
an episode that a crash ends would pay the agent to crash. Truncated by ``max_episode_steps``
(600 steps, 30 s); ``compute_truncated`` is always False, as Gymnasium-Robotics'.

## Arguments
``reward_type`` (``"sparse"`` or ``"dense"``), ``position_tolerance_m``,
``heading_tolerance_deg``, plus the options of :mod:`wmr_gym.envs.base`.
"""

_OBS_NAMES = (
    "speed",
    "yaw_rate",
    "x_est",
    "y_est",
    "cos_theta_est",
    "sin_theta_est",
    "last_action_left",
    "last_action_right",
)


class PointToPoseGoalTask(PointToPoseTask, GoalTask):
    __doc__ = _DOC

    layout = ObsLayout(
        tuple(PointToPoseTask.layout.fields[PointToPoseTask.layout[n]] for n in _OBS_NAMES)
    )
    goal_layout = ObsLayout(
        (
            ObsField("x", "x (achieved: estimated)", -20, 20, "m"),
            ObsField("y", "y (achieved: estimated)", -20, 20, "m"),
            ObsField("cos_theta", "cos of the heading", -1, 1),
            ObsField("sin_theta", "sin of the heading", -1, 1),
        )
    )
    REWARD_WEIGHTS = {"sparse": 1.0, "distance": 1.0, "heading": 0.5}

    def __init__(
        self,
        n: int = 1,
        *,
        reward_type: str = "sparse",
        position_tolerance_m: float = 0.15,
        heading_tolerance_deg: float = 10.0,
    ) -> None:
        super().__init__(
            n,
            position_tolerance_m=position_tolerance_m,
            heading_tolerance_deg=heading_tolerance_deg,
        )
        if not isinstance(reward_type, str) or reward_type not in REWARD_TYPES:
            raise ValueError(
                f"option reward_type must be one of {REWARD_TYPES}, got {reward_type!r}"
            )
        self.reward_type = reward_type
        # |heading error| < tol  <=>  cos(error) > cos(tol) (tol <= 180 deg): no arctan needed
        self.cos_heading_tolerance = math.cos(self.heading_tolerance_rad)
        self.desired = np.zeros((n, len(self.goal_layout)), dtype=np.float32)

    # --- episode --------------------------------------------------------------------------------
    def begin(self, i: int, episode: Episode, sim: Sim) -> None:
        super().begin(i, episode, sim)
        gx, gy, gth = episode.data["goal"]
        self.desired[i] = np.clip(
            [gx, gy, math.cos(gth), math.sin(gth)], self.goal_layout.low, self.goal_layout.high
        )

    # --- every step -----------------------------------------------------------------------------
    def _achieved(self, sim: Sim) -> tuple[np.ndarray, Any, Any]:
        """(achieved goals (N, 4) float32, cos and sin of the estimated heading)."""
        xp, r, est = sim.xp, sim.r, sim.encoders.pose
        x, y, th = est[r, 0], est[r, 1], est[r, 2]
        c, s = xp.cos(th), xp.sin(th)
        out = np.empty((self.n, 4), dtype=np.float32)
        out[:, 0], out[:, 1], out[:, 2], out[:, 3] = x, y, c, s
        np.maximum(out, self.goal_layout.low, out=out)
        return np.minimum(out, self.goal_layout.high, out=out), c, s

    def observe(self, sim: Sim) -> Any:  # a dict of (N, D) arrays (see GoalTask)
        r, est, a = sim.r, sim.encoders.pose, sim.last_action
        achieved, c, s = self._achieved(sim)
        v, w = sim.encoders.body_rates()
        obs = self.observation([v[r], w[r], est[r, 0], est[r, 1], c, s, a[r, 0], a[r, 1]])
        return {"observation": obs, "achieved_goal": achieved, "desired_goal": self.desired.copy()}

    def goal_reward(self, achieved, desired, v, w, collision):
        """(reward, terms, success) of goals (..., 4) with body rates and contact (...)."""
        ag = np.asarray(achieved, dtype=np.float64)
        dg = np.asarray(desired, dtype=np.float64)
        for name, g in (("achieved_goal", ag), ("desired_goal", dg)):
            if g.ndim < 1 or g.shape[-1] != len(self.goal_layout):
                raise ValueError(
                    f"{name} must have shape (..., {len(self.goal_layout)}) "
                    f"(x, y, cos theta, sin theta), got {g.shape}"
                )
        dx, dy = ag[..., 0] - dg[..., 0], ag[..., 1] - dg[..., 1]
        d = np.sqrt(dx * dx + dy * dy)
        ca, sa, cd, sd = ag[..., 2], ag[..., 3], dg[..., 2], dg[..., 3]
        dot = ca * cd + sa * sd
        norm = np.sqrt((ca * ca + sa * sa) * (cd * cd + sd * sd))
        success = (
            (d < self.position_tolerance_m)
            & (dot > self.cos_heading_tolerance * norm)
            & (np.abs(v) < STOP_SPEED_M_PER_S)
            & (np.abs(w) < STOP_YAW_RATE_RAD_PER_S)
            & ~np.asarray(collision, dtype=bool)
        )
        wt = self.reward_weights
        if self.reward_type == "sparse":
            terms = {"sparse": np.where(success, 0.0, -wt["sparse"])}
            reward = terms["sparse"]
        else:
            ec, es = ca - cd, sa - sd
            terms = {
                "distance": -wt["distance"] * d,
                "heading": -wt["heading"] * np.sqrt(ec * ec + es * es),
            }
            reward = terms["distance"] + terms["heading"]
        return reward, terms, success

    def evaluate(self, sim: Sim) -> StepResult:
        achieved, _, _ = self._achieved(sim)
        plant = sim.plant
        reward, terms, success = self.goal_reward(
            achieved, self.desired, plant.v_m_per_s, plant.w_rad_per_s, plant.in_contact
        )
        if sim.scalar:  # plain numbers, as the flat task's per-step code gives the single env
            ok: Any = bool(success[0])
            one: Any = float(reward[0])
            one_terms: Any = {k: float(t[0]) for k, t in terms.items()}
            return StepResult(one, one_terms, ok, ok)
        return StepResult(reward, terms, success.copy(), success)

    def info(self, sim: Sim) -> dict[str, Any]:
        out = super().info(sim)
        r, plant = sim.r, sim.plant
        v, w = plant.v_m_per_s[r], plant.w_rad_per_s[r]
        out["v_m_per_s"] = v if sim.scalar else v.copy()
        out["w_rad_per_s"] = w if sim.scalar else w.copy()
        return out

    # --- the GoalEnv interface ------------------------------------------------------------------
    def _info_columns(self, info: Any, shape: tuple[int, ...]) -> list[np.ndarray]:
        """``info``'s :data:`GOAL_INFO_KEYS` as arrays of the batch ``shape``: from one dict (of
        scalars, or of arrays as the vector env's) or a sequence of dicts (SB3's HER)."""
        try:
            if isinstance(info, Mapping):
                cols = [np.asarray(info[k]) for k in GOAL_INFO_KEYS]
            else:
                rows = np.asarray(info, dtype=object)
                flat = rows.reshape(-1)
                cols = [np.array([d[k] for d in flat]).reshape(rows.shape) for k in GOAL_INFO_KEYS]
        except (KeyError, TypeError) as e:
            raise ValueError(
                f"compute_reward needs info entries {GOAL_INFO_KEYS} (success needs the robot "
                f"stopped and clear of walls; the goals cannot show it), missing {e}; with SB3's "
                "HerReplayBuffer pass replay_buffer_kwargs=dict(copy_info_dict=True)"
            ) from None
        try:
            return [np.broadcast_to(c, shape) for c in cols]
        except ValueError:
            raise ValueError(
                f"compute_reward: info entries of shape {[c.shape for c in cols]} do not match "
                f"the goals' batch shape {shape}"
            ) from None

    def _batch(self, achieved_goal, desired_goal, info):
        shape = np.broadcast_shapes(np.shape(achieved_goal)[:-1], np.shape(desired_goal)[:-1])
        v, w, collision = self._info_columns(info, shape)
        return self.goal_reward(achieved_goal, desired_goal, v, w, collision)

    def compute_reward(self, achieved_goal, desired_goal, info):
        """Rewards (float64, the goals' batch shape; a scalar for one transition)."""
        return self._batch(achieved_goal, desired_goal, info)[0][()]

    def compute_terminated(self, achieved_goal, desired_goal, info):
        """Success (bool, the goals' batch shape), as ``step``'s ``terminated``."""
        return self._batch(achieved_goal, desired_goal, info)[2][()]


if PointToPoseGoalTask.__doc__:  # (None under python -OO)
    PointToPoseGoalTask.__doc__ = PointToPoseGoalTask.__doc__.format(
        obs_table=textwrap.indent(PointToPoseGoalTask.layout.table(), ""),
        goal_table=PointToPoseGoalTask.goal_layout.table(),
    )
