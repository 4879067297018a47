"""VecNormalize statistics in a file that cannot run code, and where to find them beside a model.

SB3's ``VecNormalize.save`` writes a pickle, and loading a pickle runs whatever code the file
names. Our runs and the shipped policies therefore keep the statistics in an ``.npz`` archive of
plain arrays (read with ``allow_pickle=False``): :func:`save_npz` / :func:`load_npz`. A ``Box``
observation's statistics are one mean and variance vector (format ``wmr_gym.vecnormalize.v1``);
a ``Dict`` observation's (the goal-conditioned ids: VecNormalize keeps a running mean per key,
``norm_obs_keys``) are one per normalised key, ``obs_mean/<key>``, ``obs_var/<key>``,
``obs_count/<key>`` with the keys in ``obs_keys`` (format ``wmr_gym.vecnormalize.dict.v1``).
Pickles
(``vecnormalize.pkl`` from rl-zoo3 or SB3's ``CheckpointCallback``) are read only when no such
archive is found for the model, and only from a trusted source (:func:`load_pickle`).

Lookup (:func:`candidates`), for a model ``DIR/NAME.zip`` and env id ``ENV``:

======================================================  =========================================
``DIR/NAME.vecnormalize.npz``                           ``wmr_gym/pretrained``, our ``best_model``
``DIR/NAME/vecnormalize.npz``                           our final model ``<run>/<env>.zip``
``DIR/PREFIX_vecnormalize_N_steps.npz``                 our checkpoints ``PREFIX_N_steps.zip``
``DIR/ENV/vecnormalize.npz``                            (ours, any model of a run)
``DIR/PREFIX_vecnormalize_N_steps.pkl``                 SB3 ``CheckpointCallback(save_vecnormalize)``
``DIR/NAME/vecnormalize.pkl``                           rl-zoo3 final model ``<run>/<env>.zip``
``DIR/ENV/vecnormalize.pkl``                            rl-zoo3 ``best_model.zip``, ``rl_model_N_steps.zip``
``DIR/*/vecnormalize.pkl`` (exactly one such folder)    the same when ``ENV`` is not given
``DIR/NAME.vecnormalize.pkl``                           our layout before the npz files
``DIR/vecnormalize.pkl``, ``DIR/vec_normalize.pkl``     plain ``VecNormalize.save`` beside a model
======================================================  =========================================
"""

from __future__ import annotations

import math
import pickle
import re
import zipfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

FORMAT = "wmr_gym.vecnormalize.v1"
#: the format of a Dict observation's statistics (one mean and variance per normalised key)
FORMAT_DICT = "wmr_gym.vecnormalize.dict.v1"
_CHECKPOINT = re.compile(r"^(?P<prefix>.+)_(?P<steps>\d+)_steps$")


class StatisticsError(RuntimeError):
    """Normalisation statistics that are missing, unreadable or of the wrong kind."""


def _shape(space: Any) -> tuple[int, ...]:
    return tuple(getattr(space, "shape", None) or ())


@dataclass
class NormStats:
    """What an SB3 ``VecNormalize`` needs to normalise as it did in training (and to resume).

    For a ``Dict`` observation ``obs_mean``, ``obs_var`` and ``obs_count`` are dicts keyed by the
    normalised keys (VecNormalize's ``norm_obs_keys``); the other keys pass through unchanged.
    """

    obs_mean: np.ndarray | dict[str, np.ndarray]
    obs_var: np.ndarray | dict[str, np.ndarray]
    obs_count: float | dict[str, float]
    ret_mean: float = 0.0
    ret_var: float = 1.0
    ret_count: float = 1e-4
    norm_obs: bool = True
    norm_reward: bool = True
    clip_obs: float = 10.0
    clip_reward: float = 10.0
    gamma: float = 0.99
    epsilon: float = 1e-8
    training: bool = True
    source: str = ""

    @property
    def keys(self) -> list[str] | None:
        """The normalised keys of a ``Dict`` observation, ``None`` for a ``Box`` one."""
        return list(self.obs_mean) if isinstance(self.obs_mean, dict) else None

    def _one(self, x: np.ndarray, mean: np.ndarray, var: np.ndarray) -> np.ndarray:
        return np.clip(
            (x - mean) / np.sqrt(var + self.epsilon), -self.clip_obs, self.clip_obs
        ).astype(np.float32)

    def normalize(self, obs: Any) -> Any:
        """``VecNormalize.normalize_obs`` (as float32): clip((obs - mean) / sqrt(var + eps)),
        per normalised key for a dict observation (a new dict; the other keys as given)."""
        if not self.norm_obs:
            return obs
        if isinstance(self.obs_mean, dict):
            assert isinstance(self.obs_var, dict)
            out = dict(obs)
            for k, mean in self.obs_mean.items():
                out[k] = self._one(obs[k], mean, self.obs_var[k])
            return out
        assert isinstance(self.obs_var, np.ndarray)
        return self._one(obs, self.obs_mean, self.obs_var)

    def mismatch(self, space: Any) -> str | None:
        """``None`` if these statistics normalise observations of ``space``, else what differs."""
        if not self.norm_obs:
            return None
        subspaces = getattr(space, "spaces", None)
        if not isinstance(self.obs_mean, dict):
            if isinstance(subspaces, dict):
                return (
                    f"are for one observation vector of shape {self.obs_mean.shape}, "
                    f"the observations are a dict of {sorted(subspaces)}"
                )
            if self.obs_mean.shape != _shape(space):
                return (
                    f"are for observations of shape {self.obs_mean.shape}, "
                    f"the observations' are {_shape(space)}"
                )
            return None
        if not isinstance(subspaces, dict):
            return (
                f"are per key of a dict observation ({', '.join(self.obs_mean)}), "
                f"the observations are one vector of shape {_shape(space)}"
            )
        for k, mean in self.obs_mean.items():
            if k not in subspaces:
                return f"normalise key {k!r}, which the observations lack ({sorted(subspaces)})"
            if mean.shape != _shape(subspaces[k]):
                return (
                    f"are for {k!r} of shape {mean.shape}, the observations' {k!r} is "
                    f"{_shape(subspaces[k])}"
                )
        return None

    @classmethod
    def from_vecnormalize(cls, vn: Any, source: str = "") -> NormStats:
        rms = getattr(vn, "obs_rms", None)  # (none when norm_obs is False)
        mean: Any
        var: Any
        count: Any
        if rms is None:
            mean, var, count = np.zeros(0), np.zeros(0), 0.0
        elif isinstance(rms, dict):
            mean = {k: np.asarray(r.mean, dtype=np.float64) for k, r in rms.items()}
            var = {k: np.asarray(r.var, dtype=np.float64) for k, r in rms.items()}
            count = {k: float(r.count) for k, r in rms.items()}
        else:
            mean = np.asarray(rms.mean, dtype=np.float64)
            var = np.asarray(rms.var, dtype=np.float64)
            count = float(rms.count)
        return cls(
            obs_mean=mean,
            obs_var=var,
            obs_count=count,
            ret_mean=float(np.asarray(vn.ret_rms.mean)),
            ret_var=float(np.asarray(vn.ret_rms.var)),
            ret_count=float(vn.ret_rms.count),
            norm_obs=bool(vn.norm_obs),
            norm_reward=bool(vn.norm_reward),
            clip_obs=float(vn.clip_obs),
            clip_reward=float(vn.clip_reward),
            gamma=float(vn.gamma),
            epsilon=float(vn.epsilon),
            training=bool(vn.training),
            source=source,
        )

    def to_vecnormalize(self, venv: Any, training: bool | None = None) -> Any:
        """A ``VecNormalize`` around ``venv`` holding these statistics (to resume training)."""
        from stable_baselines3.common.vec_env import VecNormalize

        problem = self.mismatch(venv.observation_space)
        if problem:
            raise StatisticsError(f"normalisation statistics {self.source} {problem}")
        vn = VecNormalize(
            venv,
            training=self.training if training is None else training,
            norm_obs=self.norm_obs,
            norm_reward=self.norm_reward,
            clip_obs=self.clip_obs,
            clip_reward=self.clip_reward,
            gamma=self.gamma,
            epsilon=self.epsilon,
            norm_obs_keys=self.keys if self.norm_obs else None,
        )
        if isinstance(self.obs_mean, dict):
            assert isinstance(self.obs_var, dict) and isinstance(self.obs_count, dict)
            for k in self.obs_mean:
                r: Any = vn.obs_rms[k]
                r.mean, r.var = self.obs_mean[k].copy(), self.obs_var[k].copy()
                r.count = self.obs_count[k]
        elif self.norm_obs:
            obs_rms: Any = vn.obs_rms  # a RunningMeanStd for a Box observation space
            obs_rms.mean = np.asarray(self.obs_mean).copy()
            obs_rms.var = np.asarray(self.obs_var).copy()
            obs_rms.count = self.obs_count
        vn.ret_rms.mean = np.float64(self.ret_mean)
        vn.ret_rms.var = np.float64(self.ret_var)
        vn.ret_rms.count = self.ret_count
        return vn


_SCALARS = {
    "ret_mean": float,
    "ret_var": float,
    "ret_count": float,
    "norm_obs": bool,
    "norm_reward": bool,
    "clip_obs": float,
    "clip_reward": float,
    "gamma": float,
    "epsilon": float,
    "training": bool,
}


def save_npz(stats: NormStats, path: str | Path) -> Path:
    """Write ``stats`` as plain arrays (no pickled objects); returns the path written."""
    path = Path(path)
    arrays: dict[str, Any]
    if isinstance(stats.obs_mean, dict):
        assert isinstance(stats.obs_var, dict) and isinstance(stats.obs_count, dict)
        keys = list(stats.obs_mean)
        arrays = {"format": np.array(FORMAT_DICT), "obs_keys": np.array(keys, dtype=np.str_)}
        for k in keys:
            arrays[f"obs_mean/{k}"] = np.asarray(stats.obs_mean[k], dtype=np.float64)
            arrays[f"obs_var/{k}"] = np.asarray(stats.obs_var[k], dtype=np.float64)
            arrays[f"obs_count/{k}"] = np.array(stats.obs_count[k], dtype=np.float64)
    else:
        arrays = {
            "format": np.array(FORMAT),
            "obs_mean": np.asarray(stats.obs_mean, dtype=np.float64),
            "obs_var": np.asarray(stats.obs_var, dtype=np.float64),
            "obs_count": np.array(stats.obs_count, dtype=np.float64),
        }
    for key, kind in _SCALARS.items():
        arrays[key] = np.array(getattr(stats, key), dtype=np.bool_ if kind is bool else np.float64)
    tmp = path.with_name(path.name + ".tmp")
    with open(tmp, "wb") as f:  # np.savez would append .npz to a name without it
        np.savez(f, **arrays)
    tmp.replace(path)  # never a half-written file under the final name
    return path


def _vectors(path: Path, data: dict[str, np.ndarray], suffix: str = "") -> tuple[Any, Any, float]:
    """(mean, var, count) of ``obs_mean<suffix>`` etc., checked."""
    names = [f"obs_mean{suffix}", f"obs_var{suffix}", f"obs_count{suffix}"]
    missing = [n for n in names if n not in data]
    if missing:
        raise StatisticsError(f"normalisation statistics {path} lack {missing}")
    mean, var, count = (data[n] for n in names)
    if mean.dtype.kind != "f" or var.dtype.kind != "f" or mean.ndim != 1 or mean.shape != var.shape:
        raise StatisticsError(
            f"normalisation statistics {path}: {names[0]} {mean.dtype}{mean.shape} and "
            f"{names[1]} {var.dtype}{var.shape} must be float vectors of one shape"
        )
    if not (np.all(np.isfinite(mean)) and np.all(np.isfinite(var)) and np.all(var >= 0)):
        raise StatisticsError(
            f"normalisation statistics {path}: non-finite {names[0]} or negative {names[1]}"
        )
    if count.shape != () or not math.isfinite(float(count)):
        raise StatisticsError(f"normalisation statistics {path}: {names[2]} is not a finite scalar")
    return mean.astype(np.float64), var.astype(np.float64), float(count)


def load_npz(path: str | Path) -> NormStats:
    """Read a file written by :func:`save_npz`; any other content is a :class:`StatisticsError`."""
    path = Path(path)
    if not zipfile.is_zipfile(path):
        raise StatisticsError(f"normalisation statistics {path} are not an npz archive")
    try:
        with np.load(path, allow_pickle=False) as d:
            data = {k: d[k] for k in d.files}
    except (OSError, ValueError, zipfile.BadZipFile, EOFError) as e:
        raise StatisticsError(
            f"normalisation statistics {path} could not be read as npz: {e}"
        ) from None
    fmt = str(data["format"]) if "format" in data else None
    if fmt not in (FORMAT, FORMAT_DICT):
        raise StatisticsError(
            f"normalisation statistics {path} are not a {FORMAT} or {FORMAT_DICT} file "
            f"(format {fmt!s}, keys {sorted(data)})"
        )
    missing = set(_SCALARS) - set(data)
    if missing:
        raise StatisticsError(f"normalisation statistics {path} lack {sorted(missing)}")
    scalars: dict[str, Any] = {}
    for key, kind in _SCALARS.items():
        v = data[key]
        if v.shape != ():
            raise StatisticsError(f"normalisation statistics {path}: {key} is not a scalar")
        scalars[key] = bool(v) if kind is bool else float(v)
        if kind is float and not math.isfinite(scalars[key]):
            raise StatisticsError(f"normalisation statistics {path}: {key} = {scalars[key]}")
    if fmt == FORMAT:
        mean, var, count = _vectors(path, data)
        return NormStats(mean, var, count, source=str(path), **scalars)
    keys = data.get("obs_keys")
    if keys is None or keys.dtype.kind != "U" or keys.ndim != 1:
        raise StatisticsError(f"normalisation statistics {path}: obs_keys must be a list of keys")
    means, variances, counts = {}, {}, {}
    for k in (str(k) for k in keys):
        means[k], variances[k], counts[k] = _vectors(path, data, f"/{k}")
    return NormStats(means, variances, counts, source=str(path), **scalars)


def load_pickle(path: str | Path) -> NormStats:
    """Read an SB3 ``VecNormalize`` pickle (rl-zoo3's ``vecnormalize.pkl``).

    Unpickling runs code named in the file: only for files from a trusted source.
    """
    from stable_baselines3.common.vec_env import VecNormalize

    path = Path(path)
    try:
        with open(path, "rb") as f:
            vn = pickle.load(f)
    except Exception as e:  # a damaged pickle can raise nearly anything
        raise StatisticsError(
            f"normalisation statistics {path} could not be unpickled: {e}"
        ) from None
    if not isinstance(vn, VecNormalize):
        raise StatisticsError(
            f"normalisation statistics {path} hold a {type(vn).__module__}.{type(vn).__qualname__}, "
            "not an SB3 VecNormalize"
        )
    return NormStats.from_vecnormalize(vn, source=str(path))


def load_stats(path: str | Path) -> NormStats:
    """:func:`load_npz` for ``.npz`` files, :func:`load_pickle` for anything else."""
    path = Path(path)
    return load_npz(path) if path.suffix == ".npz" else load_pickle(path)


def candidates(model_path: str | Path, env_id: str | None = None) -> list[Path]:
    """Every place, in order, where a model's statistics may be (see the module's table)."""
    model_path = Path(model_path)
    d, name = model_path.parent, model_path.stem
    ckpt = _CHECKPOINT.match(name)
    env_dirs = [env_id, env_id.split(":")[-1]] if env_id else []
    env_dirs = [e for i, e in enumerate(env_dirs) if e and e != name and e not in env_dirs[:i]]
    out = [d / f"{name}.vecnormalize.npz", d / name / "vecnormalize.npz"]
    if ckpt:
        out.append(d / f"{ckpt['prefix']}_vecnormalize_{ckpt['steps']}_steps.npz")
    out += [d / e / "vecnormalize.npz" for e in env_dirs]
    if ckpt:
        out.append(d / f"{ckpt['prefix']}_vecnormalize_{ckpt['steps']}_steps.pkl")
    out.append(d / name / "vecnormalize.pkl")
    out += [d / e / "vecnormalize.pkl" for e in env_dirs]
    if not env_dirs and d.is_dir():  # rl-zoo3's <run>/<env>/ when the env id is not given
        found = sorted(p for p in d.glob("*/vecnormalize.pkl") if p.parent.name != name)
        if len(found) == 1:
            out.append(found[0])
    out += [d / f"{name}.vecnormalize.pkl", d / "vecnormalize.pkl", d / "vec_normalize.pkl"]
    return out


def find_stats(model_path: str | Path, env_id: str | None = None) -> Path | None:
    """The first existing file of :func:`candidates`, or ``None``."""
    for c in candidates(model_path, env_id):
        if c.is_file():
            return c
    return None


def describe_candidates(model_path: str | Path, env_id: str | None = None) -> str:
    """The looked-up names, for an error message (relative to the model's folder)."""
    d = Path(model_path).parent
    names = []
    for c in candidates(model_path, env_id):
        try:
            names.append(str(c.relative_to(d)))
        except ValueError:  # pragma: no cover - every candidate is under d
            names.append(str(c))
    return f"{d}/{{{', '.join(names)}}}"
