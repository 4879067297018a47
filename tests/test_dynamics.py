import math

import numpy as np
import pytest

from wmr_gym import dynamics as d
from wmr_gym.params import THESIS_PARAMS as P


def test_closed_form_equals_thesis_minimum_norm_3_15():
    rng = np.random.default_rng(0)
    p = P.replace(load_mass_kg=20.0, castor_y_offset_m=0.3)
    v, w, vd, wd = rng.normal(size=(4, 2, 7))
    for weights in (d.DynamicsWeights(), d.DynamicsWeights(0.2, 3.0)):
        lit = d.inverse_dynamics_minnorm(p, v, w, vd, wd, weights)
        fast = d.inverse_dynamics(p, v, w, vd, wd, weights).as_array()
        np.testing.assert_allclose(fast, lit, atol=1e-9)
        z, b = d.contact_system(p, v, w, vd, wd)
        np.testing.assert_allclose((z @ fast[..., None])[..., 0], b, atol=1e-9)
        assert np.linalg.matrix_rank(z[0, 0]) == 8


def test_rest_loads_sum_to_weight():
    s = d.inverse_dynamics(P, 0.0, 0.0, 0.0, 0.0)
    loads = [s.n_right, s.n_left, s.n_front, s.n_rear]
    assert sum(loads) == pytest.approx(P.weight_n)
    np.testing.assert_allclose(loads, P.weight_n / 4)
    assert s.tau_right == pytest.approx(0.0, abs=1e-12)


def test_straight_constant_speed_torque_anchor():
    v = 1.5
    s = d.inverse_dynamics(P, v, 0.0, 0.0, 0.0)
    viscous = P.wheel_radius_m * P.viscous_friction_kg_per_s * v / (2 * P.gear_ratio)
    assert s.tau_right == pytest.approx(s.tau_left)
    # plus Coulomb and rolling on the loads (castor rolling is carried by the wheels)
    fric = (
        P.wheel_radius_m
        / P.gear_ratio
        * (
            (P.coulomb_friction_coeff + P.rolling_friction_coeff) * s.n_right
            + P.rolling_friction_coeff * (s.n_front + s.n_rear) / 2
        )
    )
    assert s.tau_right == pytest.approx(viscous + fric, rel=1e-3)


def test_pure_turn_needs_opposite_torques():
    s = d.inverse_dynamics(P, 0.0, 0.8, 0.0, 0.3)
    assert s.tau_right == pytest.approx(-s.tau_left, rel=1e-9)
    assert s.tau_right > 0


def test_acceleration_loads_rear_turning_loads_outer_wheel():
    s = d.inverse_dynamics(P.replace(load_mass_kg=20.0), 1.0, 0.0, 2.0, 0.0)
    assert s.n_rear > s.n_front
    s = d.inverse_dynamics(P, 1.0, 1.0, 0.0, 0.0)  # left turn: right wheel is outside
    assert s.n_right > s.n_left


def test_inverse_then_forward_returns_reference_accelerations():
    rng = np.random.default_rng(1)
    v, w, vd, wd = rng.normal(size=(4, 50))
    s = d.inverse_dynamics(P, v, w, vd, wd)
    vd2, wd2, s2 = d.forward_dynamics(P, v, w, s.tau_right, s.tau_left)
    np.testing.assert_allclose(vd2, vd, atol=1e-9)
    np.testing.assert_allclose(wd2, wd, atol=1e-9)
    np.testing.assert_allclose(s2.as_array(), s.as_array(), atol=1e-7)
    # the scalar path gives the same numbers
    a = d.forward_dynamics(P, float(v[0]), float(w[0]), float(s.tau_right[0]), float(s.tau_left[0]))
    assert a[0] == pytest.approx(vd[0]) and a[1] == pytest.approx(wd[0])


def test_equal_torques_reach_predicted_steady_speed():
    tau = 2.0
    traj = d.rollout(P, [[tau, tau]] * 30, 1.0, substeps=20)
    v_end = traj[-1, 3]
    # force balance: 2 beta tau / R = xi_v v + friction on the loads
    fric = (P.coulomb_friction_coeff + P.rolling_friction_coeff) * P.weight_n / 2 + (
        P.rolling_friction_coeff * P.weight_n / 2
    )
    v_pred = (2 * P.gear_ratio * tau / P.wheel_radius_m - fric) / P.viscous_friction_kg_per_s
    assert v_end == pytest.approx(v_pred, rel=2e-3)  # 30 s = 10 time constants
    np.testing.assert_allclose(traj[:, 1], 0.0, atol=1e-12)  # straight
    np.testing.assert_allclose(traj[:, 2], 0.0, atol=1e-12)


def test_opposite_torques_spin_in_place():
    traj = d.rollout(P, [[3.0, -3.0]] * 10, 1.0)
    np.testing.assert_allclose(traj[:, :2], 0.0, atol=1e-12)
    assert traj[-1, 4] > 0


def test_energy_balance_motor_work_equals_kinetic_plus_dissipated():
    rng = np.random.default_rng(2)
    tq = rng.uniform(-5, 5, size=(20, 2))
    h, n = 0.25 / 400, 400
    v, w = 0.0, 0.0
    work = lost = 0.0
    for t1, t2 in tq:
        for _ in range(n):
            vd, wd, s = d.forward_dynamics(P, v, w, t1, t2)
            om1, om2 = (
                (v + P.half_track_m * w) / P.wheel_radius_m,
                (v - P.half_track_m * w) / P.wheel_radius_m,
            )
            work += P.gear_ratio * (t1 * om1 + t2 * om2) * h
            lost += d.dissipated_power(P, v, w, s) * h
            v, w = v + vd * h, w + wd * h
    ke = d.kinetic_energy(P, v, w)
    assert work == pytest.approx(ke + lost, rel=5e-3)
    assert ke > 1.0 and lost > 1.0


def test_wheel_spin_inertia_adds_effective_mass():
    s = d.inverse_dynamics(P, 0.0, 0.0, 1.0, 0.0)
    force = P.gear_ratio * (s.tau_right + s.tau_left) / P.wheel_radius_m
    assert force == pytest.approx(P.total_mass_kg + P.wheel_mass_kg, rel=1e-3)
    assert math.isfinite(force)


def test_fused_scalar_and_batched_forward_dynamics_equal_the_three_solve_reference():
    rng = np.random.default_rng(0)
    n = 400
    for cy in (0.0, 0.3):
        p = P.replace(load_mass_kg=12.0, castor_y_offset_m=cy)
        v = np.concatenate([rng.normal(0, 3, n - 50), rng.normal(0, 0.01, 50)])  # and near rest
        w = rng.normal(0, 2, n)
        t1, t2 = rng.uniform(-30, 30, (2, n))
        r1, r2 = 0.18 * (1 + rng.normal(0, 0.01, (2, n)))
        batched = d.forward_dynamics(p, v, w, t1, t2, d.DEFAULT_WEIGHTS, r1, r2)
        for i in range(0, n, 7):
            args = (float(v[i]), float(w[i]), float(t1[i]), float(t2[i]))
            st = d._state(p, args[0], args[1], float(r1[i]), float(r2[i]))
            nl = d._null(p, st, float(r1[i]), float(r2[i]), d.DEFAULT_WEIGHTS)
            ref = d._forward_generic(
                p, st, nl, *args, float(r1[i]), float(r2[i]), d.DEFAULT_WEIGHTS
            )
            fused = d.forward_dynamics(p, *args, d.DEFAULT_WEIGHTS, float(r1[i]), float(r2[i]))
            want = np.array([ref[0], ref[1], *ref[2]])
            got = np.array([fused[0], fused[1], *fused[2]])
            np.testing.assert_allclose(got, want, rtol=1e-10, atol=1e-9)
            row = np.array([batched[0][i], batched[1][i], *(f[i] for f in batched[2])])
            np.testing.assert_allclose(row, want, rtol=1e-10, atol=1e-9)
