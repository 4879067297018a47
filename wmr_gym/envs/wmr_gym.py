"""The registry's entry points: every id ``wmr_gym`` registers points into this module.

Gymnasium's ``gym.pprint_registry()`` groups an id that has no namespace by the third dotted
part of its entry point (``gymnasium.envs.mujoco...`` -> ``mujoco``), so entry points in
``wmr_gym.envs.wmr_gym`` list ``WMRWallFollow-v2``, ``WMRPointToPose-v3``,
``WMRPointToPoseGoal-v1`` (and tasks added with :func:`wmr_gym.register_task`) under
``===== wmr_gym =====``, while the ids users type stay namespace-free. The classes are the
ones defined beside this module (same objects, same ``__module__``); importing this module is
what ``gym.make`` does when it first makes one of the ids.
"""

from .base import WMREnv, WMRGoalEnv
from .point_to_pose import WMRPointToPoseEnv
from .vector import (
    WMRGoalVectorEnv,
    WMRPointToPoseVectorEnv,
    WMRVectorEnv,
    WMRWallFollowVectorEnv,
)
from .wall_follow import WMRWallFollowEnv

__all__ = [
    "WMREnv",
    "WMRGoalEnv",
    "WMRGoalVectorEnv",
    "WMRPointToPoseEnv",
    "WMRPointToPoseVectorEnv",
    "WMRVectorEnv",
    "WMRWallFollowEnv",
    "WMRWallFollowVectorEnv",
]
