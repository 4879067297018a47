"""The pymunk plant: N robots driven by :mod:`wmr_gym.dynamics`, each in its own world of walls.

pymunk is imported here and nowhere else in the package.

:class:`BatchPlant` holds N robots in **one** pymunk ``Space``. Robot ``i``'s walls are placed in
its own region of the plane (its world's frame shifted by ``origin[i]``), and robots collide
with walls only, never with each other, so the N robots are N independent plants. State is read
and written in bulk with ``pymunk.batch``; the thesis's dynamics are evaluated for all N robots
at once by :func:`~wmr_gym.dynamics.forward_dynamics`'s array path (plain floats when N = 1,
which is faster there). Everything the plant reports is in each world's own frame.

Each physics sub-step of ``dt`` seconds, for every robot:

1. the motor torques (held over the control step) were checked (NaN/inf raise ``ValueError``)
   and saturated to ``[tau_min, tau_max]``; the saturation is reported;
2. from the state at the start of the sub-step (the body-frame speed ``v`` along the heading
   and the yaw rate ``w``) the **midpoint rule**: ``(v, w)`` half a sub-step on is predicted
   from the accelerations, and ``forward_dynamics`` evaluated there; its accelerations, wheel
   and castor floor forces and normal loads (the middle of the sub-step's) take ``(v, w)`` to
   the end of the sub-step, and are what the plant reports; the heading at the end is
   ``theta + (w + w') dt / 2``. The prediction uses the accelerations at the start of the
   sub-step on the first sub-step of a torque hold (a second evaluation of
   ``forward_dynamics``), and the previous sub-step's (middle) accelerations on the others,
   which differ from those at the start by O(dt): the prediction is then O(dt^2) off, and the
   sub-step still second order, at one evaluation;
3. the **lateral no-slip constraint** at the driven axle is an impulse that cancels the lateral
   velocity in the end heading's frame, capped at ``mu (N1 + N2) dt`` (the tyre friction on
   the driven wheels' normal loads): a violent command skids, and the plant reports it;
4. Chipmunk gets the **mean** of the start and end velocities (world frame) and yaw rates as the
   body's velocity, and the force and torque that take it to the end ones over its step: its
   step moves the body with the mean (the trapezoidal rule, so the chord follows the middle
   heading of the arc, as dead reckoning's mid-point rule 4-3 does), then the velocity becomes
   the end one, then wall contacts (static segments) are resolved and change it; the next
   sub-step reads it back, so walls push the robot as they should.

Traction. With ``traction="no_slip"`` (the default, the thesis's assumption) longitudinal
slip is not modelled: at the torque limit a wheel pushes ``beta tau_max / R = 667 N`` while
``mu N`` is only about 240 N, so a real robot of these numbers would spin its wheels; the plant
transmits the traction regardless, and reports ``traction_exceeds_friction`` so users can see
it. With ``traction="friction_circle"`` each driven wheel's floor force stays within its
friction circle ``mu N_i``: a wheel whose rolling would need more slides
(:func:`~wmr_gym.dynamics.forward_traction`: it transmits ``mu N_i`` along its slip), spins or
locks with its own rotational dynamics (wheel inertia, drive-train viscous and Coulomb friction
against the motor torque and the floor force), and grips again when its slip speed changes
sign; the lateral no-slip impulse is capped by what each wheel's longitudinal force leaves of
its circle (longitudinal force first: a spinning wheel holds nothing sideways). Then
``traction_exceeds_friction`` means a wheel slides, ``wheel_rates()`` are the wheels' own
spins, and the encoders count the spin, not the distance rolled, so dead reckoning drifts
under wheelspin. Below the grip limit both modes give the same trajectory.

Integration accuracy. The sub-step is **second order** in ``dt`` (midpoint rule on the
velocities, trapezoidal rule on the pose and the wheel angles; one dynamics evaluation per
sub-step, two on a hold's first). Against the analytic model
(:func:`~wmr_gym.dynamics.rollout`, RK4), 10 s of random torques from rest, 0 and 20 kg load,
at the default 0.01 s (``python -m benchmarks.plant_accuracy``: seeds 0-3, 5, 6; 2-core VM at
load average 3.2): at most 0.058 mm and 0.005 deg for +/-4 N m held 0.5 s; at most 0.52 mm
and 0.016 deg for +/-10 N m held 0.25 s (about the traction limit, 10.9 N m; the first-order
scheme this replaced gave up to 1.1 cm and 0.25 deg there). Halving the step divides the
largest error by 3.4-4.4 (the hard case from 0.005 s; from 0.01 s a wheel's speed crosses the
smoothed Coulomb friction's 0.02 m/s band in about one step, and the ratio varies).
tests/test_plant.py checks 1 mm / 0.05 deg and the ratio. Not second order: the motor's
torque-speed line (evaluated at the start of each sub-step), a sliding wheel's spin (linearly
implicit Euler), and events within a sub-step (a wheel starting to slide, skid, wall contacts:
O(dt^2) once each).

Wheel encoders: each wheel's angle integrates its rolling rate ``(v +/- l_a w) / R_i`` with the
plant's *true* radii (unequal radii are an option), so a radius mismatch bends a straight command
into an arc that the encoders cannot see (SPEC 6).

Wheel order: inside the package wheel 1 is the **right** wheel and wheel 2 the left one (the
thesis's numbering); arrays with a wheel axis are ``(..., 2)`` in that order.
:func:`wheels_from_action` and :func:`action_order` are the one place where the action's
(left, right) order is converted.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
import pymunk
import pymunk.batch as pb
from pymunk._chipmunk_cffi import lib as _cp

from . import _kernels
from .dynamics import DEFAULT_WEIGHTS, DynamicsWeights, forward_prepared, forward_traction
from .params import RobotParams
from .robot import RobotModel
from .scalar import ScalarMath
from .world import World

__all__ = [
    "BatchPlant",
    "PymunkPlant",
    "PlantState",
    "TRACTION_MODES",
    "ParamsBatch",
    "wheels_from_action",
    "action_order",
    "top_speed_m_per_s",
    "contact_travel_limit_m",
    "reachable_rates",
    "check_physics_dt",
    "CONTACT_SLOP_M",
]

ROBOT_COLLISION_TYPE = 1
WALL_COLLISION_TYPE = 2
ROBOT_CATEGORY = 0b01
WALL_CATEGORY = 0b10
_WALLS_ONLY = pymunk.ShapeFilter(mask=WALL_CATEGORY)
_RIGHT_LEFT = np.array([1.0, -1.0])  # sign of l_a w in each wheel's rolling speed
#: Points of the body outline (in units of half length, half track) for the wall clearance.
OUTLINE_SAMPLES = ((1, 1), (1, 0), (1, -1), (0, -1), (-1, -1), (-1, 0), (-1, 1), (0, 1))
#: Distance between the regions of the plane that hold the N worlds (m); worlds must fit in it.
REGION_SPACING_M = 200.0
#: the plant's traction models (``BatchPlant(traction=...)``, the envs' ``traction`` option)
TRACTION_MODES = ("no_slip", "friction_circle")
#: Overlap (m) a robot may keep with a wall after a physics step (Chipmunk's collision slop):
#: deeper overlaps are undone at the end of the step (:meth:`BatchPlant._space_step`).
CONTACT_SLOP_M = 0.005

_STATE_FIELDS = (
    pb.BodyFields.POSITION
    | pb.BodyFields.ANGLE
    | pb.BodyFields.VELOCITY
    | pb.BodyFields.ANGULAR_VELOCITY
)
#: what each sub-step hands to Chipmunk: the velocity the position moves with, and the force
#: and torque that take it to the sub-step's end velocity (:meth:`BatchPlant._hand_over`)
_SET_FIELDS = (
    pb.BodyFields.VELOCITY
    | pb.BodyFields.ANGULAR_VELOCITY
    | pb.BodyFields.FORCE
    | pb.BodyFields.TORQUE
)


def top_speed_m_per_s(params: RobotParams, radius_m: float | None = None) -> float:
    """The highest rim speed (m/s) a driven wheel of radius ``radius_m`` (default nominal)
    reaches at the motor torque limit: where the drive's power ``beta tau_max / R |u|`` is
    all spent in viscous drive-train friction ``(xi_v / 2) u^2`` (Coulomb and rolling friction
    only lower it): ``2 beta tau_max / (R xi_v)``, 33.3 m/s for Table 1 (the robot measures
    33.15 m/s driving straight and 41.4 rad/s = 33.15 m/s / l_a spinning). ``inf`` without
    viscous friction (nothing then limits the speed)."""
    r = params.wheel_radius_m if radius_m is None else radius_m
    tau = max(abs(params.motor_torque_max_nm), abs(params.motor_torque_min_nm))
    xi = params.viscous_friction_kg_per_s
    return math.inf if xi <= 0 else 2.0 * params.gear_ratio * tau / (r * xi)


def reachable_rates(params: RobotParams, top_speed: float) -> tuple[float, float]:
    """Bounds (|v| m/s, |w| rad/s) that the robot's speed and yaw rate never exceed when
    started at rest, with wheel rim speeds of at most ``top_speed`` at full torque.

    Energy: the kinetic energy ``E = a v^2 + b (l_a w)^2`` (``a = (M + m_w) / 2``,
    ``b = (I_z + m_w l_a^2) / (2 l_a^2)``, the wheels' spin included) can grow only where the
    motors' power ``sum beta tau_max / R |u_i|`` exceeds the viscous loss ``sum xi_v / 2 u_i^2``
    (``u_i = v +/- l_a w``, the rim speeds), a disc per quadrant of (u_1, u_2) through the
    origin and (V, V); Coulomb and rolling friction, the lateral no-slip impulse and the
    inelastic wall contacts only take energy away. So ``E <= E*``, its largest value on those
    discs, and ``|v| <= sqrt(E* / a)``, ``|w| <= sqrt(E* / b) / l_a``: for Table 1 33.3 m/s and
    50.7 rad/s (a crash can turn the whole energy of straight driving into yaw)."""
    if not math.isfinite(top_speed):
        return math.inf, math.inf
    la, mw = params.half_track_m, params.wheel_mass_kg
    a = 0.5 * (params.total_mass_kg + mw)
    b = 0.5 * (params.yaw_inertia_kg_m2 + mw * la * la) / (la * la)
    # on the disc of quadrant (+, +): s = V (1 + x) / 2, t = V sqrt(1 - x^2) / 2, x in [-1, 1]
    # (s = (u1 + u2) / 2, t = (u1 - u2) / 2); quadrant (+, -) swaps s and t
    best = 0.0
    for p, q in ((a, b), (b, a)):  # E / (V^2 / 4) = p (1 + x)^2 + q (1 - x^2)
        xs = [-1.0, 1.0] + ([p / (q - p)] if q > p and -1.0 <= p / (q - p) <= 1.0 else [])
        best = max(best, *(p * (1 + x) ** 2 + q * (1 - x * x) for x in xs))
    e_star = best * top_speed**2 / 4.0
    return math.sqrt(e_star / a), math.sqrt(e_star / b) / la


def contact_travel_limit_m(params: RobotParams, wall_thickness_m: float) -> float:
    """The farthest (m) the robot may move in one physics step for the contacts to be resolved:
    half of (its smallest half-extent plus half the wall's thickness). A robot that hit a wall
    is moved back out along the contact normal (:meth:`BatchPlant._space_step`); that is the
    right way out only while the wall's centre line is still ahead of the robot's centre, i.e.
    while the step moved it less than ``min(l_a, l_b) + thickness / 2`` into the wall (0.9 m
    for Table 1); the factor 1/2 covers speeds above :func:`top_speed_m_per_s` (a spinning
    robot's corner, 1.41 times faster, hitting a wall gives its centre up to that speed)."""
    return 0.5 * (min(params.half_track_m, params.half_length_m) + 0.5 * wall_thickness_m)


def check_physics_dt(
    dt: float, top_speed: float, params: RobotParams, wall_thickness_m: float, option: str
) -> None:
    """``ValueError`` (naming ``option``) unless a robot whose centre's top speed is
    ``top_speed`` (m/s; the mean of its wheels' :func:`top_speed_m_per_s`) moves at most
    :func:`contact_travel_limit_m` in one physics step of ``dt`` seconds."""
    limit = contact_travel_limit_m(params, wall_thickness_m)
    if not math.isfinite(top_speed):
        raise ValueError(
            f"{option}: a robot without viscous drive-train friction (params."
            "viscous_friction_kg_per_s = 0) has no top speed, so no physics step keeps its wall "
            "contacts resolvable; give it viscous friction (or keep domain_randomization's "
            "friction below 1)"
        )
    if top_speed * dt > limit:
        raise ValueError(
            f"{option}: physics_dt = {dt!r} s is too long for the contact solver: at its top "
            f"speed of {top_speed:.3g} m/s the robot moves {top_speed * dt:.3g} m per physics "
            f"step, more than {limit:.3g} m (half of its smallest half-extent plus half the "
            f"{wall_thickness_m:g} m wall thickness): a wall it drives into could get past its "
            "centre within one step and push it out on the far side, through the wall; use "
            f"physics_dt <= {limit / top_speed:.3g} s, or a lower torque limit"
        )


def wheels_from_action(action_lr: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(left, right) along the last axis -> (right, left): the package's wheel 1, wheel 2."""
    return action_lr[..., 1], action_lr[..., 0]


def action_order(per_wheel: np.ndarray) -> np.ndarray:
    """Per-wheel values (..., 2: right, left) -> (..., 2) in the action's (left, right) order."""
    return np.ascontiguousarray(per_wheel[..., ::-1])


class ParamsBatch:
    """N :class:`RobotParams` as one object whose every field and derived quantity is an array
    of shape (N,): it stands in for a ``RobotParams`` in :mod:`wmr_gym.dynamics`, which then
    evaluates N robots with different (randomised) parameters at once."""

    NAMES = tuple(RobotParams.__dataclass_fields__) + (
        "total_mass_kg",
        "com_height_m",
        "yaw_inertia_kg_m2",
        "weight_n",
    )

    def __init__(self, params: list[RobotParams]) -> None:
        self.n = len(params)
        for name in self.NAMES:
            setattr(self, name, np.array([getattr(p, name) for p in params], dtype=float))
        self._matrix: np.ndarray | None = None  # matrix(), built on demand

    def set(self, i: int, p: RobotParams) -> None:
        for name in self.NAMES:
            getattr(self, name)[i] = getattr(p, name)
        self._matrix = None

    def matrix(self) -> np.ndarray:
        """The parameters as one array (N, len(NAMES)), columns in ``NAMES`` order (what the
        compiled sub-step, :func:`wmr_gym._kernels.plant_substep`, reads)."""
        m = self._matrix
        if m is None:
            m = self._matrix = np.column_stack([getattr(self, k) for k in self.NAMES])
        return m

    if TYPE_CHECKING:  # every name in NAMES is an array attribute

        def __getattr__(self, name: str) -> np.ndarray: ...


def _substep(xp, model: RobotModel, th, vx, vy, w, tau1, tau2, dt, wheels=None, pred=None):
    """One physics sub-step's velocity update (module doc, steps 2-4), for floats or arrays
    (``model``: one robot's, or a batch's with array parameters and radii).

    ``th, vx, vy, w``: heading, world velocity and yaw rate at the start of the sub-step.
    ``wheels``: ``None`` for ``traction="no_slip"``; for ``"friction_circle"`` the driven
    wheels' state ``(spin right, spin left, slip right, slip left)`` (rad/s; slip 0 rolling,
    +1/-1 sliding, see :func:`~wmr_gym.dynamics.forward_traction`).
    ``pred``: ``None`` on the first sub-step of a torque hold (the accelerations at the start
    are evaluated), else the previous sub-step's ``(v', w')`` (its middle's), which predict the
    middle of this one (module doc, step 2).
    Returns the world velocity and yaw rate at the end of the sub-step, the wheels' rolled
    angles, diagnostics (from the forces at the middle of the sub-step), the wheels' new
    state (``None`` for no slip), and this sub-step's ``(v', w')`` (the next one's ``pred``).
    The caller moves the body with the mean of the start and end velocities (the trapezoidal
    rule).
    """
    p, weights, r1, r2 = model.params, model.weights, model.radius_right_m, model.radius_left_m
    v = vx * xp.cos(th) + vy * xp.sin(th)  # the body-frame speed along the heading
    la = p.half_track_m
    h = 0.5 * dt
    if wheels is not None:
        om1, om2, s1, s2 = wheels
        # a rolling wheel spins with the floor under it; a sliding one keeps its own spin
        om1 = xp.where(s1 != 0, om1, (v + la * w) / r1)
        om2 = xp.where(s2 != 0, om2, (v - la * w) / r2)
    # midpoint rule on (v, w): the forces at the predicted middle of the sub-step, predicted
    # from the accelerations at its start, or (within a hold) from the previous middle's
    if pred is not None:
        a0, b0 = pred
    elif wheels is None:
        a0, b0, _ = forward_prepared(p, weights, r1, r2, v, w, tau1, tau2)
    else:
        a0, b0, _, s1, s2 = forward_traction(p, weights, r1, r2, v, w, tau1, tau2, s1, s2)
    vm, wm = v + h * a0, w + h * b0
    if wheels is None:
        vdot, wdot, sol = forward_prepared(p, weights, r1, r2, vm, wm, tau1, tau2)
    else:
        vdot, wdot, sol, s1, s2 = forward_traction(p, weights, r1, r2, vm, wm, tau1, tau2, s1, s2)
    v_new = v + vdot * dt
    w_new = w + wdot * dt
    th_new = th + h * (w + w_new)  # the heading at the end (trapezoidal, as the body turns)
    cn, sn = xp.cos(th_new), xp.sin(th_new)
    m = p.total_mass_kg
    mu = p.tire_friction_coeff
    if wheels is None:
        cap = mu * (sol.n_right + sol.n_left) * dt
        traction = (xp.abs(sol.fx_right) > mu * sol.n_right) | (
            xp.abs(sol.fx_left) > mu * sol.n_left
        )
        new_wheels = None
    else:
        # friction circle: lateral grip is what each wheel's longitudinal force leaves of mu N
        cap = (
            _circle_rest(xp, mu * sol.n_right, sol.fx_right)
            + _circle_rest(xp, mu * sol.n_left, sol.fx_left)
        ) * dt
        sp1 = _free_spin(xp, p, r1, om1, tau1, sol.fx_right, sol.n_right, dt, s1)
        sp2 = _free_spin(xp, p, r2, om2, tau2, sol.fx_left, sol.n_left, dt, s2)
        # a sliding wheel grips again once its slip speed R om - (v +/- l_a w) changes sign
        g1, g2 = v_new + la * w_new, v_new - la * w_new
        s1 = xp.where(s1 * (r1 * sp1 - g1) > 0, s1, 0.0)
        s2 = xp.where(s2 * (r2 * sp2 - g2) > 0, s2, 0.0)
        end1, end2 = xp.where(s1 != 0, sp1, g1 / r1), xp.where(s2 != 0, sp2, g2 / r2)
        new_wheels = (end1, end2, s1, s2)
        traction = (s1 != 0) | (s2 != 0)
    # the old world velocity seen in the new frame: its lateral part is what the no-slip
    # impulse has to cancel (centripetal turning of the velocity, plus any slip or wall push);
    # the castors' lateral rolling resistance adds to it
    castor_lateral_n = m * vm * wm - (sol.fy_right + sol.fy_left)  # C3y + C4y, from eq. 4
    lat_free = -vx * sn + vy * cn + castor_lateral_n / m * dt
    need = -m * lat_free
    skid = xp.abs(need) > cap
    lat_new = xp.where(skid, lat_free + xp.copysign(cap, need) / m, 0.0)
    # forward: a gripping robot turns its velocity with the body (the tyres' lateral force is
    # centripetal and does no work); a skidding one keeps the old velocity's component along the
    # new heading, as the capped lateral impulse changes only the lateral one (taking the
    # forward speed of the old frame there would add m v_lat w per unit time: energy from
    # nowhere, issue 12's skid runaway)
    fwd = xp.where(skid, vx * cn + vy * sn + vdot * dt, v_new)
    vx_new = fwd * cn - lat_new * sn
    vy_new = fwd * sn + lat_new * cn
    # the encoders: each wheel's mean rate over the sub-step (trapezoidal rule): its rolling
    # rate (no slip, or a rolling wheel) or its own spin (a sliding one)
    if wheels is None:
        om1, om2 = (v + la * w) / r1, (v - la * w) / r2
        end1, end2 = (v_new + la * w_new) / r1, (v_new - la * w_new) / r2
    dphi1 = 0.5 * (om1 + end1) * dt
    dphi2 = 0.5 * (om2 + end2) * dt
    acc = (vdot, wdot)
    return vx_new, vy_new, w_new, dphi1, dphi2, skid, lat_new, sol, traction, new_wheels, acc


def _motor_line(xp, p, om, tau, lo, hi):
    """A DC motor's torque-speed line (stall torque = the limits, no-load speed
    ``p.motor_no_load_speed_rad_per_s`` at the motor): ``tau`` clipped to what the motor gives
    at wheel spin ``om`` (rad/s)."""
    k = p.gear_ratio * om / p.motor_no_load_speed_rad_per_s
    up = xp.clip(hi * (1.0 - k), lo, hi)
    down = xp.clip(lo * (1.0 + k), lo, hi)
    return xp.clip(tau, down, up)


def _circle_rest(xp, limit, fx):
    """What a friction circle of radius ``limit`` leaves for the lateral force beside ``fx``."""
    return xp.sqrt(xp.maximum(limit * limit - fx * fx, 0.0))


def _free_spin(xp, p, r, om, tau, fx, n, dt, slip):
    """A sliding wheel's spin after ``dt``: ``I_w om' = beta tau - R F_x - (xi_v/2) R^2 om -
    (xi_c + xi_r) R N tanh(R om / v_eps)`` (the no-slip model's wheel equation 1-2 with the
    floor force given), linearly implicit in ``om`` (the smoothed Coulomb term is stiff near
    zero spin). Rolling wheels (``slip == 0``) are returned unchanged."""
    iw = 0.5 * p.wheel_mass_kg * r * r
    c = 0.5 * p.viscous_friction_kg_per_s * r * r
    kd = (p.coulomb_friction_coeff + p.rolling_friction_coeff) * r * n
    eps = p.friction_smoothing_speed_m_per_s
    s = xp.tanh(r * om / eps)
    acc = (p.gear_ratio * tau - r * fx - c * om - kd * s) / iw
    slope = -(c + kd * (1.0 - s * s) * r / eps) / iw
    return xp.where(slip != 0, om + dt * acc / (1.0 - dt * slope), om)


class BatchPlant:
    """N robots as pymunk bodies, each in its own :class:`~wmr_gym.world.World`.

    Parameters
    ----------
    n: number of robots.
    params: the robots' nominal parameters (geometry is shared; each robot's masses, friction
        and radii are set per episode by :meth:`place`).
    dt: physics sub-step in seconds (default 0.01 s).
    weights: minimum-norm weights of the dynamics (3-15).
    traction: ``"no_slip"`` (default: the thesis's assumption, the wheels roll whatever the
        torque) or ``"friction_circle"`` (each driven wheel's floor force within mu N_i; a
        wheel beyond it spins or locks, see the module docstring).

    Per-robot state (arrays, world frames): ``pose`` (N, 3: x m, y m, theta rad, unwrapped),
    ``v_m_per_s``, ``w_rad_per_s``, ``wheel_angle_rad`` (N, 2: right, left), and after each
    :meth:`step`: ``applied_torque_nm`` (N, 2), ``saturated`` (N, 2), ``in_contact``,
    ``contact_impulse_ns``, ``skidding``, ``castor_lifted``, ``lateral_slip_m_per_s``,
    ``traction_exceeds_friction``, ``normal_loads_n`` (N, 4: right, left, front, rear);
    with ``traction="friction_circle"`` also ``wheel_spin_rad_per_s`` (N, 2) and ``wheel_slip``
    (N, 2: 0 rolling, +1 spinning faster than the floor, -1 slower or locked).
    """

    def __init__(
        self,
        n: int,
        params: RobotParams,
        dt: float = 0.01,
        weights: DynamicsWeights = DEFAULT_WEIGHTS,
        traction: str = "no_slip",
    ) -> None:
        if traction not in TRACTION_MODES:
            raise ValueError(
                f"BatchPlant: traction must be one of {TRACTION_MODES}, got {traction!r}"
            )
        self.traction = traction
        if not (isinstance(n, (int, np.integer)) and n >= 1):
            raise ValueError(f"BatchPlant: n must be a positive integer, got {n!r}")
        if not (math.isfinite(dt) and dt > 0):
            raise ValueError(f"BatchPlant: dt must be a positive number of seconds, got {dt!r}")
        self.n = int(n)
        self.dt = float(dt)
        self.weights = weights
        self.nominal = params
        self.params = ParamsBatch([params] * self.n)
        self.robot_params: list[RobotParams] = [params] * self.n  # as last placed
        #: each robot's model (parameters, weights, true radii) as last placed
        r = params.wheel_radius_m
        self.models: list[RobotModel] = [RobotModel(params, weights, r, r)] * self.n
        self.radii_m = np.full((self.n, 2), params.wheel_radius_m)  # true radii: right, left
        side = math.ceil(math.sqrt(self.n))
        k = np.arange(self.n)
        self.origin = REGION_SPACING_M * np.stack([k % side, k // side], axis=1).astype(float)
        space = pymunk.Space()
        space.gravity = (0.0, 0.0)
        space.iterations = 20
        space.collision_slop = CONTACT_SLOP_M
        # Chipmunk corrects no overlap itself (its correction is a hidden per-body bias velocity
        # that no pickle keeps): the plant moves a robot out of a wall after each step instead
        # (:meth:`_space_step`)
        space.collision_bias = 1.0
        self.space = space
        #: this step's overlaps, (robot, normal x, normal y, depth m), from the post-solve callback
        self._overlaps: list[tuple[int, float, float, float]] = []
        self.bodies: list[pymunk.Body] = []
        self._id_to_index: dict[int, int] = {}
        self._robot_ids = np.zeros(self.n, dtype=np.uintp)  # robot i's body id
        for i in range(self.n):
            self._new_body(i, params)
        self.wall_shapes: list[list[pymunk.Segment]] = [[] for _ in range(self.n)]
        self.worlds: list[World | None] = [None] * self.n
        self._buf = pb.Buffer()
        lay = pb.get_body_layout(_STATE_FIELDS)
        # the state record's float stride and the columns of x, y, angle, vx, vy, w
        pos, vel = lay[pb.BodyFields.POSITION][0], lay[pb.BodyFields.VELOCITY][0]
        self._state_cols = (
            lay.float_stride,
            [pos, pos + 1, lay[pb.BodyFields.ANGLE][0], vel, vel + 1],
            lay[pb.BodyFields.ANGULAR_VELOCITY][0],
        )
        self._cols6 = np.array([*self._state_cols[1], self._state_cols[2]], dtype=np.int64)
        flay = pb.get_body_layout(_SET_FIELDS)
        # one spare record: the static body, listed once it holds wall shapes (its row stays 0)
        self._force_rec = np.zeros((self.n + 1, flay.float_stride))
        #: columns of vx, w, Fx, torque in those records (vy, Fy follow vx, Fx)
        self._force_cols = np.array(
            [
                flay[f][0]
                for f in (
                    pb.BodyFields.VELOCITY,
                    pb.BodyFields.ANGULAR_VELOCITY,
                    pb.BodyFields.FORCE,
                    pb.BodyFields.TORQUE,
                )
            ],
            dtype=np.int64,
        )
        self._set_buf = pb.Buffer()
        self._map_records()
        self._wall_owner: dict[pymunk.Segment, int] = {}
        space.on_collision(
            ROBOT_COLLISION_TYPE,
            WALL_COLLISION_TYPE,
            begin=self._own_walls_only,
            post_solve=self._on_contact,
        )
        self.mass = np.full(self.n, params.total_mass_kg)
        self.inertia = np.full(self.n, params.yaw_inertia_kg_m2)
        # state
        self.time_s = np.zeros(self.n)
        self.pose = np.zeros((self.n, 3))
        self.velocity_world = np.zeros((self.n, 2))
        self.v_m_per_s = np.zeros(self.n)
        self.w_rad_per_s = np.zeros(self.n)
        self.wheel_angle_rad = np.zeros((self.n, 2))
        self.applied_torque_nm = np.zeros((self.n, 2))
        self.saturated = np.zeros((self.n, 2), dtype=bool)
        self.in_contact = np.zeros(self.n, dtype=bool)
        self.contact_impulse_ns = np.zeros(self.n)
        self.skidding = np.zeros(self.n, dtype=bool)
        #: a castor's normal load went below zero during the last step: the robot would tip
        #: (the rigid model keeps it down; the thesis's model has no lift-off)
        self.castor_lifted = np.zeros(self.n, dtype=bool)
        self.lateral_slip_m_per_s = np.zeros(self.n)
        self.traction_exceeds_friction = np.zeros(self.n, dtype=bool)
        self.normal_loads_n = np.tile(np.array(params.rest_normal_loads_n), (self.n, 1))
        self._out1 = np.empty(15)  # the compiled one-robot sub-step's output
        self.torque_min_nm = np.full(self.n, params.motor_torque_min_nm)
        self.torque_max_nm = np.full(self.n, params.motor_torque_max_nm)
        #: friction_circle: each driven wheel's spin (rad/s) and slip state (0, +1, -1)
        self.wheel_spin_rad_per_s = np.zeros((self.n, 2))
        self.wheel_slip = np.zeros((self.n, 2))
        self._read_state()

    def _new_body(self, i: int, params: RobotParams) -> pymunk.Body:
        """A fresh body for robot ``i`` (Chipmunk keeps a contact's position bias on the body, so a
        reused body would carry the last episode's wall push into the first step of the next)."""
        la, lb = self.nominal.half_track_m, self.nominal.half_length_m
        body = pymunk.Body(params.total_mass_kg, params.yaw_inertia_kg_m2)
        body.position = tuple(self.origin[i])
        shape = pymunk.Poly.create_box(body, (2 * lb, 2 * la))
        shape.friction = 0.5
        shape.elasticity = 0.0
        shape.collision_type = ROBOT_COLLISION_TYPE
        shape.filter = pymunk.ShapeFilter(categories=ROBOT_CATEGORY, mask=WALL_CATEGORY)
        if i < len(self.bodies):
            old = self.bodies[i]
            self.space.remove(old, *old.shapes)
            del self._id_to_index[old.id]
            self.bodies[i] = body
        else:
            self.bodies.append(body)
        self.space.add(body, shape)
        self._id_to_index[body.id] = i
        self._robot_ids[i] = body.id
        return body

    def _map_records(self) -> None:
        """Which batch record holds which robot. Chipmunk lists the dynamic bodies (the robots)
        first, then the static body once it holds wall shapes."""
        buf = self._buf
        buf.clear()
        pb.get_space_bodies(self.space, pb.BodyFields.BODY_ID, buf)
        ids = np.frombuffer(buf.int_buf(), dtype=np.uintp)[: self.n]
        robot_ids = self._robot_ids
        sorter = np.argsort(robot_ids)
        at = np.minimum(np.searchsorted(robot_ids, ids, sorter=sorter), self.n - 1)
        order = sorter[at]
        if not (np.array_equal(robot_ids[order], ids) and len(np.unique(order)) == self.n):
            raise RuntimeError("BatchPlant: pymunk did not list the robot bodies first")
        self._order = order  # record k holds robot _order[k]
        self._inverse = np.argsort(order)  # robot i is record _inverse[i]
        self._records_stale = False

    # ------------------------------------------------------------------------------------------
    def place(
        self,
        i: int,
        params: RobotParams,
        world: World | None,
        pose: tuple[float, float, float],
        v_m_per_s: float = 0.0,
        radius_right_m: float | None = None,
        radius_left_m: float | None = None,
    ) -> None:
        """Start robot ``i`` afresh: its parameters, world, pose (world frame) and speed.

        Its old walls are removed and the new ones added, so no contact impulse cached by
        Chipmunk survives into the new episode (replays stay exact).
        """
        for name, r in (("radius_right_m", radius_right_m), ("radius_left_m", radius_left_m)):
            if r is not None and not (math.isfinite(r) and r > 0):
                raise ValueError(f"BatchPlant: {name} must be > 0, got {r!r}")
        x, y, th = (float(c) for c in pose)
        space = self.space
        for seg in self.wall_shapes[i]:
            space.remove(seg)
            self._wall_owner.pop(seg, None)
        self.wall_shapes[i] = []
        ox, oy = self.origin[i]
        if world is not None:
            bx0, by0, bx1, by1 = world.bounds()
            half = 0.5 * REGION_SPACING_M
            if max(abs(bx0), abs(by0), abs(bx1), abs(by1)) > half - 10.0:
                raise ValueError(
                    f"BatchPlant: world {world.name!r} spans {world.bounds()!r} m; worlds must "
                    f"lie within +/-{half - 10.0:g} m of their origin"
                )
            radii = [
                params.wheel_radius_m if r is None else r for r in (radius_right_m, radius_left_m)
            ]
            check_physics_dt(
                self.dt,
                0.5 * sum(top_speed_m_per_s(params, r) for r in radii),  # the centre's
                params,
                world.wall_thickness_m,
                f"BatchPlant.place (world {world.name!r})",
            )
            radius = 0.5 * world.wall_thickness_m
            for a, b in world.walls:
                seg = pymunk.Segment(
                    space.static_body, (a[0] + ox, a[1] + oy), (b[0] + ox, b[1] + oy), radius
                )
                seg.friction = 0.5
                seg.elasticity = 0.0
                seg.collision_type = WALL_COLLISION_TYPE
                seg.filter = pymunk.ShapeFilter(categories=WALL_CATEGORY)
                space.add(seg)
                self.wall_shapes[i].append(seg)
                self._wall_owner[seg] = i
        self.worlds[i] = world
        self.params.set(i, params)
        self.robot_params[i] = params
        self.radii_m[i] = (
            params.wheel_radius_m if radius_right_m is None else radius_right_m,
            params.wheel_radius_m if radius_left_m is None else radius_left_m,
        )
        r1, r2 = self.radii_m[i].tolist()
        self.models[i] = RobotModel(params, self.weights, r1, r2)
        self.torque_min_nm[i] = params.motor_torque_min_nm
        self.torque_max_nm[i] = params.motor_torque_max_nm
        body = self._new_body(i, params)
        self._records_stale = True
        self.mass[i], self.inertia[i] = body.mass, body.moment
        body.position = (x + ox, y + oy)
        body.angle = th
        body.velocity = (v_m_per_s * math.cos(th), v_m_per_s * math.sin(th))
        space.reindex_shapes_for_body(body)
        self.time_s[i] = 0.0
        self.wheel_angle_rad[i] = 0.0
        self.applied_torque_nm[i] = 0.0
        self.saturated[i] = False
        self.in_contact[i] = False
        self.contact_impulse_ns[i] = 0.0
        self.skidding[i] = False
        self.castor_lifted[i] = False
        self.lateral_slip_m_per_s[i] = 0.0
        self.traction_exceeds_friction[i] = False
        self.normal_loads_n[i] = params.rest_normal_loads_n
        self.pose[i] = (x, y, th)
        self.velocity_world[i] = tuple(body.velocity)
        self.w_rad_per_s[i] = 0.0
        self.v_m_per_s[i] = float(v_m_per_s)
        self.wheel_spin_rad_per_s[i] = float(v_m_per_s) / self.radii_m[i]
        self.wheel_slip[i] = 0.0

    @property
    def radius_right_m(self) -> np.ndarray:
        """True right-wheel radii (N,), m (a view of ``radii_m``)."""
        return self.radii_m[:, 0]

    @property
    def radius_left_m(self) -> np.ndarray:
        """True left-wheel radii (N,), m (a view of ``radii_m``)."""
        return self.radii_m[:, 1]

    # --- pickling and copying: the batch buffers are rebuilt, body ids re-read ----------------
    def __getstate__(self):
        state = self.__dict__.copy()
        for key in ("_buf", "_set_buf", "_id_to_index"):
            state.pop(key, None)
        return state

    def __setstate__(self, state):
        self.__dict__.update(state)
        self._buf, self._set_buf = pb.Buffer(), pb.Buffer()
        self._id_to_index = {b.id: i for i, b in enumerate(self.bodies)}
        self._robot_ids = np.array([b.id for b in self.bodies], dtype=np.uintp)
        self._map_records()

    # ------------------------------------------------------------------------------------------
    def saturate(self, tau_right: np.ndarray, tau_left: np.ndarray) -> np.ndarray:
        """Check (finite) and clip to each robot's motor limits; returns (N, 2) right, left."""
        tau = np.stack([np.asarray(tau_right, float), np.asarray(tau_left, float)], axis=-1)
        tau = np.broadcast_to(tau, (self.n, 2))
        if not np.all(np.isfinite(tau)):
            bad = np.argwhere(~np.isfinite(tau))[0]
            name = ("tau_right", "tau_left")[bad[1]]
            raise ValueError(
                f"BatchPlant: motor torque {name} of robot {bad[0]} must be finite, "
                f"got {tau[bad[0], bad[1]]!r}"
            )
        return np.clip(tau, self.torque_min_nm[:, None], self.torque_max_nm[:, None])

    def step(self, tau_right_nm: Any, tau_left_nm: Any, n_substeps: int = 1) -> None:
        """Advance every robot ``n_substeps`` physics steps with its motor torques held."""
        if self._records_stale:
            self._map_records()
        if self.n == 1:
            self._step_scalar(tau_right_nm, tau_left_nm, n_substeps)
        else:
            tau = self.saturate(tau_right_nm, tau_left_nm)
            raw = np.broadcast_to(
                np.stack([np.asarray(tau_right_nm, float), np.asarray(tau_left_nm, float)], -1),
                (self.n, 2),
            )
            self.saturated = tau != raw
            self.applied_torque_nm = tau.copy()
            self.in_contact = np.zeros(self.n, dtype=bool)
            self.contact_impulse_ns = np.zeros(self.n)
            self._step_batched(n_substeps)
        self.time_s += n_substeps * self.dt

    def _compiled_kernel(self, which: int) -> Any:
        """The compiled sub-step (:func:`wmr_gym._kernels.plant_substep`; ``which`` 0: N
        robots, 1: one), or ``None`` where it does not serve: numba absent, or an option it
        does not cover (``traction="friction_circle"``, the motor's torque-speed line)."""
        if not _kernels.NUMBA or self.traction != "no_slip":
            return None
        if np.any(self.params.motor_no_load_speed_rad_per_s != math.inf):
            return None
        return _kernels.plant_substep()[which]

    def _step_batched(self, n_substeps: int) -> None:
        kernel = self._compiled_kernel(0)
        if kernel is not None:
            return self._step_compiled(kernel, n_substeps)
        dt, space = self.dt, self.space
        model = RobotModel(self.params, self.weights, self.radius_right_m, self.radius_left_m)
        t1, t2 = self.applied_torque_nm[:, 0], self.applied_torque_nm[:, 1]
        skid_any = np.zeros(self.n, dtype=bool)
        lift_any = np.zeros(self.n, dtype=bool)
        rec, (vc, wc, fc, tc) = self._force_rec, self._force_cols
        order = self._inverse
        wheels = None
        if self.traction == "friction_circle":
            spin, slip = self.wheel_spin_rad_per_s, self.wheel_slip
            wheels = (spin[:, 0], spin[:, 1], slip[:, 0], slip[:, 1])
        speed_line = bool(np.any(self.params.motor_no_load_speed_rad_per_s != math.inf))
        cmd = (t1, t2)
        pred = None  # the torques changed: the first sub-step evaluates at its start
        for _ in range(n_substeps):
            th = self.pose[:, 2].copy()
            vx, vy = self.velocity_world[:, 0], self.velocity_world[:, 1]
            w = self.w_rad_per_s
            if speed_line:
                spins = self.wheel_rates() if wheels is None else np.stack(wheels[:2], -1)
                if wheels is not None:  # rolling wheels spin with the floor
                    spins = np.where(
                        np.stack(wheels[2:], -1) != 0, spins, self.wheel_rates_rolling()
                    )
                t1, t2 = (
                    _motor_line(
                        np, self.params, spins[:, i], cmd[i], self.torque_min_nm, self.torque_max_nm
                    )
                    for i in (0, 1)
                )
            vxn, vyn, wn, d1, d2, skid, lat, sol, trac, wheels, pred = _substep(
                np, model, th, vx, vy, w, t1, t2, dt, wheels, pred
            )
            self.wheel_angle_rad[:, 0] += d1
            self.wheel_angle_rad[:, 1] += d2
            skid_any |= skid
            lift_any |= np.minimum(sol.n_front, sol.n_rear) < 0.0
            # Chipmunk moves the body with the mean velocity (trapezoidal rule), then the force
            # takes it to the end velocity, then wall contacts act on that
            rec[order, vc] = 0.5 * (vx + vxn)
            rec[order, vc + 1] = 0.5 * (vy + vyn)
            rec[order, wc] = 0.5 * (w + wn)
            rec[order, fc] = self.mass * (vxn - vx) / (2.0 * dt)
            rec[order, fc + 1] = self.mass * (vyn - vy) / (2.0 * dt)
            rec[order, tc] = self.inertia * (wn - w) / (2.0 * dt)
            self._set_buf.set_float_buf(rec.reshape(-1))
            pb.set_space_bodies(space, _SET_FIELDS, self._set_buf)
            self._space_step(dt)
            self._read_state()
        self._diagnostics(skid_any, lat, sol, trac)
        self.castor_lifted = lift_any
        if speed_line:
            self.saturated = self.saturated | (np.stack([t1, t2], -1) != self.applied_torque_nm)
            self.applied_torque_nm = np.stack([t1, t2], -1)
        if wheels is not None:
            self.wheel_spin_rad_per_s = np.stack(wheels[:2], axis=-1)
            self.wheel_slip = np.stack(wheels[2:], axis=-1)

    def _step_compiled(self, kernel: Any, n_substeps: int) -> None:
        """:meth:`_step_batched` with the dynamics of all robots in one compiled loop over
        :func:`_substep` (``kernel``: :func:`wmr_gym._kernels.plant_substep`; tested equal)."""
        dt, space = self.dt, self.space
        p = self.params.matrix()
        wts = np.array(self.weights, dtype=float)
        r1, r2 = np.ascontiguousarray(self.radii_m[:, 0]), np.ascontiguousarray(self.radii_m[:, 1])
        t1 = np.ascontiguousarray(self.applied_torque_nm[:, 0])
        t2 = np.ascontiguousarray(self.applied_torque_nm[:, 1])
        out = np.empty((self.n, 15))
        skid_any = np.zeros(self.n, dtype=bool)
        lift_any = np.zeros(self.n, dtype=bool)
        rec = self._force_rec
        fx = (self.mass, self.inertia, rec, self._inverse, self._force_cols, self.wheel_angle_rad,
              skid_any, lift_any)  # fmt: skip
        for k in range(n_substeps):
            kernel(
                p, wts, r1, r2, self.pose, self.velocity_world, self.w_rad_per_s, t1, t2, dt,
                out, fx, k == 0,
            )  # fmt: skip
            self._set_buf.set_float_buf(rec.reshape(-1))
            pb.set_space_bodies(space, _SET_FIELDS, self._set_buf)
            self._space_step(dt)
            self._read_state()
        self.skidding = skid_any
        self.castor_lifted = lift_any
        self.lateral_slip_m_per_s = out[:, 6].copy()
        self.traction_exceeds_friction = out[:, 11] > 0.0
        self.normal_loads_n = out[:, 7:11].copy()

    def _step_scalar(self, tau_right_nm: Any, tau_left_nm: Any, n_substeps: int) -> None:
        """N = 1 in plain floats (NumPy's per-call cost would dominate a single robot)."""
        t1, t2 = (
            float(np.asarray(tau_right_nm).reshape(-1)[0]),
            float(np.asarray(tau_left_nm).reshape(-1)[0]),
        )
        for name, t in (("tau_right", t1), ("tau_left", t2)):
            if not math.isfinite(t):
                raise ValueError(
                    f"BatchPlant: motor torque {name} of robot 0 must be finite, got {t!r}"
                )
        lo, hi = float(self.torque_min_nm[0]), float(self.torque_max_nm[0])
        c1, c2 = min(max(t1, lo), hi), min(max(t2, lo), hi)
        self.saturated[0] = (c1 != t1, c2 != t2)
        self.applied_torque_nm[0] = (c1, c2)
        self.in_contact[0] = False
        self.contact_impulse_ns[0] = 0.0
        dt, body = self.dt, self.bodies[0]
        model = self.models[0]
        a1, a2 = float(self.wheel_angle_rad[0, 0]), float(self.wheel_angle_rad[0, 1])
        m, iz = body.mass, body.moment
        skid_any = lift_any = False
        wheels = None
        if self.traction == "friction_circle":
            wheels = (*self.wheel_spin_rad_per_s[0].tolist(), *self.wheel_slip[0].tolist())
        p0 = model.params
        speed_line = p0.motor_no_load_speed_rad_per_s != math.inf
        t1_cmd, t2_cmd = c1, c2
        compiled = self._compiled_kernel(1) if wheels is None and not speed_line else None
        if compiled is not None:
            prow, wts, out = self.params.matrix()[0:1], np.array(self.weights, float), self._out1
            r1, r2 = self.radii_m[0].tolist()
        pred = None  # the torques changed: the first sub-step evaluates at its start
        for k in range(n_substeps):
            th = body.angle
            vx, vy = body.velocity
            w = body.angular_velocity
            if compiled is not None:  # the same _substep, compiled (wmr_gym._kernels)
                compiled(prow, wts, r1, r2, th, vx, vy, w, c1, c2, dt, out, k == 0)
                vxn, vyn, wn, d1, d2, skid_f, lat, *loads, trac_f, _, _, _ = out.tolist()
                skid, trac = skid_f > 0.0, trac_f > 0.0
            else:
                if speed_line:
                    om1, om2 = self._spins_scalar(wheels, th, vx, vy, w)
                    c1 = _motor_line(ScalarMath, p0, om1, t1_cmd, lo, hi)
                    c2 = _motor_line(ScalarMath, p0, om2, t2_cmd, lo, hi)
                vxn, vyn, wn, d1, d2, skid, lat, sol, trac, wheels, pred = _substep(
                    ScalarMath, model, th, vx, vy, w, c1, c2, dt, wheels, pred
                )
                loads = [sol.n_right, sol.n_left, sol.n_front, sol.n_rear]
            a1 += d1
            a2 += d2
            skid_any = skid_any or skid
            lift_any = lift_any or loads[2] < 0.0 or loads[3] < 0.0
            # as in _step_batched: moved with the mean velocity, pushed to the end one
            body.velocity = (0.5 * (vx + vxn), 0.5 * (vy + vyn))
            body.angular_velocity = 0.5 * (w + wn)
            body.force = (m * (vxn - vx) / (2.0 * dt), m * (vyn - vy) / (2.0 * dt))
            body.torque = iz * (wn - w) / (2.0 * dt)
            self._space_step(dt)
        self.wheel_angle_rad[0] = (a1, a2)
        if speed_line:
            self.applied_torque_nm[0] = (c1, c2)
            self.saturated[0] = (c1 != t1, c2 != t2)
        if wheels is not None:
            self.wheel_spin_rad_per_s[0] = wheels[:2]
            self.wheel_slip[0] = wheels[2:]
        x, y = body.position
        th = body.angle
        vx, vy = body.velocity
        w = body.angular_velocity
        ox, oy = self.origin[0]
        self.pose[0] = (x - ox, y - oy, th)
        self.velocity_world[0] = (vx, vy)
        self.w_rad_per_s[0] = w
        self.v_m_per_s[0] = vx * math.cos(th) + vy * math.sin(th)
        self.skidding[0] = skid_any
        self.castor_lifted[0] = lift_any
        self.lateral_slip_m_per_s[0] = lat
        self.traction_exceeds_friction[0] = trac
        self.normal_loads_n[0] = loads

    def _spins_scalar(self, wheels, th, vx, vy, w) -> tuple[float, float]:
        """Robot 0's wheel spins (rad/s) at the start of a sub-step."""
        v = vx * math.cos(th) + vy * math.sin(th)
        la = float(self.params.half_track_m[0])
        r1, r2 = self.radii_m[0].tolist()
        om1, om2 = (v + la * w) / r1, (v - la * w) / r2
        if wheels is not None:
            om1 = wheels[0] if wheels[2] != 0 else om1
            om2 = wheels[1] if wheels[3] != 0 else om2
        return om1, om2

    def _diagnostics(self, skid, lat, sol, trac) -> None:
        self.skidding = np.asarray(skid, dtype=bool).reshape(self.n)
        self.lateral_slip_m_per_s = np.asarray(lat, dtype=float).reshape(self.n)
        self.traction_exceeds_friction = np.asarray(trac, dtype=bool).reshape(self.n)
        self.normal_loads_n = np.stack(
            [
                np.asarray(f, dtype=float).reshape(self.n)
                for f in (sol.n_right, sol.n_left, sol.n_front, sol.n_rear)
            ],
            axis=-1,
        )

    def _own_walls_only(self, arbiter, space, data) -> None:
        """Chipmunk's begin callback: a robot touches only its own world's walls (a robot that
        drove 100 m out of its region passes through another world's walls untouched)."""
        robot_shape, wall = arbiter.shapes
        if self._wall_owner.get(wall) != self._id_to_index.get(robot_shape.body.id):
            arbiter.process_collision = False

    def _on_contact(self, arbiter, space, data) -> None:
        """Chipmunk's post-solve callback: called only for robot-wall pairs in contact.

        Records the contact and its overlap, then forgets the contact's accumulated impulses:
        Chipmunk would start the next step's solve from them (warm starting), state that a pickle
        or copy of the Space does not carry exactly (pymunk gives the copy's shapes new ids, so the
        cached impulses no longer match). Every step then solves its contacts from zero, as a
        first contact, and depends only on the bodies' positions and velocities."""
        i = self._id_to_index[arbiter.shapes[0].body.id]
        self.in_contact[i] = True
        self.contact_impulse_ns[i] += abs(arbiter.total_impulse)
        # the cffi arbiter: pymunk has no public setter for the cached impulses (and its
        # contact_point_set is slow); Chipmunk's own accessors, in the handler's shape order
        arb = arbiter._arbiter
        count = arb.count
        depth = -min(_cp.cpArbiterGetDepth(arb, k) for k in range(count))
        if depth > CONTACT_SLOP_M:
            n = _cp.cpArbiterGetNormal(arb)  # from the robot into the wall
            self._overlaps.append((i, n.x, n.y, depth))
        for k in range(count):
            con = arb.contacts[k]
            con.jnAcc = 0.0
            con.jtAcc = 0.0

    def _space_step(self, dt: float) -> None:
        """Chipmunk's step, then every robot that overlaps a wall by more than
        :data:`CONTACT_SLOP_M` moved straight out along the contact normals until it overlaps by
        that much (Chipmunk has already stopped its motion into the wall; the body now stands
        where it hit). So a robot never ends a step deeper in a wall than the slop, whatever its
        speed; :func:`max_physics_dt` bounds the step so that the wall a robot hit is still behind
        its centre when this happens (else it would be pushed out on the far side)."""
        self.space.step(dt)
        if not self._overlaps:
            return
        by_robot: dict[int, list[tuple[float, float, float]]] = {}
        for i, nx, ny, depth in self._overlaps:
            by_robot.setdefault(i, []).append((nx, ny, depth))
        self._overlaps.clear()
        for i, cons in by_robot.items():
            cons.sort()  # the same result whatever order Chipmunk reported the contacts in
            tx = ty = 0.0
            for _ in range(4):  # Gauss-Seidel over the contacts (walls meet at corners)
                for nx, ny, depth in cons:
                    excess = depth + nx * tx + ny * ty - CONTACT_SLOP_M
                    if excess > 0.0:
                        tx -= excess * nx
                        ty -= excess * ny
            body = self.bodies[i]
            x, y = body.position
            body.position = (x + tx, y + ty)

    def _read_state(self) -> None:
        """Pose, world velocity and yaw rate of every robot, and the body-frame speed v (along
        the heading)."""
        buf = self._buf
        buf.clear()
        pb.get_space_bodies(self.space, _STATE_FIELDS, buf)
        stride, cols, wcol = self._state_cols
        rec = np.frombuffer(buf.float_buf(), dtype=np.float64).reshape(-1, stride)
        if _kernels.NUMBA:
            w, v = np.empty(self.n), np.empty(self.n)  # new arrays, as below
            _kernels.read_state(
                rec, self._inverse, self._cols6, self.origin, self.pose,
                self.velocity_world, w, v,
            )  # fmt: skip
            self.w_rad_per_s, self.v_m_per_s = w, v
            return
        rec = rec[self._inverse]  # robot order (drops the static body's record)
        pos, th, vel, w = rec[:, cols[0:2]], rec[:, cols[2]], rec[:, cols[3:5]], rec[:, wcol]
        self.pose[:, :2] = pos - self.origin
        self.pose[:, 2] = th
        self.velocity_world[:] = vel
        self.w_rad_per_s = w.copy()
        self.v_m_per_s = vel[:, 0] * np.cos(th) + vel[:, 1] * np.sin(th)

    # ------------------------------------------------------------------------------------------
    def wheel_rates(self) -> np.ndarray:
        """True wheel spin rates (N, 2: right, left) in rad/s (with no slip, the rolling rates
        of the body's motion)."""
        if self.traction == "friction_circle":
            return self.wheel_spin_rad_per_s.copy()
        return self.wheel_rates_rolling()

    def wheel_rates_rolling(self) -> np.ndarray:
        """The rolling rates (N, 2) of the body's motion, rad/s (the wheels' spins with no slip)."""
        lw = (self.params.half_track_m * self.w_rad_per_s)[:, None] * _RIGHT_LEFT
        return (self.v_m_per_s[:, None] + lw) / self.radii_m

    # --- geometry queries by pymunk (fast for a few robots; WallBatch's NumPy ones for many) ---
    def raycast(
        self,
        origin: np.ndarray,
        direction: np.ndarray,
        max_range_m: np.ndarray,
        rows: np.ndarray | None = None,
    ) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`wmr_gym.world.WallBatch.raycast` by pymunk's ``segment_query_first``."""
        idx = np.arange(self.n) if rows is None else rows
        m, r = origin.shape[:2]
        dist = np.full((m, r), np.inf)
        cos_inc = np.zeros((m, r))
        rng = np.broadcast_to(max_range_m, (r,))
        query = self.space.segment_query_first
        for j, i in enumerate(idx):
            ox, oy = self.origin[i]
            for k in range(r):
                x0, y0 = float(origin[j, k, 0]) + ox, float(origin[j, k, 1]) + oy
                dx, dy = float(direction[j, k, 0]), float(direction[j, k, 1])
                reach = float(rng[k])
                hit = query((x0, y0), (x0 + dx * reach, y0 + dy * reach), 0.0, _WALLS_ONLY)
                if hit is not None:
                    nrm = hit.normal
                    dist[j, k] = hit.alpha * reach
                    cos_inc[j, k] = -(dx * nrm.x + dy * nrm.y)
        return dist, cos_inc

    def segment_query(
        self, i: int, x: float, y: float, dx: float, dy: float, reach: float
    ) -> tuple[float, float] | None:
        """Robot ``i``'s ray from (x, y) (its world's frame) along the unit (dx, dy), ``reach``
        m long: (distance m, cosine of incidence) of the first wall hit, or ``None``."""
        ox, oy = self.origin[i]
        x0, y0 = x + ox, y + oy
        hit = self.space.segment_query_first(
            (x0, y0), (x0 + dx * reach, y0 + dy * reach), 0.0, _WALLS_ONLY
        )
        if hit is None:
            return None
        nrm = hit.normal
        return hit.alpha * reach, -(dx * nrm.x + dy * nrm.y)

    def clearance(
        self, points: np.ndarray, max_distance_m: float, rows: np.ndarray | None = None
    ) -> np.ndarray:
        """:meth:`wmr_gym.world.WallBatch.clearance` by pymunk's ``point_query_nearest``."""
        idx = range(self.n) if rows is None else rows
        out = np.full(len(points), float(max_distance_m))
        query = self.space.point_query_nearest
        for j, i in enumerate(idx):
            ox, oy = self.origin[i]
            best = max_distance_m
            for px, py in points[j].tolist():
                q = query((px + ox, py + oy), max_distance_m, _WALLS_ONLY)
                if q is not None and q.distance < best:
                    best = q.distance
            out[j] = max(best, 0.0)
        return out

    def clearance_bounded(self, geometry: Any, max_distance_m: float) -> np.ndarray:
        """The body outline's clearance (N,) by ``geometry`` (this plant or a ``WallBatch``),
        capped at ``max_distance_m``; robots whose centre is farther than the outline's
        half-diagonal plus ``max_distance_m`` from every wall are ``max_distance_m`` without
        querying their outline (exact: no outline point can be nearer than that)."""
        reach = float(np.hypot(self.nominal.half_length_m, self.nominal.half_track_m))
        reach += max_distance_m
        centre = self.pose[:, None, :2]
        near = geometry.clearance(centre, reach) < reach
        out = np.full(self.n, float(max_distance_m))
        if near.all():
            return geometry.clearance(self.outline_points(), max_distance_m)
        if near.any():
            idx = np.flatnonzero(near)
            out[idx] = geometry.clearance(self.outline_points()[idx], max_distance_m, idx)
        return out

    def outline_points(self) -> np.ndarray:
        """The body outline's sample points (N, 8, 2) in each world's frame."""
        x, y, th = self.pose[:, 0:1], self.pose[:, 1:2], self.pose[:, 2:3]
        c, s = np.cos(th), np.sin(th)
        samples = np.array(OUTLINE_SAMPLES, dtype=float)
        px = samples[:, 0] * self.params.half_length_m[:, None]
        py = samples[:, 1] * self.params.half_track_m[:, None]
        return np.stack([x + c * px - s * py, y + s * px + c * py], axis=-1)


@dataclass(frozen=True)
class PlantState:
    """A snapshot of the plant (true values, for info/tests; a controller must not read these)."""

    x_m: float
    y_m: float
    theta_rad: float
    v_m_per_s: float
    w_rad_per_s: float
    wheel_angle_right_rad: float
    wheel_angle_left_rad: float


class PymunkPlant:
    """One robot: a :class:`BatchPlant` of one, with plain-float accessors.

    Parameters
    ----------
    params: the robot (Table 1 and options such as the load).
    world: walls; ``None`` for an empty floor.
    dt: physics sub-step in seconds (default 0.01 s).
    radius_right_m, radius_left_m: the plant's true driven-wheel radii (default: nominal R).
    weights: minimum-norm weights of the dynamics (3-15).
    traction: ``"no_slip"`` or ``"friction_circle"`` (see :class:`BatchPlant`).
    """

    def __init__(
        self,
        params: RobotParams,
        world: World | None = None,
        dt: float = 0.01,
        radius_right_m: float | None = None,
        radius_left_m: float | None = None,
        weights: DynamicsWeights = DEFAULT_WEIGHTS,
        traction: str = "no_slip",
    ) -> None:
        self.params = params
        self.world = world
        self.batch = BatchPlant(1, params, dt, weights, traction)
        self.dt = self.batch.dt
        self._radii = (radius_right_m, radius_left_m)
        self.batch.place(0, params, world, (0.0, 0.0, 0.0), 0.0, *self._radii)
        self.radius_right_m = float(self.batch.radius_right_m[0])
        self.radius_left_m = float(self.batch.radius_left_m[0])

    def reset(
        self, x_m: float = 0.0, y_m: float = 0.0, theta_rad: float = 0.0, v_m_per_s: float = 0.0
    ) -> None:
        self.batch.place(0, self.params, self.world, (x_m, y_m, theta_rad), v_m_per_s, *self._radii)

    def step(self, tau_right_nm: float, tau_left_nm: float, n_substeps: int = 1) -> None:
        """Advance ``n_substeps`` physics steps with the motor torques held (zero-order hold)."""
        self.batch.step(tau_right_nm, tau_left_nm, n_substeps)

    # plain-float views of robot 0
    @property
    def pose(self) -> tuple[float, float, float]:
        """True pose (x m, y m, theta rad), theta unwrapped (continuous)."""
        x, y, th = self.batch.pose[0]
        return (float(x), float(y), float(th))

    time_s = property(lambda self: float(self.batch.time_s[0]))
    v_m_per_s = property(lambda self: float(self.batch.v_m_per_s[0]))
    w_rad_per_s = property(lambda self: float(self.batch.w_rad_per_s[0]))
    wheel_angle_right_rad = property(lambda self: float(self.batch.wheel_angle_rad[0, 0]))
    wheel_angle_left_rad = property(lambda self: float(self.batch.wheel_angle_rad[0, 1]))
    skidding = property(lambda self: bool(self.batch.skidding[0]))
    in_contact = property(lambda self: bool(self.batch.in_contact[0]))
    contact_impulse_ns = property(lambda self: float(self.batch.contact_impulse_ns[0]))
    lateral_slip_m_per_s = property(lambda self: float(self.batch.lateral_slip_m_per_s[0]))
    traction_exceeds_friction = property(lambda self: bool(self.batch.traction_exceeds_friction[0]))
    normal_loads_n = property(lambda self: tuple(map(float, self.batch.normal_loads_n[0])))
    applied_torque_nm = property(lambda self: tuple(map(float, self.batch.applied_torque_nm[0])))
    saturated = property(lambda self: tuple(map(bool, self.batch.saturated[0])))

    def state(self) -> PlantState:
        x, y, th = self.pose
        return PlantState(
            x,
            y,
            th,
            self.v_m_per_s,
            self.w_rad_per_s,
            self.wheel_angle_right_rad,
            self.wheel_angle_left_rad,
        )

    def wheel_rates(self) -> tuple[float, float]:
        """True wheel spin rates (right, left) in rad/s."""
        w1, w2 = self.batch.wheel_rates()[0]
        return float(w1), float(w2)

    def raycast(
        self, start: tuple[float, float], end: tuple[float, float]
    ) -> tuple[float, float, float] | None:
        """First wall hit on the segment start -> end (world frame, m), by pymunk's own query.

        Returns ``(distance_m, normal_x, normal_y)`` (the wall's outward normal at the hit) or
        ``None``. The robot's own body is never hit. (The sonars use the batched
        :meth:`~wmr_gym.world.WallBatch.raycast`, tested equal to this.)
        """
        info = self.batch.space.segment_query_first(start, end, 0.0, _WALLS_ONLY)
        if info is None:
            return None
        dx, dy = end[0] - start[0], end[1] - start[1]
        n = info.normal
        return (info.alpha * math.hypot(dx, dy), n.x, n.y)

    def clearance(self, max_distance_m: float = 2.0) -> float:
        """Gap (m) between the body's outline samples and the nearest wall, by pymunk's query."""
        best = max_distance_m
        for px, py in self.batch.outline_points()[0]:
            q = self.batch.space.point_query_nearest(
                (float(px), float(py)), max_distance_m, _WALLS_ONLY
            )
            if q is not None and q.distance < best:
                best = q.distance
        return max(best, 0.0)
