"""Shared helpers for the training and evaluation scripts (SB3 is imported here, never in wmr_gym)."""

from __future__ import annotations

import ast
import os
from pathlib import Path
from typing import Any

import yaml

HYPERPARAMS_DIR = Path(__file__).parent / "hyperparams"
PRETRAINED_DIR = Path(__file__).parent / "pretrained"


class _Loader(yaml.SafeLoader):
    pass


def load_hyperparams(
    algo: str, env_id: str, path: str | os.PathLike | None = None
) -> dict[str, Any]:
    """The rl-zoo3-style entry for ``env_id`` in ``hyperparams/<algo>.yml`` (or ``path``)."""
    file = Path(path) if path else HYPERPARAMS_DIR / f"{algo}.yml"
    if not file.is_file():
        raise FileNotFoundError(f"no hyperparameter file {file}")
    with open(file) as f:
        table = yaml.load(f, Loader=_Loader)
    if env_id not in table:
        raise KeyError(f"{file} has no entry for env {env_id!r}; it has {sorted(table)}")
    return dict(table[env_id])


def parse_literal(value: Any) -> Any:
    """rl-zoo3 writes dicts as strings ("dict(a=1)" or "{'a': 1}"); turn them into objects."""
    if not isinstance(value, str):
        return value
    text = value.strip()
    if text.startswith("dict("):
        tree = ast.parse(text, mode="eval")
        call = tree.body
        if not isinstance(call, ast.Call):
            raise ValueError(f"cannot parse {value!r}")
        return {kw.arg: _literal(kw.value) for kw in call.keywords}
    return ast.literal_eval(text)


def _literal(node: ast.AST) -> Any:
    if isinstance(node, ast.Call) and getattr(node.func, "id", None) == "dict":
        return {kw.arg: _literal(kw.value) for kw in node.keywords}
    return ast.literal_eval(node)


#: ``--vec-env`` kinds: the native vector env (one process, N robots in one pymunk Space), or
#: SB3's DummyVecEnv / SubprocVecEnv of single envs.
VEC_ENV_KINDS = ("native", "dummy", "subproc")


def make_vec_env(env_id: str, n_envs: int, seed: int, env_kwargs: dict, kind: str = "native"):
    """SB3 vector env of ``n_envs`` robots, seeded ``seed, seed + 1, ...``, with episode
    statistics (Monitor / VecMonitor). ``kind`` is one of :data:`VEC_ENV_KINDS`."""
    from stable_baselines3.common.env_util import make_vec_env as sb3_make_vec_env
    from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv, VecMonitor

    import wmr_gym  # noqa: F401  (registers the ids)

    if kind not in VEC_ENV_KINDS:
        raise ValueError(f"vec env kind must be one of {VEC_ENV_KINDS}, got {kind!r}")
    if kind == "native":
        from wmr_gym.sb3 import make_sb3_vec_env

        return VecMonitor(make_sb3_vec_env(env_id, n_envs, seed, env_kwargs))
    subproc = kind == "subproc"
    entry = env_id if ":" in env_id or not env_id.startswith("WMR") else f"wmr_gym:{env_id}"
    return sb3_make_vec_env(
        entry,
        n_envs=n_envs,
        seed=seed,
        env_kwargs=env_kwargs,
        vec_env_cls=SubprocVecEnv if subproc else DummyVecEnv,
    )


def find_vecnormalize(model_path: Path) -> Path | None:
    """rl-zoo3 keeps ``<run>/<env_id>/vecnormalize.pkl``; we also accept one beside the model."""
    stem = model_path.stem
    cands = [
        model_path.with_name("vecnormalize.pkl"),
        # CheckpointCallback: model_<n>_steps.zip beside model_vecnormalize_<n>_steps.pkl
        model_path.with_name(stem.replace("model_", "model_vecnormalize_", 1) + ".pkl"),
        model_path.parent / model_path.stem / "vecnormalize.pkl",
        model_path.with_suffix(".vecnormalize.pkl"),
    ]
    for c in cands:
        if c.is_file():
            return c
    return None
