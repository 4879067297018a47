"""The robot as one value: parameters, minimum-norm weights and wheel radii, travelling together.

:class:`RobotModel` is what :mod:`wmr_gym.dynamics` and :mod:`wmr_gym.kinematics` take (as
toppra takes its dynamics function): ``forward_dynamics(model, v, w, tau_right, tau_left)``
instead of a parameter set plus weights plus two radii. A plain
:class:`~wmr_gym.params.RobotParams` is accepted wherever a model is, and means the nominal
robot (equal minimum-norm weights, both radii ``wheel_radius_m``).

The radii here are the *true* radii of the robot being modelled; the encoders' estimator keeps
its own model with the radii it believes (nominal unless calibrated, SPEC 6). Wheel order:
right = wheel 1, left = wheel 2 (the thesis's numbering) everywhere inside the package.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from .params import THESIS_PARAMS, RobotParams

__all__ = ["RobotModel", "as_model", "unpack"]


@dataclass(frozen=True)
class RobotModel:
    """``params`` (Table 1 and options), the minimum-norm ``weights`` (3-15), and the true
    driven-wheel radii in m (``None``: ``params.wheel_radius_m``). The radii may be arrays (one
    per robot of a batch, as the batched plant uses)."""

    params: Any = THESIS_PARAMS
    weights: Any = None  # DynamicsWeights; None: equal weights
    radius_right_m: Any = None
    radius_left_m: Any = None

    def __post_init__(self) -> None:
        from .dynamics import DEFAULT_WEIGHTS, DynamicsWeights

        if self.weights is None:
            object.__setattr__(self, "weights", DEFAULT_WEIGHTS)
        elif not isinstance(self.weights, DynamicsWeights):
            raise ValueError(f"RobotModel.weights must be DynamicsWeights, got {self.weights!r}")
        for name in ("radius_right_m", "radius_left_m"):
            r = getattr(self, name)
            if r is not None and not np.all(np.isfinite(r) & (np.asarray(r) > 0)):
                raise ValueError(f"RobotModel.{name} must be > 0 m, got {r!r}")

    @property
    def radii_m(self) -> tuple[Any, Any]:
        """(right, left) true driven-wheel radii, m."""
        r = self.params.wheel_radius_m
        return (
            r if self.radius_right_m is None else self.radius_right_m,
            r if self.radius_left_m is None else self.radius_left_m,
        )

    @property
    def torque_limit_nm(self) -> float:
        """The motor torque limit, N m (``params.motor_torque_max_nm``: stored once)."""
        return self.params.motor_torque_max_nm

    def replace(self, **changes: Any) -> RobotModel:
        return replace(self, **changes)


def as_model(robot: RobotModel | RobotParams) -> RobotModel:
    """A :class:`RobotModel` for ``robot`` (a ``RobotParams`` means the nominal robot)."""
    if isinstance(robot, RobotModel):
        return robot
    if isinstance(robot, RobotParams) or hasattr(robot, "half_track_m"):
        return RobotModel(robot)
    raise TypeError(f"expected a RobotModel or RobotParams, got {type(robot).__name__}")


def unpack(robot: Any, weights: Any = None, radius_right_m: Any = None, radius_left_m: Any = None):
    """(params, weights, radius right, radius left) of ``robot``; the keyword overrides are the
    old spelling, for a plain ``RobotParams`` only (a model carries its own)."""
    if isinstance(robot, RobotModel):
        if weights is not None or radius_right_m is not None or radius_left_m is not None:
            raise TypeError(
                "a RobotModel carries its weights and radii; pass them in the model, not beside it"
            )
        r1, r2 = robot.radii_m
        return robot.params, robot.weights, r1, r2
    from .dynamics import DEFAULT_WEIGHTS

    r = robot.wheel_radius_m
    return (
        robot,
        DEFAULT_WEIGHTS if weights is None else weights,
        r if radius_right_m is None else radius_right_m,
        r if radius_left_m is None else radius_left_m,
    )
