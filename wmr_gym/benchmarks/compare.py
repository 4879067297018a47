"""Compare controllers with the thesis's baseline on the same seeded episodes.

    python -m benchmarks.compare [--episodes 20] [--out results/compare] [--seed 0]
        [--env WMRWallFollow-v2 --env WMRPointToPose-v3] [--controller SPEC ...]

(also ``wmr-gym benchmark ...``). Every controller runs on every env over the same suite of
seeds ``seed, seed + 1, ...``. A controller SPEC is one of:

* ``baseline`` - the thesis's baseline (point to pose: Hermite path, trapezoid, its eta^2 rule
  5-7; wall following: the sonar law); ``baseline:uniform`` - the same with the largest
  feasible uniform eta; ``baseline:time_optimal`` - the improved baseline that tracks the
  fastest time-optimal plan family within a torque/grip margin
  (:class:`wmr_gym.controllers.TimeOptimalPointToPose`); ``kanayama`` - the second classical
  tracker (point to pose only);
* ``ppo`` - the shipped pretrained PPO policy for the env (``wmr_gym/pretrained``);
* ``sb3:PATH`` - any saved SB3 PPO or SAC model (its statistics are found beside it); a
  goal-conditioned one (SAC + HER trained on ``WMRPointToPoseGoal-v1``) runs on
  ``WMRPointToPose-v1``'s seeded episodes, which the goal id draws alike, from the flat
  observation (:class:`agents.policy.GoalPolicyOnFlatEnv`), judged as every controller there;
* ``module:Class`` - your own controller class with a ``predict(obs, state=None,
  episode_start=None, deterministic=True) -> (action, state)`` method, built as
  ``Class.from_env(env)`` if it has that, else ``Class()``.

Default: the baseline's three scalings, Kanayama and the shipped PPO policies on both envs.
Metrics per controller and env: success and collision rates with Wilson score intervals; the
others as means with t-intervals (ends clipped to the metric's physical range): time to goal,
its ratio to the episode's **task bound** (``time_ratio_task_bound``: the fastest of the plan
families of :mod:`wmr_gym.trajectories.plans`, each retimed time-optimally under the torque
limit and tyre grip, to the best of a sampled search of the poses and end speeds the env's
success test accepts (``task_bound(..., tolerance=...)``); ``bound_fallbacks`` counts episodes
where a family could not be retimed and was left out) and, for planning controllers, to the
time-optimal time of the plan they drove (``time_ratio_plan``: planning loss and tracking loss
apart), final position and heading error, wall-distance RMS error on straight walls and through
corners, peak motor torque, fraction of time at the torque limit, energy (integral of
|tau x wheel rate|), collisions (and those at corners). Time metrics are over successful
episodes; every mean carries its episode count (``<metric>_n``). Writes ``results.json`` (one
record per env and controller), ``results.csv``, ``episodes.json`` (every episode),
``metrics.png`` and ``trajectories_<env>.png``, and prints a markdown table.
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
from typing import TYPE_CHECKING, Any, cast

import gymnasium as gym

import wmr_gym
from wmr_gym.evaluation import (
    METRICS,
    OVER,
    BadActionError,
    plan_time_optimal_s,
    run_episode,
    summarize,
    task_bound_for,
)
from wmr_gym.pretrained import PRETRAINED_DIR as PRETRAINED

if TYPE_CHECKING:
    from wmr_gym.envs.base import WMREnv
    from wmr_gym.tasks.wall_follow import WallFollowTask

DEFAULT_CONTROLLERS = ("baseline", "baseline:uniform", "baseline:time_optimal", "kanayama", "ppo")


class ControllerError(RuntimeError):
    """A controller spec that cannot be built, named in the message."""


def is_point_to_pose(env_id: str) -> bool:
    """Whether ``env_id`` (``"wmr_gym:ID"`` too) runs the point-to-pose task, read from the
    registered env's task class (not from its name)."""
    from wmr_gym.envs.base import resolve_task
    from wmr_gym.tasks.point_to_pose import PointToPoseTask

    spec = gym.spec(env_id.split(":")[-1])
    task = (spec.kwargs or {}).get("task")
    if task is None:
        entry = spec.entry_point
        if isinstance(entry, str):
            module, _, name = entry.partition(":")
            entry = getattr(importlib.import_module(module), name)
        task = getattr(entry, "task_class", None)
    return task is not None and issubclass(resolve_task(task), PointToPoseTask)


def build_controller(spec: str, env) -> Any | None:
    """The controller for ``spec`` on ``env``, or ``None`` if it does not apply to this env."""
    from wmr_gym.controllers import (
        KanayamaPointToPose,
        ThesisPointToPose,
        ThesisWallFollow,
        TimeOptimalPointToPose,
    )

    env_id = env.spec.id
    p2p = is_point_to_pose(env_id)
    if spec == "baseline" or spec.startswith("baseline:"):
        scaling = spec.split(":", 1)[1] if ":" in spec else "thesis"
        if scaling not in ("thesis", "uniform", "time_optimal"):
            raise ControllerError(
                f"unknown controller {spec!r}: baseline scalings are thesis, uniform, time_optimal"
            )
        if p2p and scaling == "time_optimal":
            return TimeOptimalPointToPose.from_env(env)
        if p2p:
            return ThesisPointToPose.from_env(env, scaling=scaling)
        return ThesisWallFollow.from_env(env) if scaling == "thesis" else None
    if spec == "kanayama":
        return KanayamaPointToPose.from_env(env, scaling="thesis") if p2p else None
    if spec == "ppo" or spec.startswith("sb3:"):
        from wmr_gym.agents.policy import ModelLoadError, load_policy

        path = PRETRAINED / f"{env_id}.zip" if spec == "ppo" else Path(spec[4:])
        try:  # with the env: a goal-conditioned model runs on the flat env of its task
            return load_policy(path, env=env)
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


def _num(v) -> float:
    return math.nan if v is None else float(v)


def markdown(rows: list[dict]) -> str:
    """The results table: rates with their Wilson interval [low, high], other metrics as
    mean ± t-interval half-width, ``(n)`` where a mean is over fewer episodes than the row's."""
    head = (
        "| env | controller | success [95% CI] | time to goal (s) | x task bound | x own plan | "
        "final pos (m) | final heading (deg) | wall RMS straight (m) | wall RMS corners (m) | "
        "peak tau (N m) | at limit | beyond grip | castor lifted | energy (kJ) | "
        "collisions [95% CI] |"
    )
    lines = [head, "|" + "---|" * 16]

    def f(r, key, scale=1.0, digits=2, pct=False):
        m = _num(r.get(key))
        if math.isnan(m):
            return "-"
        lo, hi, ci = (_num(r.get(f"{key}_{q}")) for q in ("low", "high", "ci95"))
        n, total = r.get(f"{key}_n"), r.get("episodes")
        count = f" ({n})" if n is not None and total is not None and n < total else ""
        if pct:
            band = f" [{100 * lo:.0f}, {100 * hi:.0f}]" if not math.isnan(lo) else ""
            return f"{100 * m:.0f}%{band}"
        m, ci = m * scale, ci * scale
        return f"{m:.{digits}f}" + (f" ± {ci:.{digits}f}" if not math.isnan(ci) else "") + count

    for r in rows:
        lines.append(
            f"| {r['env']} | {r['controller']} | {f(r, 'success_rate', pct=True)} | "
            f"{f(r, 'time_to_goal_s')} | {f(r, 'time_ratio_task_bound')} | "
            f"{f(r, 'time_ratio_plan')} | "
            f"{f(r, 'final_position_error_m', digits=3)} | "
            f"{f(r, 'final_heading_error_deg', digits=1)} | "
            f"{f(r, 'tracking_error_rms_straight_m', digits=3)} | "
            f"{f(r, 'tracking_error_rms_corner_m', digits=3)} | "
            f"{f(r, 'peak_torque_nm', digits=1)} | "
            f"{f(r, 'saturated_fraction', pct=True)} | "
            f"{f(r, 'beyond_grip_fraction', pct=True)} | "
            f"{f(r, 'castor_lifted_fraction', pct=True)} | {f(r, 'energy_j', 1e-3, 1)} | "
            f"{f(r, 'collision_rate', pct=True)} |"
        )
    return "\n".join(lines)


#: metric panels of metrics.png: (key, axis label with unit)
PANELS = {
    "WMRPointToPose": [
        ("success_rate", "success rate (fraction)"),
        ("time_ratio_task_bound", "time to goal / task bound (-)"),
        ("final_position_error_m", "final position error (m)"),
        ("final_heading_error_deg", "final heading error (deg)"),
        ("peak_torque_nm", "peak motor torque (N m)"),
        ("energy_j", "energy (J)"),
    ],
    "WMRWallFollow": [
        ("success_rate", "success rate (fraction)"),
        ("tracking_error_rms_straight_m", "wall-distance RMS, straight walls (m)"),
        ("tracking_error_rms_corner_m", "wall-distance RMS, corners (m)"),
        ("collision_rate", "collision rate (fraction)"),
        ("peak_torque_nm", "peak motor torque (N m)"),
        ("energy_j", "energy (J)"),
    ],
}


def _error_bars(rows: list[dict], key: str):
    """(means, [below, above]) from each row's interval ends; the ends are already clipped to
    the metric's physical range, so the bars never leave it; no bar where there is no interval."""
    import numpy as np

    m = np.array([_num(r.get(key)) for r in rows])
    lo = np.array([_num(r.get(f"{key}_low")) for r in rows])
    hi = np.array([_num(r.get(f"{key}_high")) for r in rows])
    below = np.where(np.isfinite(lo), m - lo, 0.0)
    above = np.where(np.isfinite(hi), hi - m, 0.0)
    return m, np.nan_to_num(np.stack([below, above]))


def _heading_arrow(ax, pose, color: str) -> None:
    """A 0.5 m arrow along the heading of ``pose`` (x m, y m, theta rad)."""
    x, y, th = pose[0], pose[1], pose[2]
    ax.arrow(x, y, 0.5 * math.cos(th), 0.5 * math.sin(th), width=0.03, color=color)


def plots(out: Path, rows: list[dict], trajectories: dict) -> list[str]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    names = []
    envs = sorted({r["env"] for r in rows})
    ctrls = list(dict.fromkeys(r["controller"] for r in rows))
    colors = {c: plt.get_cmap("tab10")(i % 10) for i, c in enumerate(ctrls)}
    ncol = max(len(v) for v in PANELS.values())
    fig, axes = plt.subplots(len(envs), ncol, figsize=(3.3 * ncol, 3.4 * len(envs)), squeeze=False)
    for i, env in enumerate(envs):
        sub = [r for r in rows if r["env"] == env]
        panels = PANELS["WMRPointToPose" if is_point_to_pose(env) else "WMRWallFollow"]
        for j, (key, label) in enumerate(panels):
            ax = axes[i, j]
            vals, err = _error_bars(sub, key)
            x = np.arange(len(sub))
            ax.bar(
                x,
                np.nan_to_num(vals),
                yerr=err,
                capsize=3,
                color=[colors[r["controller"]] for r in sub],
                ecolor="k",
            )
            for xi, v in zip(x, vals, strict=True):
                if not np.isfinite(v):
                    ax.text(xi, 0, "n/a", ha="center", va="bottom", fontsize=7)
            if key == "time_ratio_task_bound":
                ax.axhline(1.0, color="k", lw=0.8, ls="--", label="task bound")
                ax.legend(fontsize=7, loc="upper right")
            if key in ("success_rate", "collision_rate"):
                ax.set_ylim(0, 1.05)
            ax.set_xticks(x, [r["controller"] for r in sub], rotation=45, ha="right", fontsize=7)
            ax.set_xlabel("controller", fontsize=7)
            ax.set_ylabel(label, fontsize=7)
            ax.set_title(env.rsplit("-v", 1)[0], fontsize=8)
        for j in range(len(panels), ncol):
            axes[i, j].axis("off")
    handles = [plt.Rectangle((0, 0), 1, 1, color=colors[c]) for c in ctrls]
    fig.legend(handles, ctrls, loc="lower center", ncol=min(len(ctrls), 6), fontsize=8)
    fig.suptitle("mean over episodes; error bars: 95% intervals (Wilson for rates)", fontsize=9)
    fig.tight_layout(rect=(0, 0.06, 1, 0.97))
    fig.savefig(out / "metrics.png", dpi=100)
    plt.close(fig)
    names.append("metrics.png")
    for env, (world, per_ctrl, goal, ref_m) in trajectories.items():
        fig, ax = plt.subplots(figsize=(6.5, 6))
        pts = [np.array([(p[0], p[1]) for p in traj]) for traj in per_ctrl.values() if traj]
        allxy = np.concatenate(pts) if pts else np.zeros((1, 2))
        if goal is not None:
            allxy = np.vstack([allxy, np.asarray(goal[:2])[None]])
        ref_line: tuple[tuple[float, float], ...] = ()
        if world.follow_path and ref_m is not None:  # wall following: the reference line
            from wmr_gym.world import offset_polyline

            ref_line = offset_polyline(
                world.follow_path, world.follow_closed, ref_m + 0.5 * world.wall_thickness_m
            )
        # fitted to the paths (and, wall following, the followed walls beside them)
        pad = 1.0 if goal is not None else (ref_m or 1.5) + 0.7
        lo, hi = allxy.min(axis=0) - pad, allxy.max(axis=0) + pad
        span = max(hi - lo)
        mid = 0.5 * (lo + hi)
        lo, hi = mid - 0.5 * span, mid + 0.5 * span  # square frame fitted to the paths
        for k, (a, b) in enumerate(world.walls):
            ax.plot([a[0], b[0]], [a[1], b[1]], "k-", lw=3, label="wall" if k == 0 else None)
        if ref_line:
            rl = np.array(ref_line + ((ref_line[0],) if world.follow_closed else ()))
            ax.plot(rl[:, 0], rl[:, 1], "k--", lw=0.8, label="reference line")
        for name, traj in per_ctrl.items():
            xy = np.array([(p[0], p[1]) for p in traj])
            ax.plot(xy[:, 0], xy[:, 1], lw=1.3, label=name, color=colors.get(name))
        if per_ctrl:
            first = next(iter(per_ctrl.values()))[0]
            ax.plot(first[0], first[1], "ko", ms=6, label="start")
            _heading_arrow(ax, first, "k")
        if goal is not None:
            ax.plot(goal[0], goal[1], "r*", ms=14, label="goal")
            _heading_arrow(ax, goal, "r")
        ax.set_xlim(lo[0], hi[0])
        ax.set_ylim(lo[1], hi[1])
        ax.set_aspect("equal")
        ax.set_xlabel("x (m)")
        ax.set_ylabel("y (m)")
        ax.legend(fontsize=7, loc="best")
        ax.set_title(f"{env}: every controller on the first seed (true pose)", fontsize=9)
        fig.tight_layout()
        name = f"trajectories_{env}.png"
        fig.savefig(out / name, dpi=100)
        plt.close(fig)
        names.append(name)
    return names


def episode_bound(env, seed: int, cache: dict[tuple, Any]):
    """The task bound of ``env``'s episode ``seed`` (:func:`wmr_gym.evaluation.task_bound_for`)
    to the states its success test accepts (:class:`~wmr_gym.trajectories.SuccessTolerance`
    from the env's task), cached on what it depends on: start and goal pose, tolerance and
    robot parameters (not on the env id: WMRPointToPose-v1 and -v2 draw the same start and goal
    per seed, so their episodes share one bound)."""
    from wmr_gym.trajectories import SuccessTolerance

    u = cast("WMREnv", env.unwrapped)
    _, info = env.reset(seed=seed)
    start = tuple(float(q) for q in info["pose"])
    goal = tuple(float(q) for q in info["goal"])
    tol = SuccessTolerance.from_task(u.task)
    params = u.params
    key = (start, goal, tol, params)
    if key not in cache:
        cache[key] = task_bound_for(params, start, goal, tolerance=tol)
    return cache[key]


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
    from wmr_gym.agents.common import (
        check_env_kwargs,
        check_output_dir,
        check_wmr_env,
        env_kwargs_of,
        fail,
    )

    if args.seed < 0:
        ap.error(f"argument --seed: must be >= 0, got {args.seed}")
    envs = args.envs or list(wmr_gym.ENV_IDS)
    for e in envs:
        problem = check_wmr_env(e)
        if problem:
            ap.error(f"--env: {problem}")
        kwargs = env_kwargs_of(args)
        problem = check_env_kwargs(e, kwargs, "--env-kwargs") if kwargs else None
        if problem:
            ap.error(problem)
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
            fits = [e for e in envs if is_point_to_pose(e)]
            misfits = [e for e in envs if e not in fits]
            if not fits or (misfits and args.envs):
                ap.error(
                    f"--controller {spec!r} applies to point to pose only, not to "
                    f"{', '.join(misfits)}; use --env WMRPointToPose-v3"
                )
            for e in misfits:
                print(
                    f"note: controller {spec!r} does not apply to {e}; skipped there",
                    file=sys.stderr,
                )
        if spec == "ppo" or spec.startswith("sb3:"):
            from wmr_gym.agents.policy import ModelLoadError, load_policy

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
    from wmr_gym.agents.common import add_env_kwargs_argument, env_kwargs_of

    add_env_kwargs_argument(ap)  # the same options for every env and controller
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
    trajectories: dict[str, tuple[Any, dict, Any, Any]] = {}
    bounds: dict[tuple, Any] = {}
    plan_cache: dict = {}
    t0 = time.perf_counter()
    failure = None
    for env_id in envs:
        env = gym.make(env_id, **env_kwargs_of(args))
        p2p = is_point_to_pose(env_id)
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
                    bound = None
                    if p2p:
                        bound = episode_bound(env, seed, bounds)

                    def plan_time(paths, _env=env):
                        return plan_time_optimal_s(_env.unwrapped.params, paths, plan_cache)

                    rec = run_episode(
                        env,
                        ctrl,
                        seed,
                        name=spec,
                        record_trajectory=i == 0,
                        task_bound=bound,
                        plan_time=plan_time if p2p else None,
                    )
                    if i == 0:
                        u = cast("WMREnv", env.unwrapped)
                        goal = u.task.overlay(0, u.sim).goal  # what the task says to draw
                        ref_m = (
                            None if p2p else float(cast("WallFollowTask", u.task).reference_m[0])
                        )
                        entry: tuple[Any, dict, Any, Any] = (u.world, {}, goal, ref_m)
                        trajectories.setdefault(env_id, entry)[1][spec] = rec.trajectory
                    recs.append(rec)
                    if bar:
                        bar.update(1)
            except BadActionError as e:
                failure = f"controller {spec!r} on {env_id}: {e}"
                break
            summary = summarize(recs)
            row = {"env": env_id, "controller": spec, "episodes": summary["episodes"]}
            for key in METRICS:
                for suffix in ("", "_ci95", "_low", "_high", "_n"):
                    v = summary[key + suffix]
                    row[key + suffix] = None if isinstance(v, float) and math.isnan(v) else v
            row["bound_fallbacks"] = summary["bound_fallbacks"]
            ratios = [
                r.time_ratio_task_bound for r in recs if math.isfinite(r.time_ratio_task_bound)
            ]
            row["time_ratio_task_bound_min"] = min(ratios) if ratios else None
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
        "\nx task bound: time to goal over the fastest time-optimal plan of the families "
        "(torque limit and the driven wheels' lateral grip, not their grip along the wheel; every "
        "path rest to rest, except that the last may end at the success test's speed thresholds "
        "at a target inside its position and heading tolerance, found by a sampled search; "
        "excludes settling and the 20 Hz control period); x own plan: over the time-optimal time "
        "of the plan the controller drove. (n): a mean over n < all episodes ("
        + "; ".join(f"{k}: {v}" for k, v in OVER.items() if "time" in k)
        + ")."
    )
    for r in rows:
        if is_point_to_pose(r["env"]):
            print(
                f"{r['controller']}: bound fallbacks {r['bound_fallbacks']}, fastest episode "
                f"{_num(r['time_ratio_task_bound_min']):.3f} x its task bound"
            )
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
