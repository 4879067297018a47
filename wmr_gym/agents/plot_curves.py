"""Learning curves of ``agents.train`` runs: evaluation success rate and mean episode return
against timesteps and against wall-clock time. Runs given the same label are seeds of one
setting: they are drawn as their mean with a band from the lowest to the highest seed.

    python -m agents.plot_curves RUN_DIR[=LABEL] ... [--out docs/learning_curves.png]
        [--data docs/learning_curves.json]
    python -m agents.plot_curves --from-data docs/learning_curves.json --out ...

Reads each run's ``eval/evaluations.npz`` (the evaluation callback's success and return per
episode at each evaluation: ``successes``, ``results``, ``timesteps``), the wall time of those
evaluations from the run's TensorBoard events (``eval/success_rate``; minutes since the run's
first event) and the run's ``command.txt`` and ``train_summary.json``. ``--data`` writes what
was plotted (and where it came from) as JSON, so that ``--from-data`` redraws the figure
without the run folders. Returns are each run's own reward (comparable only between runs of
one env and reward).
"""

from __future__ import annotations

import argparse
import glob
import json
import sys
from pathlib import Path
from typing import Any

import numpy as np

from .common import check_output_file, fail


def _wall_minutes(run: Path, n: int) -> list[float] | None:
    """Minutes since the run's first TensorBoard event at each of the ``n`` evaluations."""
    files = sorted(glob.glob(str(run / "tb" / "*" / "events.out.tfevents.*")))
    if not files:
        return None
    try:
        from tensorboard.backend.event_processing.event_accumulator import EventAccumulator
    except ImportError:  # pragma: no cover - tensorboard comes with SB3's extras here
        return None
    ea = EventAccumulator(files[-1])
    ea.Reload()
    scalars = ea.Tags().get("scalars", [])
    if "eval/success_rate" not in scalars:
        return None
    t0 = min(ea.Scalars(t)[0].wall_time for t in scalars)
    walls = [(e.wall_time - t0) / 60.0 for e in ea.Scalars("eval/success_rate")]
    return walls if len(walls) == n else None


def read_run(run: Path, label: str | None = None) -> dict[str, Any]:
    """One run's curve: ``timesteps``, ``success_rate`` (and its episodes), ``wall_min``."""
    path = run / "eval" / "evaluations.npz"
    if not path.is_file():
        fail(f"run {run}: no {path.relative_to(run)} (not an agents.train run with evaluations)")
    with np.load(path) as d:
        if "successes" not in d.files:
            fail(f"run {run}: {path} has no successes (the env reports no is_success)")
        steps, succ = d["timesteps"].astype(int), d["successes"].astype(float)
        per_step = d["results"].sum(axis=1) / np.maximum(d["ep_lengths"].sum(axis=1), 1)
        returns = d["results"].mean(axis=1)
    summary_path = run / "train_summary.json"
    summary = json.loads(summary_path.read_text()) if summary_path.is_file() else {}
    commands = [p for p in (run / "command.txt", *run.glob("*/command.txt")) if p.is_file()]
    command = commands[0].read_text().strip() if commands else ""
    return {
        "label": label or run.name,
        "run": str(run),
        "command": command,
        "env": summary.get("env", run.name.rsplit("_", 1)[0]),
        "interrupted": summary.get("interrupted"),
        "wall_time_s": summary.get("wall_time_s"),
        "timesteps": steps.tolist(),
        "success_rate": succ.mean(axis=1).tolist(),
        "reward_per_step": per_step.tolist(),
        "episode_return": returns.tolist(),
        "episodes_per_evaluation": int(succ.shape[1]),
        "wall_min": _wall_minutes(run, len(steps)),
    }


def _groups(curves: list[dict[str, Any]]) -> dict[str, list[dict[str, Any]]]:
    groups: dict[str, list[dict[str, Any]]] = {}
    for c in curves:
        groups.setdefault(c["label"], []).append(c)
    return groups


def plot(curves: list[dict[str, Any]], out: Path, title: str) -> None:
    """Success (%) and mean episode return against timesteps and wall time, one colour per
    label: the mean over its runs, and a band from the lowest to the highest run."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, 2, figsize=(12, 8.4))
    for k, (label, runs) in enumerate(_groups(curves).items()):
        n = min(len(c["timesteps"]) for c in runs)  # evaluations every run reached
        color = f"C{k % 10}"
        steps = np.array(runs[0]["timesteps"][:n]) / 1e6
        walls = [c["wall_min"][:n] for c in runs if c["wall_min"] is not None]
        wall = np.mean(walls, axis=0) if len(walls) == len(runs) else None
        eps = runs[0]["episodes_per_evaluation"]
        name = (
            f"{label}: {len(runs)} run{'s' if len(runs) > 1 else ''}, {eps} episodes per evaluation"
        )
        for row, key, scale in ((0, "success_rate", 100.0), (1, "episode_return", 1.0)):
            ys = scale * np.array([c.get(key, [np.nan] * n)[:n] for c in runs], dtype=float)
            mean = ys.mean(axis=0)
            for col, x in ((0, steps), (1, wall)):
                if x is None:
                    continue
                ax = axes[row, col]
                ax.plot(x, mean, "o-", ms=3, color=color, label=name if row == col == 0 else None)
                if len(runs) > 1:
                    ax.fill_between(x, ys.min(axis=0), ys.max(axis=0), color=color, alpha=0.2)
    for row in (0, 1):
        axes[row, 0].set_xlabel("environment timesteps (millions)")
        axes[row, 1].set_xlabel("wall-clock time since the run's start (min)")
    for col in (0, 1):
        axes[0, col].set_ylabel("evaluation success rate (%)")
        axes[0, col].set_ylim(-3, 103)
        axes[1, col].set_ylabel("evaluation mean episode return\n(each env's own reward, -)")
    for ax in axes.flat:
        ax.grid(alpha=0.3)
    fig.legend(loc="lower center", ncol=2, fontsize=8, frameon=False)
    fig.suptitle(title + "\nlines: mean over runs; bands: lowest to highest run", fontsize=10)
    fig.tight_layout(rect=(0, 0.07, 1, 0.95))
    fig.savefig(out, dpi=120)
    plt.close(fig)


def main(argv: list[str] | None = None) -> list[dict[str, Any]]:
    ap = argparse.ArgumentParser(
        prog="python -m wmr_gym.agents.plot_curves",
        description=__doc__,
        formatter_class=argparse.RawTextHelpFormatter,
    )
    ap.add_argument("runs", nargs="*", help="run folders of agents.train, optionally =LABEL")
    ap.add_argument("--out", default="docs/learning_curves.png")
    ap.add_argument("--data", default=None, help="also write the plotted curves as JSON here")
    ap.add_argument("--from-data", default=None, help="redraw from a --data JSON file")
    ap.add_argument(
        "--title",
        default="Evaluation success during training (the evaluation callback's seeds)",
    )
    args = ap.parse_args(argv)
    if bool(args.runs) == bool(args.from_data):
        ap.error("give run folders or --from-data, not both and not neither")
    for flag, value in (("--out", args.out), ("--data", args.data)):
        problem = check_output_file(value, flag) if value else None
        if problem:
            ap.error(problem)
    if args.from_data:
        curves = json.loads(Path(args.from_data).read_text())["curves"]
    else:
        curves = []
        for item in args.runs:
            path, _, label = item.partition("=")
            if not Path(path).is_dir():
                ap.error(f"run folder {path} does not exist")
            curves.append(read_run(Path(path), label or None))
    plot(curves, Path(args.out), args.title)
    if args.data:
        Path(args.data).write_text(json.dumps({"curves": curves}, indent=1) + "\n")
    print(f"wrote {args.out}" + (f" and {args.data}" if args.data else ""), file=sys.stderr)
    return curves


if __name__ == "__main__":
    main()
