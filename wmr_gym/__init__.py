"""wmr_gym: Gymnasium environments of a torque-limited 4-wheel, 2-DOF wheeled mobile robot.

``import wmr_gym`` registers the environments; nothing heavy is imported here.
"""

from .params import THESIS_PARAMS, RobotParams

__version__ = "0.1.0"
__all__ = ["RobotParams", "THESIS_PARAMS", "__version__"]
