"""Compare controllers with the thesis's baseline on the same seeded episodes.

    python -m benchmarks.compare [--episodes 20] [--out results/compare] [--seed 0]
        [--env WMRWallFollow-v0 --env WMRPointToPose-v0] [--controller SPEC ...]

(also ``wmr-gym benchmark ...``). Every controller runs on every env over the same suite of
seeds ``seed, seed + 1, ...``. A controller SPEC is one of:

* ``baseline`` - the thesis's baseline (point to pose: thesis scaling rule; wall following: the
  sonar law); ``baseline:uniform`` and ``baseline:time_optimal`` - the other scalings;
  ``kanayama`` - the second classical tracker (point to pose only);
* ``ppo`` - the shipped pretrained PPO policy for the env (``agents/pretrained``);
* ``sb3:PATH`` - any saved SB3 PPO model (its ``vecnormalize.pkl`` is found beside it);
* ``module:Class`` - your own controller class with a ``predict(obs, state=None,
  episode_start=None, deterministic=True) -> (action, state)`` method, built as
  ``Class.from_env(env)`` if it has that, else ``Class()``.

Default: the baseline's three scalings, Kanayama and the shipped PPO policies on both envs.
Metrics per controller and env, mean with a 95% confidence interval: success rate, time to goal
and its ratio to the time-optimal bound of that episode's path (point to pose), final position
and heading error, wall-distance tracking error (RMS), peak motor torque, fraction of time at the
torque limit, energy (integral of |tau x wheel rate|), collisions. Writes ``results.json`` (a list
of records with ``env``, ``controller`` and one key per metric), ``results.csv``, ``episodes.json``
(every episode), ``metrics.png`` and ``trajectories_<env>.png``, and prints a markdown table.
Results are written after every controller, so a failing one leaves the others' results whole.
"""

from __future__ import annotations

import argparse
import csv
import importlib
import json
import math
import platform
import sys
import time
from pathlib import Path
from typing import Any

import gymnasium as gym

import wmr_gym
from wmr_gym.evaluation import METRICS, BadActionError, run_episode, summarize, time_optimal_bound

PRETRAINED = Path(__file__).resolve().parent.parent / "agents" / "pretrained"
DEFAULT_CONTROLLERS = ("baseline", "baseline:uniform", "baseline:time_optimal", "kanayama", "ppo")


class ControllerError(RuntimeError):
    """A controller spec that cannot be built, named in the message."""


def build_controller(spec: str, env) -> Any | None:
    """The controller for ``spec`` on ``env``, or ``None`` if it does not apply to this env."""
    from wmr_gym.controllers import KanayamaPointToPose, ThesisPointToPose, ThesisWallFollow

    env_id = env.spec.id
    p2p = env_id.startswith("WMRPointToPose")
    if spec == "baseline" or spec.startswith("baseline:"):
        scaling = spec.split(":", 1)[1] if ":" in spec else "thesis"
        if p2p:
            return ThesisPointToPose.from_env(env, scaling=scaling)
        return ThesisWallFollow.from_env(env) if scaling == "thesis" else None
    if spec == "kanayama":
        return KanayamaPointToPose.from_env(env, scaling="thesis") if p2p else None
    if spec == "ppo" or spec.startswith("sb3:"):
        from agents.policy import ModelLoadError, load_policy

        path = PRETRAINED / f"{env_id}.zip" if spec == "ppo" else Path(spec[4:])
        try:
            return load_policy(path)
        except ModelLoadError as e:
            raise ControllerError(f"controller {spec!r}: {e}") from None
    if ":" in spec:
        mod_name, _, cls_name = spec.partition(":")
        try:
            mod = importlib.import_module(mod_name)
        except ImportError as e:
            raise ControllerError(
                f"controller {spec!r}: cannot import module {mod_name!r} ({e})"
            ) from None
        cls = getattr(mod, cls_name, None)
        if cls is None:
            raise ControllerError(f"controller {spec!r}: module {mod_name!r} has no {cls_name!r}")
        ctrl = cls.from_env(env) if hasattr(cls, "from_env") else cls()
        if not callable(getattr(ctrl, "predict", None)):
            raise ControllerError(f"controller {spec!r}: {cls_name} has no predict() method")
        return ctrl
    raise ControllerError(
        f"unknown controller {spec!r}: use baseline[:uniform|:time_optimal], kanayama, ppo, "
        "sb3:PATH or module:Class"
    )


def write_outputs(out: Path, rows: list[dict], episodes: list[dict]) -> None:
    out.mkdir(parents=True, exist_ok=True)
    (out / "results.json").write_text(json.dumps(rows, indent=2))
    (out / "episodes.json").write_text(json.dumps(episodes, indent=2))
    if rows:
        keys = list(rows[0])
        with open(out / "results.csv", "w", newline="") as f:
            w = csv.DictWriter(f, fieldnames=keys)
            w.writeheader()
            w.writerows(rows)


def markdown(rows: list[dict]) -> str:
    head = (
        "| env | controller | success | time to goal (s) | x time-optimal | final pos (m) | "
        "final heading (deg) | wall dist RMS (m) | peak tau (N m) | at limit | energy (kJ) | "
        "collisions |"
    )
    lines = [head, "|" + "---|" * 12]

    def f(r, key, scale=1.0, digits=2, pct=False):
        m, ci = r[key], r[f"{key}_ci95"]
        if m is None or (isinstance(m, float) and math.isnan(m)):
            return "-"
        m, ci = m * scale, ci * scale if ci is not None and not math.isnan(ci) else math.nan
        if pct:
            return f"{100 * m:.0f}%" + (f" ± {100 * ci:.0f}" if not math.isnan(ci) else "")
        return f"{m:.{digits}f}" + (f" ± {ci:.{digits}f}" if not math.isnan(ci) else "")

    for r in rows:
        lines.append(
            f"| {r['env']} | {r['controller']} | {f(r, 'success_rate', pct=True)} | "
            f"{f(r, 'time_to_goal_s')} | {f(r, 'time_ratio')} | "
            f"{f(r, 'final_position_error_m', digits=3)} | {f(r, 'final_heading_error_deg', digits=1)} | "
            f"{f(r, 'tracking_error_rms_m', digits=3)} | {f(r, 'peak_torque_nm', digits=1)} | "
            f"{f(r, 'saturated_fraction', pct=True)} | {f(r, 'energy_j', 1e-3, 1)} | "
            f"{f(r, 'collision_rate', pct=True)} |"
        )
    return "\n".join(lines)


def plots(out: Path, rows: list[dict], trajectories: dict) -> list[str]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    names = []
    envs = sorted({r["env"] for r in rows})
    shown = [
        ("success_rate", "success rate"),
        ("time_ratio", "time / time-optimal"),
        ("final_position_error_m", "final position error (m)"),
        ("peak_torque_nm", "peak torque (N m)"),
        ("saturated_fraction", "time at limit"),
        ("energy_j", "energy (J)"),
    ]
    fig, axes = plt.subplots(
        len(envs), len(shown), figsize=(3.2 * len(shown), 3.2 * len(envs)), squeeze=False
    )
    for i, env in enumerate(envs):
        sub = [r for r in rows if r["env"] == env]
        labels = [r["controller"] for r in sub]
        env_shown = list(shown)
        if not env.startswith("WMRPointToPose"):  # no time-optimal bound: show the tracking
            env_shown[1] = ("tracking_error_rms_m", "wall-distance RMS error (m)")
            env_shown[2] = ("final_position_error_m", "final distance error (m)")
        for j, (key, title) in enumerate(env_shown):
            ax = axes[i, j]
            vals = np.array([np.nan if r[key] is None else r[key] for r in sub], dtype=float)
            errs = np.array(
                [np.nan if r[f"{key}_ci95"] is None else r[f"{key}_ci95"] for r in sub], dtype=float
            )
            ax.bar(
                range(len(sub)),
                np.nan_to_num(vals),
                yerr=np.nan_to_num(errs),
                capsize=3,
                color="tab:blue",
            )
            ax.set_xticks(range(len(sub)), labels, rotation=45, ha="right", fontsize=7)
            ax.set_title(f"{env.replace('-v0', '')}: {title}", fontsize=8)
    fig.tight_layout()
    fig.savefig(out / "metrics.png", dpi=100)
    plt.close(fig)
    names.append("metrics.png")
    for env, (world, per_ctrl) in trajectories.items():
        fig, ax = plt.subplots(figsize=(6, 6))
        for a, b in world.walls:
            ax.plot([a[0], b[0]], [a[1], b[1]], "k-", lw=3)
        for name, traj in per_ctrl.items():
            xy = np.array([(p[0], p[1]) for p in traj])
            ax.plot(xy[:, 0], xy[:, 1], lw=1.3, label=name)
        if per_ctrl:
            first = next(iter(per_ctrl.values()))[0]
            ax.plot(first[0], first[1], "ko", ms=5, label="start")
        ax.set_aspect("equal")
        ax.legend(fontsize=7)
        ax.set_title(f"{env}: every controller on the first seed")
        fig.tight_layout()
        name = f"trajectories_{env}.png"
        fig.savefig(out / name, dpi=100)
        plt.close(fig)
        names.append(name)
    return names


BASELINE_VARIANTS = ("thesis", "uniform", "time_optimal")
POINT_TO_POSE_ONLY = ("baseline:uniform", "baseline:time_optimal", "kanayama")


def validate_args(ap: argparse.ArgumentParser, args: argparse.Namespace) -> None:
    """Refuse, before any episode runs, what would give a wrong or empty benchmark (exit 2).

    Seeds must be >= 0, envs wmr_gym's, ``--out`` writable. A named controller must apply to
    every env named with ``--env`` and to at least one env of the run: an unknown
    ``baseline:`` variant, ``kanayama`` or a non-thesis scaling on wall following only, and an
    ``sb3:``/``ppo`` model whose spaces or statistics do not fit an env of the run (loaded with
    :func:`agents.policy.load_policy`, as the benchmark loads it) are errors. With the default
    envs a point-to-pose-only controller is skipped on wall following, with a note.
    """
    from agents.common import check_output_dir, check_wmr_env, fail

    if args.seed < 0:
        ap.error(f"argument --seed: must be >= 0, got {args.seed}")
    envs = args.envs or list(wmr_gym.ENV_IDS)
    for e in envs:
        problem = check_wmr_env(e)
        if problem:
            ap.error(f"--env: {problem}")
    problem = check_output_dir(args.out, "--out")
    if problem:
        ap.error(problem)
    for spec in args.controllers or []:
        name = spec
        if spec.startswith("baseline:"):
            variant = spec.split(":", 1)[1]
            if variant not in BASELINE_VARIANTS:
                ap.error(
                    f"--controller {spec!r}: unknown baseline variant {variant!r}; use "
                    + ", ".join(["baseline"] + [f"baseline:{v}" for v in BASELINE_VARIANTS[1:]])
                )
            name = "baseline" if variant == "thesis" else spec
        elif spec not in ("baseline", "kanayama", "ppo") and ":" not in spec:
            ap.error(
                f"--controller: unknown controller {spec!r}: use baseline[:uniform|:time_optimal], "
                "kanayama, ppo, sb3:PATH or module:Class"
            )
        if name in POINT_TO_POSE_ONLY:
            fits = [e for e in envs if e.split(":")[-1].startswith("WMRPointToPose")]
            misfits = [e for e in envs if e not in fits]
            if not fits or (misfits and args.envs):
                ap.error(
                    f"--controller {spec!r} applies to point to pose only, not to "
                    f"{', '.join(misfits)}; use --env WMRPointToPose-v0"
                )
            for e in misfits:
                print(
                    f"note: controller {spec!r} does not apply to {e}; skipped there",
                    file=sys.stderr,
                )
        if spec == "ppo" or spec.startswith("sb3:"):
            from agents.policy import ModelLoadError, load_policy

            for e in envs:
                path = PRETRAINED / f"{e.split(':')[-1]}.zip" if spec == "ppo" else Path(spec[4:])
                try:
                    load_policy(path, env=e)
                except ModelLoadError as err:
                    hint = "" if args.envs else " (name the env it is for with --env)"
                    fail(f"--controller {spec!r} on {e}: {err}{hint}")


def main(argv: list[str] | None = None) -> list[dict]:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--episodes", type=int, default=20, help="seeded episodes per env")
    ap.add_argument("--seed", type=int, default=0, help="first seed of the suite")
    ap.add_argument("--out", default="results/compare")
    ap.add_argument(
        "--env",
        action="append",
        dest="envs",
        default=None,
        help=f"env id (repeatable; default {', '.join(wmr_gym.ENV_IDS)})",
    )
    ap.add_argument(
        "--controller",
        action="append",
        dest="controllers",
        default=None,
        help=f"controller spec (repeatable; default {', '.join(DEFAULT_CONTROLLERS)})",
    )
    ap.add_argument("--no-plots", action="store_true")
    ap.add_argument("--no-progress", action="store_true")
    args = ap.parse_args(argv)
    validate_args(ap, args)
    if args.episodes < 1:
        ap.error(f"--episodes must be >= 1, got {args.episodes}")
    envs = args.envs or list(wmr_gym.ENV_IDS)
    for e in envs:
        if e not in gym.registry:
            ap.error(f"unknown env {e!r}; wmr_gym registers {wmr_gym.ENV_IDS}")
    specs = args.controllers or list(DEFAULT_CONTROLLERS)
    if args.controllers is None and not all((PRETRAINED / f"{e}.zip").is_file() for e in envs):
        specs = [s for s in specs if s != "ppo"]
        print("note: no shipped PPO policy found, comparing the baselines only", file=sys.stderr)
    out = Path(args.out)
    seeds = [args.seed + i for i in range(args.episodes)]
    try:
        from tqdm import tqdm
    except ImportError:  # pragma: no cover
        tqdm = None
    total = len(envs) * len(specs) * len(seeds)
    bar = (
        tqdm(total=total, desc="benchmark", file=sys.stderr, disable=args.no_progress)
        if tqdm
        else None
    )
    rows: list[dict] = []
    episodes: list[dict] = []
    trajectories: dict[str, tuple[Any, dict]] = {}
    bounds: dict[tuple[str, int], float] = {}
    t0 = time.perf_counter()
    failure = None
    for env_id in envs:
        env = gym.make(env_id)
        p2p = env_id.startswith("WMRPointToPose")
        for spec in specs:
            try:
                ctrl = build_controller(spec, env)
            except ControllerError as e:
                failure = str(e)
                break
            if ctrl is None:
                if bar:
                    bar.update(len(seeds))
                continue
            recs = []
            try:
                for i, seed in enumerate(seeds):
                    bound = math.nan
                    if p2p:
                        if (env_id, seed) not in bounds:
                            _, info = env.reset(seed=seed)
                            bounds[(env_id, seed)] = time_optimal_bound(
                                env.unwrapped.params, info["pose"], info["goal"]
                            )
                        bound = bounds[(env_id, seed)]
                    rec = run_episode(
                        env, ctrl, seed, name=spec, record_trajectory=i == 0, time_optimal_s=bound
                    )
                    if i == 0:
                        trajectories.setdefault(env_id, (env.unwrapped.world, {}))[1][spec] = (
                            rec.trajectory
                        )
                    recs.append(rec)
                    if bar:
                        bar.update(1)
            except BadActionError as e:
                failure = f"controller {spec!r} on {env_id}: {e}"
                break
            summary = summarize(recs)
            row = {"env": env_id, "controller": spec, "episodes": summary["episodes"]}
            for key in METRICS:
                for suffix in ("", "_ci95"):
                    v = summary[key + suffix]
                    row[key + suffix] = None if isinstance(v, float) and math.isnan(v) else v
            rows.append(row)
            episodes.extend(r.as_dict() for r in recs)
            write_outputs(out, rows, episodes)  # after every controller: nothing is lost
        env.close()
        if failure:
            break
    if bar:
        bar.close()
    elapsed = time.perf_counter() - t0
    write_outputs(out, rows, episodes)
    if rows and not args.no_plots:
        plots(out, rows, trajectories)
    print(
        f"# Controllers on the same {args.episodes} seeds ({args.seed}..{args.seed + args.episodes - 1})"
    )
    print(f"machine: {platform.machine()}, Python {platform.python_version()}; {elapsed:.0f} s\n")
    print(markdown(rows))
    print(
        f"\nfiles in {out}/: results.json, results.csv, episodes.json"
        + ("" if args.no_plots else ", metrics.png, trajectories_*.png")
    )
    if failure:
        print(f"error: {failure}; results computed before it are kept in {out}/", file=sys.stderr)
        raise SystemExit(2)
    return rows


if __name__ == "__main__":
    main()
