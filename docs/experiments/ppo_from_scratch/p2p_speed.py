"""Point-to-pose speed of a PPO model, as the benchmark scores it, and where the time goes.

    python docs/experiments/ppo_from_scratch/p2p_speed.py MODEL.zip [--phases] [--bounds FILE]

Prints success on the held-out seeds 1000..1099 (time to the goal, final error) and, on the
benchmark's seeds 0..19, the time to the goal over each episode's task bound (mean, median,
fastest). The bounds are read from a benchmark's episodes (``--bounds``, default the committed
docs/compare/episodes.json; its point-to-pose rows, any version: they draw the same episodes):
they depend on the seed's start and goal (and, since 0.7.0, the tolerance), not on the
controller. Session 7's figures used 0.6.0's file (``git show dcbaeac:docs/compare/episodes.json``,
the exact-pose bound) so that they compare with session 6's. ``--phases`` adds, per
benchmark seed, when the robot first came within 0.3 m and 0.15 m of the goal (in units of the
bound), whether it backed up (v < -0.5 m/s), and when the episode succeeded.
"""

import argparse
import json
from pathlib import Path

import gymnasium as gym
import numpy as np

from wmr_gym.agents.policy import load_policy
from wmr_gym.evaluation import run_episode

ENV = "WMRPointToPose-v3"
EPISODES = Path(__file__).resolve().parents[3] / "docs" / "compare" / "episodes.json"

ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
ap.add_argument("model")
ap.add_argument("--phases", action="store_true")
ap.add_argument("--bounds", type=Path, default=EPISODES)
args = ap.parse_args()
bound = {
    e["seed"]: e["task_bound_s"]
    for e in json.loads(args.bounds.read_text())
    if e["env"].startswith("WMRPointToPose-v") and e["controller"] == "baseline"
}
env = gym.make(ENV)
pol = load_policy(args.model, env=env)
ratios = [
    r.time_to_goal_s / bound[s] for s in range(20) if (r := run_episode(env, pol, s)).success
]
held = [run_episode(env, pol, s) for s in range(1000, 1100)]
ok = [r for r in held if r.success]
print(
    f"{args.model}: benchmark seeds {len(ratios)}/20, time / task bound mean "
    f"{np.mean(ratios):.2f} median {np.median(ratios):.2f} fastest {np.min(ratios):.2f} | "
    f"held-out {len(ok)}/100, {np.mean([r.time_to_goal_s for r in ok]):.2f} s to the goal, "
    f"final error {100 * np.mean([r.final_position_error_m for r in held]):.1f} cm"
)
if args.phases:
    for seed in range(20):
        obs, info = env.reset(seed=seed)
        t, t3, t15, back, state = 0.0, None, None, False, None
        while True:
            a, state = pol.predict(obs, state=state, deterministic=True)
            obs, _, term, trunc, info = env.step(a)
            t += 0.05
            d = float(info["position_error_m"])
            back |= bool(obs[5] < -0.5)  # the speed field, m/s
            t3 = t if t3 is None and d < 0.3 else t3
            t15 = t if t15 is None and d < 0.15 else t15
            if term or trunc:
                break
        b = bound[seed]
        x = lambda v: f"{v / b:4.2f}x" if v else "  -  "  # noqa: E731
        end = x(t) if info["is_success"] else "failed"
        print(f"seed {seed:2d} bound {b:.2f} s backs up {back!s:5} 0.3 m at {x(t3)} "
              f"0.15 m at {x(t15)} success at {end}")  # fmt: skip
