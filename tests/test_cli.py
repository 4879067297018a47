"""The command lines as a user meets them: bad input is refused before any work, with exit code 2
and a message naming the flag and the value; models without their statistics or for another env
are refused; nothing is left behind by a failed run."""

import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
PRETRAINED = ROOT / "wmr_gym" / "pretrained"
P2P = PRETRAINED / "WMRPointToPose-v2.zip"
WF = PRETRAINED / "WMRWallFollow-v2.zip"

needs_pretrained = pytest.mark.skipif(
    not (P2P.is_file() and WF.is_file()), reason="no shipped policies"
)


def run(*args, timeout=120):
    return subprocess.run(
        [sys.executable, "-m", *map(str, args)],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=timeout,
    )


def last_line(proc) -> str:
    lines = [ln for ln in proc.stderr.splitlines() if ln.strip()]
    return lines[-1] if lines else ""


def call(main, argv, capsys) -> tuple[int, str, int]:
    """``main(argv)`` in this process (what ``python -m`` runs): exit code, last stderr line,
    number of stderr lines."""
    capsys.readouterr()
    try:
        main([str(a) for a in argv])
        code = 0
    except SystemExit as e:
        code = e.code if isinstance(e.code, int) else 1
    err = [ln for ln in capsys.readouterr().err.splitlines() if ln.strip()]
    return code, err[-1] if err else "", len(err)


@pytest.mark.parametrize(
    "args, named",
    [
        (("--seed", "-5"), ["--seed", "-5"]),
        (("--n-envs", "0"), ["--n-envs", "0"]),
        (("-params", "n_steps:abc"), ["-params n_steps:abc", "integer"]),
    ],
)
def test_train_refuses_bad_arguments_before_writing_anything(tmp_path, args, named):
    logs = tmp_path / "logs"
    proc = run("agents.train", "--env", "WMRPointToPose-v2", "--log-folder", logs, *args)
    assert proc.returncode == 2, proc.stderr[-2000:]
    msg = last_line(proc)
    assert "error" in msg and all(n in msg for n in named), msg
    assert not logs.exists()  # no stub run folder


@pytest.mark.parametrize(
    "args, named",
    [
        (("-params", "gamma:1.5"), ["-params gamma:1.5", "[0, 1]"]),
        (("-params", "learning_rate:-1"), ["learning_rate", "-1"]),
        (("-params", "n_steps:True"), ["n_steps", "True"]),
        (("-params", "no_such_key:1"), ["no_such_key"]),
        (("-params", "n_steps"), ["KEY:VALUE", "n_steps"]),
        (("--n-envs", "1", "-params", "n_steps:1"), ["n_steps * n_envs > 1"]),
        (("--env", "CartPole-v1"), ["CartPole-v1", "WMRWallFollow-v2"]),
        (("--bc-noise", "nan"), ["--bc-noise", "nan"]),
        (("--checkpoint-minutes", "0"), ["--checkpoint-minutes", "0"]),
        (("--eval-episodes", "0"), ["--eval-episodes", "0"]),
        (("-i", "no_such_model.zip"), ["no_such_model.zip", "does not exist"]),
        (("--env-kwargs", "load:5"), ["--env-kwargs", "'load'", "load_mass_kg"]),
        (("--env-kwargs", "traction:grip"), ["--env-kwargs", "traction", "'grip'"]),
        (("--env-kwargs", "sensor_noise:-1"), ["sensor_noise", "-1"]),
        (("--env-kwargs", "sensor_noise"), ["--env-kwargs", "KEY:VALUE", "sensor_noise"]),
        (("--num-threads", "0"), ["--num-threads", "0"]),
        (("-P", "--no-progress"), ["--progress", "--no-progress"]),
    ],
)
def test_train_refuses_bad_arguments_in_process(tmp_path, capsys, args, named):
    from wmr_gym.agents.train import main

    logs = tmp_path / "logs"
    code, msg, _ = call(main, ["--env", "WMRPointToPose-v2", "--log-folder", logs, *args], capsys)
    assert code == 2 and "error" in msg and all(n in msg for n in named), msg
    assert not logs.exists()


def test_train_log_folder_that_cannot_be_made(tmp_path, capsys):
    from wmr_gym.agents.train import main

    blocker = tmp_path / "a_file"
    blocker.write_text("x")
    code, msg, _ = call(
        main, ["--env", "WMRPointToPose-v2", "--log-folder", blocker / "logs"], capsys
    )
    assert code == 2 and "--log-folder" in msg and str(blocker) in msg, msg


def test_ppo_policy_names_are_sb3s():
    from stable_baselines3 import PPO

    from wmr_gym.agents.train import PPO_POLICIES

    assert set(PPO.policy_aliases) == PPO_POLICIES


@needs_pretrained
def test_train_resume_with_a_model_for_another_env_names_both_spaces(tmp_path, capsys):
    from wmr_gym.agents.train import main

    logs = tmp_path / "logs"
    code, msg, lines = call(
        main, ["--env", "WMRPointToPose-v2", "-i", WF, "--log-folder", logs], capsys
    )
    assert code == 2 and lines == 1, msg
    assert "shape=(11,)" in msg and "shape=(16,)" in msg and "WMRPointToPose-v2" in msg, msg
    assert not logs.exists()


@needs_pretrained
def test_train_resume_without_statistics_names_the_files_looked_for(tmp_path, capsys):
    from wmr_gym.agents.train import main

    model = tmp_path / "m" / "WMRPointToPose-v2.zip"
    model.parent.mkdir()
    shutil.copyfile(P2P, model)
    logs = tmp_path / "logs"
    code, msg, _ = call(
        main, ["--env", "WMRPointToPose-v2", "-i", model, "--log-folder", logs], capsys
    )
    assert code == 2 and "no normalisation statistics" in msg, msg
    assert "WMRPointToPose-v2/vecnormalize.pkl" in msg and not logs.exists()


def test_a_run_that_fails_before_training_leaves_no_folder(tmp_path):
    # a policy_kwargs dict that passes the type check but that SB3 cannot build a network from
    logs = tmp_path / "logs"
    proc = run(
        "agents.train",
        "--env",
        "WMRPointToPose-v2",
        "--log-folder",
        logs,
        "-n",
        "64",
        "--no-progress",
        "-params",
        "policy_kwargs:dict(net_arch=dict(pi=['x']))",
    )
    assert proc.returncode != 0
    assert not logs.exists() or not any(logs.rglob("*")), sorted(logs.rglob("*"))


@pytest.mark.parametrize(
    "args, named",
    [
        (("--seed", "-5"), ["--seed", "-5"]),
        (("--episodes", "0"), ["--episodes", "0"]),
        (("--env", "CartPole-v1"), ["CartPole-v1"]),
        (("--env-kwargs", "load_kg:5"), ["--env-kwargs", "'load_kg'", "load_mass_kg"]),
        (("--env-kwargs", "domain_randomization:maybe"), ["domain_randomization", "maybe"]),
    ],
)
def test_evaluate_refuses_bad_arguments(capsys, args, named):
    from wmr_gym.agents.evaluate import main

    code, msg, _ = call(main, [P2P, "--env", "WMRPointToPose-v2", *args], capsys)
    assert code == 2 and all(n in msg for n in named), msg


@needs_pretrained
def test_unwritable_output_refused_before_a_long_evaluation(tmp_path):
    missing_dir = tmp_path / "no_such_dir" / "out.json"
    # 100,000 episodes would take hours: an answer within the timeout means nothing ran
    proc = run(
        "agents.evaluate",
        P2P,
        "--env",
        "WMRPointToPose-v2",
        "--episodes",
        "100000",
        "--json",
        missing_dir,
        timeout=60,
    )
    assert proc.returncode == 2, proc.stderr[-2000:]
    assert "--json" in last_line(proc) and str(missing_dir) in last_line(proc)


@pytest.mark.parametrize("flag", ["--json", "--gif", "--png"])
def test_every_output_path_is_checked(tmp_path, capsys, flag):
    from wmr_gym.agents.evaluate import main

    argv = [P2P, "--env", "WMRPointToPose-v2", "--episodes", "100000"]
    code, msg, _ = call(main, [*argv, flag, tmp_path / "no_such_dir" / "x"], capsys)
    assert code == 2 and flag in msg and "no_such_dir" in msg, msg
    code, msg, _ = call(main, [*argv, flag, tmp_path], capsys)  # a directory where a file is wanted
    assert code == 2 and flag in msg and "is a directory" in msg, msg
    existing = tmp_path / "kept.txt"
    existing.write_text("keep me")  # checking an existing file leaves it as it was
    from wmr_gym.agents.common import check_output_file

    assert check_output_file(existing, flag) is None and existing.read_text() == "keep me"
    assert check_output_file(tmp_path / "new.txt", flag) is None
    assert not (tmp_path / "new.txt").exists()


@needs_pretrained
def test_evaluate_without_statistics_is_an_error_unless_no_normalize(tmp_path, capsys):
    model = tmp_path / "WMRPointToPose-v2.zip"
    shutil.copyfile(P2P, model)
    proc = run("agents.evaluate", model, "--env", "WMRPointToPose-v2", "--episodes", "1")
    assert proc.returncode == 2, proc.stderr[-2000:]
    msg = last_line(proc)
    assert "no normalisation statistics" in msg and "--no-normalize" in msg
    for looked in ("WMRPointToPose-v2.vecnormalize.npz", "WMRPointToPose-v2/vecnormalize.pkl"):
        assert looked in msg, msg
    from wmr_gym.agents.evaluate import main

    out = tmp_path / "raw.json"
    argv = [model, "--env", "WMRPointToPose-v2", "--episodes", "1", "--json", out]
    code, msg, _ = call(main, [*argv, "--no-normalize"], capsys)
    assert code == 0 and out.is_file(), msg
    import json

    assert json.loads(out.read_text())["summary"]["statistics"] is None


@needs_pretrained
def test_evaluate_with_statistics_of_the_wrong_kind(tmp_path, capsys):
    import pickle

    from wmr_gym.agents.evaluate import main

    model = tmp_path / "WMRPointToPose-v2.zip"
    shutil.copyfile(P2P, model)
    (tmp_path / "WMRPointToPose-v2").mkdir()
    with open(tmp_path / "WMRPointToPose-v2" / "vecnormalize.pkl", "wb") as f:
        pickle.dump({"obs_rms": None}, f)
    code, msg, _ = call(main, [model, "--env", "WMRPointToPose-v2", "--episodes", "1"], capsys)
    assert code == 2 and "vecnormalize.pkl" in msg and "not an SB3 VecNormalize" in msg, msg
    (tmp_path / "WMRPointToPose-v2.vecnormalize.npz").write_text("not an archive")
    code, msg, _ = call(main, [model, "--env", "WMRPointToPose-v2", "--episodes", "1"], capsys)
    assert code == 2 and "WMRPointToPose-v2.vecnormalize.npz" in msg, msg


@needs_pretrained
def test_evaluate_model_for_another_env_names_both_spaces():
    proc = run("agents.evaluate", WF, "--env", "WMRPointToPose-v3", "--episodes", "1")
    assert proc.returncode == 2, proc.stderr[-2000:]
    msg = last_line(proc)
    assert "WMRWallFollow-v2.zip" in msg and "WMRPointToPose-v3" in msg
    assert "shape=(11,)" in msg and "shape=(16,)" in msg, msg
    assert len(proc.stderr.strip().splitlines()) == 1  # one line, no traceback


@pytest.mark.parametrize(
    "args, named",
    [
        (("--controller", "baseline:fastest"), ["baseline:fastest", "baseline:uniform"]),
        (("--controller", "teleport"), ["teleport"]),
        (("--env", "WMRWallFollow-v2", "--controller", "kanayama"), ["kanayama"]),
        (
            ("--env", "WMRWallFollow-v2", "--controller", "baseline:time_optimal"),
            ["baseline:time_optimal", "WMRWallFollow-v2"],
        ),
        (("--seed", "-5"), ["--seed", "-5"]),
        (("--env-kwargs", "load:5"), ["--env-kwargs", "'load'", "load_mass_kg"]),
        (("--env-kwargs", "traction:grip"), ["traction", "'grip'"]),
    ],
)
def test_benchmark_refuses_what_would_be_an_empty_or_wrong_benchmark(tmp_path, capsys, args, named):
    from wmr_gym.benchmarks.compare import main

    out = tmp_path / "out"
    code, msg, _ = call(main, ["--episodes", "1", "--out", out, "--no-progress", *args], capsys)
    assert code == 2 and all(n in msg for n in named), msg
    assert not out.exists()


def test_benchmark_unknown_baseline_variant_from_the_command_line(tmp_path):
    out = tmp_path / "out"
    proc = run("benchmarks.compare", "--episodes", "1", "--out", out, "--controller", "baseline:x")
    assert proc.returncode == 2 and "baseline:x" in last_line(proc), proc.stderr[-2000:]
    assert not out.exists()


def test_benchmark_default_envs_skip_a_point_to_pose_only_controller_with_a_note(tmp_path, capsys):
    from wmr_gym.benchmarks.compare import main

    out = tmp_path / "out"
    rows = main(
        [
            "--episodes",
            "1",
            "--out",
            str(out),
            "--no-progress",
            "--no-plots",
            "--controller",
            "kanayama",
        ]
    )
    assert [(r["env"], r["controller"]) for r in rows] == [("WMRPointToPose-v3", "kanayama")]
    assert "does not apply to WMRWallFollow-v2" in capsys.readouterr().err


@needs_pretrained
def test_benchmark_sb3_model_goes_through_the_checked_loader(tmp_path, capsys):
    from wmr_gym.benchmarks.compare import main

    out = tmp_path / "out"
    base = ["--episodes", "1", "--out", out, "--no-progress"]
    code, msg, lines = call(
        main, [*base, "--env", "WMRPointToPose-v2", "--controller", f"sb3:{WF}"], capsys
    )
    assert code == 2 and lines == 1 and "shape=(11,)" in msg and "shape=(16,)" in msg, msg
    code, msg, _ = call(main, [*base, "--controller", f"sb3:{P2P}"], capsys)  # default: both envs
    assert code == 2 and "WMRWallFollow-v2" in msg and "--env" in msg, msg
    bare = tmp_path / "m" / "WMRPointToPose-v2.zip"
    bare.parent.mkdir()
    shutil.copyfile(P2P, bare)
    code, msg, _ = call(
        main, [*base, "--env", "WMRPointToPose-v2", "--controller", f"sb3:{bare}"], capsys
    )
    assert code == 2 and "no normalisation statistics" in msg, msg
    blocker = tmp_path / "file"
    blocker.write_text("x")
    code, msg, _ = call(main, ["--out", blocker, "--controller", "baseline"], capsys)
    assert code == 2 and "--out" in msg and str(blocker) in msg, msg
    assert not out.exists()


def test_wmr_gym_console_script_exit_codes():
    proc = run("wmr_gym.cli", "nosuch")
    assert proc.returncode == 2 and "nosuch" in proc.stderr
    proc = run("wmr_gym.cli")
    assert proc.returncode == 2 and "no command" in proc.stderr
    proc = run("wmr_gym.cli", "evaluate", P2P, "--env", "WMRPointToPose-v2", "--seed", "-5")
    assert proc.returncode == 2 and "--seed" in last_line(proc)


def test_version_flag_prints_the_package_version():
    import subprocess
    import sys
    from pathlib import Path

    import wmr_gym

    root = Path(__file__).resolve().parent.parent
    proc = subprocess.run(
        [sys.executable, "-m", "wmr_gym.cli", "--version"], cwd=root, capture_output=True, text=True
    )
    assert proc.returncode == 0 and proc.stdout.strip() == f"wmr-gym {wmr_gym.__version__}"


def test_a_missing_extra_is_named_not_a_traceback(monkeypatch, capsys):
    import builtins

    import pytest

    from wmr_gym import cli

    real_import = builtins.__import__

    def no_yaml(name, *args, **kwargs):
        if name == "yaml":
            raise ModuleNotFoundError("No module named 'yaml'", name="yaml")
        return real_import(name, *args, **kwargs)

    import sys

    monkeypatch.setattr(builtins, "__import__", no_yaml)
    for mod in ("wmr_gym.agents.train", "wmr_gym.agents.common"):
        monkeypatch.delitem(sys.modules, mod, raising=False)
    with pytest.raises(SystemExit) as exc:
        cli.main(["train", "--help"])
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert "wmr-gym[train]" in err and "yaml" in err


def test_env_kwargs_take_rl_zoo3_syntax_and_reach_the_env(monkeypatch, tmp_path):
    """``KEY:VALUE`` items as rl-zoo3 writes them (literals; a bare word is a string), given to
    the env that agents.evaluate and the benchmark make."""
    import argparse

    import gymnasium as gym

    from wmr_gym.agents.common import add_env_kwargs_argument, env_kwargs_of

    ap = argparse.ArgumentParser()
    add_env_kwargs_argument(ap)
    args = ap.parse_args(
        ["--env-kwargs", "load_mass_kg:5", "traction:friction_circle", "domain_randomization:True"]
    )
    want = {"load_mass_kg": 5, "traction": "friction_circle", "domain_randomization": True}
    assert env_kwargs_of(args) == want
    made = []
    real_make = gym.make

    def spy(env_id, **kwargs):
        made.append((env_id, kwargs))
        return real_make(env_id, **kwargs)

    monkeypatch.setattr(gym, "make", spy)
    from wmr_gym.benchmarks.compare import main

    main(
        ["--env", "WMRPointToPose-v2", "--controller", "baseline", "--episodes", "1"]
        + ["--no-plots", "--no-progress", "--out", str(tmp_path / "out")]
        + ["--env-kwargs", "load_mass_kg:5", "traction:friction_circle"]
    )
    wanted = {"load_mass_kg": 5, "traction": "friction_circle"}
    assert ("WMRPointToPose-v2", wanted) in made


@needs_pretrained
def test_evaluate_runs_the_episodes_with_the_env_kwargs(tmp_path, capsys):
    import json

    from wmr_gym.agents.evaluate import main

    out = tmp_path / "e.json"
    argv = [P2P, "--env", "WMRPointToPose-v2", "--episodes", "2", "--json", out]
    code, msg, _ = call(main, [*argv, "--env-kwargs", "max_episode_steps:7"], capsys)
    assert code == 0, msg
    d = json.loads(out.read_text())
    assert d["summary"]["env_kwargs"] == {"max_episode_steps": 7}
    assert [e["steps"] for e in d["episodes"]] == [7, 7]  # the pretrained policy needs ~140


@needs_pretrained
def test_train_resumes_a_shipped_policy_whose_bounds_differ(tmp_path):
    """The shipped v0-era policies differ from the v1 ids in observation bounds only: check_spaces
    warns, and the run resumes (SB3's own check would refuse the bounds)."""
    logs = tmp_path / "logs"
    args = ["--env", "WMRPointToPose-v2", "-i", P2P, "--n-envs", "2", "-params", "n_steps:64"]
    args += ["-n", "128", "-f", logs, "--no-progress", "--eval-freq", "100000"]
    proc = run("agents.train", *args)
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert (logs / "ppo" / "WMRPointToPose-v2_1" / "WMRPointToPose-v2.zip").is_file()


def test_a_missing_extra_met_after_the_command_starts_is_named_and_other_errors_are_not(
    monkeypatch, capsys
):
    """A subcommand may import an optional module only when it gets to it (``benchmark``
    imports ``yaml`` in its ``main``); a module outside every extra is a bug: its traceback."""
    import types

    from wmr_gym import cli

    def needs(name):
        def main(argv):
            raise ModuleNotFoundError(f"No module named {name!r}", name=name)

        return main

    fake = types.ModuleType("wmr_gym_fake_command")
    monkeypatch.setitem(sys.modules, fake.__name__, fake)
    monkeypatch.setitem(cli.COMMANDS, "benchmark", fake.__name__)
    for module, extra in (("torch.nn", "train"), ("rl_zoo3", "zoo"), ("matplotlib", "plot")):
        fake.main = needs(module)
        with pytest.raises(SystemExit) as exc:
            cli.main(["benchmark"])
        assert exc.value.code == 2
        assert f"wmr-gym[{extra}]" in capsys.readouterr().err
    fake.main = needs("no_such_module_of_ours")
    with pytest.raises(ModuleNotFoundError, match="no_such_module_of_ours"):
        cli.main(["benchmark"])
    monkeypatch.setitem(cli.COMMANDS, "benchmark", "wmr_gym.no_such_command")
    with pytest.raises(ModuleNotFoundError):
        cli.main(["benchmark"])
