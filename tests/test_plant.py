import math

import numpy as np
import pytest

from wmr_gym import kinematics as k
from wmr_gym.dynamics import rollout
from wmr_gym.params import THESIS_PARAMS as P
from wmr_gym.plant import PymunkPlant
from wmr_gym.world import World, thesis_wall


@pytest.mark.parametrize("seed", [0, 1, 2])
@pytest.mark.parametrize("load", [0.0, 20.0])
def test_plant_agrees_with_analytic_model_on_open_floor(seed, load):
    p = P.replace(load_mass_kg=load)
    rng = np.random.default_rng(seed)
    tq = rng.uniform(-4.0, 4.0, size=(20, 2))  # 20 holds of 0.5 s: 10 s
    ref = rollout(p, tq, 0.5, substeps=50)
    plant = PymunkPlant(p, None, dt=0.01)
    skid = False
    for t1, t2 in tq:
        plant.step(t1, t2, 50)
        skid |= plant.skidding
    assert not skid
    x, y, th = plant.pose
    err = math.hypot(x - ref[-1, 0], y - ref[-1, 1])
    assert err < 0.01, err  # under 1 cm after 10 s
    assert abs(math.degrees(th - ref[-1, 2])) < 0.5
    assert plant.v_m_per_s == pytest.approx(ref[-1, 3], abs=5e-3)
    assert math.hypot(ref[-1, 0], ref[-1, 1]) > 0.1  # it did move


def test_nan_and_inf_torque_raise_and_leave_state_intact():
    plant = PymunkPlant(P)
    plant.step(1.0, 1.0, 10)
    before = plant.state()
    for bad in (math.nan, math.inf, -math.inf):
        with pytest.raises(ValueError, match="finite"):
            plant.step(bad, 0.0)
        with pytest.raises(ValueError, match="tau_left"):
            plant.step(0.0, bad)
    assert plant.state() == before


def test_saturation_is_applied_and_reported():
    plant = PymunkPlant(P)
    plant.step(50.0, -45.0)
    assert plant.applied_torque_nm == (30.0, -30.0)
    assert plant.saturated == (True, True)
    plant.step(10.0, -10.0)
    assert plant.saturated == (False, False)


def test_violent_turn_at_speed_skids():
    plant = PymunkPlant(P)
    plant.reset(v_m_per_s=8.0)
    plant.step(30.0, -30.0, 20)
    assert plant.skidding
    assert abs(plant.lateral_slip_m_per_s) > 0.01


def test_straight_and_spin_closed_forms_in_plant():
    plant = PymunkPlant(P)
    plant.step(3.0, 3.0, 300)
    x, y, th = plant.pose
    assert x > 1 and abs(y) < 1e-9 and abs(th) < 1e-12
    plant = PymunkPlant(P)
    plant.step(3.0, -3.0, 300)
    x, y, th = plant.pose
    assert math.hypot(x, y) < 1e-9 and th > 1


def test_larger_left_wheel_veers_right_and_encoders_do_not_see_it():
    # SPEC 6 is kinematic: equal *wheel rates* (a wheel-speed loop on the encoders), not torques
    plant = PymunkPlant(P, radius_right_m=0.18, radius_left_m=0.183)
    target = 5.0  # rad/s on both wheels
    for _ in range(400):
        w1, w2 = plant.wheel_rates()
        plant.step(2.0 + 20.0 * (target - w1), 2.0 + 20.0 * (target - w2), 1)
    x, y, th = plant.pose
    assert x > 3 and y < -0.01 and th < 0
    # dead reckoning with the nominal radii sees (almost) equal encoder angles: straight
    est = k.dead_reckoning_step(
        (0.0, 0.0, 0.0), plant.wheel_angle_right_rad, plant.wheel_angle_left_rad, P
    )
    assert abs(est[2]) < 0.2 * abs(th)


def test_encoders_integrate_wheel_rolling():
    plant = PymunkPlant(P)
    plant.step(2.0, 1.0, 200)
    x, y, th = plant.pose
    r, la = P.wheel_radius_m, P.half_track_m
    dth = r * (plant.wheel_angle_right_rad - plant.wheel_angle_left_rad) / (2 * la)
    assert dth == pytest.approx(th, rel=1e-6)


def test_wall_contact_detected_and_no_tunnelling_at_top_speed():
    world = thesis_wall()
    plant = PymunkPlant(P, world)
    v_top = P.max_straight_speed_m_per_s
    plant.reset(x_m=2.0, y_m=0.0, theta_rad=math.pi, v_m_per_s=v_top)  # straight at the wall
    hit = False
    surface = -1.0  # thesis_wall puts the surface on x = -1
    deepest = 0.0
    for _ in range(200):
        plant.step(30.0, 30.0, 1)
        hit |= plant.in_contact
        deepest = max(deepest, surface - (plant.pose[0] - P.half_length_m))
    assert hit
    # one sub-step at top speed can overlap by at most v dt, never pass through
    assert deepest <= v_top * plant.dt + 1e-6
    # and the overlap is resolved while the motors keep pushing at full torque
    assert surface - (plant.pose[0] - P.half_length_m) < 0.03


def test_reset_rebuilds_space_for_replay():
    plant = PymunkPlant(P, World(walls=(((3.0, -5.0), (3.0, 5.0)),)))

    def run():
        plant.reset()
        out = []
        for i in range(60):
            plant.step(20.0 + (i % 3), 18.0, 2)
            out.append(plant.pose)
        return out

    assert run() == run()


def test_castor_lift_off_is_reported_when_braking_hard_from_speed():
    # braking shifts load forward: from 8 m/s at full reverse torque the rear castor's
    # normal load goes negative in the rigid model (issue 13); at rest nothing lifts
    plant = PymunkPlant(P)
    plant.step(0.0, 0.0, 5)
    assert not plant.batch.castor_lifted[0]
    plant.reset(v_m_per_s=8.0)
    lifted = False
    for _ in range(20):
        plant.step(-30.0, -30.0, 5)
        lifted |= bool(plant.batch.castor_lifted[0])
        if plant.normal_loads_n[3] < 0:
            assert plant.batch.castor_lifted[0]
    assert lifted
