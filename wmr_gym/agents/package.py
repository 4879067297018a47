"""Ship a trained run as a pretrained policy, with its provenance and its evaluation.

    python -m agents.package RUN_DIR [--which final|best] [--episodes 100] [--seed 1000]

Copies the run's model to ``wmr_gym/pretrained/<env>.zip`` and its VecNormalize statistics to
``<env>.vecnormalize.npz`` (plain arrays, no pickle: :mod:`agents.normalization`), evaluates it
with :mod:`agents.evaluate` over ``--episodes`` seeded episodes (seeds ``seed ..``, disjoint
from the training and evaluation-callback seeds), writes ``<env>.json`` (the exact training
command, seed, timesteps, wall time, throughput, and the evaluation summary) and regenerates
``wmr_gym/pretrained/README.md`` from every such file.
"""

from __future__ import annotations

import argparse
import json
import re
import shutil
from pathlib import Path

from .common import PRETRAINED_DIR, int_at_least, machine
from .evaluate import main as evaluate_main
from .normalization import StatisticsError, describe_candidates, find_stats, load_stats, save_npz


def render_readme(directory: Path) -> str:
    lines = [
        "# Pretrained PPO policies",
        "",
        "Written by `python -m agents.package RUN_DIR` from a run of `agents.train`; each row is",
        "that script's record of the run (`<env>.json`), evaluated by `agents.evaluate` on seeded",
        "episodes disjoint from the training seeds. Load one with",
        "`wmr_gym.pretrained.load_pretrained('<env>')` (needs the `[train]` extra; the VecNormalize",
        "statistics beside it, `<env>.vecnormalize.npz`, plain arrays read without unpickling, are",
        "loaded too), or compare it with `wmr-gym benchmark`.",
        "",
        "| env | success rate (95% CI) | episodes (seeds) | model at timestep | run: timesteps, "
        "wall time, timesteps/s | seed | machine |",
        "|---|---|---|---|---|---|---|",
    ]
    cmds = []
    for f in sorted(directory.glob("*.json")):
        rec = json.loads(f.read_text())
        ev = rec["evaluation"]
        lines.append(
            f"| {rec['env']} | {100 * ev['success_rate']:.0f}% "
            f"(+/- {100 * (ev['success_rate_ci95'] or 0):.0f}) | {ev['episodes']} "
            f"({rec['eval_seed']}..{rec['eval_seed'] + ev['episodes'] - 1}) | "
            f"{rec.get('model_timesteps', rec['num_timesteps']):,} | {rec['num_timesteps']:,}, "
            f"{rec['wall_time_s'] / 60:.1f} min, {rec['timesteps_per_s']:.0f} | {rec['seed']} | "
            f"{rec['machine']} |"
        )
        how = (
            "behaviour cloning of the env's classical controller (agents/bc.py), then PPO"
            if "--bc-transitions" in rec["command"]
            else "PPO from scratch"
        )
        cmds.append(f"* {rec['env']} ({rec['which']} model of the run; {how}): `{rec['command']}`")
    lines += ["", "Training commands, exactly as run:", "", *cmds, ""]
    notes = directory / "NOTES.md"
    if notes.is_file():  # hand-written context that the records cannot carry
        lines += [notes.read_text()]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("run_dir")
    ap.add_argument("--which", choices=["final", "best"], default="final")
    ap.add_argument("--episodes", type=int_at_least(1), default=100)
    ap.add_argument("--seed", type=int_at_least(0), default=1000)
    ap.add_argument("--dest", default=str(PRETRAINED_DIR))
    args = ap.parse_args(argv)
    run = Path(args.run_dir)
    summary = json.loads((run / "train_summary.json").read_text())
    env_id = summary["env"]
    model = run / (f"{env_id}.zip" if args.which == "final" else "best_model.zip")
    if not model.is_file():
        raise SystemExit(f"error: model {model} does not exist")
    stats_path = find_stats(model, env_id)
    if stats_path is None:
        raise SystemExit(
            f"error: no normalisation statistics for {model}: looked for "
            f"{describe_candidates(model, env_id)}"
        )
    try:
        stats = load_stats(stats_path)
    except StatisticsError as e:
        raise SystemExit(f"error: {e}") from None
    # the command as run: <run>/<env>/command.txt (rl-zoo3's layout) or <run>/command.txt
    # (older runs); looked up before anything is copied, so a failure leaves dest as it was
    commands = [p for p in (run / env_id / "command.txt", run / "command.txt") if p.is_file()]
    if not commands:
        raise SystemExit(f"error: run {run} has no {env_id}/command.txt or command.txt")
    command = commands[0].read_text().strip()
    dest = Path(args.dest)
    dest.mkdir(parents=True, exist_ok=True)
    shutil.copyfile(model, dest / f"{env_id}.zip")
    save_npz(stats, dest / f"{env_id}.vecnormalize.npz")
    model_steps = summary["num_timesteps"]
    if args.which == "best":  # the evaluation callback's pick: its best mean reward
        import numpy as np

        d = np.load(run / "eval" / "evaluations.npz")
        model_steps = int(d["timesteps"][int(np.argmax(d["results"].mean(axis=1)))])
    ev = evaluate_main(
        [
            str(dest / f"{env_id}.zip"),
            "--env",
            env_id,
            "--episodes",
            str(args.episodes),
            "--seed",
            str(args.seed),
        ]
    )
    rec = {
        "env": env_id,
        "which": args.which,
        # older runs recorded the interpreter's full path; the command is the same with `python`
        "command": re.sub(r"^\S*/python[0-9.]*\s", "python ", command),
        "demonstrations": bool(summary.get("behaviour_cloning")),
        "seed": summary["seed"],
        "num_timesteps": summary["num_timesteps"],
        "model_timesteps": model_steps,
        "wall_time_s": summary["wall_time_s"],
        "timesteps_per_s": summary["timesteps_per_s"],
        "n_envs": summary["n_envs"],
        "machine": machine(),
        "eval_seed": args.seed,
        "evaluation": {k: v for k, v in ev.items() if not isinstance(v, (list, dict))},
    }
    (dest / f"{env_id}.json").write_text(json.dumps(rec, indent=2))
    (dest / "README.md").write_text(render_readme(dest))
    return rec


if __name__ == "__main__":
    main()
