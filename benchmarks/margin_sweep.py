"""Choose the time-optimal baseline's torque and grip margin by a sweep.

    python -m benchmarks.margin_sweep [--margins 0.85 0.9 0.95] [--seed 1000]
        [--episodes 10] [--json docs/compare/margin_sweep.json]

For each margin, :class:`~wmr_gym.controllers.TimeOptimalPointToPose` runs on
``WMRPointToPose-v1`` over held-out seeds (default 1000.., not the benchmark's 0..19), on the
nominal env and with domain randomisation (mass, inertia, friction, wheel radii: the plant
differs from the model the plan was made with, which is what the margin is for). Per margin
and condition it prints the success rate, the *strict* success rate (success with a final error
<= 3 cm and 2 deg), and the mean time over the episode's task bound (computed with the env's
drawn parameters). The chosen margin (:func:`choose`) is the largest (fastest) whose strict
success rate is >= 95% on the nominal env and whose success rate is >= 95% randomised;
:data:`wmr_gym.controllers.time_optimal.DEFAULT_MARGIN` holds it.
"""

from __future__ import annotations

import argparse
import json
import math
import platform
import time
from pathlib import Path

import gymnasium as gym
import numpy as np

import wmr_gym  # noqa: F401  (registers the envs)
from wmr_gym.controllers import TimeOptimalPointToPose
from wmr_gym.evaluation import run_episode
from wmr_gym.trajectories import task_bound

CONDITIONS = {"nominal": {}, "randomized": {"domain_randomization": True}}


def strict(rec) -> bool:
    return bool(
        rec.success and rec.final_position_error_m <= 0.03 and abs(rec.final_heading_error_deg) <= 2
    )


RULE = "largest margin with strict success >= 95% nominal and success >= 95% randomized"


def choose(rows: list[dict]) -> float | None:
    """The chosen margin: the largest (fastest) whose strict success rate is >= 95% on the
    nominal env and whose success rate is >= 95% with domain randomisation. (Randomised, the
    final error is dominated by dead reckoning, which cannot see the wheel-radius draw: a few
    cm over a few m whatever the margin, so the strict rate does not measure the margin there.)
    """
    ok = []
    for m in sorted({r["margin"] for r in rows}):
        nom = [r for r in rows if r["margin"] == m and r["condition"] == "nominal"]
        rnd = [r for r in rows if r["margin"] == m and r["condition"] == "randomized"]
        if all(r["strict_success_rate"] >= 0.95 for r in nom) and all(
            r["success_rate"] >= 0.95 for r in rnd
        ):
            ok.append(m)
    return max(ok) if ok else None


def main(argv: list[str] | None = None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--margins", type=float, nargs="+", default=[0.85, 0.9, 0.95])
    ap.add_argument("--seed", type=int, default=1000)
    ap.add_argument("--episodes", type=int, default=10)
    ap.add_argument("--json", default=None, help="write the table here")
    args = ap.parse_args(argv)
    for m in args.margins:
        if not 0 < m <= 1:
            ap.error(f"--margins must be in (0, 1], got {m}")
    if args.episodes < 1:
        ap.error("--episodes must be >= 1")
    seeds = [args.seed + i for i in range(args.episodes)]
    t0 = time.perf_counter()
    rows = []
    for cond, kwargs in CONDITIONS.items():
        env = gym.make("WMRPointToPose-v1", **kwargs)
        bounds = {}
        for s in seeds:
            _, info = env.reset(seed=s)
            bounds[s] = task_bound(env.unwrapped.params, info["pose"], info["goal"]).time_s
        for m in args.margins:
            recs = [
                run_episode(env, TimeOptimalPointToPose.from_env(env, margin=m), s) for s in seeds
            ]
            ratios = [r.time_to_goal_s / bounds[r.seed] for r in recs if r.success]
            rows.append(
                {
                    "condition": cond,
                    "margin": m,
                    "episodes": len(recs),
                    "success_rate": float(np.mean([r.success for r in recs])),
                    "strict_success_rate": float(np.mean([strict(r) for r in recs])),
                    "time_ratio_task_bound": float(np.mean(ratios)) if ratios else math.nan,
                    "time_ratio_task_bound_max": float(np.max(ratios)) if ratios else math.nan,
                    "final_position_error_m_max": float(
                        max(r.final_position_error_m for r in recs)
                    ),
                    "final_heading_error_deg_max": float(
                        max(abs(r.final_heading_error_deg) for r in recs)
                    ),
                }
            )
            print(
                f"{cond:10s} margin {m:.2f}: success {rows[-1]['success_rate']:.0%}, strict "
                f"{rows[-1]['strict_success_rate']:.0%}, x task bound "
                f"{rows[-1]['time_ratio_task_bound']:.3f} (max "
                f"{rows[-1]['time_ratio_task_bound_max']:.3f})",
                flush=True,
            )
        env.close()
    chosen = choose(rows)
    elapsed = time.perf_counter() - t0
    print(
        f"\nchosen margin: {chosen} ({RULE}); "
        f"seeds {seeds[0]}..{seeds[-1]}; {platform.machine()}, Python "
        f"{platform.python_version()}; {elapsed:.0f} s"
    )
    out = {"seeds": seeds, "rows": rows, "chosen_margin": chosen, "rule": RULE}
    out["elapsed_s"] = elapsed
    if args.json:
        Path(args.json).parent.mkdir(parents=True, exist_ok=True)
        Path(args.json).write_text(json.dumps(out, indent=2))
    return out


if __name__ == "__main__":
    main()
