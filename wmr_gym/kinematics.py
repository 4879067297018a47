"""Kinematics of the differential-drive robot (thesis ch. 2 and 4.1).

Conventions: pose q = (x, y, theta) of the centre of mass in the world frame F; body speed v
(m/s, along the heading) and yaw rate w (rad/s, counter-clockwise positive); wheel 1 is the
**right** driven wheel, wheel 2 the **left** one, wheel rates w1, w2 in rad/s, positive when the
wheel rolls the robot forward.

* forward kinematics (2-13): ``v = R (w1 + w2) / 2``, ``w = R (w1 - w2) / (2 l_a)``
* inverse kinematics (2-9): ``w1 = (v + l_a w) / R``, ``w2 = (v - l_a w) / R``

Both are also obtained, as the thesis does, from the stacked wheel Jacobians by least squares
(:func:`forward_kinematics_lstsq`, :func:`inverse_kinematics_lstsq`); tests show the two agree.

Controllability (thesis 2.3). The thesis states that the Lie bracket of the two input fields of
(2-14) vanishes, so the robot is uncontrollable when the control point is the centre of mass.
That is wrong: ``[f1, f2] = (sin theta, -cos theta, 0)``, and ``{f1, f2, [f1, f2]}`` has rank 3
everywhere, for the centre of mass and for the offset point P alike (Chow's theorem: both are
controllable; both are nonholonomic). :func:`controllability_rank` computes it numerically. What
the offset l_b buys is an invertible *decoupling matrix* for P (:func:`control_point_jacobian`),
which is what input-output linearisation needs.

All functions accept NumPy arrays with arbitrary leading (batch) dimensions, or plain floats.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .params import RobotParams
from .robot import RobotModel, unpack

__all__ = [
    "forward_kinematics",
    "inverse_kinematics",
    "wheel_jacobian",
    "forward_kinematics_lstsq",
    "inverse_kinematics_lstsq",
    "world_rates",
    "control_point",
    "control_point_jacobian",
    "lie_bracket",
    "controllability_rank",
    "dead_reckoning_step",
    "calibrate_wheel_radii",
]


def _robot(robot: Any, radius_right_m: Any, radius_left_m: Any) -> tuple[RobotParams, Any, Any]:
    """(params, true radius right, left) of a RobotModel, or of RobotParams plus overrides."""
    params, _, r1, r2 = unpack(robot, None, radius_right_m, radius_left_m)
    return params, r1, r2


def _num(x):
    """Plain numbers stay plain (fast scalar path); anything else becomes a float array."""
    return x if isinstance(x, (float, int)) else np.asarray(x, dtype=float)


def forward_kinematics(
    w1: Any,
    w2: Any,
    params: RobotModel | RobotParams,
    radius_right_m: float | None = None,
    radius_left_m: float | None = None,
):
    """Wheel rates (rad/s) -> (v m/s, w rad/s), eq. (2-13); unequal radii allowed (SPEC 6)."""
    params, r1, r2 = _robot(params, radius_right_m, radius_left_m)
    s1, s2 = r1 * _num(w1), r2 * _num(w2)
    return 0.5 * (s1 + s2), (s1 - s2) / (2.0 * params.half_track_m)


def inverse_kinematics(
    v: Any,
    w: Any,
    params: RobotModel | RobotParams,
    radius_right_m: float | None = None,
    radius_left_m: float | None = None,
):
    """(v m/s, w rad/s) -> wheel rates (w1 right, w2 left) in rad/s, eq. (2-9)."""
    params, r1, r2 = _robot(params, radius_right_m, radius_left_m)
    v, w = _num(v), _num(w)
    la = params.half_track_m
    return (v + la * w) / r1, (v - la * w) / r2


def wheel_jacobian(x_m: float, y_m: float, radius_m: float) -> NDArray[np.float64]:
    """Jacobian of a conventional, non-steered wheel at (x_m, y_m) in the body frame.

    Maps the wheel's joint rates (spin w_i in rad/s, twist about the contact point in rad/s) to the
    body's planar velocity (v_x, v_y, w) expressed in the body frame. Rolling without slip means
    the contact point's velocity is ``R w_i`` along the wheel's plane and zero across it, so

        v_x - w y_i = R w_i,     v_y + w x_i = 0,     w = twist.

    Returned as the 3x2 matrix ``J`` with ``(v_x, v_y, w) = J @ (w_i, twist)``. (The castors'
    Jacobians are square, all their joints unactuated and unsensed, so they add no equation on the
    body velocity and are left out of the stack; thesis 2-7.)
    """
    return np.array([[radius_m, y_m], [0.0, -x_m], [0.0, 1.0]])


def _driven_wheel_positions(params: RobotParams) -> tuple[tuple[float, float], tuple[float, float]]:
    la = params.half_track_m
    return (0.0, -la), (0.0, la)  # right wheel at -y, left wheel at +y


def forward_kinematics_lstsq(
    w1: float,
    w2: float,
    params: RobotModel | RobotParams,
    radius_right_m: float | None = None,
    radius_left_m: float | None = None,
) -> NDArray[np.float64]:
    """Sensed forward solution (2-8): body velocity (v_x, v_y, w) from encoder rates by least squares.

    Stack ``J_i q_i = p'`` for both driven wheels, move the unsensed joints (the twists) to the
    unknowns, and solve ``[A  -B_n] [p'; q_n] = B_s q_s`` in the least-squares sense.
    """
    params, r1, r2 = _robot(params, radius_right_m, radius_left_m)
    (x1, y1), (x2, y2) = _driven_wheel_positions(params)
    j1, j2 = wheel_jacobian(x1, y1, r1), wheel_jacobian(x2, y2, r2)
    eye = np.eye(3)
    # unknowns: v_x, v_y, w, twist_1, twist_2
    lhs = np.zeros((6, 5))
    lhs[0:3, 0:3] = eye
    lhs[3:6, 0:3] = eye
    lhs[0:3, 3] = -j1[:, 1]
    lhs[3:6, 4] = -j2[:, 1]
    rhs = np.concatenate([j1[:, 0] * w1, j2[:, 0] * w2])
    sol, *_ = np.linalg.lstsq(lhs, rhs, rcond=None)
    return sol[:3]


def inverse_kinematics_lstsq(
    body_velocity: Any,
    params: RobotModel | RobotParams,
    radius_right_m: float | None = None,
    radius_left_m: float | None = None,
) -> NDArray[np.float64]:
    """Actuated inverse solution (2-11, 2-12): wheel rates (w1, w2) for a body velocity (v_x, v_y, w).

    Each wheel's joint rates are the least-squares solution of ``J_i q_i = p'`` (exact when
    ``v_y = 0``, the nonholonomic constraint); the spin components are the actuated rates.
    """
    params, r1, r2 = _robot(params, radius_right_m, radius_left_m)
    p = np.asarray(body_velocity, dtype=float)
    out = []
    for (x, y), r in zip(_driven_wheel_positions(params), (r1, r2), strict=True):
        q, *_ = np.linalg.lstsq(wheel_jacobian(x, y, r), p, rcond=None)
        out.append(q[0])
    return np.array(out)


def world_rates(pose: Any, v: Any, w: Any) -> NDArray[np.float64]:
    """(2-14): ``(x', y', theta') = (v cos theta, v sin theta, w)``; pose shape (..., 3)."""
    pose = np.asarray(pose, dtype=float)
    th = pose[..., 2]
    v = np.asarray(v, dtype=float)
    return np.stack([v * np.cos(th), v * np.sin(th), np.broadcast_to(w, th.shape)], axis=-1)


def control_point(pose: Any, offset_m: float) -> NDArray[np.float64]:
    """(2-15): the point P ``offset_m`` ahead of the centre of mass, shape (..., 2)."""
    pose = np.asarray(pose, dtype=float)
    th = pose[..., 2]
    return np.stack(
        [pose[..., 0] + offset_m * np.cos(th), pose[..., 1] + offset_m * np.sin(th)], -1
    )


def control_point_jacobian(theta: Any, params: RobotParams, offset_m: float | None = None):
    """Decoupling matrix D(theta), shape (..., 2, 2): ``P' = D @ (w1, w2)``.

    ``det D = -offset R^2 / (2 l_a)``: invertible exactly when the offset is non-zero.
    """
    lb = params.half_length_m if offset_m is None else offset_m
    th = np.asarray(theta, dtype=float)
    c, s = np.cos(th), np.sin(th)
    r, la = params.wheel_radius_m, params.half_track_m
    # P' = [[c, -lb s], [s, lb c]] @ (v, w), (v, w) = [[R/2, R/2], [R/2la, -R/2la]] @ (w1, w2)
    a = np.stack([np.stack([c, -lb * s], -1), np.stack([s, lb * c], -1)], -2)
    k = np.array([[r / 2, r / 2], [r / (2 * la), -r / (2 * la)]])
    return a @ k


VectorField = Callable[[NDArray[np.float64]], NDArray[np.float64]]


def _jacobian_fd(f: VectorField, q: NDArray[np.float64], eps: float) -> NDArray[np.float64]:
    n = q.size
    cols = []
    for i in range(n):
        dq = np.zeros(n)
        dq[i] = eps
        cols.append((f(q + dq) - f(q - dq)) / (2 * eps))
    return np.stack(cols, axis=-1)


def lie_bracket(f: VectorField, g: VectorField, q: Any, eps: float = 1e-6):
    """``[f, g](q) = Dg(q) f(q) - Df(q) g(q)``, by central finite differences."""
    q = np.asarray(q, dtype=float)
    return _jacobian_fd(g, q, eps) @ f(q) - _jacobian_fd(f, q, eps) @ g(q)


def controllability_rank(offset_m: float, pose: Any, tol: float = 1e-6) -> int:
    """Rank of ``{f1, f2, [f1, f2]}`` at ``pose`` for the point ``offset_m`` ahead of the CoM.

    State (P_x, P_y, theta) with inputs (v, w): ``f1 = (cos, sin, 0)``,
    ``f2 = (-offset sin, offset cos, 1)``. With offset 0 this is (2-14) itself. The answer is 3 for
    every offset and pose: the thesis's claim of a zero bracket is wrong (see module docstring).
    """

    def f1(q):
        return np.array([np.cos(q[2]), np.sin(q[2]), 0.0])

    def f2(q):
        return np.array([-offset_m * np.sin(q[2]), offset_m * np.cos(q[2]), 1.0])

    q = np.asarray(pose, dtype=float)
    m = np.stack([f1(q), f2(q), lie_bracket(f1, f2, q)], axis=-1)
    return int(np.linalg.matrix_rank(m, tol=tol))


def dead_reckoning_step(
    pose: tuple[Any, Any, Any],
    dphi_right_rad: Any,
    dphi_left_rad: Any,
    params: RobotModel | RobotParams,
    radius_right_m: float | None = None,
    radius_left_m: float | None = None,
) -> tuple[Any, Any, Any]:
    """One dead-reckoning update (4-1..4-3) from encoder increments in rad over one sample.

    ``ds = (R1 dphi1 + R2 dphi2) / 2``, ``dtheta = (R1 dphi1 - R2 dphi2) / (2 l_a)``, then a step
    along the mid-sample heading ``theta + dtheta / 2``. The radii are what the *estimator* believes
    (nominal unless calibrated), not necessarily the plant's.
    """
    params, r1, r2 = _robot(params, radius_right_m, radius_left_m)
    s1, s2 = r1 * dphi_right_rad, r2 * dphi_left_rad
    ds = 0.5 * (s1 + s2)
    dth = (s1 - s2) / (2.0 * params.half_track_m)
    x, y, th = pose
    mid = th + 0.5 * dth
    xp = np if isinstance(mid, np.ndarray) else math
    return (x + ds * xp.cos(mid), y + ds * xp.sin(mid), th + dth)


def calibrate_wheel_radii(
    end_xy_m: tuple[float, float],
    phi_right_rad: float,
    phi_left_rad: float,
    params: RobotParams,
) -> tuple[float, float]:
    """Both driven-wheel radii from one "straight" run (SPEC 6, the thesis's wheel weight).

    The robot starts at the origin heading along +x and is commanded straight; unequal radii bend
    the run into an arc. From the externally measured end point (x, y) the arc's heading change is
    ``dtheta = 2 atan2(y, x)`` and its length ``s = dtheta / kappa`` with curvature
    ``kappa = 2 y / (x^2 + y^2)`` (the chord itself when y = 0). With the total encoder angles,
    ``s = (R1 phi1 + R2 phi2) / 2`` and ``dtheta = (R1 phi1 - R2 phi2) / (2 l_a)`` give R1 (right)
    and R2 (left). The ratio R1 / R2 is the thesis's "wheel weight".
    """
    x, y = end_xy_m
    chord2 = x * x + y * y
    if chord2 <= 0 or phi_right_rad <= 0 or phi_left_rad <= 0:
        raise ValueError(
            f"calibration needs a forward run: end point {end_xy_m!r}, "
            f"encoder angles ({phi_right_rad!r}, {phi_left_rad!r}) rad"
        )
    dth = 2.0 * math.atan2(y, x)
    kappa = 2.0 * y / chord2
    s = math.sqrt(chord2) if abs(kappa) < 1e-12 else dth / kappa
    la = params.half_track_m
    # R1 phi1 + R2 phi2 = 2 s ;  R1 phi1 - R2 phi2 = 2 la dth
    r1 = (s + la * dth) / phi_right_rad
    r2 = (s - la * dth) / phi_left_rad
    return r1, r2
