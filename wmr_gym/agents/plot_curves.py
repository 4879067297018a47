"""Learning curves of ``agents.train`` runs: evaluation success rate against timesteps and
against wall-clock time, and the evaluation's mean reward per step (each run's own reward, so
comparable only between runs of one reward), one line per run.

    python -m agents.plot_curves RUN_DIR[=LABEL] ... [--out docs/learning_curves.png]
        [--data docs/learning_curves.json]
    python -m agents.plot_curves --from-data docs/learning_curves.json --out ...

Reads each run's ``eval/evaluations.npz`` (the evaluation callback's success per episode at
each evaluation: ``successes``, ``timesteps``), the wall time of those evaluations from the
run's TensorBoard events (``eval/success_rate``; minutes since the run's first event) and the
run's ``command.txt`` and ``train_summary.json``. ``--data`` writes what was plotted (and where
it came from) as JSON, so that ``--from-data`` redraws the figure without the run folders.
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
    summary_path = run / "train_summary.json"
    summary = json.loads(summary_path.read_text()) if summary_path.is_file() else {}
    command = (run / "command.txt").read_text().strip() if (run / "command.txt").is_file() else ""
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
        "episodes_per_evaluation": int(succ.shape[1]),
        "wall_min": _wall_minutes(run, len(steps)),
    }


def plot(curves: list[dict[str, Any]], out: Path, title: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax1, ax2, ax3) = plt.subplots(1, 3, figsize=(14, 4.8))
    for c in curves:
        n = c["episodes_per_evaluation"]
        label = f"{c['label']} ({n} episodes per evaluation)"
        success = 100 * np.array(c["success_rate"])
        (line,) = ax1.plot(np.array(c["timesteps"]) / 1e3, success, "o-", ms=3, label=label)
        if c["wall_min"] is not None:
            ax2.plot(c["wall_min"], success, "o-", ms=3, color=line.get_color())
        ax3.plot(
            np.array(c["timesteps"]) / 1e3,
            c["reward_per_step"],
            "o-",
            ms=3,
            color=line.get_color(),
        )
    ax1.set_xlabel("environment timesteps (thousands)")
    ax2.set_xlabel("wall-clock time since the run's start (min, log scale)")
    ax2.set_xscale("log")
    ax3.set_xlabel("environment timesteps (thousands)")
    ax1.set_ylabel("evaluation success rate (%)")
    ax2.set_ylabel("evaluation success rate (%)")
    ax3.set_ylabel("evaluation mean reward per step\n(each run's own reward, -)")
    for ax in (ax1, ax2):
        ax.set_ylim(-3, 103)
    for ax in (ax1, ax2, ax3):
        ax.grid(alpha=0.3)
    fig.legend(loc="lower center", ncol=2, fontsize=8, frameon=False)
    fig.suptitle(title, fontsize=10)
    fig.tight_layout(rect=(0, 0.12, 1, 0.95))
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
