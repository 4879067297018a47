import math

import numpy as np
import pytest

from wmr_gym import kinematics as k
from wmr_gym.params import THESIS_PARAMS as P


def test_closed_forms_round_trip_batched():
    rng = np.random.default_rng(0)
    v, w = rng.normal(size=(2, 3, 4))
    w1, w2 = k.inverse_kinematics(v, w, P)
    v2, ww2 = k.forward_kinematics(w1, w2, P)
    np.testing.assert_allclose(v2, v, atol=1e-12)
    np.testing.assert_allclose(ww2, w, atol=1e-12)


def test_right_wheel_faster_turns_left():
    v, w = k.forward_kinematics(2.0, 1.0, P)
    assert v > 0 and w > 0


@pytest.mark.parametrize("w1,w2", [(1.0, 1.0), (2.0, -1.0), (0.3, 5.0)])
def test_least_squares_from_stacked_jacobians_equals_closed_form(w1, w2):
    v, w = k.forward_kinematics(w1, w2, P)
    np.testing.assert_allclose(k.forward_kinematics_lstsq(w1, w2, P), [v, 0.0, w], atol=1e-12)
    np.testing.assert_allclose(
        k.inverse_kinematics_lstsq([v, 0.0, w], P), k.inverse_kinematics(v, w, P), atol=1e-12
    )


def test_control_point_decoupling_matrix():
    th = 0.7
    d = k.control_point_jacobian(th, P)
    assert abs(np.linalg.det(d)) == pytest.approx(
        P.half_length_m * P.wheel_radius_m**2 / (2 * P.half_track_m)
    )
    assert abs(np.linalg.det(k.control_point_jacobian(th, P, offset_m=0.0))) < 1e-15
    # D (w1, w2) is the finite-difference velocity of P
    w1, w2, dt = 1.3, 0.4, 1e-6
    v, w = k.forward_kinematics(w1, w2, P)
    pose = np.array([0.2, -0.1, th])
    p0 = k.control_point(pose, P.half_length_m)
    p1 = k.control_point(pose + dt * k.world_rates(pose, v, w), P.half_length_m)
    np.testing.assert_allclose((p1 - p0) / dt, d @ [w1, w2], atol=1e-5)


@pytest.mark.parametrize("offset", [0.0, 0.8])
@pytest.mark.parametrize("theta", [0.0, 1.0, -2.5])
def test_controllable_with_and_without_offset_unlike_the_thesis(offset, theta):
    # The thesis says the bracket vanishes at the CoM (offset 0). It does not: rank 3.
    assert k.controllability_rank(offset, [0.0, 0.0, theta]) == 3


def test_lie_bracket_matches_closed_form():
    def f1(q):
        return np.array([math.cos(q[2]), math.sin(q[2]), 0.0])

    def f2(q):
        return np.array([0.0, 0.0, 1.0])

    th = 0.4
    np.testing.assert_allclose(
        k.lie_bracket(f1, f2, [0, 0, th]), [math.sin(th), -math.cos(th), 0.0], atol=1e-8
    )


def test_dead_reckoning_on_exact_encoder_data_reproduces_circle():
    v, w, n = 1.0, 0.5, 250  # radius 2 m, one lap in n samples
    dt = 2 * math.pi / w / n
    w1, w2 = k.inverse_kinematics(v, w, P)
    pose = (0.0, 0.0, 0.0)
    radii = []
    for _ in range(n):
        pose = k.dead_reckoning_step(pose, w1 * dt, w2 * dt, P)
        radii.append(math.hypot(pose[0], pose[1] - v / w))
    # the mid-point rule's chord is short by dtheta^2 / 24 per step, so the radius drifts O(dt^2)
    np.testing.assert_allclose(radii, v / w, atol=2e-4)
    assert pose[2] == pytest.approx(2 * math.pi, abs=1e-9)
    assert math.hypot(pose[0], pose[1]) < 1e-3  # back at the start


def test_larger_left_wheel_veers_right():
    v, w = k.forward_kinematics(5.0, 5.0, P, radius_right_m=0.18, radius_left_m=0.182)
    assert w < 0


def test_calibration_recovers_radii_from_a_straight_run():
    r1, r2 = 0.179, 0.1815
    phi = 40.0
    # the exact arc that equal wheel angles roll with these radii
    s = (r1 + r2) * phi / 2
    dth = (r1 - r2) * phi / (2 * P.half_track_m)
    kappa = dth / s
    end = (math.sin(kappa * s) / kappa, (1 - math.cos(kappa * s)) / kappa)
    assert end[1] < 0  # veered right
    e1, e2 = k.calibrate_wheel_radii(end, phi, phi, P)
    assert e1 == pytest.approx(r1, rel=1e-9) and e2 == pytest.approx(r2, rel=1e-9)
    with pytest.raises(ValueError, match="forward run"):
        k.calibrate_wheel_radii((0.0, 0.0), phi, phi, P)
