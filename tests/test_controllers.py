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
from wmr_gym.tasks.wall_follow import WallFollowTask

WF = WallFollowTask.layout


def _run_p2p(ctrl, case, extra_s=3.0, **env_kwargs):
    """Run to the scaled reference's end plus ``extra_s`` (tolerances tight: no early stop)."""
    env = gym.make(
        "WMRPointToPose-v2",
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
    env = gym.make("WMRWallFollow-v2", sensor_noise=0.0, max_episode_steps=1200)
    rec = run_episode(env, ThesisWallFollow.from_env(env), 0, options={"case": case})
    assert rec.success and not rec.collision
    assert rec.final_position_error_m < 0.1 and abs(rec.final_heading_error_deg) < 5


def test_wall_following_random_rooms_with_noise():
    env = gym.make("WMRWallFollow-v2")
    recs = [run_episode(env, ThesisWallFollow.from_env(env), s) for s in range(4)]
    assert summarize(recs)["success_rate"] >= 0.75


def test_bad_action_from_a_controller_is_named():
    class Broken:
        def predict(self, obs, state=None, episode_start=None, deterministic=True):
            return np.array([np.nan, 0.0]), state

    env = gym.make("WMRPointToPose-v2")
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


def test_batched_predict_acts_as_one_controller_per_env():
    """Two episodes stepped side by side: the batched call (one state per env) commands
    exactly what a controller of its own commands in each, step after step."""
    envs = [gym.make("WMRWallFollow-v2") for _ in range(2)]
    obs = np.stack([e.reset(seed=s)[0] for e, s in zip(envs, (0, 1), strict=True)])
    batched = ThesisWallFollow.from_env(envs[0])
    own = [ThesisWallFollow.from_env(e) for e in envs]
    states, own_states = None, [None, None]
    for _ in range(120):
        a, states = batched.predict(obs, states)
        assert len(states) == 2 and states[0] is not states[1]
        for i in range(2):
            a_i, own_states[i] = own[i].predict(obs[i], own_states[i])
            np.testing.assert_array_equal(a[i], a_i)
        obs = np.stack([e.step(a[i])[0] for i, e in enumerate(envs)])


def test_polar_regulator_reaches_random_goals():
    from wmr_gym.controllers import PolarPointToPose

    env = gym.make("WMRPointToPose-v2")
    recs = [run_episode(env, PolarPointToPose.from_env(env), s) for s in range(5)]
    assert summarize(recs)["success_rate"] == 1.0


@pytest.mark.parametrize(
    "start,goal",
    [((0.0, 0.0, 0.0), (1.5, 7.0, math.pi / 2)), ((0.0, 0.0, 0.0), (-4.0, 1.0, 0.3))],
)
def test_time_optimal_baseline_drives_close_to_its_bound_and_stops_on_the_goal(start, goal):
    from wmr_gym.trajectories import task_bound

    env = gym.make("WMRPointToPose-v2")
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
    env = gym.make("WMRPointToPose-v2", sensor_noise=0.0)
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


def test_wall_follower_on_the_benchmark_seeds_never_collides_and_holds_two_cm():
    """The benchmark's default seeds 0..19 (rooms and L-rooms with convex corners; seed 10
    ran into the wall after a convex corner before the corner manoeuvre), default sonar
    noise, dropouts and outliers: every episode succeeds without touching a wall, and the
    straight-wall RMS (the benchmark's mean over episodes) is at most 2 cm."""
    env = gym.make("WMRWallFollow-v2")
    recs = [run_episode(env, ThesisWallFollow.from_env(env), seed) for seed in range(20)]
    for rec in recs:
        assert rec.success and not rec.collision, rec.seed
    assert summarize(recs)["tracking_error_rms_straight_m"] <= 0.02
    for rec in recs[:4]:  # seeds with long straight walls: each episode on its own too
        assert rec.tracking_error_rms_straight_m <= 0.02, rec.seed


def _ray_to_walls(px, py, dx, dy, walls, max_range=8.0):
    """Range along the ray (px, py) + t (dx, dy) to the nearest of the segments; max_range if
    it meets none."""
    best = max_range
    for (ax, ay), (bx, by) in walls:
        ex, ey = bx - ax, by - ay
        den = dx * ey - dy * ex
        if abs(den) < 1e-12:
            continue
        t = ((ax - px) * ey - (ay - py) * ex) / den
        u = ((ax - px) * dy - (ay - py) * dx) / den
        if t > 0 and 0 <= u <= 1:
            best = min(best, t)
    return best


def _distance_to_segments(x, y, walls):
    out = math.inf
    for (ax, ay), (bx, by) in walls:
        ex, ey = bx - ax, by - ay
        u = min(1.0, max(0.0, ((x - ax) * ex + (y - ay) * ey) / (ex * ex + ey * ey)))
        out = min(out, math.hypot(x - ax - u * ex, y - ay - u * ey))
    return out


@pytest.mark.parametrize("turn_deg", [60.0, 90.0, 120.0])
def test_round_corner_law_ends_parallel_to_the_next_wall_whatever_the_corner(turn_deg):
    """Kinematic closed loop of the convex-corner law alone: a unicycle at 0.6 m/s whose yaw
    rate is what :meth:`ThesisWallFollow._round_corner` commands from an ideal left-front
    sonar (the range along its axis). The followed wall (surface y = 0, x <= 0) ends at the
    origin; the next one leaves it at ``turn_deg``. Starting at the wall's end on the
    reference line, the robot turns round the corner without coming nearer than the
    reference, ends parallel to the next wall at the reference distance, and holds it."""
    ctrl = ThesisWallFollow()
    d_ref, v, dt = 1.5, 0.6, 0.01
    beta = math.radians(turn_deg)
    walls = [((-20.0, 0.0), (0.0, 0.0)), ((0.0, 0.0), (20 * math.cos(beta), 20 * math.sin(beta)))]
    xs, la = 0.5 * ctrl.sonar_spacing_m, ctrl.params.half_track_m
    x, y, th = 0.0, -d_ref, 0.0
    obs = np.zeros(11)
    obs[WF["reference_distance"]] = d_ref
    closest = math.inf
    for _ in range(round((beta * d_ref + 5.0) / (v * dt))):
        c, s = math.cos(th), math.sin(th)
        sx, sy = x + xs * c - la * s, y + xs * s + la * c  # left-front sonar, looking left
        obs[WF["sonar_left_front"]] = _ray_to_walls(sx, sy, -s, c, walls)
        w = ctrl._round_corner(obs, v, d_ref)
        assert abs(w) <= v / d_ref + 1e-12
        x, y, th = (
            x + v * math.cos(th + 0.5 * w * dt) * dt,
            y + v * math.sin(th + 0.5 * w * dt) * dt,
            th + w * dt,
        )
        closest = min(closest, _distance_to_segments(x, y, walls))
    assert closest >= d_ref - 0.05  # never nearer the walls than the reference (the body: 0.8)
    assert abs(math.degrees(th - beta)) < 2.0  # parallel to the next wall
    # at the reference distance from it (signed distance to its line, on the robot's right)
    dist = x * math.sin(beta) - y * math.cos(beta)
    assert abs(dist - d_ref) < 0.03


def test_wall_estimate_after_a_loss_ignores_a_pair_straddling_the_corner():
    """Lost after following a wall (estimate on the line, parallel): a pair whose rear sonar
    still reads that wall while the front reads another is not taken for the next wall; a
    pair that agrees with itself over ``gate_updates`` fresh readings is, and a reading a
    metre or more off the reference is not (another wall past the corner's end)."""
    from wmr_gym.sensors import wall_geometry_from_pair

    ctrl = ThesisWallFollow(control_dt=0.05)
    st = ctrl._initial_state(None)

    def obs(front, rear, valid=True):
        d, psi = wall_geometry_from_pair(front, rear, ctrl.sonar_spacing_m, 0.8)
        o = np.array([front, rear, 8.0, d - 1.5, psi, float(valid), 0.0, 0.0, 0, 0, 1.5])
        return o if valid else np.where(np.arange(11) == 5, 0.0, o)

    for k in range(4):  # parallel on the line: both sonars read 1.5 - 0.8 = 0.7 m
        _, _, ok = ctrl._wall_estimate(obs(0.7 + 1e-3 * k, 0.7), st)
    assert ok
    for k in range(10):  # the front sonar loses the wall (0.5 s): lost
        _, _, ok = ctrl._wall_estimate(obs(8.0 - 1e-3 * k, 0.7, valid=False), st)
    assert not ok
    for k in range(8):  # front on the next wall, rear still on the last: a straddle, rejected
        _, _, ok = ctrl._wall_estimate(obs(1.2 + 1e-3 * k, 0.7), st)
        assert not ok, k
    for k in range(3):  # the next wall, 0.3 m farther, both sonars: found on the 3rd fresh one
        e, psi, ok = ctrl._wall_estimate(obs(1.0 + 1e-3 * k, 1.0), st)
        assert ok == (k == 2), k
    assert e == pytest.approx(0.3, abs=0.01) and abs(psi) < 0.01
    for k in range(3):  # a wall 3.3 m off the reference: not the wall, however consistent
        _, _, ok = ctrl._wall_estimate(obs(4.0 + 1e-3 * k, 4.0), st)
    assert st["est"][0] == pytest.approx(0.3, abs=0.01)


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
