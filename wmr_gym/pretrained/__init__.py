"""The pretrained PPO policies shipped with the package (this folder: ``<env>.zip``, its
VecNormalize statistics ``<env>.vecnormalize.npz`` and its record ``<env>.json``; README.md
says how each was trained and how well it does).

Finding the files needs nothing beyond the package; loading a policy needs the ``[train]``
extra (stable-baselines3, torch)::

    from wmr_gym.pretrained import load_pretrained, pretrained_path

    pretrained_path("WMRWallFollow-v2")        # .../wmr_gym/pretrained/WMRWallFollow-v2.zip
    policy = load_pretrained("WMRWallFollow-v2")  # wmr_gym.agents.policy.SB3Policy
    action, _ = policy.predict(obs, deterministic=True)
"""

from __future__ import annotations

import importlib.util
from pathlib import Path
from typing import Any

#: the folder of the shipped files (package data of wmr_gym)
PRETRAINED_DIR = Path(__file__).resolve().parent

#: what loading a policy imports, each a module of the ``[train]`` extra
TRAIN_MODULES = ("stable_baselines3", "torch", "yaml")


def available() -> list[str]:
    """The env ids with a shipped policy (a ``<env>.zip`` in :data:`PRETRAINED_DIR`)."""
    return sorted(p.stem for p in PRETRAINED_DIR.glob("*.zip"))


def pretrained_path(env_id: str) -> Path:
    """The shipped model file of ``env_id``; a ValueError naming the ids that have one."""
    path = PRETRAINED_DIR / f"{env_id}.zip"
    if not path.is_file():
        raise ValueError(
            f"env_id={env_id!r}: no pretrained policy is shipped for it; "
            f"choose from {', '.join(available())}"
        )
    return path


def load_pretrained(env_id: str, device: str = "cpu", **kwargs: Any) -> Any:
    """The shipped policy of ``env_id`` with its statistics, checked against the env
    (:func:`wmr_gym.agents.policy.load_policy` with ``env=env_id``; ``kwargs`` go there).

    Raises ImportError naming the ``[train]`` extra when stable-baselines3, torch or PyYAML is
    missing, and ValueError for an id without a shipped policy."""
    path = pretrained_path(env_id)
    missing = [m for m in TRAIN_MODULES if importlib.util.find_spec(m) is None]
    if missing:
        raise ImportError(
            f"loading the pretrained policy {path.name} needs {', '.join(missing)}, which "
            f"{'is' if len(missing) == 1 else 'are'} not installed: "
            'pip install "wmr-gym[train]"'
        )
    from wmr_gym.agents.policy import load_policy

    kwargs.setdefault("env", env_id)
    return load_policy(path, device=device, **kwargs)
