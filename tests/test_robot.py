import gymnasium as gym
import numpy as np
import pytest

import wmr_gym  # noqa: F401
from wmr_gym import dynamics as d
from wmr_gym import kinematics as k
from wmr_gym.params import THESIS_PARAMS as P
from wmr_gym.plant import action_order, wheels_from_action
from wmr_gym.robot import RobotModel, as_model


def test_a_model_carries_parameters_weights_and_radii_as_one_value():
    weights = d.DynamicsWeights(0.3, 2.0)
    model = RobotModel(P.replace(load_mass_kg=20.0), weights, 0.181, 0.179)
    args = (0.7, -0.4, 12.0, -3.0)
    via_model = d.forward_dynamics(model, *args)
    via_parts = d.forward_dynamics(model.params, *args, weights, 0.181, 0.179)
    assert via_model[0] == via_parts[0] and via_model[1] == via_parts[1]
    nominal = d.forward_dynamics(P, *args)
    assert nominal[0] != via_model[0]  # the load, weights and radii changed the answer
    assert model.torque_limit_nm == P.motor_torque_max_nm
    assert as_model(P) == RobotModel(P)


def test_inverse_then_forward_with_a_model_is_the_identity():
    model = RobotModel(P, d.DynamicsWeights(1.0, 4.0), 0.182, 0.178)
    sol = d.inverse_dynamics(model, 1.2, 0.3, 0.4, -0.7)
    vdot, wdot, _ = d.forward_dynamics(model, 1.2, 0.3, sol.tau_right, sol.tau_left)
    assert (vdot, wdot) == pytest.approx((0.4, -0.7), abs=1e-9)


def test_model_and_loose_overrides_together_are_refused():
    model = RobotModel(P, None, 0.18, 0.18)
    with pytest.raises(TypeError, match="carries"):
        d.forward_dynamics(model, 0.0, 0.0, 1.0, 1.0, radius_right_m=0.2)
    with pytest.raises(ValueError, match="radius_left_m"):
        RobotModel(P, None, 0.18, -1.0)


def test_kinematics_take_the_model():
    model = RobotModel(P, None, 0.18, 0.182)
    assert k.forward_kinematics(5.0, 5.0, model) == k.forward_kinematics(
        5.0, 5.0, P, radius_right_m=0.18, radius_left_m=0.182
    )


def test_wheel_order_is_converted_in_one_place_and_means_left_then_right():
    a = np.array([[0.2, -0.7], [1.0, 0.0]])  # (left, right) per robot
    right, left = wheels_from_action(a)
    assert right.tolist() == [-0.7, 0.0] and left.tolist() == [0.2, 1.0]
    np.testing.assert_array_equal(action_order(np.stack([right, left], -1)), a)
    env = gym.make("WMRPointToPose-v2", sensor_noise=0.0)
    env.reset(seed=0)
    for _ in range(10):
        *_, info = env.step(np.array([0.5, 0.0], dtype=np.float32))  # left wheel only
    assert info["motor_torque"] == pytest.approx([15.0, 0.0])
    assert info["velocity"][1] < 0  # the left wheel pushes: the robot turns right (clockwise)
