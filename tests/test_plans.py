"""The task bound: plan families, each retimed time-optimally, and their minimum."""

import math

import numpy as np
import pytest

from wmr_gym.dynamics import forward_dynamics
from wmr_gym.params import THESIS_PARAMS as P
from wmr_gym.trajectories import (
    FAMILIES,
    SUCCESS_SPEED_M_PER_S,
    SUCCESS_YAW_RATE_RAD_PER_S,
    HermitePath,
    Reference,
    ReversedPath,
    SpinPath,
    SuccessTolerance,
    TrapezoidTiming,
    base_family,
    plan_families,
    reference_torques,
    retime_plan,
    task_bound,
    time_optimal_scaling,
)
from wmr_gym.trajectories.plans import INSIDE, wrap


def _bang_bang_straight(params, length, dt=2e-4, v_end=0.0):
    """Time over a straight line from rest to ``v_end`` (m/s; 0: to rest) at full torque, by
    direct integration of the forward dynamics: accelerate at +tau_max until the full-brake
    distance from the current speed down to ``v_end`` meets the rest of the line, then brake at
    tau_min (independent of the phase-plane code)."""
    tmax, tmin = params.motor_torque_max_nm, params.motor_torque_min_nm
    # full brake from a high speed to v_end: speed, distance and time along it
    v, d, t = 15.0, 0.0, 0.0
    vs, ds, ts = [v], [d], [t]
    while v > v_end:
        vdot, _, _ = forward_dynamics(params, v, 0.0, tmin, tmin)
        d, v, t = d + v * dt + 0.5 * vdot * dt * dt, v + vdot * dt, t + dt
        vs.append(v)
        ds.append(d)
        ts.append(t)
    vs, ds, ts = np.array(vs[::-1]), d - np.array(ds[::-1]), t - np.array(ts[::-1])
    # (increasing speed; braking distance and time from that speed down to v_end)
    v, s, t = 0.0, 0.0, 0.0
    while v < v_end or s + np.interp(v, vs, ds) < length:
        vdot, _, _ = forward_dynamics(params, v, 0.0, tmax, tmax)
        s, v, t = s + v * dt + 0.5 * vdot * dt * dt, v + vdot * dt, t + dt
    return t + float(np.interp(v, vs, ts))


def test_bound_on_a_goal_straight_ahead_is_the_straight_line_time():
    start = (0.5, -1.0, 0.3)
    d = 4.0
    goal = (start[0] + d * math.cos(0.3), start[1] + d * math.sin(0.3), 0.3)
    b = task_bound(P, start, goal)
    line = HermitePath(start, goal, tangent_scale=1.0)
    direct = time_optimal_scaling(
        P, Reference(line, TrapezoidTiming(line.length, 10.0, 0.5)), n_grid=300, grip=True
    )
    assert base_family(b.family) in ("forward", "turn_straight_turn")  # straight lines here
    assert b.time_s == pytest.approx(direct.travel_time_s, rel=1e-6)
    # and the straight-line time-optimal time is the bang-bang one of the dynamics
    assert b.time_s == pytest.approx(_bang_bang_straight(P, d), rel=0.01)
    assert b.time_s >= _bang_bang_straight(P, d) * 0.999  # the grid is conservative


@pytest.mark.parametrize(
    "start,goal",
    [((0.0, 0.0, 0.0), (3.0, 2.0, 2.5)), ((1.0, 1.0, 1.0), (-3.0, -1.0, 0.8))],
)
def test_bound_is_never_above_any_familys_time_optimal_time(start, goal):
    b = task_bound(P, start, goal)
    assert not b.fallback and math.isfinite(b.time_s)
    geo = plan_families(start, goal)
    assert {base_family(f) for f in geo} <= set(FAMILIES) and len(geo) >= 10
    for fam, paths in geo.items():
        # each family retimed on its own, path by path, directly (grid refined where stuck)
        total = 0.0
        for p in paths:
            ref = Reference(p, TrapezoidTiming(p.length, 10.0, 0.5))
            for n in (300, 600, 1200):
                try:
                    total += time_optimal_scaling(P, ref, n_grid=n, grip=True).travel_time_s
                    break
                except ValueError:
                    continue
        assert b.time_s <= b.times[fam] + 1e-9
        assert b.times[fam] == pytest.approx(total, rel=0.02)
    assert b.time_s == min(b.times.values())


def test_goal_straight_behind_is_fastest_backing_up():
    b = task_bound(P, (0.0, 0.0, 0.0), (-4.0, 0.0, 0.0))
    assert base_family(b.family) in ("reverse", "turn_straight_turn_rev")
    # the same time as driving 4 m forwards (the robot is symmetric front to back)
    ahead = task_bound(P, (0.0, 0.0, 0.0), (4.0, 0.0, 0.0))
    assert b.time_s == pytest.approx(ahead.time_s, rel=1e-6)


def test_plan_of_the_bound_is_within_the_limits_and_ends_at_the_goal():
    start, goal = (0.0, 0.0, 0.0), (2.0, -3.0, -2.0)
    b = task_bound(P, start, goal)
    plan = b.plan
    assert plan is not None and plan.duration == pytest.approx(b.time_s)
    for ref in plan.references:
        t = ref.grid(0.002)
        sol = reference_torques(P, ref.sample(t))
        # constrained at the phase-plane grid points; between them (tight Hermite paths) the
        # torque may exceed the limit slightly, which makes the bound, if anything, lower
        assert np.max(np.abs([sol.tau_right, sol.tau_left])) <= 30.0 * 1.01
    end, _ = plan.sample(plan.duration + 1.0)
    assert end[:2] == pytest.approx(goal[:2], abs=1e-6)
    assert math.cos(end[2] - goal[2]) == pytest.approx(1.0, abs=1e-9)
    assert end[3:] == (0.0, 0.0, 0.0, 0.0)  # at rest after the end, no acceleration fed forward


def test_reversed_path_drives_backwards_and_spin_turns_in_place():
    rp = ReversedPath((0.0, 0.0, 0.0), (-3.0, 1.0, 0.0))
    ref = Reference(rp, TrapezoidTiming(rp.length, 5.0, 0.5))
    r = ref.sample(np.array([1.0, 2.5]))
    assert np.all(r["v"] < 0)  # backwards
    assert r["theta"][0] == pytest.approx(0.0, abs=0.6)  # heading still roughly along +x
    sp = SpinPath(1.0, 2.0, 0.5, -1.2)
    ref = Reference(sp, TrapezoidTiming(sp.length, 2.0, 0.5))
    r = ref.sample(np.array([0.3, 1.0, 2.0]))
    assert np.allclose(r["v"], 0) and np.all(r["w"][:2] < 0)
    assert r["x"][-1] == 1.0 and r["theta"][-1] == pytest.approx(0.5 - 1.2)


def test_failed_retiming_is_counted_not_nan(monkeypatch):
    from wmr_gym.trajectories import plans

    real = plans.time_optimal_scaling

    def flaky(params, ref, **kw):
        if isinstance(ref.path, ReversedPath):
            raise ValueError("stuck")
        return real(params, ref, **kw)

    monkeypatch.setattr(plans, "time_optimal_scaling", flaky)
    b = task_bound(P, (0.0, 0.0, 0.0), (3.0, 1.0, 0.5))
    assert b.fallback and "reverse" in b.failed and math.isfinite(b.time_s)
    assert b.refinements >= 3  # the grid was refined before giving up


def test_retimed_plan_is_none_when_a_path_fails(monkeypatch):
    from wmr_gym.trajectories import plans

    monkeypatch.setattr(
        plans, "time_optimal_scaling", lambda *a, **k: (_ for _ in ()).throw(ValueError("x"))
    )
    plan, used = retime_plan(P, "forward", [SpinPath(0, 0, 0, 1.0)])
    assert plan is None and used == 3


def test_straight_line_time_to_an_end_speed_is_the_bang_bang_time():
    """Retimed to arrive at v_end, a straight line takes the bang-bang time to v_end of the
    dynamics, less than to rest."""
    d, v_end = 3.0, 0.08
    line = HermitePath((0.0, 0.0, 0.0), (d, 0.0, 0.0), tangent_scale=1.0)
    ref = Reference(line, TrapezoidTiming(line.length, 10.0, 0.5))
    res = time_optimal_scaling(P, ref, n_grid=300, grip=True, end_speed=v_end)
    closed = _bang_bang_straight(P, d, v_end=v_end)
    assert res.travel_time_s == pytest.approx(closed, rel=0.01)
    assert res.travel_time_s >= closed * 0.999  # the grid is conservative
    assert closed < _bang_bang_straight(P, d)
    assert res.violation_nm < 0.01


def _env_at(start, goal):
    import gymnasium as gym

    import wmr_gym  # noqa: F401

    env = gym.make("WMRPointToPose-v2", sensor_noise=0.0)
    env.reset(seed=0, options={"start_pose": start, "goal_pose": goal})
    return env


def _accepted(env, x, y, th, v, w) -> bool:
    """The env's own success test on the state (x, y, th, v, w), set into its plant."""
    u = env.unwrapped
    plant = u.sim.plant
    plant.pose[0] = (x, y, th)
    plant.v_m_per_s[0], plant.w_rad_per_s[0] = v, w
    return bool(u.task.evaluate(u.sim).success)


def test_success_tolerance_mirrors_the_tasks_success_test():
    goal = (1.0, 2.0, 0.3)
    env = _env_at(goal, goal)
    tol = SuccessTolerance.from_task(env.unwrapped.task)
    assert tol == SuccessTolerance()  # the task's defaults
    x, y, th = goal
    d, h = tol.position_m, tol.heading_rad
    sp, yr = SUCCESS_SPEED_M_PER_S, SUCCESS_YAW_RATE_RAD_PER_S
    assert (sp, yr) == (tol.speed_m_per_s, tol.yaw_rate_rad_per_s)
    for f, ok in ((0.999, True), (1.001, False)):
        assert _accepted(env, x + f * d, y, th, 0.0, 0.0) is ok
        assert _accepted(env, x, y, th - f * h, 0.0, 0.0) is ok
        assert _accepted(env, x, y, th, -f * sp, 0.0) is ok
        assert _accepted(env, x, y, th, 0.0, f * yr) is ok
    # every threshold at 0.999 at once is accepted too (the corner of the accepted set)
    c, s_ = math.cos(1.0), math.sin(1.0)
    assert _accepted(
        env, x + 0.999 * d * c, y + 0.999 * d * s_, th + 0.999 * h, 0.999 * sp, 0.999 * yr
    )
    env.close()


def test_tolerant_bound_straight_ahead_is_the_shortened_line_time():
    """With the success tolerance, the bound on a goal straight ahead is the bang-bang time
    over the line shortened by the position tolerance, arriving at the speed threshold."""
    start, d = (0.5, -1.0, 0.3), 4.0
    goal = (start[0] + d * math.cos(0.3), start[1] + d * math.sin(0.3), 0.3)
    tol = SuccessTolerance()
    kw = {"families": ("forward",), "tangent_scale": 1.0}
    b = task_bound(P, start, goal, tolerance=tol, **kw)
    closed = _bang_bang_straight(P, d - INSIDE * tol.position_m, v_end=INSIDE * tol.speed_m_per_s)
    assert b.time_s == pytest.approx(closed, rel=0.01)
    assert b.time_s >= closed * 0.999
    assert b.exact_time_s == pytest.approx(_bang_bang_straight(P, d), rel=0.01)
    assert b.time_s < b.exact_time_s
    assert b.end_speed == pytest.approx(INSIDE * tol.speed_m_per_s)


@pytest.fixture(scope="module")
def tolerant_episode():
    """A random point-to-pose episode (-v2, seed 2) and its bound within the env's tolerance."""
    import gymnasium as gym

    import wmr_gym  # noqa: F401

    env = gym.make("WMRPointToPose-v2")
    _, info = env.reset(seed=2)
    start = tuple(map(float, info["pose"]))
    goal = tuple(map(float, info["goal"]))
    tol = SuccessTolerance.from_task(env.unwrapped.task)
    params = env.unwrapped.params
    env.close()
    return params, start, goal, tol, task_bound(params, start, goal, tolerance=tol)


def test_tolerant_bound_is_below_the_exact_one_and_ends_inside_the_tolerance(tolerant_episode):
    params, start, goal, tol, b = tolerant_episode
    assert b.tolerance == tol and not b.fallback
    assert b.exact_time_s == min(b.times.values()) and b.exact_family in b.times
    assert b.time_s <= b.exact_time_s and b.time_s == min([b.exact_time_s, *b.searched.values()])
    assert b.time_s < b.exact_time_s  # a larger target set, reached moving: strictly faster
    assert b.plan is not None and b.plan.duration == pytest.approx(b.time_s)
    tx, ty, tth = b.target
    assert math.hypot(tx - goal[0], ty - goal[1]) < tol.position_m
    assert abs(wrap(tth - goal[2])) < tol.heading_rad
    last = b.plan.references[-1]
    end = {k: float(v) for k, v in last.sample(last.duration).items()}
    assert (end["x"], end["y"]) == pytest.approx((tx, ty), abs=1e-6)
    assert math.cos(end["theta"] - tth) == pytest.approx(1.0, abs=1e-9)
    assert abs(end["v"]) < tol.speed_m_per_s and abs(end["w"]) < tol.yaw_rate_rad_per_s
    for ref in b.plan.references:  # the torque limit, as on the exact bound's plan
        sol = reference_torques(params, ref.sample(ref.grid(0.002)))
        assert np.max(np.abs([sol.tau_right, sol.tau_left])) <= 30.0 * 1.01


def test_tolerant_plan_resimulated_ends_where_the_success_test_accepts(tolerant_episode):
    """Feed the plan's inverse-dynamics torques through the analytic model (as
    test_scaled_reference_resimulated_reaches_the_goal): it ends at the plan's end state, and
    that state passes the env's own success test."""
    from wmr_gym.dynamics import inverse_dynamics, rollout

    params, start, goal, tol, b = tolerant_episode
    last = b.plan.references[-1]
    e = {k: float(v) for k, v in last.sample(last.duration).items()}
    env = _env_at(start, goal)
    assert _accepted(env, e["x"], e["y"], e["theta"], e["v"], e["w"])
    env.close()
    pose, v, w = start, 0.0, 0.0
    for ref in b.plan.references:
        n = max(1, round(ref.duration / 0.001))
        r = ref.sample((np.arange(n) + 0.5) * ref.duration / n)  # torque at mid-hold
        sol = inverse_dynamics(params, r["v"], r["w"], r["vdot"], r["wdot"])
        tq = np.stack([sol.tau_right, sol.tau_left], -1)
        traj = rollout(params, tq, ref.duration / n, substeps=1, pose0=pose, v0=v, w0=w)
        pose, v, w = tuple(traj[-1][:3]), float(traj[-1][3]), float(traj[-1][4])
    assert math.hypot(pose[0] - e["x"], pose[1] - e["y"]) < 0.01
    assert abs(wrap(pose[2] - e["theta"])) < math.radians(0.5)
    assert abs(v - e["v"]) < 0.01 and abs(w - e["w"]) < 0.01


def test_a_profile_that_nearly_stops_inside_a_path_is_refined_not_timed_at_years():
    """WMRPointToPose seed 7's forward Hermite path (tangent 1 x the chord): on the default
    grid one interior point of the profile came out nearly at rest, and the interval's time
    2 ds / (sd_k + sd_k+1) made the plan 2.5e7 s long (the benchmark then asked for a 187 GB
    time grid). Such a profile is now refused as stuck and the grid refined."""
    from wmr_gym.params import THESIS_PARAMS
    from wmr_gym.trajectories.plans import plan_families, retime_path

    start = (0.750572799628002, 2.383282805817453, 1.7321842783482628)
    goal = (2.0296872193999276, -1.539476294794735, 2.3471055195601043)
    (path,) = plan_families(start, goal)["forward@1"]
    res, _ = retime_path(THESIS_PARAMS, path)
    assert res is not None
    # at least the time to cover it at the robot's top speed, and far below a minute
    assert path.length / 10.0 < res.travel_time_s < 10.0
