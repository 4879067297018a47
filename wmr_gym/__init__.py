"""wmr_gym: Gymnasium environments of a torque-limited 4-wheel, 2-DOF wheeled mobile robot.

``import wmr_gym`` registers ``WMRWallFollow-v0`` and ``WMRPointToPose-v0`` with string entry
points; nothing heavy (pymunk, pygame) is imported until an env is made.
"""

from gymnasium.envs.registration import register, registry

from .params import THESIS_PARAMS, RobotParams

__version__ = "0.1.0"
__all__ = ["RobotParams", "THESIS_PARAMS", "ENV_IDS", "__version__"]

ENV_IDS = ("WMRWallFollow-v0", "WMRPointToPose-v0")

for _id, _entry in (
    ("WMRWallFollow-v0", "wmr_gym.envs.wall_follow:WMRWallFollowEnv"),
    ("WMRPointToPose-v0", "wmr_gym.envs.point_to_pose:WMRPointToPoseEnv"),
):
    if _id not in registry:
        register(id=_id, entry_point=_entry, max_episode_steps=600)
