import math

import gymnasium as gym
import numpy as np
import pytest

import wmr_gym  # noqa: F401
from wmr_gym.controllers import (
    KanayamaPointToPose,
    ThesisPointToPose,
    ThesisWallFollow,
    TimeOptimalPointToPose,
)
from wmr_gym.dynamics import forward_dynamics, inverse_dynamics
from wmr_gym.evaluation import BadActionError, run_episode, summarize
from wmr_gym.params import THESIS_PARAMS as P


def _run_p2p(ctrl, case, extra_s=3.0, **env_kwargs):
    """Run to the scaled reference's end plus ``extra_s`` (tolerances tight: no early stop)."""
    env = gym.make(
        "WMRPointToPose-v0",
        position_tolerance_m=1e-3,
        heading_tolerance_deg=0.01,
        max_episode_steps=2000,
        **env_kwargs,
    )
    obs, info = env.reset(seed=0, options={"case": case})
    state, actions, infos = None, [], []
    while True:
        a, state = ctrl.predict(obs, state)
        actions.append(a)
        obs, _, term, trunc, info = env.step(a)
        infos.append(info)
        if term or trunc or len(actions) * 0.05 > state["plan"].travel_time_s + extra_s:
            break
    return np.array(actions), infos, state


def _replay(actions, start, params=P, control_dt=0.05, dt=0.001):
    """Re-simulate commanded actions (zero-order hold) in the analytic model: forward dynamics
    and the rolling kinematics, integrated finely; independent of the pymunk plant."""
    x, y, th = start
    v = w = 0.0
    n = round(control_dt / dt)
    for a in actions:
        tau_l, tau_r = np.clip(a, -1, 1) * params.motor_torque_max_nm
        for _ in range(n):
            vdot, wdot, _ = forward_dynamics(params, v, w, tau_r, tau_l)
            mid = th + 0.5 * w * dt
            x += v * math.cos(mid) * dt
            y += v * math.sin(mid) * dt
            th += w * dt
            v += vdot * dt
            w += wdot * dt
    return x, y, th, v, w


@pytest.mark.parametrize("case,load", [("thesis", 0.0), ("thesis_load", 20.0)])
@pytest.mark.parametrize("scaling", ["thesis", "uniform"])
def test_baseline_reaches_thesis_accuracy_without_noise(case, load, scaling):
    ctrl = ThesisPointToPose(
        params=P.replace(load_mass_kg=load), scaling=scaling, duration_s=17.0, tangent_scale=1.0
    )
    actions, infos, _ = _run_p2p(ctrl, case, sensor_noise=0.0)
    x, y, th = infos[-1]["pose"]
    assert math.hypot(x - 1.5, y - 7.0) < 0.02  # thesis: (0.015, 0.005) and (-0.020, 0.011)
    assert abs(math.degrees(th - math.pi / 2)) < 1.0
    # what it commanded, re-simulated in the analytic model, also ends at the goal at rest
    rx, ry, rth, rv, rw = _replay(actions, (0.0, 0.0, 0.0), P.replace(load_mass_kg=load))
    assert math.hypot(rx - 1.5, ry - 7.0) < 0.03 and abs(math.degrees(rth - math.pi / 2)) < 1.0
    assert abs(rv) < 0.01 and abs(rw) < 0.01


def test_kanayama_second_baseline_also_arrives():
    ctrl = KanayamaPointToPose(params=P, scaling="uniform", duration_s=17.0)
    _, infos, _ = _run_p2p(ctrl, "thesis", sensor_noise=0.0)
    x, y, th = infos[-1]["pose"]
    assert math.hypot(x - 1.5, y - 7.0) < 0.05 and abs(math.degrees(th - math.pi / 2)) < 2.0


def test_commanded_torque_is_what_inverse_dynamics_of_the_reference_needs_when_on_track():
    """Re-simulate: on the reference with zero error, the command is the feed-forward alone."""
    ctrl = ThesisPointToPose(params=P, scaling="uniform", duration_s=17.0)
    res = ctrl.plan((0.0, 0.0, 0.0), (1.5, 7.0, math.pi / 2))
    ref = res.reference
    for t in (0.3, 2.0, 4.0):
        r = ref.sample(t)
        vals = [float(r[k]) for k in ("x", "y", "theta", "v", "w", "vdot", "wdot")]
        a = ctrl._track(*vals, vals[0], vals[1], vals[2], vals[3], vals[4])
        sol = inverse_dynamics(P, vals[3], vals[4], vals[5], vals[6])
        np.testing.assert_allclose(a * 30.0, [sol.tau_left, sol.tau_right], atol=1e-9)


@pytest.mark.parametrize("case", ["thesis_1", "thesis_2"])
def test_wall_following_cases_converge(case):
    env = gym.make("WMRWallFollow-v0", sensor_noise=0.0, max_episode_steps=1200)
    rec = run_episode(env, ThesisWallFollow.from_env(env), 0, options={"case": case})
    assert rec.success and not rec.collision
    assert rec.final_position_error_m < 0.1 and abs(rec.final_heading_error_deg) < 5


def test_wall_following_random_rooms_with_noise():
    env = gym.make("WMRWallFollow-v0")
    recs = [run_episode(env, ThesisWallFollow.from_env(env), s) for s in range(4)]
    assert summarize(recs)["success_rate"] >= 0.75


def test_bad_action_from_a_controller_is_named():
    class Broken:
        def predict(self, obs, state=None, episode_start=None, deterministic=True):
            return np.array([np.nan, 0.0]), state

    env = gym.make("WMRPointToPose-v0")
    with pytest.raises(BadActionError, match="broken"):
        run_episode(env, Broken(), 0, name="broken")


def test_controller_arguments_checked():
    with pytest.raises(ValueError, match="scaling"):
        ThesisPointToPose(scaling="fast")
    with pytest.raises(ValueError, match="torque_fraction"):
        ThesisPointToPose(torque_fraction=1.5)
    with pytest.raises(ValueError, match="margin"):
        TimeOptimalPointToPose(margin=0.0)
    with pytest.raises(ValueError, match="families"):
        TimeOptimalPointToPose(families=("teleport",))


def test_batched_predict_keeps_one_state_per_env():
    ctrl = ThesisWallFollow()
    obs = np.zeros((3, 11), dtype=np.float32)
    obs[:, 10] = 1.5
    a, states = ctrl.predict(obs)
    assert a.shape == (3, 2) and len(states) == 3 and states[0] is not states[1]


def test_polar_regulator_reaches_random_goals():
    from wmr_gym.controllers import PolarPointToPose

    env = gym.make("WMRPointToPose-v0")
    recs = [run_episode(env, PolarPointToPose.from_env(env), s) for s in range(5)]
    assert summarize(recs)["success_rate"] == 1.0


@pytest.mark.parametrize(
    "start,goal",
    [((0.0, 0.0, 0.0), (1.5, 7.0, math.pi / 2)), ((0.0, 0.0, 0.0), (-4.0, 1.0, 0.3))],
)
def test_time_optimal_baseline_drives_close_to_its_bound_and_stops_on_the_goal(start, goal):
    from wmr_gym.trajectories import task_bound

    env = gym.make("WMRPointToPose-v0")
    ctrl = TimeOptimalPointToPose.from_env(env)
    rec = run_episode(env, ctrl, 0, options={"start_pose": start, "goal_pose": goal})
    bound = task_bound(env.unwrapped.params, start, goal)
    assert rec.success and not rec.collision
    assert rec.final_position_error_m <= 0.03 and abs(rec.final_heading_error_deg) <= 2
    assert 0.98 * bound.time_s <= rec.time_to_goal_s <= 1.2 * bound.time_s
    if goal[0] < 0:  # behind: it backs up, as the bound's plan does
        from wmr_gym.trajectories import base_family

        fam = base_family(ctrl.last_plan.family)
        assert fam.endswith("rev") or fam == "reverse"


def test_time_optimal_commands_replayed_in_the_model_reach_the_goal():
    """Re-simulate what the controller commanded (the plant's clipping included) in the
    analytic model: the commands themselves take the robot to the goal and stop it."""
    env = gym.make("WMRPointToPose-v0", sensor_noise=0.0)
    ctrl = TimeOptimalPointToPose.from_env(env)
    actions = []
    obs, info = env.reset(seed=0, options={"case": "thesis"})
    state = None
    for _ in range(200):
        a, state = ctrl.predict(obs, state)
        actions.append(a)
        obs, _, term, trunc, info = env.step(a)
        if term or trunc:
            break
    assert info["is_success"]
    rx, ry, rth, rv, rw = _replay(actions, (0.0, 0.0, 0.0))
    assert math.hypot(rx - 1.5, ry - 7.0) < 0.05 and abs(math.degrees(rth - math.pi / 2)) < 2
    assert abs(rv) < 0.15 and abs(rw) < 0.3


def test_wall_follower_holds_two_cm_on_straight_walls_with_default_noise():
    env = gym.make("WMRWallFollow-v0")  # default sonar noise, dropouts and outliers
    for seed in range(4):
        rec = run_episode(env, ThesisWallFollow.from_env(env), seed)
        assert rec.success and not rec.collision, seed
        assert rec.tracking_error_rms_straight_m <= 0.02, (seed, rec.tracking_error_rms_straight_m)


def test_wall_estimate_ignores_an_outlier_echo_and_rides_through_a_dropout():
    ctrl = ThesisWallFollow(control_dt=0.05)
    st = ctrl._initial_state(None)

    def obs(r0, r1, e, psi, valid, v=1.0, w=0.0):
        return np.array([r0, r1, 5.0, e, psi, float(valid), v, w, 0, 0, 1.5])

    for k in range(6):  # on the line, parallel to the wall, fresh readings each step
        e, psi, ok = ctrl._wall_estimate(obs(1.0 + 1e-3 * k, 1.0 + 1e-3 * k, 0.0, 0.0, True), st)
    assert ok and abs(e) < 0.01 and abs(psi) < 0.01
    # a random echo: the front sonar reads 0.3 m for one update
    e, psi, ok = ctrl._wall_estimate(obs(0.3, 1.0, -0.35, 0.62, True), st)
    assert ok and abs(e) < 0.01 and abs(psi) < 0.01
    # a dropout (max range: invalid) for two steps: the estimate carries on
    for _ in range(2):
        e, psi, ok = ctrl._wall_estimate(obs(8.0, 1.0, 0.0, 0.0, False), st)
        assert ok and abs(e) < 0.01
    # raw mode (the thesis's): the echo goes straight through
    raw = ThesisWallFollow(filter_sonar=False)
    e, psi, ok = raw._wall_estimate(obs(0.3, 1.0, -0.35, 0.62, True), raw._initial_state(None))
    assert psi == pytest.approx(0.62)
