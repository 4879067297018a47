"""The task bound: plan families, each retimed time-optimally, and their minimum."""

import math

import numpy as np
import pytest

from wmr_gym.dynamics import forward_dynamics
from wmr_gym.params import THESIS_PARAMS as P
from wmr_gym.trajectories import (
    FAMILIES,
    HermitePath,
    Reference,
    ReversedPath,
    SpinPath,
    TrapezoidTiming,
    base_family,
    plan_families,
    reference_torques,
    retime_plan,
    task_bound,
    time_optimal_scaling,
)


def _bang_bang_straight(params, length, dt=2e-4):
    """Rest-to-rest time over a straight line at full torque, by direct integration of the
    forward dynamics: accelerate at +tau_max until the full-brake stopping distance from the
    current speed meets the rest of the line, then brake at tau_min (independent of the
    phase-plane code)."""
    tmax, tmin = params.motor_torque_max_nm, params.motor_torque_min_nm
    # full brake from a high speed to rest: speed, distance and time along it
    v, d, t = 15.0, 0.0, 0.0
    vs, ds, ts = [v], [d], [t]
    while v > 0:
        vdot, _, _ = forward_dynamics(params, v, 0.0, tmin, tmin)
        d, v, t = d + v * dt + 0.5 * vdot * dt * dt, v + vdot * dt, t + dt
        vs.append(v)
        ds.append(d)
        ts.append(t)
    vs, ds, ts = np.array(vs[::-1]), d - np.array(ds[::-1]), t - np.array(ts[::-1])
    # (increasing speed; stopping distance and stopping time from that speed)
    v, s, t = 0.0, 0.0, 0.0
    while s + np.interp(v, vs, ds) < length:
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
