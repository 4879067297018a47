"""The wheel: only the ``wmr_gym`` package (no top-level ``agents`` or ``benchmarks`` to clash
with another project's), with every file of it, the pretrained policies and the hyperparameters
as package data, the license and the ``wmr-gym`` script (issue 14, item 1).

The wheel is built from a copy of the repo's tracked files (no stale ``build/`` can leak in)
with this interpreter's setuptools, offline. The install of that wheel into a fresh virtual
environment without extras is ``.ci/check-wheel`` (it needs the package index).
"""

import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

import wmr_gym

ROOT = Path(__file__).resolve().parent.parent


def tracked_files():
    if shutil.which("git") is None or not (ROOT / ".git").exists():
        pytest.skip("needs a git checkout (the wheel is built from its tracked files)")
    out = subprocess.run(
        ["git", "ls-files", "-z"], cwd=ROOT, capture_output=True, text=True, check=True
    ).stdout
    return [f for f in out.split("\0") if f and (ROOT / f).is_file()]


@pytest.fixture(scope="module")
def wheel(tmp_path_factory):
    pytest.importorskip("setuptools", reason="building the wheel offline needs setuptools")
    src = tmp_path_factory.mktemp("src")
    for f in tracked_files():
        (src / f).parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(ROOT / f, src / f)
    dist = tmp_path_factory.mktemp("dist")
    cmd = [sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation", "-q"]
    proc = subprocess.run(
        [*cmd, "-w", str(dist), str(src)], capture_output=True, text=True, timeout=300
    )
    assert proc.returncode == 0, proc.stderr
    (path,) = dist.glob("wmr_gym-*.whl")
    with zipfile.ZipFile(path) as z:
        names = z.namelist()
        meta = {n.rsplit("/", 1)[-1]: z.read(n).decode() for n in names if ".dist-info/" in n}
    return path, names, meta


def test_the_wheel_installs_wmr_gym_alone(wheel):
    path, names, meta = wheel
    dist_info = f"wmr_gym-{wmr_gym.__version__}.dist-info"
    assert path.name.startswith(f"wmr_gym-{wmr_gym.__version__}-")
    assert {n.split("/")[0] for n in names} == {"wmr_gym", dist_info}
    assert meta["top_level.txt"].split() == ["wmr_gym"]
    assert not [n for n in names if n.startswith(("agents/", "benchmarks/"))]
    assert "wmr-gym = wmr_gym.cli:main" in meta["entry_points.txt"]
    assert "License-Expression: MIT" in meta["METADATA"]
    assert meta["LICENSE"] == (ROOT / "LICENSE").read_text()


def test_the_wheel_has_every_file_of_the_package_and_its_data(wheel):
    _, names, _ = wheel
    package = {f for f in tracked_files() if f.startswith("wmr_gym/")}
    assert package - set(names) == set()  # every tracked file of wmr_gym, data included
    for env_id in (
        "WMRWallFollow-v1",
        "WMRWallFollow-v2",
        "WMRPointToPose-v1",
        "WMRPointToPose-v2",
    ):
        for suffix in (".zip", ".vecnormalize.npz", ".json"):
            assert f"wmr_gym/pretrained/{env_id}{suffix}" in names
    for algo in ("ppo", "sac"):
        assert f"wmr_gym/agents/hyperparams/{algo}.yml" in names
    for module in ("cli", "agents/train", "agents/evaluate", "benchmarks/compare", "_raster"):
        assert f"wmr_gym/{module}.py" in names


def test_the_cli_modules_are_the_packaged_ones():
    """Every subcommand runs a module inside wmr_gym, and the repo's thin scripts run the same
    ``main`` (one copy of the code)."""
    import importlib

    from wmr_gym import cli

    for name, module in cli.COMMANDS.items():
        assert module.startswith("wmr_gym."), name
        assert callable(importlib.import_module(module).main)
    for script, module in (
        ("agents/train/__main__.py", "wmr_gym.agents.train"),
        ("agents/evaluate/__main__.py", "wmr_gym.agents.evaluate"),
        ("benchmarks/compare/__main__.py", "wmr_gym.benchmarks.compare"),
        ("benchmarks/thesis/__main__.py", "wmr_gym.benchmarks.thesis"),
    ):
        assert f"from {module} import main" in (ROOT / script).read_text()


def test_pretrained_files_are_found_and_an_unknown_id_is_named():
    from wmr_gym import pretrained

    assert pretrained.available() == [
        "WMRPointToPose-v1",
        "WMRPointToPose-v2",
        "WMRPointToPose-v3",
        "WMRWallFollow-v1",
        "WMRWallFollow-v2",
    ]
    path = pretrained.pretrained_path("WMRWallFollow-v2")
    assert path.is_file() and path.parent == Path(wmr_gym.__file__).resolve().parent / "pretrained"
    with pytest.raises(ValueError, match="env_id='CartPole-v1'.*WMRPointToPose-v1"):
        pretrained.pretrained_path("CartPole-v1")


def test_loading_a_pretrained_policy_without_sb3_names_the_train_extra(monkeypatch):
    import importlib.util

    from wmr_gym import pretrained

    real = importlib.util.find_spec
    monkeypatch.setattr(
        importlib.util,
        "find_spec",
        lambda name, *a: None if name == "stable_baselines3" else real(name, *a),
    )
    with pytest.raises(ImportError, match=r"stable_baselines3.*wmr-gym\[train\]"):
        pretrained.load_pretrained("WMRPointToPose-v1")


def test_a_pretrained_policy_loads_by_its_id_and_acts():
    pytest.importorskip("stable_baselines3")
    import gymnasium as gym

    from wmr_gym.pretrained import load_pretrained

    policy = load_pretrained("WMRPointToPose-v2")
    env = gym.make("WMRPointToPose-v2")
    obs, _ = env.reset(seed=0)
    action, _ = policy.predict(obs, deterministic=True)
    assert env.action_space.contains(action)
    env.close()
