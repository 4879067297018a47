"""From-scratch training over several seeds, each final policy evaluated on held-out seeds, and
the learning curves: the evidence that a hyperparameter file learns an env.

    python -m agents.seeds --env WMRWallFollow-v2 WMRPointToPose-v3 --seeds 0 1 2 \\
        [--algo ppo] [-f runs/seeds] [--out docs/seeds] [--episodes 100] [--eval-seed 1000]
        [--eval-freq 100000] [-n N] [--n-envs N] [-P] [-params KEY:VALUE ...]

For every env and seed, one ``agents.train`` run with the hyperparameter file's settings and no
demonstrations (``-f``/``<algo>``/``<env>_<k>``), then ``agents.evaluate`` of its final model on
``--episodes`` episodes seeded ``--eval-seed, --eval-seed + 1, ...`` (disjoint from the training
robots' seeds ``seed .. seed + n_envs - 1`` and the evaluation callback's ``seed + 10000 ..``).
Writes, in ``--out``: ``<algo>_<env>_seed<s>.json`` (the final model's evaluation: summary
and every episode; ``..._best.json`` the same for the run's ``best_model.zip``, the evaluation
callback's choice on its own seeds), ``<algo>_summary.json`` (per run: command, timesteps, wall time, throughput, held-out
success and the evaluation's summary; per env: mean, lowest and highest success over the seeds),
and ``<algo>_learning_curves.png`` / ``.json`` (:mod:`wmr_gym.agents.plot_curves`, one label per
env: mean over the seeds and a band from the lowest to the highest). Every output path is checked
before the first run; a run already in ``<algo>_summary.json`` is not repeated unless ``--force``
(an interrupted sweep resumes), and the summary is rewritten whole after every run.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import platform
import shlex
import sys
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from .common import check_output_dir, check_wmr_env, fail, int_at_least, machine, write_whole


def _machine() -> str:
    return f"{machine()}, Python {platform.python_version()}"


def main(argv: list[str] | None = None) -> dict[str, Any]:
    ap = argparse.ArgumentParser(
        prog="python -m wmr_gym.agents.seeds",
        description=__doc__,
        formatter_class=argparse.RawTextHelpFormatter,
    )
    ap.add_argument("--env", nargs="+", required=True, help="wmr_gym env ids")
    ap.add_argument("--seeds", nargs="+", type=int_at_least(0), default=[0, 1, 2])
    ap.add_argument("--algo", choices=("ppo", "sac"), default="ppo")
    ap.add_argument("-f", "--log-folder", default="runs/seeds")
    ap.add_argument("--out", default="docs/seeds", help="folder for the evaluations and curves")
    ap.add_argument("--episodes", type=int_at_least(1), default=100)
    ap.add_argument("--eval-seed", type=int_at_least(0), default=1000)
    ap.add_argument("--eval-freq", type=int_at_least(1), default=100_000)
    ap.add_argument("-n", "--n-timesteps", type=int_at_least(1), default=None)
    ap.add_argument("--n-envs", type=int_at_least(1), default=None)
    ap.add_argument("-P", "--progress", action="store_true", help="progress bars")
    ap.add_argument("-params", "--hyperparams", nargs="+", default=[], metavar="KEY:VALUE")
    ap.add_argument("--force", action="store_true", help="repeat runs already in the summary")
    args = ap.parse_args(argv)
    for env_id in args.env:
        problem = check_wmr_env(env_id)
        if problem:
            ap.error(problem)
    if len(set(args.seeds)) != len(args.seeds):
        ap.error(f"--seeds repeat: {args.seeds}")
    for flag, folder in (("-f", args.log_folder), ("--out", args.out)):
        problem = check_output_dir(folder, flag)
        if problem:
            ap.error(problem)
    from .evaluate import main as evaluate
    from .plot_curves import plot
    from .train import main as train

    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    summary_path = out / f"{args.algo}_summary.json"
    summary: dict[str, Any] = {"algo": args.algo, "machine": _machine(), "runs": [], "envs": {}}
    if summary_path.is_file():  # runs of other envs and seeds stay in it
        summary = json.loads(summary_path.read_text())
    done = set() if args.force else {(r["env"], r["seed"]) for r in summary["runs"]}
    for env_id in args.env:
        for seed in args.seeds:
            if (env_id, seed) in done:
                print(f"{env_id} seed {seed}: in {summary_path} already (--force repeats it)")
                continue
            cmd = ["--env", env_id, "--algo", args.algo, "--seed", str(seed)]
            cmd += ["-f", args.log_folder, "--eval-freq", str(args.eval_freq)]
            cmd += ["-P"] if args.progress else ["--no-progress"]
            if args.n_timesteps is not None:
                cmd += ["-n", str(args.n_timesteps)]
            if args.n_envs is not None:
                cmd += ["--n-envs", str(args.n_envs)]
            if args.hyperparams:
                cmd += ["-params", *args.hyperparams]
            run = train(cmd)
            if run["interrupted"]:
                fail(f"{env_id} seed {seed}: training interrupted; nothing recorded", 130)
            ev_path = out / f"{args.algo}_{env_id}_seed{seed}.json"
            held_out = ["--env", env_id, "--episodes", str(args.episodes)]
            held_out += ["--seed", str(args.eval_seed)]
            ev = evaluate([run["model"], *held_out, "--json", str(ev_path)])
            best = Path(run["run_dir"]) / "best_model.zip"
            best_path = out / f"{args.algo}_{env_id}_seed{seed}_best.json"
            ev_best = (
                evaluate([str(best), *held_out, "--json", str(best_path)])
                if best.is_file()
                else None
            )
            record = {
                "env": env_id,
                "seed": seed,
                "command": "python -m agents.train " + shlex.join(cmd),
                "run_dir": run["run_dir"],
                "num_timesteps": run["num_timesteps"],
                "wall_time_s": run["wall_time_s"],
                "timesteps_per_s": run["timesteps_per_s"],
                "demonstrations": bool(run["behaviour_cloning"]),
                "eval_seeds": [args.eval_seed, args.eval_seed + args.episodes - 1],
                "success_rate": ev["success_rate"],
                "evaluation": ev_path.name,
                "evaluation_summary": ev,
                # the evaluation callback's best model (chosen on its own seeds)
                "best_success_rate": None if ev_best is None else ev_best["success_rate"],
                "best_evaluation": None if ev_best is None else best_path.name,
                "best_evaluation_summary": ev_best,
            }
            summary = _record(summary_path, summary, record)
    with _locked(summary_path):  # (another sweep into --out may be writing them too)
        if summary_path.is_file():
            summary = json.loads(summary_path.read_text())
        data = out / f"{args.algo}_learning_curves.json"
        curves = _curves(summary, data)
        if curves:
            png = out / f"{args.algo}_learning_curves.png"
            plot(curves, png, f"{args.algo.upper()} from scratch ({summary['machine']})")
            write_whole(data, json.dumps({"curves": curves}, indent=1) + "\n")
            print(f"wrote {png} and {data}", file=sys.stderr)
    print(table(summary))
    for env_id, agg in summary["envs"].items():
        print(
            f"{env_id}: held-out success {100 * agg['success_mean']:.1f}% mean over "
            f"{agg['runs']} seeds (lowest {100 * agg['success_min']:.0f}%, highest "
            f"{100 * agg['success_max']:.0f}%), wall time {agg['wall_time_s_max'] / 60:.1f} min "
            f"at most"
            + (
                f"; best models {100 * agg['best_success_mean']:.1f}% mean, lowest "
                f"{100 * agg['best_success_min']:.0f}%"
                if agg.get("best_success_mean") is not None
                else ""
            )
        )
    return summary


def _curves(summary: dict[str, Any], data: Path) -> list[dict[str, Any]]:
    """The learning curve of every run in the summary: read from its run folder, or, where the
    folder is gone (another machine, a fresh clone), kept from the previous curves file
    ``data``, so that a sweep of one env does not drop the other envs' curves. A run with
    neither is left out, and said so."""
    from .plot_curves import read_run

    def args_of(command: str) -> tuple[str, ...]:  # "python -m [wmr_gym.]agents.train ARGS"
        return tuple(shlex.split(command.split("train ", 1)[-1]))

    # a run is its folder and its arguments: a fresh clone numbers its runs from 1 again, so a
    # folder name alone may be another run's
    kept: dict[tuple[str, tuple[str, ...]], dict[str, Any]] = {}
    if data.is_file():
        kept = {
            (c["run"], args_of(c["command"])): c for c in json.loads(data.read_text())["curves"]
        }
    curves = []
    for r in summary["runs"]:
        key = (r["run_dir"], args_of(r["command"]))
        fresh = read_run(Path(r["run_dir"]), r["env"]) if Path(r["run_dir"]).is_dir() else None
        if fresh is not None and args_of(fresh["command"]) == key[1]:
            curves.append(fresh)
        elif key in kept:
            curves.append(kept[key])
        else:
            print(
                f"{r['env']} seed {r['seed']}: no run folder {r['run_dir']} and no curve "
                f"in {data}: left out of the curves",
                file=sys.stderr,
            )
    return curves


def _record(summary_path: Path, summary: dict[str, Any], record: dict[str, Any]) -> dict[str, Any]:
    """Add one run to the summary file, written whole (a partial file, then renamed), under an
    exclusive lock, re-reading the file first: sweeps of other seeds into the same ``--out``
    may run at the same time (one per core), and none loses another's runs."""
    with _locked(summary_path):
        if summary_path.is_file():
            summary = json.loads(summary_path.read_text())
        key = (record["env"], record["seed"])
        summary["runs"] = [r for r in summary["runs"] if (r["env"], r["seed"]) != key]
        summary["runs"].append(record)
        _aggregate(summary)
        write_whole(summary_path, json.dumps(summary, indent=2, default=float) + "\n")
    return summary


@contextlib.contextmanager
def _locked(summary_path: Path) -> Iterator[None]:
    """An exclusive lock (``<summary>.lock`` beside it) over reading and writing the summary and
    the curves: sweeps of other seeds into the same ``--out`` wait for it."""
    import fcntl

    with open(summary_path.with_suffix(".json.lock"), "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        yield


def table(summary: dict[str, Any]) -> str:
    """The runs as a Markdown table (what the README quotes)."""

    def ev(e: dict[str, Any] | None) -> str:
        if e is None:
            return "-"
        t = e.get("time_to_goal_s")
        t_text = "-" if t is None or t != t else f"{t:.1f} s"
        return (
            f"{100 * e['success_rate']:.0f}% (+/- {100 * e['success_rate_ci95']:.0f}), "
            f"{100 * e['collision_rate']:.0f}% collisions, {t_text} to the goal"
        )

    lines = [
        "| env | seed | timesteps | wall time | timesteps/s | final model, held-out | "
        "best model, held-out |",
        "|---|---|---|---|---|---|---|",
    ]
    for r in summary["runs"]:
        lines.append(
            f"| {r['env']} | {r['seed']} | {r['num_timesteps']:,} | "
            f"{r['wall_time_s'] / 60:.1f} min | {r['timesteps_per_s']:,.0f} | "
            f"{ev(r['evaluation_summary'])} | {ev(r.get('best_evaluation_summary'))} |"
        )
    return "\n".join(lines)


def _aggregate(summary: dict[str, Any]) -> None:
    envs: dict[str, Any] = {}
    for env_id in sorted({r["env"] for r in summary["runs"]}):
        rows = [r for r in summary["runs"] if r["env"] == env_id]
        succ = [r["success_rate"] for r in rows]
        best = [r["best_success_rate"] for r in rows if r.get("best_success_rate") is not None]
        envs[env_id] = {
            "runs": len(rows),
            "seeds": [r["seed"] for r in rows],
            "success_mean": sum(succ) / len(succ),
            "success_min": min(succ),
            "success_max": max(succ),
            "wall_time_s_max": max(r["wall_time_s"] for r in rows),
            "best_success_mean": sum(best) / len(best) if best else None,
            "best_success_min": min(best) if best else None,
        }
    summary["envs"] = envs


if __name__ == "__main__":
    main()
