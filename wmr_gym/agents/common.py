"""Shared helpers for the training and evaluation scripts (SB3 is imported here, never in wmr_gym)."""

from __future__ import annotations

import argparse
import ast
import math
import os
import sys
from pathlib import Path
from typing import Any, NoReturn, cast

import yaml

from wmr_gym.pretrained import PRETRAINED_DIR  # noqa: F401  (one source: wmr_gym/pretrained)

HYPERPARAMS_DIR = Path(__file__).parent / "hyperparams"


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


def parse_literal(value: Any, classes: bool = True) -> Any:
    """rl-zoo3 writes dicts as strings ("dict(a=1)" or "{'a': 1}"); turn them into objects.
    A wmr_gym class named in them (:func:`_wmr_gym_class`) is imported, or with
    ``classes=False`` left as its dotted name (for readers without its dependencies)."""
    if not isinstance(value, str):
        return value
    text = value.strip()
    if text.startswith("dict("):
        tree = ast.parse(text, mode="eval")
        call = tree.body
        if not isinstance(call, ast.Call):
            raise ValueError(f"cannot parse {value!r}")
        return {kw.arg: _literal(kw.value, classes) for kw in call.keywords}
    return ast.literal_eval(text)


def _literal(node: ast.AST, classes: bool = True) -> Any:
    if isinstance(node, ast.Call) and getattr(node.func, "id", None) == "dict":
        return {kw.arg: _literal(kw.value, classes) for kw in node.keywords}
    if isinstance(node, ast.Attribute) and isinstance(node.value, ast.Call):
        return _wmr_gym_class(node, classes)
    return ast.literal_eval(node)


def class_text(cls: type) -> str:
    """``cls`` named as the hyperparameter files name a class (read by :func:`_wmr_gym_class`,
    and by rl-zoo3's ``eval``)."""
    return f"__import__({cls.__module__!r}, fromlist=[{cls.__name__!r}]).{cls.__name__}"


def machine() -> str:
    """This machine as the run records name it, e.g. ``x86_64 Linux, 2 cores``."""
    import platform

    return f"{platform.machine()} {platform.system()}, {os.cpu_count()} cores"


def _wmr_gym_class(node: ast.Attribute, resolve: bool = True) -> Any:
    """``__import__('wmr_gym.sb3', fromlist=['X']).X``: a class of wmr_gym's, named the one way
    that rl-zoo3's ``eval`` of the same string also understands (it imports nothing of ours).
    Only wmr_gym modules are imported; nothing is evaluated."""
    call = node.value
    assert isinstance(call, ast.Call)
    module = call.args[0].value if call.args and isinstance(call.args[0], ast.Constant) else None
    if (
        getattr(call.func, "id", None) != "__import__"
        or not isinstance(module, str)
        or not (module == "wmr_gym" or module.startswith("wmr_gym."))
        or not any(
            kw.arg == "fromlist" and node.attr in ast.literal_eval(kw.value) for kw in call.keywords
        )
    ):
        raise ValueError(
            f"only wmr_gym classes may be named, as __import__('wmr_gym.<module>', "
            f"fromlist=['<Name>']).<Name>; got {ast.unparse(node)!r}"
        )
    if not resolve:
        return f"{module}.{node.attr}"
    import importlib

    try:
        return getattr(importlib.import_module(module), node.attr)
    except (ImportError, AttributeError) as e:
        raise ValueError(f"cannot find {module}.{node.attr}: {e}") from None


#: ``--vec-env`` kinds: the native vector env (one process, N robots in one pymunk Space), or
#: SB3's DummyVecEnv / SubprocVecEnv of single envs.
VEC_ENV_KINDS = ("native", "dummy", "subproc")


def make_vec_env(
    env_id: str,
    n_envs: int,
    seed: int,
    env_kwargs: dict,
    kind: str = "native",
    info_keys: tuple[str, ...] = (),
):
    """SB3 vector env of ``n_envs`` robots, seeded ``seed, seed + 1, ...``, with episode
    statistics (Monitor / VecMonitor). ``kind`` is one of :data:`VEC_ENV_KINDS`; ``info_keys``
    are the native vector env's per-step ``info`` entries (:class:`wmr_gym.sb3.SB3VecEnv`)."""
    from stable_baselines3.common.env_util import make_vec_env as sb3_make_vec_env
    from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv, VecMonitor

    import wmr_gym  # noqa: F401  (registers the ids)

    if kind not in VEC_ENV_KINDS:
        raise ValueError(f"vec env kind must be one of {VEC_ENV_KINDS}, got {kind!r}")
    if kind == "native":
        from wmr_gym.sb3 import make_sb3_vec_env

        return VecMonitor(make_sb3_vec_env(env_id, n_envs, seed, env_kwargs, info_keys))
    subproc = kind == "subproc"
    entry = env_id if ":" in env_id or not env_id.startswith("WMR") else f"wmr_gym:{env_id}"
    return sb3_make_vec_env(
        entry,
        n_envs=n_envs,
        seed=seed,
        env_kwargs=env_kwargs,
        vec_env_cls=SubprocVecEnv if subproc else DummyVecEnv,
    )


def fail(message: str, code: int = 2) -> NoReturn:
    """Exit with one line on stderr, ``error: <message>`` (for files, models and envs; flag
    syntax goes through ``argparse``'s ``error``, which also prints the usage)."""
    print(f"error: {' '.join(message.split())}", file=sys.stderr)
    raise SystemExit(code)


def check_wmr_env(env_id: str) -> str | None:
    """``None`` for a registered wmr_gym env id (also as ``wmr_gym:ID``), else the error."""
    import gymnasium as gym

    import wmr_gym

    name = env_id.split(":", 1)[1] if env_id.startswith("wmr_gym:") else env_id
    spec = gym.registry.get(name)
    entry = getattr(spec, "entry_point", None)
    if spec is None or not (isinstance(entry, str) and entry.startswith("wmr_gym.")):
        what = "not registered" if spec is None else f"not a wmr_gym env (entry point {entry!r})"
        return f"env {env_id!r} is {what}; wmr_gym registers {', '.join(wmr_gym.ENV_IDS)}"
    return None


def int_at_least(minimum: int):
    """An argparse ``type``: an integer >= ``minimum`` (argparse names the flag on error)."""

    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"must be an integer, got {text!r}") from None
        if value < minimum:
            raise argparse.ArgumentTypeError(f"must be >= {minimum}, got {value}")
        return value

    parse.__name__ = f"integer >= {minimum}"
    return parse


def finite_at_least(minimum: float, strict: bool = False):
    """An argparse ``type``: a finite float >= ``minimum`` (> with ``strict``)."""
    rel = ">" if strict else ">="

    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"must be a number, got {text!r}") from None
        if not math.isfinite(value) or value < minimum or (strict and value == minimum):
            raise argparse.ArgumentTypeError(f"must be a finite number {rel} {minimum}, got {text}")
        return value

    parse.__name__ = f"number {rel} {minimum}"
    return parse


def write_whole(path: Path, data: str | bytes) -> None:
    """Write a file whole: a temporary file of this process beside it, then renamed over
    ``path``, so a kill mid-write (or another process writing the same file) never leaves a
    half-written file under the final name."""
    tmp = path.with_name(f"{path.name}.{os.getpid()}.tmp")
    if isinstance(data, bytes):
        tmp.write_bytes(data)
    else:
        tmp.write_text(data)
    tmp.replace(path)


def check_output_file(path: str | os.PathLike, flag: str) -> str | None:
    """``None`` if ``path`` can be written now (tried, and left as it was), else the error."""
    p = Path(path)
    if p.is_dir():
        return f"{flag} {p}: is a directory, not a file"
    if not p.parent.is_dir():
        return f"{flag} {p}: directory {p.parent} does not exist"
    existed = p.exists()
    try:
        with open(p, "ab"):
            pass
    except OSError as e:
        return f"{flag} {p}: cannot be written ({e.strerror or e})"
    if not existed:
        p.unlink()
    return None


def check_output_dir(path: str | os.PathLike, flag: str) -> str | None:
    """``None`` if ``path`` is, or can be made, a writable directory (nothing is created)."""
    p = Path(path)
    if p.exists() and not p.is_dir():
        return f"{flag} {p}: exists and is not a directory"
    probe = p
    while not probe.exists():  # the nearest existing ancestor must take the new folders
        probe = probe.parent
    if not probe.is_dir():
        return f"{flag} {p}: {probe} is not a directory"
    if not os.access(probe, os.W_OK | os.X_OK):
        return f"{flag} {p}: {probe} is not writable"
    try:  # os.access can say yes where a write fails (read-only mounts, some ACLs)
        import tempfile

        with tempfile.TemporaryFile(dir=probe):
            pass
    except OSError as e:
        return f"{flag} {p}: {probe} cannot be written ({e.strerror or e})"
    return None


#: gym.make's own keywords that may come with the env options (rl-zoo3 passes them alike)
MAKE_KWARGS = frozenset({"max_episode_steps"})


def env_option_names(env_id: str) -> frozenset[str]:
    """Every option ``gym.make(env_id, ...)`` takes: the options of every wmr_gym env
    (:data:`wmr_gym.envs.core.COMMON_OPTIONS`: load, noise, randomisation, traction, ...),
    every task's (:data:`wmr_gym.envs.base.TASK_OPTIONS`: ``reward_weights``), the task's own
    (its constructor's keywords) and :data:`MAKE_KWARGS`."""
    import inspect

    import gymnasium as gym

    from wmr_gym.envs.base import TASK_OPTIONS, WMREnv
    from wmr_gym.envs.core import COMMON_OPTIONS

    name = env_id.split(":", 1)[1] if env_id.startswith("wmr_gym:") else env_id
    env = gym.make(name)
    try:
        task_cls = type(cast(WMREnv, env.unwrapped).task)
    finally:
        env.close()
    own: set[str] = set()
    for cls in task_cls.__mro__:
        init = cls.__dict__.get("__init__")
        if init is None:
            continue
        for p in list(inspect.signature(init).parameters.values())[2:]:  # (self, n, ...)
            if p.kind in (p.POSITIONAL_OR_KEYWORD, p.KEYWORD_ONLY):
                own.add(p.name)
    return frozenset(COMMON_OPTIONS | TASK_OPTIONS | own | MAKE_KWARGS)


def env_kwarg(text: str) -> tuple[str, Any]:
    """An argparse ``type`` for one ``--env-kwargs`` item, rl-zoo3's ``KEY:VALUE``: the value
    is a Python literal (``0.5``, ``True``, ``"{'mass_kg': 2.0}"``, ``dict(a=1)``), or the
    text itself where it is none (``traction:friction_circle``). rl-zoo3 ``eval``s the value;
    here nothing is run."""
    key, sep, value = text.partition(":")
    if not sep or not key.isidentifier():
        raise argparse.ArgumentTypeError(
            f"takes KEY:VALUE items (rl-zoo3's syntax, e.g. sensor_noise:0.5), got {text!r}"
        )
    try:
        return key, parse_literal(value)
    except (ValueError, SyntaxError, TypeError):
        return key, value


env_kwarg.__name__ = "KEY:VALUE"


def add_env_kwargs_argument(ap: argparse.ArgumentParser) -> None:
    """``--env-kwargs KEY:VALUE ...`` (rl-zoo3's flag) on ``ap``; read it with
    :func:`env_kwargs_of` and check it with :func:`check_env_kwargs`."""
    ap.add_argument(
        "--env-kwargs",
        nargs="+",
        type=env_kwarg,
        default=None,
        metavar="KEY:VALUE",
        help="env options, rl-zoo3's syntax (e.g. load_mass_kg:5 sensor_noise:0.5 "
        "domain_randomization:True traction:friction_circle); a bad key or value is an error",
    )


def env_kwargs_of(args: argparse.Namespace) -> dict[str, Any]:
    """``--env-kwargs`` as a dict (the last of a repeated key wins, as in rl-zoo3)."""
    return dict(args.env_kwargs or [])


def check_env_kwargs(env_id: str, env_kwargs: dict[str, Any], flag: str) -> str | None:
    """``None`` if ``gym.make(env_id, **env_kwargs)`` works, else the error naming the bad key
    (with the env's options) or the env's own error naming the bad value."""
    import gymnasium as gym

    known = env_option_names(env_id)
    unknown = sorted(set(env_kwargs) - known)
    if unknown:
        return (
            f"{flag}: {env_id} has no option {unknown[0]!r}; its options are "
            f"{', '.join(sorted(known))}"
        )
    name = env_id.split(":", 1)[1] if env_id.startswith("wmr_gym:") else env_id
    try:
        gym.make(name, **env_kwargs).close()
    except (TypeError, ValueError) as e:
        return f"{flag} {env_kwargs!r} for {env_id}: {e}"
    return None
