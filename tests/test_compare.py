import json
import math
from pathlib import Path

import numpy as np
import pytest

from wmr_gym.benchmarks import compare
from wmr_gym.evaluation import EpisodeRecord, run_episode, summarize, wilson_interval

DOCS = Path(__file__).resolve().parent.parent / "docs" / "compare"


def _run(tmp_path, *extra, name="out"):
    out = tmp_path / name
    argv = ["--episodes", "2", "--out", str(out), "--no-progress", *extra]
    return out, compare.main(argv)


def test_harness_two_episodes_per_env_writes_its_files(tmp_path):
    out, rows = _run(
        tmp_path, "--controller", "baseline", "--controller", "user_controllers:GentleForward"
    )
    for f in (
        "results.json",
        "results.csv",
        "episodes.json",
        "metrics.png",
        "trajectories_WMRWallFollow-v2.png",
        "trajectories_WMRPointToPose-v3.png",
    ):
        assert (out / f).is_file() and (out / f).stat().st_size > 0, f
    res = json.loads((out / "results.json").read_text())
    assert {(r["env"], r["controller"]) for r in res} == {
        ("WMRWallFollow-v2", "baseline"),
        ("WMRWallFollow-v2", "user_controllers:GentleForward"),
        ("WMRPointToPose-v3", "baseline"),
        ("WMRPointToPose-v3", "user_controllers:GentleForward"),
    }
    for r in res:
        assert 0.0 <= r["success_rate_low"] <= r["success_rate"] <= r["success_rate_high"] <= 1
        assert r["episodes"] == 2
        for key in ("peak_torque_nm", "energy_j", "time_ratio_task_bound", "time_ratio_plan"):
            assert key in r
        assert "bound_fallbacks" in r
    base = {r["env"]: r for r in res if r["controller"] == "baseline"}
    p2p = base["WMRPointToPose-v3"]
    assert p2p["success_rate"] == 1.0 and p2p["success_rate_low"] < 1.0  # Wilson, not "+/- 0"
    assert p2p["time_ratio_task_bound"] >= 1.0  # never faster than the bound
    # the thesis's plan driven at its own (slower) scaling: slower than that plan's optimum too
    assert p2p["time_ratio_plan"] >= 1.0 and p2p["bound_fallbacks"] == 0
    wf = base["WMRWallFollow-v2"]
    for key in (
        "tracking_error_rms_straight_m",
        "tracking_error_rms_corner_m",
        "collision_rate",
        "corner_collision_rate",
    ):
        assert key in wf and f"{key}_low" in wf and f"{key}_n" in wf
    assert wf["tracking_error_rms_corner_m"] is not None  # both rooms have corners
    eps = json.loads((out / "episodes.json").read_text())
    assert len(eps) == 8 and {e["seed"] for e in eps} == {0, 1}
    for e in eps:
        if e["env"] == "WMRWallFollow-v2":
            for key in (
                "tracking_error_rms_straight_m",
                "tracking_error_rms_corner_m",
                "collision_at_corner",
            ):
                assert key in e
        if e["env"] == "WMRPointToPose-v3":
            assert math.isfinite(e["task_bound_s"]) and "time_ratio_task_bound" in e
            if e["success"]:
                assert math.isfinite(e["time_ratio_task_bound"])
    assert "| WMRPointToPose-v3 | baseline |" in compare.markdown(rows)


def test_same_seeds_same_results(tmp_path):
    a, _ = _run(tmp_path, "--controller", "kanayama", "--no-plots", name="a")
    b, _ = _run(tmp_path, "--controller", "kanayama", "--no-plots", name="b")
    assert (a / "results.json").read_text() == (b / "results.json").read_text()
    assert (a / "episodes.json").read_text() == (b / "episodes.json").read_text()


def test_missing_user_controller_stops_with_its_name_and_keeps_results(tmp_path, capsys):
    with pytest.raises(SystemExit):
        _run(
            tmp_path,
            "--env",
            "WMRPointToPose-v3",
            "--controller",
            "baseline",
            "--controller",
            "no_such_module:Thing",
        )
    err = capsys.readouterr().err
    assert "no_such_module:Thing" in err
    res = json.loads((tmp_path / "out" / "results.json").read_text())
    assert [r["controller"] for r in res] == ["baseline"]


def test_bad_action_stops_with_the_controllers_name_and_keeps_results(tmp_path, capsys):
    with pytest.raises(SystemExit):
        _run(
            tmp_path,
            "--env",
            "WMRWallFollow-v2",
            "--controller",
            "baseline",
            "--controller",
            "user_controllers:ReturnsNaN",
        )
    err = capsys.readouterr().err
    assert "user_controllers:ReturnsNaN" in err and "bad action" in err
    res = json.loads((tmp_path / "out" / "results.json").read_text())
    assert [r["controller"] for r in res] == ["baseline"]


def test_unknown_spec_and_missing_model_named(tmp_path):
    import gymnasium as gym

    env = gym.make("WMRPointToPose-v3")
    with pytest.raises(compare.ControllerError, match="teleport"):
        compare.build_controller("teleport", env)
    with pytest.raises(compare.ControllerError, match="nope.zip"):
        compare.build_controller(f"sb3:{tmp_path / 'nope.zip'}", env)
    with pytest.raises(compare.ControllerError, match="has no 'Missing'"):
        compare.build_controller("user_controllers:Missing", env)


def _rec(**kw):
    base = dict(
        env="E",
        controller="c",
        seed=0,
        success=True,
        steps=10,
        time_s=1.0,
        time_to_goal_s=1.0,
        task_bound_s=0.8,
        task_bound_family="forward",
        bound_fallback=False,
        time_ratio_task_bound=1.25,
        plan_time_optimal_s=math.nan,
        time_ratio_plan=math.nan,
        final_position_error_m=0.01,
        final_heading_error_deg=0.5,
        tracking_error_rms_m=math.nan,
        tracking_error_rms_straight_m=math.nan,
        tracking_error_rms_corner_m=math.nan,
        peak_torque_nm=20.0,
        saturated_fraction=0.0,
        energy_j=100.0,
        collision=False,
        collision_at_corner=False,
    )
    base.update(kw)
    return EpisodeRecord(**base)


def test_wilson_interval_matches_its_closed_form_at_the_edges():
    z = 1.959964
    lo, hi = wilson_interval(20, 20)
    assert hi == 1.0 and lo == pytest.approx(20 / (20 + z * z))  # k = n: n / (n + z^2)
    lo, hi = wilson_interval(0, 2)
    assert lo == 0.0 and hi == pytest.approx(z * z / (2 + z * z))  # k = 0: z^2 / (n + z^2)
    lo, hi = wilson_interval(10, 20)
    assert lo == pytest.approx(0.2993, abs=1e-4) and hi == pytest.approx(0.7007, abs=1e-4)
    assert all(math.isnan(v) for v in wilson_interval(0, 0))


def test_summary_counts_every_episode_and_keeps_intervals_in_range():
    recs = [_rec(seed=i, final_position_error_m=e) for i, e in enumerate((0.0, 0.0, 0.3))]
    recs.append(
        _rec(
            seed=3,
            success=False,
            time_to_goal_s=math.nan,
            time_ratio_task_bound=math.nan,
            collision=True,
            bound_fallback=True,
        )
    )
    s = summarize(recs)
    assert s["episodes"] == 4 and s["bound_fallbacks"] == 1
    assert (
        s["success_rate"] == 0.75
        and 0 <= s["success_rate_low"] < 0.75 < s["success_rate_high"] <= 1
    )
    # time metrics over the 3 successful episodes, the failure counted as excluded
    assert s["time_ratio_task_bound_n"] == 3 and s["time_ratio_task_bound_excluded"] == 1
    # a t-interval that would reach below 0 m is clipped to the physical range
    assert s["final_position_error_m_low"] == 0.0
    assert s["collision_rate"] == 0.25 and s["collision_rate_low"] > 0.0
    assert s["time_ratio_plan_n"] == 0 and math.isnan(s["time_ratio_plan"])


@pytest.mark.skipif(not (DOCS / "episodes.json").is_file(), reason="no committed benchmark")
def test_committed_benchmark_no_episode_beats_its_task_bound():
    """Over the benchmark's default seeds (docs/compare, regenerated by the script): every
    point-to-pose episode has a bound, no successful one is faster than it (the bound counts
    the success tolerance; a bound beaten here means the bound must be mended), and the
    results carry the fields the README reads."""
    eps = json.loads((DOCS / "episodes.json").read_text())
    p2p = [e for e in eps if e["env"] == "WMRPointToPose-v3"]
    assert {e["seed"] for e in p2p} == set(range(20))
    for e in p2p:
        assert math.isfinite(e["task_bound_s"]), e
        if e["success"]:
            assert e["time_ratio_task_bound"] >= 1.0, (e["controller"], e["seed"])
    rows = json.loads((DOCS / "results.json").read_text())
    for r in rows:
        for key in ("success_rate", "success_rate_low", "success_rate_high", "bound_fallbacks"):
            assert key in r
        if r["env"] == "WMRPointToPose-v3":
            assert r["time_ratio_task_bound"] is not None and "time_ratio_plan" in r
            assert r["time_ratio_task_bound_n"] == round(r["success_rate"] * r["episodes"])
    # the classical wall follower on the same seeds: no collision (at a corner or elsewhere),
    # <= 2 cm RMS on straight walls (mean over the episodes), both RMS split reported per episode
    wf = next(r for r in rows if r["env"] == "WMRWallFollow-v2" and r["controller"] == "baseline")
    assert wf["collision_rate"] == 0 and wf["corner_collision_rate"] == 0
    assert wf["success_rate"] == 1.0 and wf["tracking_error_rms_straight_m"] <= 0.02
    wf_eps = [e for e in eps if e["env"] == "WMRWallFollow-v2" and e["controller"] == "baseline"]
    assert {e["seed"] for e in wf_eps} == set(range(20))
    assert all("tracking_error_rms_corner_m" in e for e in wf_eps)


def test_plotted_error_bars_stay_inside_the_physical_range():
    rows = [
        {"success_rate": 1.0, "success_rate_low": 0.84, "success_rate_high": 1.0},
        {"success_rate": 0.0, "success_rate_low": 0.0, "success_rate_high": 0.16},
        {"success_rate": None, "success_rate_low": None, "success_rate_high": None},
    ]
    m, err = compare._error_bars(rows, "success_rate")
    top, bottom = m + err[1], m - err[0]
    assert top[0] == 1.0 and bottom[1] == 0.0 and err[1][0] == 0.0
    assert (err[:, 2] == 0).all()  # no interval, no bar
    rows = [compare_row := {"final_position_error_m": 0.01}]
    compare_row.update(final_position_error_m_low=0.0, final_position_error_m_high=0.03)
    m, err = compare._error_bars(rows, "final_position_error_m")
    assert m[0] - err[0][0] == 0.0  # clipped at 0 m, not below


class _ScriptedWallEnv:
    """A stand-in env that walks a given list of poses with given wall-distance errors (what
    ``run_episode`` reads from a wall-following env), colliding at step ``collide_at``."""

    control_dt = 0.05
    spec = None

    def __init__(self, world, poses, errors, collide_at=None):
        self.world, self.poses, self.errors, self.collide_at = world, poses, errors, collide_at
        self.unwrapped = self

    def _info(self, k):
        return {
            "pose": np.array(self.poses[k]),
            "reference_distance_m": 1.5,
            "distance_error_m": self.errors[k],
            "heading_error_rad": 0.0,
            "motor_torque": np.zeros(2),
            "saturated": np.zeros(2, bool),
            "traction_exceeds_friction": False,
            "castor_lifted": False,
            "collision": k == self.collide_at,
            "is_success": False,
            "energy_j": 0.0,
        }

    def reset(self, seed=None, options=None):
        self.k = 0
        return np.zeros(11, np.float32), self._info(0)

    def step(self, action):
        self.k += 1
        info = self._info(self.k)
        done = self.k == len(self.poses) - 1 or info["collision"]
        return np.zeros(11, np.float32), 0.0, done, False, info


class _Still:
    def predict(self, obs, state=None, episode_start=None, deterministic=True):
        return np.zeros(2), state


def _walk_room():
    """Along the reference line of room(12, 10) followed 1.5 m from its walls (0.2 m thick):
    the line's corners are at 1.5 + 0.1 from the walls' centre lines, (1.6, 1.6), (10.4, 1.6),
    (10.4, 8.4), (1.6, 8.4). From (4.5, 8.4) east to the corner, then south to (10.4, 4.5),
    5 cm a step: 0.3 m off for the first 6 steps (not yet on the line), then +/-2 cm on the
    straight walls and +/-10 cm within 2.5 m of a corner (known RMS: 2 cm and 10 cm)."""
    from wmr_gym.world import room

    corners = [(1.6, 1.6), (10.4, 1.6), (10.4, 8.4), (1.6, 8.4)]
    east = [(4.5 + 0.05 * i, 8.4, 0.0) for i in range(118)]  # 4.5 .. 10.35
    south = [(10.4, 8.4 - 0.05 * i, -math.pi / 2) for i in range(79)]  # 8.4 .. 4.5
    poses = east + south
    zone = [min(math.hypot(x - cx, y - cy) for cx, cy in corners) < 2.5 for x, y, _ in poses]
    errors = [0.3 if k < 6 else (0.1 if zone[k] else 0.02) * (-1) ** k for k in range(len(poses))]
    return room(12.0, 10.0), poses, errors, zone


def test_wall_rms_straight_and_corner_on_a_scripted_walk_with_a_known_answer():
    world, poses, errors, zone = _walk_room()
    rec = run_episode(_ScriptedWallEnv(world, poses, errors), _Still(), 0)
    assert rec.tracking_error_rms_straight_m == pytest.approx(0.02, rel=1e-9)
    assert rec.tracking_error_rms_corner_m == pytest.approx(0.1, rel=1e-9)
    # all steps after the reset: the 0.3 m acquisition is in the overall RMS only
    steps = range(1, len(poses))
    n_acq = sum(1 for k in steps if k < 6)
    n_corner = sum(1 for k in steps if zone[k])
    n_straight = len(steps) - n_acq - n_corner
    assert n_corner > 10 and n_straight > 10 and not any(zone[:6])
    overall = math.sqrt((n_acq * 0.09 + n_straight * 0.02**2 + n_corner * 0.1**2) / len(steps))
    assert rec.tracking_error_rms_m == pytest.approx(overall, rel=1e-9)
    assert not rec.collision and not rec.collision_at_corner


@pytest.mark.parametrize("where,at_corner", [("straight", False), ("corner", True)])
def test_collision_at_corner_flag_follows_the_corner_zone(where, at_corner):
    world, poses, errors, zone = _walk_room()
    k = next(i for i in range(10, len(poses)) if zone[i] == (where == "corner"))
    rec = run_episode(_ScriptedWallEnv(world, poses, errors, collide_at=k), _Still(), 0)
    assert rec.collision and rec.steps == k and rec.collision_at_corner == at_corner
    s = summarize([rec])
    assert s["collision_rate"] == 1.0 and s["corner_collision_rate"] == float(at_corner)


def test_task_bound_is_cached_on_start_goal_tolerance_and_params_not_on_the_env_id(monkeypatch):
    import gymnasium as gym

    from wmr_gym.trajectories import SuccessTolerance

    calls = []

    def fake(params, start, goal, tolerance=None):
        calls.append((start, goal, tolerance))
        return object()

    monkeypatch.setattr(compare, "task_bound_for", fake)
    v1, v2 = gym.make("WMRPointToPose-v1"), gym.make("WMRPointToPose-v2")
    # the two versions draw the same start and goal per seed (what makes sharing safe)
    for seed in (0, 1):
        i1, i2 = v1.reset(seed=seed)[1], v2.reset(seed=seed)[1]
        np.testing.assert_array_equal(i1["pose"], i2["pose"])
        np.testing.assert_array_equal(i1["goal"], i2["goal"])
    cache: dict = {}
    a = compare.episode_bound(v1, 0, cache)
    assert compare.episode_bound(v2, 0, cache) is a and len(calls) == 1
    assert compare.episode_bound(v2, 1, cache) is not a and len(calls) == 2
    assert calls[0][2] == SuccessTolerance.from_task(v2.unwrapped.task) == SuccessTolerance()
    # a different tolerance is a different bound
    tight = gym.make("WMRPointToPose-v2", position_tolerance_m=0.05)
    compare.episode_bound(tight, 0, cache)
    assert len(calls) == 3 and calls[2][2].position_m == 0.05
    for e in (v1, v2, tight):
        e.close()
