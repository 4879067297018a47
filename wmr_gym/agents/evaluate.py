"""Evaluate a saved agent (with its normalisation statistics) on seeded episodes.

    python -m agents.evaluate PATH --env ID [--episodes 100] [--seed 0] [--json out.json]
        [--gif episode.gif] [--png trajectories.png] [--no-normalize]
        [--env-kwargs KEY:VALUE ...]   # e.g. load_mass_kg:5 sensor_noise:0.5 (rl-zoo3's syntax)

The model's VecNormalize statistics are looked up beside it in every layout ``agents.train``,
SB3 and rl-zoo3 write (``agents.normalization``); missing or unreadable statistics, a model
whose observation or action space is not the env's, or a non-wmr_gym env are errors (exit 2)
before any episode runs, and so is an output path that cannot be written. PPO and SAC models
are read alike (which one, from the file). A goal-conditioned model (SAC + HER on
``WMRPointToPoseGoal-v1``: Dict observations, per-key statistics) is evaluated on the goal id
(its own success: the dead-reckoned pose, stopped) or on ``WMRPointToPose-v1`` (the flat env's
success on the true pose, the same seeded episodes: :class:`agents.policy.GoalPolicyOnFlatEnv`).
Episode i is reset with seed ``seed + i``. Prints the success rate, time to goal, tracking
error, peak torque and the rest of :func:`wmr_gym.evaluation.summarize`; ``--json`` writes the
summary (``success_rate`` among its keys) and every episode's record.
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import math
import sys
from pathlib import Path
from typing import TYPE_CHECKING, Any, cast

import gymnasium as gym

from wmr_gym.evaluation import METRICS, run_episode, summarize

from .common import (
    add_env_kwargs_argument,
    check_env_kwargs,
    check_output_file,
    check_wmr_env,
    env_kwargs_of,
    fail,
    int_at_least,
)
from .normalization import find_stats
from .policy import ModelLoadError, load_policy

if TYPE_CHECKING:
    from numpy.typing import ArrayLike

    from wmr_gym.envs.base import WMREnv


def write_gif(env_id: str, policy, seed: int, path: Path, env_kwargs: dict | None = None) -> None:
    import imageio.v2 as imageio

    env = gym.make(env_id, render_mode="rgb_array", **(env_kwargs or {}))
    obs, _ = env.reset(seed=seed)
    frames, state, start = [env.render()], None, True
    while True:
        a, state = policy.predict(obs, state=state, episode_start=[start], deterministic=True)
        start = False
        obs, _, term, trunc, _ = env.step(a)
        frames.append(env.render())
        if term or trunc:
            break
    env.close()
    # render_mode="rgb_array": every frame is an RGB array
    frames_rgb = cast("list[ArrayLike]", frames[::2])
    imageio.mimsave(path, frames_rgb, duration=2 * cast("WMREnv", env.unwrapped).control_dt, loop=0)


def _scenery(records, env_kwargs: dict | None) -> list:
    """Each record's walls, reference line and goal, rebuilt by resetting the env with the
    record's seed (``None`` where the rebuilt start is not the recorded one: other options)."""
    out: list = []
    envs: dict = {}
    for r in records:
        if r.env not in envs:
            envs[r.env] = gym.make(r.env, **(env_kwargs or {}))
        _, info = envs[r.env].reset(seed=r.seed)
        start = r.trajectory[0] if r.trajectory else ()
        if not all(
            math.isclose(a, b, abs_tol=1e-9) for a, b in zip(info["pose"], start, strict=True)
        ):
            out.append(None)
            continue
        sim = envs[r.env].unwrapped.sim
        overlay = sim.task.overlay(0, sim)
        walls = tuple((tuple(a), tuple(b)) for a, b in sim.worlds[0].walls)
        out.append((walls, tuple(map(tuple, overlay.polyline or ())), overlay.goal))
    for env in envs.values():
        env.close()
    return out


#: at most this many episodes get a panel each when their walls differ
MAX_PANELS = 16


def plot_trajectories(records, path: Path, title: str, env_kwargs: dict | None = None) -> None:
    """The episodes' paths (green: success, red: failure) over their walls (grey), reference
    lines (dashed) and goal poses (arrows), in metres: one panel for episodes in the same walls,
    one panel per episode (the first :data:`MAX_PANELS`) when the walls differ by episode."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.lines import Line2D

    scenery = _scenery(records, env_kwargs)
    shared = len({sc[0] for sc in scenery if sc is not None}) <= 1
    panels = [list(range(len(records)))] if shared else [[i] for i in range(len(records))]
    panels = panels[:MAX_PANELS]
    cols = math.ceil(math.sqrt(len(panels)))
    rows = math.ceil(len(panels) / cols)
    fig, axes = plt.subplots(rows, cols, figsize=(6.4, 6.4), squeeze=False)
    for ax in axes.flat[len(panels) :]:
        ax.set_visible(False)
    for ax, members in zip(axes.flat, panels, strict=False):
        for k, i in enumerate(members):
            sc, r = scenery[i], records[i]
            if sc is not None and (k == 0 or not shared):
                for a, b in sc[0]:
                    ax.plot([a[0], b[0]], [a[1], b[1]], "-", lw=2.5, color="0.35")
            if sc is not None and sc[1]:
                ax.plot(*zip(*sc[1], strict=True), "--", lw=0.7, color="0.55")
            if sc is not None and sc[2] is not None:
                gx, gy, gth = sc[2]
                ax.annotate(
                    "",
                    (gx + 0.4 * math.cos(gth), gy + 0.4 * math.sin(gth)),
                    (gx, gy),
                    arrowprops={"arrowstyle": "->", "color": "tab:blue", "lw": 1.2},
                )
            xy = [(p[0], p[1]) for p in r.trajectory]
            if xy:
                xs, ys = zip(*xy, strict=True)
                ok = "tab:green" if r.success else "tab:red"
                ax.plot(xs, ys, "-", lw=1, color=ok, alpha=0.7)
                ax.plot(xs[0], ys[0], "k.", ms=3)
        ax.set_aspect("equal")
        if shared:
            ax.set_xlabel("x (m)")
            ax.set_ylabel("y (m)")
        else:
            ax.set_title(f"seed {records[members[0]].seed}", fontsize=7, pad=2)
            ax.tick_params(labelsize=6)
    handles = [
        Line2D([], [], color="tab:green", label="success"),
        Line2D([], [], color="tab:red", label="failure"),
        Line2D([], [], color="k", marker=".", ls="", label="start"),
        Line2D([], [], color="0.35", lw=2.5, label="wall"),
        Line2D([], [], color="0.55", ls="--", label="reference line"),
        Line2D([], [], color="tab:blue", label="goal pose (arrow)"),
    ]
    kinds = {
        "wall": any(sc and sc[0] for sc in scenery),
        "reference line": any(sc and sc[1] for sc in scenery),
    }
    kinds["goal pose (arrow)"] = any(sc and sc[2] is not None for sc in scenery)
    handles = [h for h in handles if kinds.get(cast(str, h.get_label()), True)]
    n_ok = sum(r.success for r in records)
    head = f"{title}\n{n_ok} of {len(records)} episodes successful"
    if not shared:
        head += f"; axes in m{'' if len(records) <= MAX_PANELS else f', first {MAX_PANELS} shown'}"
    fig.suptitle(head, fontsize=10)
    fig.legend(handles=handles, loc="lower center", ncol=len(handles), fontsize=7, frameon=False)
    fig.tight_layout(rect=(0, 0.04, 1, 1))
    fig.savefig(path, dpi=120)
    plt.close(fig)


def main(argv: list[str] | None = None) -> dict[str, Any]:
    ap = argparse.ArgumentParser(
        prog="python -m wmr_gym.agents.evaluate",
        description=__doc__,
        formatter_class=argparse.RawTextHelpFormatter,
    )
    ap.add_argument("path", help="model .zip")
    ap.add_argument("--env", required=True, help="a wmr_gym env id, e.g. WMRPointToPose-v3")
    ap.add_argument("--episodes", type=int_at_least(1), default=100)
    ap.add_argument("--seed", type=int_at_least(0), default=0, help="first episode's seed")
    ap.add_argument("--json", default=None, help="write the summary and every episode here")
    ap.add_argument("--gif", default=None, help="write a GIF of the first episode")
    ap.add_argument("--png", default=None, help="write a PNG of the episodes' trajectories")
    ap.add_argument(
        "--no-normalize",
        action="store_true",
        help="run the model on raw observations, without VecNormalize statistics (only for a "
        "model trained without them; by default missing statistics are an error)",
    )
    add_env_kwargs_argument(ap)
    args = ap.parse_args(argv)
    problem = check_wmr_env(args.env)
    if problem:
        ap.error(problem)
    env_kwargs = env_kwargs_of(args)
    problem = check_env_kwargs(args.env, env_kwargs, "--env-kwargs") if env_kwargs else None
    if problem:
        ap.error(problem)
    for flag, value in (("--json", args.json), ("--gif", args.gif), ("--png", args.png)):
        problem = check_output_file(value, flag) if value else None
        if problem:
            ap.error(problem)
    for flag, value, module in (("--gif", args.gif, "imageio"), ("--png", args.png, "matplotlib")):
        if value and importlib.util.find_spec(module) is None:
            ap.error(f"{flag} needs {module}, which is not installed")
    env = gym.make(args.env, **env_kwargs)
    try:
        policy = load_policy(args.path, env=env, normalize=not args.no_normalize)
    except ModelLoadError as e:
        fail(str(e))
    if args.no_normalize:
        unused = find_stats(args.path, args.env)
        if unused is not None:
            print(
                f"warning: --no-normalize: the model runs on raw observations although "
                f"normalisation statistics {unused} are beside it",
                file=sys.stderr,
            )
    try:
        from tqdm import tqdm
    except ImportError:  # pragma: no cover

        def tqdm(x, **k):
            return x

    records = []
    try:
        for i in tqdm(range(args.episodes), desc=f"evaluating on {args.env}", file=sys.stderr):
            records.append(
                run_episode(
                    env,
                    policy,
                    args.seed + i,
                    name=Path(args.path).name,
                    record_trajectory=bool(args.png),
                )
            )
    except KeyboardInterrupt:
        print(f"interrupted after {len(records)} episodes; nothing written", file=sys.stderr)
        raise SystemExit(130) from None
    summary = summarize(records)
    summary.update(
        env=args.env,
        env_kwargs=env_kwargs,
        model=str(args.path),
        seed=args.seed,
        statistics=policy.stats.source if policy.stats is not None else None,
    )
    print(
        f"{args.env}: {args.episodes} episodes (seeds {args.seed}..{args.seed + args.episodes - 1})"
    )
    for key in METRICS:
        m, ci = summary[key], summary[f"{key}_ci95"]
        if not math.isnan(m):
            print(
                f"  {key:24s} {m:10.4f}"
                + (f"  +/- {ci:.4f} (95% CI)" if not math.isnan(ci) else "")
            )
    if args.json:
        out = {
            "summary": summary,
            "success_rate": summary["success_rate"],
            "episodes": [r.as_dict() for r in records],
        }
        Path(args.json).write_text(json.dumps(out, indent=2))
    if args.png:
        plot_trajectories(
            records, Path(args.png), f"{args.env}: {Path(args.path).name}", env_kwargs
        )
    if args.gif:
        write_gif(args.env, policy, args.seed, Path(args.gif), env_kwargs)
    return summary


if __name__ == "__main__":
    main()
