import json
import math
import subprocess
import sys
from pathlib import Path

from benchmarks import step_rate, thesis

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
    # the thesis's arithmetic, and the eta^2 rule overshooting where it must slow down
    assert math.isclose(data["thesis_arithmetic"]["0.0"]["travel_time_s"], 18.58, abs_tol=0.005)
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
    assert "35.84" in (out / "thesis.md").read_text()
    assert res["point_to_pose"] == p2p


def test_step_rate_script_reports_ratio_to_cartpole(tmp_path, capsys):
    argv = ["--steps", "50", "--rounds", "1", "--vector-n", "1", "3", "--vector-steps", "5"]
    out = step_rate.main([*argv, "--json", str(tmp_path / "s.json")])
    ids = [r["env"] for r in out["results"]]
    assert ids[0] == "CartPole-v1" and "WMRWallFollow-v0" in ids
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
