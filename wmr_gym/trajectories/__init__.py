"""Reference paths, speed profiles and time scaling (thesis ch. 5)."""

from .plans import (
    FAMILIES,
    SUCCESS_SPEED_M_PER_S,
    SUCCESS_YAW_RATE_RAD_PER_S,
    TANGENT_SCALES,
    Plan,
    SuccessTolerance,
    TaskBound,
    base_family,
    end_speed_within,
    plan_families,
    retime_path,
    retime_plan,
    task_bound,
)
from .reference import (
    HermitePath,
    PhaseTiming,
    Reference,
    ReversedPath,
    ScaledTiming,
    SpinPath,
    TrapezoidTiming,
    reference_torques,
)
from .scaling import (
    ScalingResult,
    peak_torque,
    scale_reference,
    thesis_eta_squared,
    thesis_scaling,
    time_optimal_scaling,
    uniform_scaling,
)

__all__ = [
    "FAMILIES",
    "TANGENT_SCALES",
    "base_family",
    "Plan",
    "TaskBound",
    "SuccessTolerance",
    "SUCCESS_SPEED_M_PER_S",
    "SUCCESS_YAW_RATE_RAD_PER_S",
    "end_speed_within",
    "plan_families",
    "retime_path",
    "retime_plan",
    "task_bound",
    "ReversedPath",
    "SpinPath",
    "HermitePath",
    "PhaseTiming",
    "Reference",
    "ScaledTiming",
    "TrapezoidTiming",
    "reference_torques",
    "ScalingResult",
    "peak_torque",
    "scale_reference",
    "thesis_eta_squared",
    "thesis_scaling",
    "time_optimal_scaling",
    "uniform_scaling",
]


def thesis_reference(
    start=(0.0, 0.0, 0.0), goal=(1.5, 7.0, 1.5707963267948966), duration_s=17.0, accel_time_s=0.5
) -> Reference:
    """The thesis's point-to-pose reference, reconstructed (SPEC 7): Hermite path, trapezoid."""
    path = HermitePath(start, goal)
    return Reference(path, TrapezoidTiming(path.length, duration_s, accel_time_s))
