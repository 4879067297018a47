import json

import pytest

from benchmarks import compare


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
        "trajectories_WMRWallFollow-v0.png",
        "trajectories_WMRPointToPose-v0.png",
    ):
        assert (out / f).is_file() and (out / f).stat().st_size > 0, f
    res = json.loads((out / "results.json").read_text())
    assert {(r["env"], r["controller"]) for r in res} == {
        ("WMRWallFollow-v0", "baseline"),
        ("WMRWallFollow-v0", "user_controllers:GentleForward"),
        ("WMRPointToPose-v0", "baseline"),
        ("WMRPointToPose-v0", "user_controllers:GentleForward"),
    }
    for r in res:
        assert 0.0 <= r["success_rate"] <= 1.0 and r["episodes"] == 2
        assert "peak_torque_nm" in r and "energy_j" in r and "time_ratio" in r
    base = {r["env"]: r for r in res if r["controller"] == "baseline"}
    assert base["WMRPointToPose-v0"]["success_rate"] == 1.0
    assert base["WMRPointToPose-v0"]["time_ratio"] >= 1.0  # never faster than the bound
    eps = json.loads((out / "episodes.json").read_text())
    assert len(eps) == 8 and {e["seed"] for e in eps} == {0, 1}
    assert "| WMRPointToPose-v0 | baseline |" in compare.markdown(rows)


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
            "WMRPointToPose-v0",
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
            "WMRWallFollow-v0",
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

    env = gym.make("WMRPointToPose-v0")
    with pytest.raises(compare.ControllerError, match="teleport"):
        compare.build_controller("teleport", env)
    with pytest.raises(compare.ControllerError, match="nope.zip"):
        compare.build_controller(f"sb3:{tmp_path / 'nope.zip'}", env)
    with pytest.raises(compare.ControllerError, match="has no 'Missing'"):
        compare.build_controller("user_controllers:Missing", env)
