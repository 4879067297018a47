import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from wmr_gym.benchmarks import step_rate, thesis

ROOT = Path(__file__).resolve().parent.parent


def test_thesis_benchmark_writes_table_figures_and_json(tmp_path):
    out = tmp_path / "thesis"
    res = thesis.main(["--out", str(out), "--json", str(tmp_path / "t.json")])
    data = json.loads((tmp_path / "t.json").read_text())
    p2p = data["point_to_pose"]
    assert {(r["load_kg"], r["method"]) for r in p2p} == {
        (load, m) for load in (0.0, 20.0) for m in ("thesis", "uniform", "time_optimal")
    }
    keys = {
        "load_kg",
        "method",
        "peak_torque_unscaled_nm",
        "eta",
        "travel_time_s",
        "peak_torque_scaled_nm",
        "final_position_error_m",
        "final_heading_error_deg",
    }
    for r in p2p:
        assert keys <= set(r)
        assert r["peak_torque_scaled_nm"] <= 30.0 + 0.01
    for r in p2p:
        if r["method"] in ("thesis", "uniform"):  # the thesis's accuracy, noise off
            assert r["final_position_error_m"] < 0.02 and abs(r["final_heading_error_deg"]) < 1
    wf = data["wall_follow"]
    assert [r["case"] for r in wf] == ["thesis_1", "thesis_2"]
    for r in wf:
        assert {"case", "final_distance_error_m", "final_heading_error_deg"} <= set(r)
        assert abs(r["final_distance_error_m"]) < 0.02 and r["time_to_converge_s"] is not None
    # the eta^2 rule overshooting where it must slow down
    fast = {r["method"]: r for r in data["fast_reference"] if r["load_kg"] == 0.0}
    assert fast["thesis"]["torque_violation_nm"] > 0 and fast["uniform"]["torque_violation_nm"] == 0
    for f in (
        "thesis.md",
        "speed_and_torque.png",
        "point_to_pose_paths.png",
        "wall_follow_convergence.png",
        "wall_follow_paths.png",
    ):
        assert (out / f).stat().st_size > 0
    assert res["point_to_pose"] == p2p
    # the reported scalings, re-checked independently: scale the reconstructed reference by the
    # reported eta and evaluate the inverse dynamics on a fine grid here
    from wmr_gym.dynamics import inverse_dynamics
    from wmr_gym.params import THESIS_PARAMS
    from wmr_gym.trajectories import thesis_reference

    ref = thesis_reference(duration_s=17.0, accel_time_s=0.5)
    t = np.linspace(0.0, ref.duration, 8001)
    r = ref.sample(t)

    def peak(eta, load):
        sol = inverse_dynamics(
            THESIS_PARAMS.replace(load_mass_kg=load),
            eta * r["v"],
            eta * r["w"],
            eta**2 * r["vdot"],
            eta**2 * r["wdot"],
        )
        return float(np.max(np.abs([sol.tau_right, sol.tau_left])))

    # which acceleration phase reproduces the thesis's 35.84 N m: every row re-checked here on
    # its own reference, the thesis's rule applied by hand
    hyp = {(h["reading"], h["load_kg"]): h for h in data["acceleration_hypothesis"]}
    assert {k[0] for k in hyp} == {"stated", "hypothesis", "fitted"}
    for (_reading, load), h in hyp.items():
        href = thesis_reference(duration_s=17.0, accel_time_s=h["accel_time_s"])
        hr = href.sample(np.linspace(0.0, href.duration, 34001))
        sol = inverse_dynamics(
            THESIS_PARAMS.replace(load_mass_kg=load), hr["v"], hr["w"], hr["vdot"], hr["wdot"]
        )
        tau = np.concatenate([sol.tau_right, sol.tau_left])
        assert h["peak_torque_unscaled_nm"] == pytest.approx(np.max(np.abs(tau)), rel=2e-3)
        eta2 = 30.0 / np.max(tau)  # the thesis's rule (5-7); the peak is a positive torque
        assert h["eta_squared"] == pytest.approx(eta2, rel=2e-3)
        assert h["travel_time_s"] == pytest.approx(17.0 / math.sqrt(eta2), rel=2e-3)
        assert h["start_accel_m_per_s2"] == pytest.approx(np.max(hr["vdot"]), rel=1e-6)
    assert hyp[("stated", 0.0)]["peak_torque_unscaled_nm"] < 6.0  # 0.5 s: nowhere near
    fitted = hyp[("fitted", 0.0)]
    assert fitted["peak_torque_unscaled_nm"] == pytest.approx(35.84, abs=0.01)
    assert fitted["travel_time_s"] == pytest.approx(18.58, abs=0.01)  # the thesis's time
    assert 0.045 < fitted["accel_time_s"] < 0.05
    for reading in ("hypothesis", "fitted"):  # a start no tyre of mu = 0.8 can deliver
        h = hyp[(reading, 0.0)]
        assert h["start_accel_m_per_s2"] > 2.0 * h["grip_accel_m_per_s2"]
    assert "## Which reference gives the thesis's 35.84 N m?" in (out / "thesis.md").read_text()
    for row in p2p:
        assert row["peak_torque_unscaled_nm"] == pytest.approx(peak(1.0, row["load_kg"]), rel=1e-3)
        if row["method"] in ("thesis", "uniform"):
            assert row["travel_time_s"] == pytest.approx(17.0 / row["eta"], rel=1e-6)
            assert row["peak_torque_scaled_nm"] == pytest.approx(
                peak(row["eta"], row["load_kg"]), abs=0.02
            )
        if row["method"] == "uniform":  # the largest feasible eta: at the limit, not past it
            assert peak(row["eta"], row["load_kg"]) == pytest.approx(30.0, abs=0.02)
            assert peak(1.002 * row["eta"], row["load_kg"]) > 30.0
        if row["method"] == "time_optimal":  # the improved baseline, at the thesis's accuracy
            assert row["final_position_error_m"] < 0.02
            assert abs(row["final_heading_error_deg"]) < 1.0


def test_thesis_wall_follow_runs_its_steps_whatever_timelimit_reports(monkeypatch):
    # rl-zoo3 replaces gymnasium's TimeLimit on import with one that reports truncated=False once
    # the episode is done (terminated); the wall-following run steps on past its success, so it
    # must count its own steps. (Reading `truncated`, it ran on to a collision, or for ever.)
    import gymnasium

    class NeverTruncates(gymnasium.wrappers.TimeLimit):
        def step(self, action):
            obs, reward, terminated, _, info = self.env.step(action)
            self._elapsed_steps += 1
            return obs, reward, terminated, False, info

    monkeypatch.setattr(gymnasium.wrappers, "TimeLimit", NeverTruncates)  # what gym.make uses
    rec, trace = thesis.run_wall_follow("thesis_1", 0.0, n_steps=300)
    assert len(trace["d"]) == 300 and not rec["collision"]
    assert abs(rec["final_distance_error_m"]) < 0.02 and abs(rec["final_heading_error_deg"]) < 2


def test_step_rate_script_reports_ratio_to_cartpole(tmp_path, capsys):
    argv = ["--steps", "50", "--rounds", "1", "--vector-n", "1", "3", "--vector-steps", "5"]
    out = step_rate.main([*argv, "--json", str(tmp_path / "s.json")])
    ids = [r["env"] for r in out["results"]]
    assert ids[0] == "CartPole-v1" and "WMRWallFollow-v2" in ids
    assert all(r["ratio_to_cartpole"] > 0 for r in out["results"])
    assert "x CartPole" in capsys.readouterr().out
    vec = {(r["env"], r["num_envs"]) for r in out["vector_results"]}
    assert vec == {(e, n) for e in ("CartPole-v1", *ids[1::2]) for n in (1, 3)}
    assert json.loads((tmp_path / "s.json").read_text())["vector_results"]


def test_console_script_dispatches():
    proc = subprocess.run(
        [sys.executable, "-m", "wmr_gym.cli", "--help"], cwd=ROOT, capture_output=True, text=True
    )
    assert proc.returncode == 0 and "benchmark" in proc.stdout
    proc = subprocess.run(
        [sys.executable, "-m", "wmr_gym.cli", "fly"], cwd=ROOT, capture_output=True, text=True
    )
    assert proc.returncode != 0 and "fly" in proc.stderr


def test_margin_sweep_runs_and_the_default_margin_is_the_committed_sweeps_choice(tmp_path):
    from benchmarks import margin_sweep
    from wmr_gym.controllers.time_optimal import DEFAULT_MARGIN

    out = margin_sweep.main(
        ["--margins", "0.9", "--episodes", "1", "--json", str(tmp_path / "m.json")]
    )
    assert {r["condition"] for r in out["rows"]} == {"nominal", "randomized"}
    for r in out["rows"]:
        assert 0 <= r["strict_success_rate"] <= r["success_rate"] <= 1
        assert r["time_ratio_task_bound"] >= 0.98  # never faster than its bound
    committed = json.loads((ROOT / "docs" / "compare" / "margin_sweep.json").read_text())
    assert committed["chosen_margin"] == DEFAULT_MARGIN
