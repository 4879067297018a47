import math

import numpy as np
import pytest

from benchmarks.plant_accuracy import HARD_SEEDS, plant_vs_model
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


@pytest.mark.parametrize("seed", HARD_SEEDS)
@pytest.mark.parametrize("load", [0.0, 20.0])
def test_plant_vs_model_with_hard_torques_up_to_the_traction_limit(seed, load):
    # +/-10 N m (the traction limit is mu (Mg/4) R / beta = 10.9 N m) held 0.25 s for 10 s at
    # the default physics_dt: within the claimed 1 cm and 0.5 deg; the second-order sub-step
    # gives under 1 mm and 0.05 deg (the first-order one it replaced gave 0.7-1.1 cm)
    e, h, worst = plant_vs_model(seed, 0.01, load=load)
    assert e < 0.01 and h < 0.5
    assert worst < 1e-3 and h < 0.05, (worst, h)


def test_the_skidding_seed_is_refused_by_the_comparison():
    # seed 4 of the hard case skids, where the no-slip model is no reference (HARD_SEEDS)
    with pytest.raises(ValueError, match="skids"):
        plant_vs_model(4, 0.01)


@pytest.mark.parametrize("seed", [0, 1, 2])
@pytest.mark.parametrize(("amp", "hold", "dt"), [(4.0, 0.5, 0.01), (10.0, 0.25, 0.005)])
def test_plant_integration_is_second_order(seed, amp, hold, dt):
    # the largest position error over 10 s falls 4-fold when the step halves (a first-order
    # scheme: 2-fold). The hard case is checked from 0.005 s: at 0.01 s a wheel's speed crosses
    # the smoothed Coulomb friction's 0.02 m/s band in about one step, not yet asymptotic
    _, _, coarse = plant_vs_model(seed, dt, amp, hold)
    _, _, fine = plant_vs_model(seed, dt / 2, amp, hold)
    assert 0.2 < fine / coarse < 0.3, (coarse, fine)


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


# --- traction="friction_circle" (issue 13) ----------------------------------------------------


def _grip_accel(p, sign=1.0):
    """Closed form: both driven wheels sliding, straight, at speed: M v' = +/- mu (N1 + N2) -
    xi_r (N3 + N4), the weight shared Mg/2 between the driven pair and the castor pair."""
    half = 0.5 * p.weight_n
    return (sign * p.tire_friction_coeff * half - p.rolling_friction_coeff * half) / p.total_mass_kg


@pytest.mark.parametrize("load", [0.0, 20.0])
def test_friction_circle_full_torque_accelerates_at_the_grip_limit(load):
    p = P.replace(load_mass_kg=load)
    plant = PymunkPlant(p, traction="friction_circle")
    plant.step(30.0, 30.0, 50)  # 0.5 s: at speed (castor rolling saturated)
    v0 = plant.v_m_per_s
    plant.step(30.0, 30.0, 50)
    accel = (plant.v_m_per_s - v0) / 0.5
    assert accel == pytest.approx(_grip_accel(p), rel=2e-3)
    assert plant.batch.wheel_slip[0].tolist() == [1.0, 1.0]
    assert plant.traction_exceeds_friction
    # the wheels spin faster than the floor passes under them
    assert min(plant.wheel_rates()) > 2 * plant.v_m_per_s / p.wheel_radius_m
    # the no-slip plant transmits 667 N per wheel regardless: over twice the grip
    ideal = PymunkPlant(p)
    ideal.step(30.0, 30.0, 50)
    assert ideal.v_m_per_s > 2.0 * v0


def test_friction_circle_full_reverse_torque_brakes_at_the_grip_limit_and_the_wheels_lock():
    plant = PymunkPlant(P, traction="friction_circle")
    plant.reset(v_m_per_s=6.0)
    plant.step(-30.0, -30.0, 20)
    v0 = plant.v_m_per_s
    plant.step(-30.0, -30.0, 50)
    assert (plant.v_m_per_s - v0) / 0.5 == pytest.approx(_grip_accel(P, -1.0), rel=2e-3)
    assert plant.batch.wheel_slip[0].tolist() == [-1.0, -1.0]
    assert max(plant.wheel_rates()) < plant.v_m_per_s / P.wheel_radius_m  # slower than rolling


def test_encoders_overestimate_distance_under_wheelspin():
    plant = PymunkPlant(P, traction="friction_circle")
    plant.step(30.0, 30.0, 100)
    x, y, th = plant.pose
    rolled = P.wheel_radius_m * 0.5 * (plant.wheel_angle_right_rad + plant.wheel_angle_left_rad)
    assert x > 1.0 and rolled > 2.0 * x
    est = k.dead_reckoning_step(
        (0.0, 0.0, 0.0), plant.wheel_angle_right_rad, plant.wheel_angle_left_rad, P
    )
    assert est[0] > 2.0 * x
    ideal = PymunkPlant(P)  # the wheels roll: the encoders measure the distance
    ideal.step(30.0, 30.0, 100)
    rolled = P.wheel_radius_m * 0.5 * (ideal.wheel_angle_right_rad + ideal.wheel_angle_left_rad)
    assert rolled == pytest.approx(ideal.pose[0], rel=1e-6)


@pytest.mark.parametrize("load", [0.0, 20.0])
def test_below_the_grip_limit_both_traction_options_give_the_same_trajectory(load):
    p = P.replace(load_mass_kg=load)
    rng = np.random.default_rng(3)
    tq = rng.uniform(-4.0, 4.0, size=(20, 2))
    runs = []
    for traction in ("no_slip", "friction_circle"):
        plant = PymunkPlant(p, thesis_wall(), traction=traction)
        plant.reset(x_m=0.5, theta_rad=1.0)
        out = []
        for t1, t2 in tq:
            plant.step(t1, t2, 25)
            assert not plant.traction_exceeds_friction
            out.append((plant.pose, plant.wheel_angle_right_rad, plant.wheel_angle_left_rad))
        runs.append(out)
    assert runs[0] == runs[1]
    assert math.hypot(*runs[0][-1][0][:2]) > 0.1


def test_friction_circle_batched_path_equals_the_scalar_path():
    from wmr_gym.plant import BatchPlant

    rng = np.random.default_rng(4)
    tq = rng.uniform(-30.0, 30.0, size=(30, 3, 2))  # hard: wheels spin, lock and grip again
    batch = BatchPlant(3, P, traction="friction_circle")
    singles = [PymunkPlant(P, traction="friction_circle") for _ in range(3)]
    slid = 0
    for t in tq:
        batch.step(t[:, 0], t[:, 1], 5)
        for i, s in enumerate(singles):
            s.step(t[i, 0], t[i, 1], 5)
            np.testing.assert_allclose(batch.pose[i], s.pose, atol=1e-9)
            np.testing.assert_allclose(batch.wheel_rates()[i], s.wheel_rates(), atol=1e-7)
            assert batch.wheel_slip[i].tolist() == s.batch.wheel_slip[0].tolist()
        slid += int(batch.traction_exceeds_friction.sum())
    assert slid > 10


def test_traction_option_is_validated():
    import gymnasium as gym

    import wmr_gym  # noqa: F401
    from wmr_gym.plant import BatchPlant

    with pytest.raises(ValueError, match="traction"):
        BatchPlant(2, P, traction="ice")
    for env_id in ("WMRPointToPose-v2", "WMRWallFollow-v2"):
        with pytest.raises(ValueError, match="traction.*'ice'"):
            gym.make(env_id, traction="ice")
    with pytest.raises(ValueError, match="traction"):
        gym.make_vec(
            "WMRPointToPose-v2", num_envs=2, vectorization_mode="vector_entry_point", traction=0
        )


def test_friction_circle_in_the_envs_reports_wheelspin_and_dead_reckoning_drifts():
    import gymnasium as gym

    import wmr_gym  # noqa: F401

    env = gym.make("WMRPointToPose-v2", traction="friction_circle", sensor_noise=0.0)
    env.reset(seed=0)
    for _ in range(20):
        _, _, _, _, info = env.step(np.array([1.0, 1.0], dtype=np.float32))
    assert info["traction_exceeds_friction"]
    v = info["velocity"][0]
    assert np.all(info["wheel_speed_rad_per_s"] > 2 * v / P.wheel_radius_m)
    drift = np.hypot(*(info["pose_estimate"][:2] - info["pose"][:2]))
    assert drift > 1.0
    venv = gym.make_vec(
        "WMRPointToPose-v2",
        num_envs=2,
        vectorization_mode="vector_entry_point",
        traction="friction_circle",
        sensor_noise=0.0,
    )
    venv.reset(seed=0)
    for _ in range(20):
        _, _, _, _, vinfo = venv.step(np.ones((2, 2), dtype=np.float32))
    np.testing.assert_allclose(
        vinfo["wheel_speed_rad_per_s"][0], info["wheel_speed_rad_per_s"], rtol=1e-9
    )
    assert vinfo["traction_exceeds_friction"].all()


# --- motor torque-speed line (issue 13) --------------------------------------------------------


@pytest.mark.parametrize("traction", ["no_slip", "friction_circle"])
def test_dc_motor_line_limits_top_speed_to_its_closed_form(traction):
    w0 = 300.0  # motor rad/s at no load
    p = P.replace(motor_no_load_speed_rad_per_s=w0)
    plant = PymunkPlant(p, traction=traction)
    for _ in range(80):
        plant.step(30.0, 30.0, 50)  # 40 s at full command: steady
    # per wheel: beta T (1 - beta om / w0) = (xi_v / 2) R^2 om + R (xi_c + 2 xi_r) Mg / 4
    r, beta, t = p.wheel_radius_m, p.gear_ratio, p.motor_torque_max_nm
    c = 0.5 * p.viscous_friction_kg_per_s * r * r
    fric = r * (p.coulomb_friction_coeff + 2 * p.rolling_friction_coeff) * p.weight_n / 4
    om = (beta * t - fric) / (c + beta * beta * t / w0)
    assert plant.wheel_rates()[0] == pytest.approx(om, rel=2e-3)
    assert plant.v_m_per_s == pytest.approx(om * r, rel=2e-3)
    assert plant.applied_torque_nm[0] == pytest.approx(t * (1 - beta * om / w0), rel=2e-3)
    assert plant.saturated[0]  # the line, not the command, sets the torque
    free = PymunkPlant(P)
    for _ in range(80):
        free.step(30.0, 30.0, 50)
    assert free.v_m_per_s > 2.0 * plant.v_m_per_s


def test_dc_motor_line_in_the_vector_env_equals_the_single_env_and_is_validated():
    import gymnasium as gym

    import wmr_gym  # noqa: F401

    kw = {"motor_no_load_speed_rad_per_s": 300.0, "sensor_noise": 0.0}
    env = gym.make("WMRPointToPose-v2", **kw)
    env.reset(seed=0)
    venv = gym.make_vec("WMRPointToPose-v2", 2, vectorization_mode="vector_entry_point", **kw)
    venv.reset(seed=0)
    for _ in range(10):  # 0.5 s at full command, on the open floor
        _, _, term, _, info = env.step(np.array([1.0, 1.0], dtype=np.float32))
        _, _, _, _, vinfo = venv.step(np.ones((2, 2), dtype=np.float32))
        assert not term
    np.testing.assert_allclose(vinfo["motor_torque"][0], info["motor_torque"], rtol=1e-9)
    assert np.all(info["motor_torque"] < 25.0) and info["velocity"][0] > 2.0
    for bad in (0.0, -5.0, math.nan):
        with pytest.raises(ValueError, match="motor_no_load_speed_rad_per_s"):
            gym.make("WMRPointToPose-v2", motor_no_load_speed_rad_per_s=bad)
    with pytest.raises(ValueError, match="motor_no_load_speed_rad_per_s"):
        P.replace(motor_no_load_speed_rad_per_s=-math.inf)
