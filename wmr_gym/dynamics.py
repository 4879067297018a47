"""Newton-Euler dynamics of the robot and its wheel/floor contacts (thesis ch. 3, rebuilt).

The printed equations of motion lost most of their symbols; this module rebuilds them from
Newton-Euler with Table 1's geometry, following the thesis's structure: unknown contact forces and
motor torques ``X`` satisfy a linear system ``Z X = b`` with fewer equations than unknowns, and the
thesis picks the **weighted minimum-norm solution** (3-15)
``X = W^-1 Z^T (Z W^-1 Z^T)^-1 b`` with ``W = diag(w_tau I, w_f I)``.

Frames and sign conventions: body frame at the centre of mass (CoM), x forward, y left, z up.
Wheel 1 is the right driven wheel at (0, -l_a), wheel 2 the left one at (0, +l_a); the front
castor's swivel axis is at (+l_e, +l_c), the rear one's at (-l_e, -l_c) (l_c = 0 by default, see
``params``). The CoM is at height h above the floor and above the axle's midpoint.

Unknowns (10), in this order::

    X = [tau_1, tau_2,  F1x, F2x,  F1y, F2y,  N1, N2, N3, N4]

motor torques (N m), longitudinal and lateral floor forces on the driven wheels (N), normal loads
on right wheel, left wheel, front castor, rear castor (N).

Equations (8):

1-2. spin of each driven wheel i (radius R_i, spin inertia I_w = m_w R_i^2 / 2)::

        beta tau_i - R_i F_ix - (xi_c + xi_r) R_i s_i N_i = I_w w_i' + (xi_v / 2) R_i^2 w_i

     ``s_i = tanh(R_i w_i / v_eps)`` is the smoothed sign of the wheel's rolling speed. The viscous
     drive-train torque ``(xi_v/2) R_i^2 w_i`` per wheel makes straight driving at speed v cost the
     total force ``xi_v v`` (SPEC 3's anchor ``tau = R xi_v v / (2 beta)``); Coulomb (xi_c) and
     rolling (xi_r) friction act on the wheel's normal load.
3.   longitudinal: ``F1x + F2x + C3x + C4x = M v'``
4.   lateral: ``F1y + F2y + C3y + C4y = M v w`` (centripetal; no lateral slip at the axle)
5.   yaw about the CoM: ``l_a (F1x - F2x) + sum_j (x_j C_jy - y_j C_jx) = I_z w'``
6.   vertical: ``N1 + N2 + N3 + N4 = M g``
7.   roll about the CoM: ``sum_k y_k N_k + h sum_k F_ky = 0``
8.   pitch about the CoM: ``-sum_k x_k N_k - h sum_k F_kx = 0``

     so acceleration shifts load to the rear castor and turning shifts it to the outer wheel; the
     load's height l_Lh raises h and with it this coupling.

Castor j rolls with resistance ``C_j = -xi_r N_j u_j``, ``u_j`` the smoothed unit vector of its
swivel axis's velocity (a castor trails its axis; its 0.018 m trail l_g is dropped).

**Kept:** everything above, including the wheels' spin inertia (it adds m_w to the effective
mass, 1.3 %) and the castors' rolling resistance with its yaw moment.
**Dropped**, with their size at 1 m/s and 1 rad/s: the gyroscopic roll moment of the spinning
wheels ``w I_w (w1 + w2)`` (0.28 N m against the 42 N m of centripetal roll moment, 0.7 %); the
pitch reaction of the wheels' spin acceleration ``I_w (w1' + w2')`` (0.28 N m per 1 m/s^2 against
42 N m, 0.7 %); the castor trail (moves the castor contact 1.8 cm, < 0.1 % of its moment arm);
castor swivel and spin inertia (no mass given in Table 1); motor rotor inertia (not given); roll
and pitch motion of the body (rigid suspension); air drag.

Null space and the minimum-norm choice. ``Z`` has full row rank 8, so the solution set has two
free directions: how the lateral force splits between the driven wheels (minimum norm: equally),
and how the weight splits between the driven wheels and the castors (the four-point support is
statically indeterminate). Along the second direction the motor torques change through the
friction terms, so the weights ``w_tau, w_f`` matter (very slightly). With equal weights the rest
load is Mg/4 on every contact.

Two implementations, tested equal to 1e-9:

* :func:`contact_system` / :func:`inverse_dynamics_minnorm` build ``Z`` and ``b`` and apply (3-15)
  literally (batched with NumPy);
* :func:`inverse_dynamics` / :func:`forward_dynamics` use a particular solution plus the explicit
  null-space projection: the same point, but cheap enough for every physics sub-step, and they
  accept plain floats as well as arrays with leading batch dimensions.

Forward dynamics uses that the torques are affine in the accelerations for a fixed velocity state:
``tau = A(v, w) (v', w') + c(v, w)``; it evaluates the inverse dynamics at three accelerations and
solves the 2x2 system, so forward then inverse dynamics is the identity to round-off by
construction.
"""

from __future__ import annotations

import math
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import NDArray

from .params import RobotParams
from .robot import RobotModel, unpack
from .scalar import ScalarMath

__all__ = [
    "ContactSolution",
    "DynamicsWeights",
    "contact_system",
    "inverse_dynamics_minnorm",
    "inverse_dynamics",
    "forward_dynamics",
    "forward_traction",
    "kinetic_energy",
    "dissipated_power",
    "rollout",
]


class DynamicsWeights(NamedTuple):
    """Weights of the minimum-norm solution (3-15): ``W = diag(w_tau I_2, w_f I_8)``."""

    torque: float = 1.0
    force: float = 1.0


DEFAULT_WEIGHTS = DynamicsWeights()


class ContactSolution(NamedTuple):
    """Motor torques (N m) and floor forces (N); each field a float or an array of batch shape."""

    tau_right: Any
    tau_left: Any
    fx_right: Any
    fx_left: Any
    fy_right: Any
    fy_left: Any
    n_right: Any
    n_left: Any
    n_front: Any
    n_rear: Any

    def as_array(self) -> NDArray[np.float64]:
        """Shape (..., 10) in the order of ``X``."""
        return np.stack(np.broadcast_arrays(*[np.asarray(f, dtype=float) for f in self]), axis=-1)


def _lib(*xs):
    """``math`` for plain floats (fast scalar path), ``numpy`` otherwise."""
    for x in xs:
        if type(x) is not float and not isinstance(x, (float, int)):
            return np
    return math


class _State(NamedTuple):
    """Velocity-dependent quantities shared by every acceleration at one state."""

    w1: Any
    w2: Any
    s1: Any
    s2: Any
    u3x: Any
    u3y: Any
    u4x: Any
    u4y: Any
    m3: Any
    m4: Any


def _castor_mounts(p: RobotParams) -> tuple[tuple[float, float], tuple[float, float]]:
    return (p.castor_x_offset_m, p.castor_y_offset_m), (-p.castor_x_offset_m, -p.castor_y_offset_m)


def _state(p: RobotParams, v, w, r1: float, r2: float) -> _State:
    xp = _lib(v, w)
    la, eps = p.half_track_m, p.friction_smoothing_speed_m_per_s
    w1 = (v + la * w) / r1
    w2 = (v - la * w) / r2
    s1 = xp.tanh(r1 * w1 / eps)
    s2 = xp.tanh(r2 * w2 / eps)
    (x3, y3), (x4, y4) = _castor_mounts(p)
    # swivel-axis velocity (v - w y_j, w x_j), smoothed to a unit vector
    vx3, vy3 = v - w * y3, w * x3
    vx4, vy4 = v - w * y4, w * x4
    n3 = xp.sqrt(vx3 * vx3 + vy3 * vy3 + eps * eps)
    n4 = xp.sqrt(vx4 * vx4 + vy4 * vy4 + eps * eps)
    u3x, u3y, u4x, u4y = vx3 / n3, vy3 / n3, vx4 / n4, vy4 / n4
    m3 = x3 * u3y - y3 * u3x  # yaw moment arm of -xi_r N_j u_j, per unit force
    m4 = x4 * u4y - y4 * u4x
    return _State(w1, w2, s1, s2, u3x, u3y, u4x, u4y, m3, m4)


def contact_system(
    robot: RobotModel | RobotParams,
    v: Any,
    w: Any,
    vdot: Any,
    wdot: Any,
    radius_right_m: float | None = None,
    radius_left_m: float | None = None,
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The thesis's ``Z X = b`` (3-13, 3-14): ``Z`` of shape (..., 8, 10), ``b`` of shape (..., 8)."""
    p, _, r1, r2 = unpack(robot, None, radius_right_m, radius_left_m)
    v, w, vdot, wdot = np.broadcast_arrays(
        *(np.asarray(a, dtype=float) for a in (v, w, vdot, wdot))
    )
    st = _state(p, v, w, r1, r2)
    la, h, beta = p.half_track_m, p.com_height_m, p.gear_ratio
    kd, xr = p.coulomb_friction_coeff + p.rolling_friction_coeff, p.rolling_friction_coeff
    (x3, y3), (x4, y4) = _castor_mounts(p)
    m, iz = p.total_mass_kg, p.yaw_inertia_kg_m2
    shape = v.shape
    z = np.zeros(shape + (8, 10))
    b = np.zeros(shape + (8,))
    # 1-2: wheel spin
    z[..., 0, 0] = beta
    z[..., 0, 2] = -r1
    z[..., 0, 6] = -kd * r1 * st.s1
    z[..., 1, 1] = beta
    z[..., 1, 3] = -r2
    z[..., 1, 7] = -kd * r2 * st.s2
    iw1, iw2 = 0.5 * p.wheel_mass_kg * r1**2, 0.5 * p.wheel_mass_kg * r2**2
    xv = p.viscous_friction_kg_per_s
    b[..., 0] = iw1 * (vdot + la * wdot) / r1 + 0.5 * xv * r1**2 * st.w1
    b[..., 1] = iw2 * (vdot - la * wdot) / r2 + 0.5 * xv * r2**2 * st.w2
    # 3: longitudinal
    z[..., 2, 2] = 1.0
    z[..., 2, 3] = 1.0
    z[..., 2, 8] = -xr * st.u3x
    z[..., 2, 9] = -xr * st.u4x
    b[..., 2] = m * vdot
    # 4: lateral
    z[..., 3, 4] = 1.0
    z[..., 3, 5] = 1.0
    z[..., 3, 8] = -xr * st.u3y
    z[..., 3, 9] = -xr * st.u4y
    b[..., 3] = m * v * w
    # 5: yaw
    z[..., 4, 2] = la
    z[..., 4, 3] = -la
    z[..., 4, 8] = -xr * st.m3
    z[..., 4, 9] = -xr * st.m4
    b[..., 4] = iz * wdot
    # 6: vertical
    z[..., 5, 6:10] = 1.0
    b[..., 5] = p.weight_n
    # 7: roll: sum y_k N_k + h sum F_ky = 0
    z[..., 6, 6] = -la
    z[..., 6, 7] = la
    z[..., 6, 8] = y3 - h * xr * st.u3y
    z[..., 6, 9] = y4 - h * xr * st.u4y
    z[..., 6, 4] = h
    z[..., 6, 5] = h
    # 8: pitch: -sum x_k N_k - h sum F_kx = 0
    z[..., 7, 8] = -x3 + h * xr * st.u3x
    z[..., 7, 9] = -x4 + h * xr * st.u4x
    z[..., 7, 2] = -h
    z[..., 7, 3] = -h
    return z, b


def _weight_vector(weights: DynamicsWeights) -> NDArray[np.float64]:
    return np.array([weights.torque] * 2 + [weights.force] * 8, dtype=float)


def inverse_dynamics_minnorm(
    robot: RobotModel | RobotParams,
    v: Any,
    w: Any,
    vdot: Any,
    wdot: Any,
    weights: DynamicsWeights | None = None,
    radius_right_m: float | None = None,
    radius_left_m: float | None = None,
) -> NDArray[np.float64]:
    """(3-15) literally: ``X = W^-1 Z^T (Z W^-1 Z^T)^-1 b``; returns X of shape (..., 10)."""
    params, weights, r1, r2 = unpack(robot, weights, radius_right_m, radius_left_m)
    z, b = contact_system(params, v, w, vdot, wdot, r1, r2)
    winv = 1.0 / _weight_vector(weights)
    zw = z * winv  # Z W^-1
    g = zw @ np.swapaxes(z, -1, -2)
    lam = np.linalg.solve(g, b[..., None])[..., 0]
    return winv * (np.swapaxes(z, -1, -2) @ lam[..., None])[..., 0]


class _Null(NamedTuple):
    """The load-sharing null direction of Z at one state (N += (-1, -1, 1, 1), see module doc)."""

    et1: Any
    et2: Any
    e1x: Any
    e2x: Any
    ey: Any
    den: Any


def _null(p: RobotParams, st: _State, r1: float, r2: float, weights: DynamicsWeights) -> _Null:
    la, beta = p.half_track_m, p.gear_ratio
    kd, xr = p.coulomb_friction_coeff + p.rolling_friction_coeff, p.rolling_friction_coeff
    e_sx = xr * (st.u3x + st.u4x)
    e_dx = xr * (st.m3 + st.m4) / la
    e1x, e2x = 0.5 * (e_sx + e_dx), 0.5 * (e_sx - e_dx)
    ey = 0.5 * xr * (st.u3y + st.u4y)
    et1 = (r1 * e1x - kd * r1 * st.s1) / beta
    et2 = (r2 * e2x - kd * r2 * st.s2) / beta
    wt, wf = weights
    den = wt * (et1 * et1 + et2 * et2) + wf * (e1x * e1x + e2x * e2x + 2 * ey * ey + 4.0)
    return _Null(et1, et2, e1x, e2x, ey, den)


def _solve(
    p: RobotParams,
    st: _State,
    nl: _Null,
    v,
    w,
    vdot,
    wdot,
    r1: float,
    r2: float,
    weights: DynamicsWeights,
    homogeneous: Any = False,
) -> ContactSolution:
    """Particular solution + projection off the null direction ``nl`` (see module doc).

    ``homogeneous=True`` drops the terms that do not depend on the accelerations (weight,
    centripetal, viscous), giving the linear part used by :func:`forward_dynamics`. An array
    ``inhom`` of 0/1 factors instead (``homogeneous="mask"``, factors in ``vdot``'s leading axis)
    evaluates several cases in one pass; see :func:`_forward_batched`.
    """
    la, h, beta = p.half_track_m, p.com_height_m, p.gear_ratio
    kd, xr = p.coulomb_friction_coeff + p.rolling_friction_coeff, p.rolling_friction_coeff
    cy, le = p.castor_y_offset_m, p.castor_x_offset_m
    m, iz = p.total_mass_kg, p.yaw_inertia_kg_m2
    mw, xv = p.wheel_mass_kg, p.viscous_friction_kg_per_s
    if homogeneous is True:
        quarter, vw, visc1, visc2 = 0.0, 0.0, 0.0, 0.0
    else:
        quarter, vw = 0.25 * p.weight_n, v * w
        visc1, visc2 = 0.5 * xv * r1 * r1 * st.w1, 0.5 * xv * r2 * r2 * st.w2
        if homogeneous is not False:  # an array of 0/1 factors: 1 keeps the state-only terms
            quarter, vw, visc1, visc2 = (homogeneous * t for t in (quarter, vw, visc1, visc2))
    # normal loads with N1 + N2 = N3 + N4 = Mg / 2
    d34 = -h * m * vdot / le  # N3 - N4 (pitch)
    d21 = (-h * m * vw - cy * d34) / la  # N2 - N1 (roll)
    n1, n2 = quarter - 0.5 * d21, quarter + 0.5 * d21
    n3, n4 = quarter + 0.5 * d34, quarter - 0.5 * d34
    fy = 0.5 * (m * vw + xr * (st.u3y * n3 + st.u4y * n4))
    sx = m * vdot + xr * (st.u3x * n3 + st.u4x * n4)
    dx = (iz * wdot + xr * (st.m3 * n3 + st.m4 * n4)) / la
    f1x, f2x = 0.5 * (sx + dx), 0.5 * (sx - dx)
    wd1, wd2 = (vdot + la * wdot) / r1, (vdot - la * wdot) / r2
    t1 = (0.5 * mw * r1 * r1 * wd1 + visc1 + r1 * f1x + kd * r1 * st.s1 * n1) / beta
    t2 = (0.5 * mw * r2 * r2 * wd2 + visc2 + r2 * f2x + kd * r2 * st.s2 * n2) / beta
    wt, wf = weights
    num = wt * (t1 * nl.et1 + t2 * nl.et2) + wf * (
        f1x * nl.e1x + f2x * nl.e2x + 2 * fy * nl.ey - n1 - n2 + n3 + n4
    )
    c = num / nl.den
    return ContactSolution(
        t1 - c * nl.et1,
        t2 - c * nl.et2,
        f1x - c * nl.e1x,
        f2x - c * nl.e2x,
        fy - c * nl.ey,
        fy - c * nl.ey,
        n1 + c,
        n2 + c,
        n3 - c,
        n4 - c,
    )


def _prep(*xs):
    for x in xs:
        if type(x) is not float and not isinstance(x, (float, int)):
            return tuple(np.broadcast_arrays(*(np.asarray(x, dtype=float) for x in xs)))
    return tuple(float(x) for x in xs)


def inverse_dynamics(
    robot: RobotModel | RobotParams,
    v: Any,
    w: Any,
    vdot: Any,
    wdot: Any,
    weights: DynamicsWeights | None = None,
    radius_right_m: float | None = None,
    radius_left_m: float | None = None,
) -> ContactSolution:
    """Reference motion (v m/s, w rad/s, v' m/s^2, w' rad/s^2) -> motor torques and floor forces.

    Same result as :func:`inverse_dynamics_minnorm` (the thesis's 3-15), computed in closed form.
    Floats in, floats out; arrays broadcast. ``robot``: a :class:`~wmr_gym.robot.RobotModel`
    (or a ``RobotParams``, the nominal robot; the keyword overrides are for that case only).
    """
    params, weights, r1, r2 = unpack(robot, weights, radius_right_m, radius_left_m)
    v, w, vdot, wdot = _prep(v, w, vdot, wdot)
    st = _state(params, v, w, r1, r2)
    return _solve(params, st, _null(params, st, r1, r2, weights), v, w, vdot, wdot, r1, r2, weights)


def forward_dynamics(
    robot: RobotModel | RobotParams,
    v: Any,
    w: Any,
    tau_right: Any,
    tau_left: Any,
    weights: DynamicsWeights | None = None,
    radius_right_m: float | None = None,
    radius_left_m: float | None = None,
):
    """Motor torques (N m) at state (v, w) -> accelerations (v' m/s^2, w' rad/s^2) and contact forces.

    Returns ``(vdot, wdot, ContactSolution)``. The torques are taken as given (saturation is the
    plant's job). ``robot``: a :class:`~wmr_gym.robot.RobotModel` (or a ``RobotParams``, as for
    :func:`inverse_dynamics`).
    """
    params, weights, r1, r2 = unpack(robot, weights, radius_right_m, radius_left_m)
    v, w, tau_right, tau_left = _prep(v, w, tau_right, tau_left)
    return forward_prepared(params, weights, r1, r2, v, w, tau_right, tau_left)


def forward_prepared(params, weights, r1, r2, v, w, tau_right, tau_left):
    """:func:`forward_dynamics` for callers that hold the model's parts and pass floats, or
    arrays of one shape (the plant, every physics sub-step)."""
    st = _state(params, v, w, r1, r2)
    nl = _null(params, st, r1, r2, weights)
    if isinstance(v, np.ndarray):
        return _forward_batched(params, st, nl, v, w, tau_right, tau_left, r1, r2, weights)
    return _forward_scalar(params, st, nl, v, w, tau_right, tau_left, r1, r2, weights)


def _forward_generic(params, st, nl, v, w, tau_right, tau_left, r1, r2, weights):
    """:func:`forward_dynamics` by three calls of :func:`_solve` (the reference the fused
    scalar and batched paths are tested against)."""
    c0 = _solve(params, st, nl, v, w, 0.0, 0.0, r1, r2, weights)
    dv = _solve(params, st, nl, v, w, 1.0, 0.0, r1, r2, weights, homogeneous=True)
    dw = _solve(params, st, nl, v, w, 0.0, 1.0, r1, r2, weights, homogeneous=True)
    a11, a12, a21, a22 = dv.tau_right, dw.tau_right, dv.tau_left, dw.tau_left
    b1, b2 = tau_right - c0.tau_right, tau_left - c0.tau_left
    det = a11 * a22 - a12 * a21
    vdot = (a22 * b1 - a12 * b2) / det
    wdot = (a11 * b2 - a21 * b1) / det
    # the solution is affine in the accelerations: combine instead of solving a fourth time
    sol = ContactSolution._make(
        [f0 + fv * vdot + fw * wdot for f0, fv, fw in zip(c0, dv, dw, strict=True)]
    )
    return vdot, wdot, sol


def _forward_scalar(p, st, nl, v, w, tau_right, tau_left, r1, r2, weights):
    """:func:`forward_dynamics` on plain floats (tested equal to :func:`_forward_generic`). The
    plant calls this every physics sub-step."""
    c0, cv, cw = _affine_scalar(p, st, nl, v, w, r1, r2, weights)
    a11, a12, a21, a22 = cv[0], cw[0], cv[1], cw[1]
    b1, b2 = tau_right - c0[0], tau_left - c0[1]
    det = a11 * a22 - a12 * a21
    vdot = (a22 * b1 - a12 * b2) / det
    wdot = (a11 * b2 - a21 * b1) / det
    # (no strict=: numba compiles this function for the plant, wmr_gym._kernels)
    f = [a + bv * vdot + bw * wdot for a, bv, bw in zip(c0, cv, cw)]  # noqa: B905
    return vdot, wdot, ContactSolution(f[0], f[1], f[2], f[3], f[4], f[4], f[5], f[6], f[7], f[8])


def _affine_scalar(p, st, nl, v, w, r1, r2, weights):
    """The contact solution at rest acceleration and its unit responses to v' and w', each as
    (tau1, tau2, F1x, F2x, Fy, N1, N2, N3, N4) on plain floats: :func:`_solve`'s three cases
    written out in one body, the terms that vanish in the responses dropped."""
    la, h, beta = p.half_track_m, p.com_height_m, p.gear_ratio
    kd, xr = p.coulomb_friction_coeff + p.rolling_friction_coeff, p.rolling_friction_coeff
    cy, le = p.castor_y_offset_m, p.castor_x_offset_m
    m, iz = p.total_mass_kg, p.yaw_inertia_kg_m2
    mw, xv = p.wheel_mass_kg, p.viscous_friction_kg_per_s
    wt, wf = weights
    s1, s2, u3x, u3y, u4x, u4y, m3, m4 = st.s1, st.s2, st.u3x, st.u3y, st.u4x, st.u4y, st.m3, st.m4
    et1, et2, e1x, e2x, ey, den = nl
    k1, k2 = kd * r1 * s1, kd * r2 * s2
    i1, i2 = 0.5 * mw * r1 * r1, 0.5 * mw * r2 * r2

    def project(t1, t2, f1x, f2x, fy, n1, n2, n3, n4):
        num = wt * (t1 * et1 + t2 * et2) + wf * (
            f1x * e1x + f2x * e2x + 2 * fy * ey - n1 - n2 + n3 + n4
        )
        c = num / den
        return (
            t1 - c * et1,
            t2 - c * et2,
            f1x - c * e1x,
            f2x - c * e2x,
            fy - c * ey,
            n1 + c,
            n2 + c,
            n3 - c,
            n4 - c,
        )

    # at rest acceleration: weight, centripetal and viscous terms only
    q, vw = 0.25 * p.weight_n, v * w
    d21 = -h * m * vw / la
    n1, n2, n3, n4 = q - 0.5 * d21, q + 0.5 * d21, q, q
    fy = 0.5 * (m * vw + xr * (u3y * n3 + u4y * n4))
    sx = xr * (u3x * n3 + u4x * n4)
    dx = xr * (m3 * n3 + m4 * n4) / la
    f1x, f2x = 0.5 * (sx + dx), 0.5 * (sx - dx)
    t1 = (0.5 * xv * r1 * r1 * st.w1 + r1 * f1x + k1 * n1) / beta
    t2 = (0.5 * xv * r2 * r2 * st.w2 + r2 * f2x + k2 * n2) / beta
    c0 = project(t1, t2, f1x, f2x, fy, n1, n2, n3, n4)
    # unit v': load moves to the rear castor (pitch) and across (roll, through l_c)
    d34 = -h * m / le
    d21 = -cy * d34 / la
    n1, n2, n3, n4 = -0.5 * d21, 0.5 * d21, 0.5 * d34, -0.5 * d34
    fy = 0.5 * xr * (u3y * n3 + u4y * n4)
    sx = m + xr * (u3x * n3 + u4x * n4)
    dx = xr * (m3 * n3 + m4 * n4) / la
    f1x, f2x = 0.5 * (sx + dx), 0.5 * (sx - dx)
    t1 = (i1 / r1 + r1 * f1x + k1 * n1) / beta
    t2 = (i2 / r2 + r2 * f2x + k2 * n2) / beta
    cv = project(t1, t2, f1x, f2x, fy, n1, n2, n3, n4)
    # unit w': no load transfer
    dx = iz / la
    t1 = (i1 * la / r1 + r1 * 0.5 * dx) / beta
    t2 = (-i2 * la / r2 - r2 * 0.5 * dx) / beta
    cw = project(t1, t2, 0.5 * dx, -0.5 * dx, 0.0, 0.0, 0.0, 0.0, 0.0)
    return c0, cv, cw


def forward_traction(params, weights, r1, r2, v, w, tau_right, tau_left, slip_right, slip_left):
    """Forward dynamics with each driven wheel either rolling or sliding on the floor.

    A rolling wheel (``slip_i = 0``) keeps its spin equation (1-2): its motor torque is given,
    as in :func:`forward_prepared`. A sliding wheel (``slip_i = +1``: spinning faster than the
    floor passes, ``-1``: slower, braking or locked) transmits the kinetic friction
    ``F_ix = slip_i mu N_i`` (``mu = params.tire_friction_coeff``) and its spin is free (the
    plant integrates it). The contact solution stays affine in (v', w'), so each wheel's
    condition is one linear equation and the pair a 2x2 system. A rolling wheel whose floor
    force would exceed ``mu N_i`` starts to slide in that force's direction, and the system is
    solved again (at most twice). Floats or arrays of one shape; returns ``(vdot, wdot,
    ContactSolution, slip_right, slip_left)``; a sliding wheel's ``tau`` field in the solution is
    the torque rolling would have needed, not its motor's.
    """
    st = _state(params, v, w, r1, r2)
    nl = _null(params, st, r1, r2, weights)
    if isinstance(v, np.ndarray):
        xp: Any = np
        F: Any = _affine_batched(params, st, nl, v, w, r1, r2, weights)  # F[field][case]
    else:
        xp = ScalarMath
        c0, cv, cw = _affine_scalar(params, st, nl, v, w, r1, r2, weights)
        F = [(a, b, c) for a, b, c in zip(c0, cv, cw, strict=True)]
        F.insert(5, F[4])  # Fy right and left are one value: ContactSolution's 10 fields
    mu = params.tire_friction_coeff
    slips = [slip_right, slip_left]
    taus = (tau_right, tau_left)
    for _ in range(3):
        rows = []
        for i in (0, 1):
            t, fx, n, s = F[i], F[2 + i], F[6 + i], slips[i]
            k = s * mu
            slide = s != 0
            rows.append(
                (
                    xp.where(slide, fx[1] - k * n[1], t[1]),
                    xp.where(slide, fx[2] - k * n[2], t[2]),
                    xp.where(slide, k * n[0] - fx[0], taus[i] - t[0]),
                )
            )
        (a11, a12, b1), (a21, a22, b2) = rows
        det = a11 * a22 - a12 * a21
        vdot = (a22 * b1 - a12 * b2) / det
        wdot = (a11 * b2 - a21 * b1) / det
        sol = ContactSolution._make([f[0] + f[1] * vdot + f[2] * wdot for f in F])
        changed = False
        for i, (fx, n) in enumerate(((sol.fx_right, sol.n_right), (sol.fx_left, sol.n_left))):
            over = (slips[i] == 0) & (xp.abs(fx) > mu * n)
            if np.any(over):
                slips[i] = xp.where(over, xp.sign(fx), slips[i])
                changed = True
        if not changed:
            break
    return vdot, wdot, sol, slips[0], slips[1]


# rows: vdot, wdot, state-only factor; columns: at rest acceleration, unit v', unit w'
_CASES = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [1.0, 0.0, 0.0]])


def _forward_batched(p, st, nl, v, w, tau_right, tau_left, r1, r2, weights):
    """:func:`forward_dynamics` for arrays: the three evaluations of the particular solution
    (at rest acceleration, and the unit responses to v' and w') stacked on a new leading axis of
    length 3, so that every NumPy operation runs once on three times the data (the per-call
    overhead, not the arithmetic, is what costs at batch sizes of a few hundred)."""
    stacked = _affine_batched(p, st, nl, v, w, r1, r2, weights)
    t1, t2 = stacked[0], stacked[1]
    a11, a12, a21, a22 = t1[1], t1[2], t2[1], t2[2]
    b1, b2 = tau_right - t1[0], tau_left - t2[0]
    det = a11 * a22 - a12 * a21
    vdot = (a22 * b1 - a12 * b2) / det
    wdot = (a11 * b2 - a21 * b1) / det
    sol = stacked[:, 0] + stacked[:, 1] * vdot + stacked[:, 2] * wdot
    return vdot, wdot, ContactSolution._make(sol)


def _affine_batched(p, st, nl, v, w, r1, r2, weights):
    """The contact solution at rest acceleration and its unit responses to v' and w', as one
    array (10 fields in :class:`ContactSolution`'s order, 3 cases, ...)."""
    shape = (3,) + (1,) * v.ndim
    vd, wd, inhom = (c.reshape(shape) for c in _CASES)
    all3 = _solve(p, st, nl, v, w, vd, wd, r1, r2, weights, homogeneous=inhom)
    return np.stack(np.broadcast_arrays(*all3))  # (10, 3, ...)


def kinetic_energy(
    robot: RobotModel | RobotParams,
    v: Any,
    w: Any,
    radius_right_m: float | None = None,
    radius_left_m: float | None = None,
):
    """Kinetic energy (J): translation, yaw, and the driven wheels' spin."""
    params, _, r1, r2 = unpack(robot, None, radius_right_m, radius_left_m)
    la = params.half_track_m
    w1, w2 = (v + la * w) / r1, (v - la * w) / r2
    iw1, iw2 = 0.5 * params.wheel_mass_kg * r1**2, 0.5 * params.wheel_mass_kg * r2**2
    return 0.5 * (
        params.total_mass_kg * v * v
        + params.yaw_inertia_kg_m2 * w * w
        + iw1 * w1 * w1
        + iw2 * w2 * w2
    )


def dissipated_power(
    robot: RobotModel | RobotParams,
    v: Any,
    w: Any,
    sol: ContactSolution,
    radius_right_m: float | None = None,
    radius_left_m: float | None = None,
):
    """Power (W) lost to viscous, Coulomb and rolling friction at state (v, w) with loads ``sol``."""
    p, _, r1, r2 = unpack(robot, None, radius_right_m, radius_left_m)
    st = _state(p, v, w, r1, r2)
    kd, xr = p.coulomb_friction_coeff + p.rolling_friction_coeff, p.rolling_friction_coeff
    xv = p.viscous_friction_kg_per_s
    wheel = sum(
        0.5 * xv * r * r * om * om + kd * r * s * n * om
        for r, om, s, n in ((r1, st.w1, st.s1, sol.n_right), (r2, st.w2, st.s2, sol.n_left))
    )
    (x3, y3), (x4, y4) = _castor_mounts(p)
    castor = xr * sol.n_front * (st.u3x * (v - w * y3) + st.u3y * w * x3) + xr * sol.n_rear * (
        st.u4x * (v - w * y4) + st.u4y * w * x4
    )
    return wheel + castor


def rollout(
    robot: RobotModel | RobotParams,
    torques_nm: Any,
    hold_s: float,
    substeps: int = 20,
    pose0: tuple[float, float, float] = (0.0, 0.0, 0.0),
    v0: float = 0.0,
    w0: float = 0.0,
    weights: DynamicsWeights | None = None,
    radius_right_m: float | None = None,
    radius_left_m: float | None = None,
) -> NDArray[np.float64]:
    """Integrate the analytic model (2-14 with forward dynamics) by classical RK4.

    ``torques_nm`` has shape (n, 2): motor torques (right, left) held for ``hold_s`` seconds each,
    integrated in ``substeps`` RK4 steps per hold. Returns the states (n + 1, 5) with columns
    x, y, theta, v, w (no skid: the no-slip model itself). The reference the pymunk plant is
    tested against.
    """
    tq = np.asarray(torques_nm, dtype=float)
    if tq.ndim != 2 or tq.shape[1] != 2:
        raise ValueError(f"rollout: torques_nm must have shape (n, 2), got {tq.shape}")

    model = RobotModel(*unpack(robot, weights, radius_right_m, radius_left_m))

    def f(s, t1, t2):
        x, y, th, v, w = s
        vd, wd, _ = forward_dynamics(model, v, w, t1, t2)
        return (v * math.cos(th), v * math.sin(th), w, vd, wd)

    s = (float(pose0[0]), float(pose0[1]), float(pose0[2]), float(v0), float(w0))
    out = [s]
    h = hold_s / substeps
    for t1, t2 in tq:
        t1, t2 = float(t1), float(t2)
        for _ in range(substeps):
            k1 = f(s, t1, t2)
            k2 = f(tuple(a + 0.5 * h * b for a, b in zip(s, k1, strict=True)), t1, t2)
            k3 = f(tuple(a + 0.5 * h * b for a, b in zip(s, k2, strict=True)), t1, t2)
            k4 = f(tuple(a + h * b for a, b in zip(s, k3, strict=True)), t1, t2)
            s = tuple(
                a + h / 6.0 * (b1 + 2 * b2 + 2 * b3 + b4)
                for a, b1, b2, b3, b4 in zip(s, k1, k2, k3, k4, strict=True)
            )
        out.append(s)
    return np.array(out)
