"""Time scaling of a reference to the motor-torque limit, three ways (thesis 5.2 and past it).

* :func:`thesis_scaling` - the rule as printed (5-7): ``eta^2 = min_k tau_lim / tau_com(t_k)``
  (``tau_max / tau`` where tau > 0, ``tau_min / tau`` where tau < 0). It assumes every torque
  scales by eta^2. Only inertial (and centripetal) terms do; viscous friction scales by eta and
  Coulomb/rolling friction not at all (SPEC 5), so with this robot's xi_v = 40 kg/s the rule's
  re-checked torque overshoots the limit whenever it slows a reference down (eta < 1).
* :func:`uniform_scaling` - the largest *feasible* uniform eta, found by bisection on the exact
  inverse dynamics of the scaled reference (every term scales as it really does).
* :func:`time_optimal_scaling` - time-optimal non-uniform retiming along the same path: the
  phase-plane method (Bobrow; Shin & McKay) on a grid of path positions, with the exact
  velocity-dependent torque constraints (viscous friction included, which TOPP-RA's
  ``a s'' + b s'^2 + c`` form cannot express), forward and backward passes that keep each grid
  interval feasible at both its ends.

Every function returns a :class:`ScalingResult` with the retimed reference and its torque
re-checked by inverse dynamics on a fine time grid (``check_dt``, default 1 ms).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..dynamics import inverse_dynamics
from ..params import RobotParams
from .reference import PhaseTiming, Reference, ScaledTiming, coeff_rates, reference_torques

__all__ = [
    "ScalingResult",
    "thesis_eta_squared",
    "thesis_scaling",
    "uniform_scaling",
    "time_optimal_scaling",
    "peak_torque",
    "scale_reference",
]


@dataclass
class ScalingResult:
    """A retimed reference and what its torque really is.

    ``eta`` is the uniform scaler (for ``time_optimal``, the ratio of the original to the new
    duration, for comparison). ``peak_torque_scaled_nm`` is the largest |tau| of the retimed
    reference on the check grid; ``violation_nm`` how far it exceeds the limit (0 if not).
    """

    method: str
    reference: Reference
    eta: float
    travel_time_s: float
    peak_torque_unscaled_nm: float
    peak_torque_scaled_nm: float
    violation_nm: float
    check_dt_s: float
    n_infeasible: int = 0
    profiles: dict | None = None  # time_optimal: s grid, MVC, backward and forward s'

    @property
    def eta_squared(self) -> float:
        return self.eta**2


#: a retimed profile longer than this (s) is treated as stuck (no plan here takes minutes)
MAX_PROFILE_S = 1e3


def peak_torque(params: RobotParams, ref: Reference, dt: float = 0.001) -> tuple[float, float]:
    """(peak |tau| over both motors in N m, worst violation of [tau_min, tau_max] in N m)."""
    sol = reference_torques(params, ref.sample(ref.grid(dt)))
    tau = np.stack([sol.tau_right, sol.tau_left])
    over = max(
        float(np.max(tau - params.motor_torque_max_nm)),
        float(np.max(params.motor_torque_min_nm - tau)),
        0.0,
    )
    return float(np.max(np.abs(tau))), over


def thesis_eta_squared(tau_com: Any, tau_max: float, tau_min: float) -> float:
    """The thesis's admissible scaler (5-7): the minimum over samples of the per-sample bound.

    ``tau_max / tau`` where tau > 0, ``tau_min / tau`` where tau < 0, no bound where tau = 0.
    """
    tau = np.asarray(tau_com, dtype=float).ravel()
    bounds = np.full(tau.shape, np.inf)
    pos, neg = tau > 0, tau < 0
    bounds[pos] = tau_max / tau[pos]
    bounds[neg] = tau_min / tau[neg]
    return float(np.min(bounds)) if bounds.size else math.inf


def _result(method, params, ref, new_ref, eta, check_dt) -> ScalingResult:
    peak0, _ = peak_torque(params, ref, check_dt)
    peak1, over = peak_torque(params, new_ref, check_dt)
    return ScalingResult(
        method, new_ref, float(eta), new_ref.duration, peak0, peak1, over, check_dt
    )


def thesis_scaling(params: RobotParams, ref: Reference, check_dt: float = 0.001) -> ScalingResult:
    """The thesis's rule (5-7) applied literally on the fine grid, then re-checked."""
    sol = reference_torques(params, ref.sample(ref.grid(check_dt)))
    eta2 = thesis_eta_squared(
        np.concatenate([sol.tau_right, sol.tau_left]),
        params.motor_torque_max_nm,
        params.motor_torque_min_nm,
    )
    eta = math.sqrt(eta2)
    new = Reference(ref.path, ScaledTiming(ref.timing, eta))
    return _result("thesis", params, ref, new, eta, check_dt)


def uniform_scaling(
    params: RobotParams,
    ref: Reference,
    check_dt: float = 0.001,
    margin: float = 1.0,
    tol: float = 1e-6,
) -> ScalingResult:
    """The largest uniform eta whose exact torque stays within ``margin`` x the limits.

    The torque of ``s(eta t)`` is evaluated on the original grid points (it is the same motion,
    just at eta times the speed), so the grid is the same for every eta; bisection in log eta.
    """
    t = ref.grid(check_dt)
    s, sd, sdd = ref.timing.sample(t)
    co = ref.path.rate_coeffs(s)
    hi_lim, lo_lim = margin * params.motor_torque_max_nm, margin * params.motor_torque_min_nm

    def feasible(eta: float) -> bool:
        sol = inverse_dynamics(params, *coeff_rates(co, eta * sd, eta**2 * sdd))
        tau = np.stack([sol.tau_right, sol.tau_left])
        return bool(np.all(tau <= hi_lim) and np.all(tau >= lo_lim))

    lo, hi = 1e-3, 1.0
    if not feasible(lo):
        raise ValueError("uniform_scaling: even eta = 1e-3 violates the torque limit")
    while feasible(hi):
        lo, hi = hi, 2 * hi
        if hi > 1e4:
            raise ValueError("uniform_scaling: no torque bound reached up to eta = 1e4")
    while hi / lo - 1 > tol:
        mid = math.sqrt(lo * hi)
        lo, hi = (mid, hi) if feasible(mid) else (lo, mid)
    new = Reference(ref.path, ScaledTiming(ref.timing, lo))
    return _result("uniform", params, ref, new, lo, check_dt)


def _accel_bounds(params, coeffs, sd, lo_lim, hi_lim, grip=False, grip_fraction=1.0, support=False):
    """Admissible path accelerations [alpha, beta] at (s, s') for both motors (arrays).

    ``coeffs`` are the path's rate coefficients at the points (see ``coeff_rates``). With
    ``grip``, states whose centripetal force exceeds the tyre friction on the driven wheels,
    ``|F1y + F2y| > grip_fraction mu (N1 + N2)``, are inadmissible (alpha > beta): the plant
    skids there. With ``support``, every contact's normal load (both driven wheels and both
    castors) must stay >= 0 (a negative one means the robot would tip; the rigid model keeps it
    down): the loads are affine in s'' too, so each gives one more bound.
    """
    zero = 0.0 * np.asarray(sd, dtype=float)
    c = inverse_dynamics(params, *coeff_rates(coeffs, sd, zero))  # s'' = 0
    c1 = inverse_dynamics(params, *coeff_rates(coeffs, sd, zero + 1.0))  # s'' = 1
    alpha = np.full(np.shape(c.tau_right), -np.inf)
    beta = np.full(np.shape(c.tau_right), np.inf)
    for b, a1 in ((c.tau_right, c1.tau_right), (c.tau_left, c1.tau_left)):
        a = a1 - b  # tau = a s'' + b
        with np.errstate(divide="ignore", invalid="ignore"):
            up = (hi_lim - b) / a
            dn = (lo_lim - b) / a
        # arrays even for one point (plain floats): ~ on a Python bool is an int (3.12+ warns)
        pos, neg = np.asarray(a > 1e-12), np.asarray(a < -1e-12)
        beta = np.where(pos, np.minimum(beta, up), np.where(neg, np.minimum(beta, dn), beta))
        alpha = np.where(pos, np.maximum(alpha, dn), np.where(neg, np.maximum(alpha, up), alpha))
        # a ~ 0: feasible only if b itself is within the limits
        bad = ~(pos | neg) & ((b > hi_lim) | (b < lo_lim))
        alpha = np.where(bad, np.inf, alpha)
        beta = np.where(bad, -np.inf, beta)
    if support:
        for n0, n1 in (
            (c.n_right, c1.n_right),
            (c.n_left, c1.n_left),
            (c.n_front, c1.n_front),
            (c.n_rear, c1.n_rear),
        ):
            a = np.asarray(n1 - n0, dtype=float)  # N = a s'' + n0 >= 0
            with np.errstate(divide="ignore", invalid="ignore"):
                edge = -n0 / a
            pos, neg = a > 1e-12, a < -1e-12
            alpha = np.where(pos, np.maximum(alpha, edge), alpha)
            beta = np.where(neg, np.minimum(beta, edge), beta)
            bad = ~(pos | neg) & (n0 < 0)
            alpha = np.where(bad, np.inf, alpha)
            beta = np.where(bad, -np.inf, beta)
    if grip:
        mu = grip_fraction * params.tire_friction_coeff
        skid = np.abs(c.fy_right + c.fy_left) > mu * (c.n_right + c.n_left)
        alpha = np.where(skid, np.inf, alpha)
        beta = np.where(skid, -np.inf, beta)
    return alpha, beta


def time_optimal_scaling(
    params: RobotParams,
    ref: Reference,
    n_grid: int = 600,
    check_dt: float = 0.001,
    margin: float = 1.0,
    iterations: int = 3,
    grip: bool = False,
    grip_fraction: float = 1.0,
    support: bool = False,
    end_speed: float = 0.0,
) -> ScalingResult:
    """Time-optimal retiming along ``ref.path`` from rest to rest within ``margin`` x the limits.

    ``end_speed`` (path-parameter units: m/s of arc length on Hermite, straight and reversed
    paths, rad/s of angle turned on a :class:`~wmr_gym.trajectories.reference.SpinPath`; >= 0)
    lets the profile arrive at up to that speed instead of at rest (capped by the maximum
    velocity curve at the end); the default 0 is rest to rest. The duration is the profile's
    time to reach the end of the path, whatever the speed there.

    Reachability analysis in the phase plane (as TOPP-RA, but with the exact velocity-dependent
    torque constraints, viscous friction included, which TOPP-RA's ``a s'' + b s'^2 + c`` form
    cannot express). On ``n_grid`` path positions with ``x = s'^2`` and a constant path
    acceleration ``u`` on each interval (``x_{k+1} = x_k + 2 u ds``), ``u`` admissible at the
    interval's start:

    1. maximum velocity curve: the largest x at each point where some u is admissible;
    2. backward pass: the controllable sets ``[0, X_k]``, X_k the largest x (under the curve) from
       which a deceleration admissible at both ends of the interval still lands in
       ``[0, X_{k+1}]``, with ``X_N = 0`` (stop at the goal; ``min(end_speed^2, MVC_N^2)`` with
       an ``end_speed``); a short fixed-point iteration per
       point, since the bounds depend on the speed;
    3. forward pass from rest: the largest u admissible at both ends of its interval that stays
       in the controllable set.

    The profile is the pointwise largest one that can still stop, so it is never slower than a
    uniform scaling of the same path under the same constraints. ``grip=True`` adds the tyres'
    lateral friction limit (the plant skids beyond it; the thesis's model has no such limit),
    which the torque limit alone does not imply on curves at speed. ``support=True`` adds
    "every normal load >= 0" (no castor or wheel lifts: braking hard from speed would tip the
    robot forward onto its front castor, lifting the rear one). Between grid points the torque is not constrained; the
    re-check on the fine time grid (``violation_nm``) measures what that costs (a few mN m at the
    default grid). ``profiles`` on the result holds the grid, the curve and both passes.
    """
    if not (math.isfinite(end_speed) and end_speed >= 0):
        raise ValueError(
            f"time_optimal_scaling: end_speed must be finite and >= 0, got {end_speed!r}"
        )
    path = ref.path
    s = np.linspace(0.0, path.length, n_grid)
    ds = s[1] - s[0]
    co = tuple(np.broadcast_to(np.asarray(c, dtype=float), s.shape) for c in path.rate_coeffs(s))
    hi_lim, lo_lim = margin * params.motor_torque_max_nm, margin * params.motor_torque_min_nm

    def bounds(k, sd):
        return _accel_bounds(
            params, tuple(c[k] for c in co), sd, lo_lim, hi_lim, grip, grip_fraction, support
        )

    # 1. maximum velocity curve (in s')
    lo = np.zeros(n_grid)
    hi = np.full(n_grid, min(2.0 * params.max_straight_speed_m_per_s, 200.0))
    idx = np.arange(n_grid)
    for _ in range(40):
        mid = 0.5 * (lo + hi)
        al, be = bounds(idx, mid)
        ok = al <= be
        lo, hi = np.where(ok, mid, lo), np.where(ok, hi, mid)
    mvc = lo
    n_bad = 0

    # 2. backward pass: X[k] = largest s'^2 at k from which the interval's constant
    #    deceleration, admissible at both its ends, still lands in [0, X[k+1]]
    X = np.zeros(n_grid)
    if end_speed > 0:  # (0: X_N = 0 exactly, as rest to rest always was)
        X[-1] = min(end_speed**2, mvc[-1] ** 2)
    for k in range(n_grid - 2, -1, -1):
        al_end = float(bounds(k + 1, math.sqrt(X[k + 1]))[0])
        xk = X[k + 1] - 2 * al_end * ds
        for _ in range(iterations):
            # evaluate at or below the curve: above it nothing is admissible (alpha > beta, or
            # infinite where the tyres would skid)
            xe = min(max(xk, 0.0), mvc[k] ** 2)
            al_k = float(bounds(k, math.sqrt(xe))[0])
            xk = X[k + 1] - 2 * max(al_k, al_end) * ds
        X[k] = min(max(xk, 0.0), mvc[k] ** 2)
    # 3. forward pass from rest: the largest u admissible at both ends that stays controllable
    x = np.zeros(n_grid)
    n_cand = 24
    k_end = np.empty(n_cand, dtype=int)
    for k in range(n_grid - 1):
        al, be = (float(b) for b in bounds(k, math.sqrt(x[k])))
        u_hi = min(be, (X[k + 1] - x[k]) / (2 * ds))
        u_lo = max(al, -x[k] / (2 * ds))  # never below rest
        k_end.fill(k + 1)
        u = None
        # the largest u in [u_lo, u_hi] also admissible at the interval's end (u <= beta_end),
        # by two batched grid searches (a fixed-point iteration can overshoot to a stop here)
        for _ in range(2):
            cand = np.linspace(u_hi, u_lo, n_cand) if u_hi > u_lo else np.array([u_hi] * n_cand)
            ends = np.sqrt(np.maximum(x[k] + 2 * cand * ds, 0.0))
            ok = cand <= bounds(k_end, ends)[1] + 1e-9
            if not ok.any():
                break
            j = int(np.argmax(ok))
            u = float(cand[j])
            if j == 0:
                break
            u_hi, u_lo = float(cand[j - 1]), float(cand[j])
        if u is None:
            n_bad += 1
            u = u_lo
        x[k + 1] = max(x[k] + 2 * u * ds, 0.0)
    sd = np.sqrt(x)
    stuck = (sd[1:-2] < 1e-9) & (sd[2:-1] < 1e-9)
    if stuck.any():
        raise ValueError(
            "time_optimal_scaling: the profile comes to rest inside the path (at s = "
            f"{s[1 + int(np.argmax(stuck))]:.3f} m of {path.length:.3f} m); refine n_grid"
        )
    timing = PhaseTiming(s, sd)
    if not timing.duration < MAX_PROFILE_S:
        # one interior grid point (nearly) at rest: the interval's time 2 ds / (sd_k + sd_k+1)
        # explodes (seen: 2.5e7 s on a Hermite path with a tight end), a stuck profile too
        raise ValueError(
            f"time_optimal_scaling: the profile takes {timing.duration:.3g} s over "
            f"{path.length:.3f} m (it nearly comes to rest inside the path); refine n_grid"
        )
    new = Reference(path, timing)
    eta = ref.duration / timing.duration
    res = _result("time_optimal", params, ref, new, eta, check_dt)
    res.n_infeasible = n_bad
    res.profiles = {"s": s, "mvc": mvc, "controllable": np.sqrt(X), "forward": sd}
    return res


def scale_reference(
    params: RobotParams, ref: Reference, method: str, **kwargs: Any
) -> ScalingResult:
    """Dispatch by name: ``thesis``, ``uniform`` or ``time_optimal``."""
    if method == "thesis":
        return thesis_scaling(params, ref, **kwargs)
    if method == "uniform":
        return uniform_scaling(params, ref, **kwargs)
    if method == "time_optimal":
        return time_optimal_scaling(params, ref, **kwargs)
    raise ValueError(
        f"scaling method must be 'thesis', 'uniform' or 'time_optimal', got {method!r}"
    )
