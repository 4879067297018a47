"""wmr_gym: Gymnasium environments of a torque-limited 4-wheel, 2-DOF wheeled mobile robot.

``import wmr_gym`` registers ``WMRWallFollow-v2``, ``WMRPointToPose-v3`` (and their predecessors
``WMRWallFollow-v1``, ``WMRPointToPose-v1``, ``-v2``, kept for the runs made on them) and the goal-conditioned
``WMRPointToPoseGoal-v1`` (``Dict`` observations, ``compute_reward``) with string entry points,
for ``gym.make`` (one robot) and ``gym.make_vec(..., vectorization_mode="vector_entry_point")``
(N robots in one native vector env); nothing heavy (pymunk, pygame) is imported until an env is
made. :func:`register_task` registers a new task the same way. Every entry point is in
:mod:`wmr_gym.envs.wmr_gym`, so ``gym.pprint_registry()`` lists the ids under ``wmr_gym``.
"""

from __future__ import annotations

from typing import Any

from gymnasium.envs.registration import register, registry

from .params import THESIS_PARAMS, RobotParams

__version__ = "0.7.0"
__all__ = [
    "RobotParams",
    "THESIS_PARAMS",
    "ENV_IDS",
    "GOAL_ENV_IDS",
    "SUPERSEDED_ENV_IDS",
    "register_task",
    "__version__",
]

ENV_IDS = ("WMRWallFollow-v2", "WMRPointToPose-v3")
#: Registered ids that a newer version supersedes (``gym.make`` warns; kept for the runs and
#: policies made on them).
SUPERSEDED_ENV_IDS = ("WMRWallFollow-v1", "WMRPointToPose-v1", "WMRPointToPose-v2")
#: Goal-conditioned ids (``Dict`` observations, ``compute_reward``; not in ``ENV_IDS``, whose
#: flat observations the controllers and benchmarks read).
GOAL_ENV_IDS = ("WMRPointToPoseGoal-v1",)
#: Episode length of every registered id (control steps; 30 s at the default 20 Hz).
MAX_EPISODE_STEPS = 600
#: The module of every registered id's entry points (``gym.pprint_registry`` groups by it).
ENTRY_POINTS = "wmr_gym.envs.wmr_gym"


def register_task(
    env_id: str,
    task: str,
    max_episode_steps: int = MAX_EPISODE_STEPS,
    *,
    goal: bool = False,
    **kwargs: Any,
) -> None:
    """Register ``env_id`` for a task given as ``"module:TaskClass"`` (a
    :class:`wmr_gym.tasks.Task` subclass): ``gym.make(env_id)`` then gives one robot on it and
    ``gym.make_vec(env_id, num_envs=N, vectorization_mode="vector_entry_point")`` N robots.
    ``goal=True`` for a :class:`~wmr_gym.tasks.base.GoalTask` (the envs then have
    ``compute_reward``). ``kwargs`` become the id's default options."""
    if env_id in registry:
        return
    kind = "Goal" if goal else ""
    register(
        id=env_id,
        entry_point=f"{ENTRY_POINTS}:WMR{kind}Env",
        vector_entry_point=f"{ENTRY_POINTS}:WMR{kind}VectorEnv",
        max_episode_steps=max_episode_steps,
        kwargs={"task": task, **kwargs},
    )


#: the registered ids of the flat tasks, with the default options that make each version (the
#: version history is in each env's docstring and in the README)
_FLAT_IDS: tuple[tuple[str, str, dict[str, Any]], ...] = (
    ("WMRWallFollow-v1", "WallFollow", {"precision_weight": 0.0}),  # no precision term
    ("WMRWallFollow-v2", "WallFollow", {}),
    ("WMRPointToPose-v1", "PointToPose", {"skid_weight": 0.0, "heading_radius_m": 2.0}),
    ("WMRPointToPose-v2", "PointToPose", {"heading_radius_m": 2.0}),  # = HEADING_RADIUS_V2_M
    ("WMRPointToPose-v3", "PointToPose", {}),
)
for _id, _name, _kwargs in _FLAT_IDS:
    if _id not in registry:
        register(
            id=_id,
            entry_point=f"{ENTRY_POINTS}:WMR{_name}Env",
            vector_entry_point=f"{ENTRY_POINTS}:WMR{_name}VectorEnv",
            max_episode_steps=MAX_EPISODE_STEPS,
            kwargs=dict(_kwargs),
        )

register_task(
    "WMRPointToPoseGoal-v1", "wmr_gym.tasks.point_to_pose_goal:PointToPoseGoalTask", goal=True
)
