import math

import numpy as np
import pytest

from wmr_gym.dynamics import inverse_dynamics, rollout
from wmr_gym.params import THESIS_PARAMS as P
from wmr_gym.trajectories import (
    HermitePath,
    Reference,
    TrapezoidTiming,
    peak_torque,
    scale_reference,
    thesis_eta_squared,
    thesis_reference,
    thesis_scaling,
    time_optimal_scaling,
    uniform_scaling,
)


def test_thesis_arithmetic_holds():
    eta2 = thesis_eta_squared([35.84], 30.0, -30.0)
    assert eta2 == pytest.approx(0.837, abs=5e-4)
    assert 17.0 / math.sqrt(eta2) == pytest.approx(18.58, abs=0.005)
    assert thesis_eta_squared([40.92], 30.0, -30.0) == pytest.approx(0.733, abs=5e-4)
    # negative torques bind through tau_min; zero torque gives no bound
    assert thesis_eta_squared([-60.0, 0.0, 10.0], 30.0, -30.0) == pytest.approx(0.5)


def test_path_meets_both_poses_and_its_geometry_is_consistent():
    start, goal = (0.0, 0.0, 0.0), (1.5, 7.0, math.pi / 2)
    path = HermitePath(start, goal)
    g0, g1 = path.evaluate(0.0), path.evaluate(path.length)
    np.testing.assert_allclose([g0["x"], g0["y"], g0["theta"]], start, atol=1e-9)
    np.testing.assert_allclose([g1["x"], g1["y"], g1["theta"]], goal, atol=1e-6)
    s = np.linspace(0.1, path.length - 0.1, 200)
    h = 1e-4
    gp, gm, g = path.evaluate(s + h), path.evaluate(s - h), path.evaluate(s)
    # unit speed in s, curvature = dtheta/ds, dkappa/ds consistent
    np.testing.assert_allclose(
        np.hypot(gp["x"] - gm["x"], gp["y"] - gm["y"]) / (2 * h), 1, atol=1e-6
    )
    np.testing.assert_allclose((gp["theta"] - gm["theta"]) / (2 * h), g["kappa"], atol=1e-3)
    np.testing.assert_allclose((gp["kappa"] - gm["kappa"]) / (2 * h), g["dkappa_ds"], atol=1e-3)
    with pytest.raises(ValueError, match="coincide"):
        HermitePath(start, (0.0, 0.0, 1.0))


def test_trapezoid_profile():
    tm = TrapezoidTiming(8.0, 17.0, 0.5)
    s, sd, sdd = tm.sample(np.array([0.0, 0.25, 5.0, 16.75, 17.0]))
    assert s[0] == 0.0 and s[-1] == pytest.approx(8.0)
    assert sd[2] == pytest.approx(8.0 / 16.5)
    assert sdd[1] > 0 and sdd[3] < 0
    with pytest.raises(ValueError, match="accel_time_s"):
        TrapezoidTiming(8.0, 0.8, 0.5)


def test_reference_rates_match_finite_differences():
    ref = thesis_reference(duration_s=6.0)
    t = np.linspace(0.6, 5.4, 50)
    h = 1e-5
    a, b, r = ref.sample(t + h), ref.sample(t - h), ref.sample(t)
    np.testing.assert_allclose((a["theta"] - b["theta"]) / (2 * h), r["w"], atol=1e-4)
    v = np.hypot(a["x"] - b["x"], a["y"] - b["y"]) / (2 * h)
    np.testing.assert_allclose(v, r["v"], atol=1e-5)
    np.testing.assert_allclose((a["w"] - b["w"]) / (2 * h), r["wdot"], atol=1e-3)


@pytest.mark.parametrize("load", [0.0, 20.0])
def test_thesis_rule_overshoots_with_viscous_friction_feasible_uniform_does_not(load):
    p = P.replace(load_mass_kg=load)
    ref = thesis_reference(duration_s=3.0)  # fast: peak torque above 30 N m, so eta < 1
    th = thesis_scaling(p, ref)
    un = uniform_scaling(p, ref)
    assert th.peak_torque_unscaled_nm > 30.0 and th.eta < 1.0
    assert th.violation_nm > 0.05  # the eta^2 rule is not safe here
    assert un.violation_nm == 0.0 and un.peak_torque_scaled_nm == pytest.approx(30.0, abs=0.01)
    assert un.eta < th.eta  # the safe scaler slows it further
    # without friction every torque term scales by eta^2 and the thesis rule is exact
    q = p.replace(
        viscous_friction_kg_per_s=0.0, coulomb_friction_coeff=0.0, rolling_friction_coeff=0.0
    )
    assert thesis_scaling(q, ref).violation_nm < 1e-6


@pytest.mark.parametrize("duration", [3.0, 17.0])
def test_time_optimal_never_slower_than_uniform_and_within_limit(duration):
    ref = thesis_reference(duration_s=duration)
    un = uniform_scaling(P, ref)
    to = time_optimal_scaling(P, ref)
    assert to.travel_time_s <= un.travel_time_s
    assert to.n_infeasible == 0
    assert to.violation_nm < 0.01  # stated grid tolerance: 10 mN m on the 1 ms check grid
    peak, over = peak_torque(P, to.reference, 0.0005)  # and on a finer grid still
    assert over < 0.01


def test_scaled_reference_resimulated_reaches_the_goal():
    """Feed the inverse-dynamics torques of the scaled reference to the forward model."""
    ref = uniform_scaling(P, thesis_reference(duration_s=3.0)).reference
    dt = 0.001
    t = np.arange(0.0, ref.duration, dt)
    r = ref.sample(t + 0.5 * dt)  # torques at mid-hold
    sol = inverse_dynamics(P, r["v"], r["w"], r["vdot"], r["wdot"])
    traj = rollout(P, np.stack([sol.tau_right, sol.tau_left], -1), dt, substeps=1)
    end = traj[-1]
    assert math.hypot(end[0] - 1.5, end[1] - 7.0) < 0.05
    assert abs(end[2] - math.pi / 2) < math.radians(1.0)
    assert np.max(np.abs([sol.tau_right, sol.tau_left])) <= 30.0 + 1e-6


def test_unknown_method_named():
    with pytest.raises(ValueError, match="fastest"):
        scale_reference(P, thesis_reference(), "fastest")


def test_time_optimal_agrees_with_toppra_where_its_assumptions_hold():
    toppra = pytest.importorskip("toppra")
    # toppra's a s'' + b s'^2 + c form holds without viscous (and Coulomb) friction
    p = P.replace(
        viscous_friction_kg_per_s=0.0, coulomb_friction_coeff=0.0, rolling_friction_coeff=0.0
    )
    path = HermitePath((0.0, 0.0, 0.0), (1.5, 7.0, math.pi / 2))
    ss = np.linspace(0, path.length, 300)
    g = path.evaluate(ss)
    qs = np.stack([g["x"], g["y"], g["theta"]], -1)
    spline = toppra.SplineInterpolator(ss, qs)

    def inv_dyn(q, qd, qdd):
        th = q[2]
        c, s = math.cos(th), math.sin(th)
        v, w = qd[0] * c + qd[1] * s, qd[2]
        vd = qdd[0] * c + qdd[1] * s
        sol = inverse_dynamics(p, float(v), float(w), float(vd), float(qdd[2]))
        return np.array([sol.tau_right, sol.tau_left])

    def F(q):
        return np.vstack([np.eye(2), -np.eye(2)])

    def gvec(q):
        return np.array([30.0, 30.0, 30.0, 30.0])

    con = toppra.constraint.SecondOrderConstraint(
        inv_dyn,
        F,
        gvec,
        dof=3,
        discretization_scheme=toppra.constraint.DiscretizationType.Interpolation,
    )
    algo = toppra.algorithm.TOPPRA([con], spline, gridpoints=np.linspace(0, path.length, 401))
    traj = algo.compute_trajectory(0, 0)
    ours = time_optimal_scaling(p, Reference(path, TrapezoidTiming(path.length, 17.0, 0.5)))
    assert traj is not None
    assert ours.travel_time_s == pytest.approx(traj.duration, rel=0.02)


def _resimulated_min_normal_loads(p, ref):
    """Drive the pymunk plant open loop with the reference's inverse-dynamics torques (sampled
    at the middle of each 10 ms sub-step) and return each contact's smallest normal load (N)."""
    from wmr_gym.plant import PymunkPlant

    plant = PymunkPlant(p, dt=0.01)
    t = np.arange(0.0, ref.duration, plant.dt)
    r = ref.sample(t + 0.5 * plant.dt)
    sol = inverse_dynamics(p, r["v"], r["w"], r["vdot"], r["wdot"])
    low = np.full(4, np.inf)
    for t1, t2 in zip(sol.tau_right, sol.tau_left, strict=True):
        plant.step(float(t1), float(t2), 1)
        low = np.minimum(low, plant.normal_loads_n)
    end = plant.pose
    assert math.hypot(end[0] - 1.5, end[1] - 7.0) < 0.2  # it did drive the plan
    return low


@pytest.mark.parametrize("load", [0.0, 20.0])
def test_time_optimal_retiming_with_support_keeps_every_normal_load_non_negative(load):
    p = P.replace(load_mass_kg=load)
    ref = thesis_reference()
    free = time_optimal_scaling(p, ref, grip=True)
    held = time_optimal_scaling(p, ref, grip=True, support=True)
    # without the constraint the plan brakes hard enough to tip the robot onto its front castor
    assert _resimulated_min_normal_loads(p, free.reference)[3] < -10.0
    low = _resimulated_min_normal_loads(p, held.reference)
    assert np.all(low >= -0.01 * p.weight_n / 4), low  # re-simulated: within 1 % of Mg/4
    # on the fine check grid of the plan itself, every load >= 0 (to the grid's tolerance)
    sol = inverse_dynamics(
        p,
        *(
            held.reference.sample(held.reference.grid(0.0005))[q]
            for q in ("v", "w", "vdot", "wdot")
        ),
    )
    assert min(sol.n_right.min(), sol.n_left.min(), sol.n_front.min(), sol.n_rear.min()) > -0.5
    assert held.violation_nm < 0.01 and held.travel_time_s >= free.travel_time_s


def test_time_optimal_baseline_plans_keep_every_normal_load_non_negative():
    from wmr_gym.controllers import TimeOptimalPointToPose
    from wmr_gym.trajectories import task_bound

    p = P.replace(load_mass_kg=20.0)
    goal = (1.5, 7.0, math.pi / 2)
    kw = {"families": ("forward",), "tangent_scale": 1.0}
    ctrl = TimeOptimalPointToPose(params=p, **kw)
    free = task_bound(p, (0.0, 0.0, 0.0), goal, margin=0.95, grip_fraction=0.95, **kw).plan
    for plan, lowest in ((ctrl.plan((0.0, 0.0, 0.0), goal), -0.5), (free, -math.inf)):
        ref = plan.references[0]
        r = ref.sample(ref.grid(0.001))
        sol = inverse_dynamics(p, r["v"], r["w"], r["vdot"], r["wdot"])
        low = min(sol.n_front.min(), sol.n_rear.min(), sol.n_right.min(), sol.n_left.min())
        assert low > lowest
    assert low < -10.0  # the same plan without the constraint would tip the robot


def _straight(length=3.0, heading=0.4):
    start = (0.2, -0.1, heading)
    goal = (start[0] + length * math.cos(heading), start[1] + length * math.sin(heading), heading)
    path = HermitePath(start, goal)
    return Reference(path, TrapezoidTiming(path.length, 10.0, 0.5))


def test_end_speed_zero_is_rest_to_rest_bit_for_bit():
    ref = thesis_reference()
    default = time_optimal_scaling(P, ref, n_grid=200, grip=True)
    zero = time_optimal_scaling(P, ref, n_grid=200, grip=True, end_speed=0.0)
    for key in default.profiles:
        np.testing.assert_array_equal(zero.profiles[key], default.profiles[key])
    assert zero.travel_time_s == default.travel_time_s
    assert default.profiles["controllable"][-1] == 0.0 and default.profiles["forward"][-1] == 0.0
    assert float(default.reference.sample(default.reference.duration)["v"]) == pytest.approx(
        0.0, abs=1e-9
    )


def test_straight_path_with_end_speed_is_faster_ends_at_that_speed_within_the_limit():
    ref = _straight()
    rest = time_optimal_scaling(P, ref, n_grid=300, grip=True)
    v_end = 0.08
    moving = time_optimal_scaling(P, ref, n_grid=300, grip=True, end_speed=v_end)
    assert moving.travel_time_s < rest.travel_time_s
    assert moving.profiles["forward"][-1] == pytest.approx(v_end, rel=1e-9)
    new = moving.reference
    end = new.sample(new.duration)
    assert float(end["v"]) == pytest.approx(v_end, rel=1e-9)
    assert float(end["s"]) == pytest.approx(ref.path.length, abs=1e-9)
    # the duration is the time to cover the path: the sampled speed integrates to its length
    t = new.grid(0.0005)
    v = new.sample(t)["v"]
    assert float(np.sum(0.5 * (v[1:] + v[:-1]) * np.diff(t))) == pytest.approx(
        ref.path.length, rel=1e-4
    )
    # the torque limit still holds on the fine check grids (the same re-check as rest to rest)
    assert moving.violation_nm < 0.01 and moving.n_infeasible == 0
    assert peak_torque(P, new, 0.0005)[1] < 0.01


def test_spin_with_end_speed_ends_at_that_yaw_rate():
    from wmr_gym.trajectories import SpinPath

    sp = SpinPath(0.0, 0.0, 0.3, -1.5)
    ref = Reference(sp, TrapezoidTiming(sp.length, 3.0, 0.5))
    rest = time_optimal_scaling(P, ref, n_grid=120, grip=True)
    w_end = 0.15  # rad/s: s is the angle turned on a spin
    moving = time_optimal_scaling(P, ref, n_grid=120, grip=True, end_speed=w_end)
    end = moving.reference.sample(moving.reference.duration)
    assert float(end["w"]) == pytest.approx(-w_end, rel=1e-9) and float(end["v"]) == 0.0
    assert float(end["theta"]) == pytest.approx(0.3 - 1.5, abs=1e-12)
    assert moving.travel_time_s < rest.travel_time_s and moving.violation_nm < 0.01


def test_end_speed_is_capped_by_the_velocity_curve_and_must_be_non_negative():
    ref = thesis_reference()
    res = time_optimal_scaling(P, ref, n_grid=200, grip=True, end_speed=1e3)
    prof = res.profiles
    assert prof["forward"][-1] <= prof["mvc"][-1] + 1e-12
    assert prof["controllable"][-1] == pytest.approx(prof["mvc"][-1], rel=1e-12)
    assert res.violation_nm < 0.05
    for bad in (-0.1, math.nan, math.inf):
        with pytest.raises(ValueError, match="end_speed"):
            time_optimal_scaling(P, ref, n_grid=50, end_speed=bad)
