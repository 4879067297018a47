"""Steps per second of each wmr_gym env beside CartPole-v1, measured in the same run.

    python -m benchmarks.step_rate [--steps 3000] [--rounds 5] [--json PATH]

Each round times ``--steps`` steps of every env (gym.make with its default wrappers, seeded
random actions, resets included) in turn, so that a noisy shared machine slows all of them alike;
the table reports the median over rounds and the ratio of each env's step time to CartPole's.
"""

from __future__ import annotations

import argparse
import json
import platform
import statistics
import time

import gymnasium as gym

import wmr_gym


def time_steps(env_id: str, steps: int, seed: int = 0, **kwargs) -> float:
    """Seconds per step over ``steps`` steps (resets included)."""
    env = gym.make(env_id, **kwargs)
    env.reset(seed=seed)
    env.action_space.seed(seed)
    actions = [env.action_space.sample() for _ in range(steps)]
    if isinstance(env.action_space, gym.spaces.Box):
        actions = [0.3 * a for a in actions]  # moderate torques: the robot stays on the floor
    t0 = time.perf_counter()
    for a in actions:
        _, _, term, trunc, _ = env.step(a)
        if term or trunc:
            env.reset()
    dt = time.perf_counter() - t0
    env.close()
    return dt / steps


def main(argv: list[str] | None = None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--steps", type=int, default=3000)
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--json", type=str, default=None, help="write the results here")
    args = ap.parse_args(argv)
    if args.steps < 1 or args.rounds < 1:
        ap.error(f"--steps and --rounds must be >= 1, got {args.steps}, {args.rounds}")
    # (label, env id, kwargs): the defaults, and each env with a coarser physics step (2
    # sub-steps per control step instead of 5), the knob that trades accuracy for speed
    configs = [("CartPole-v1", "CartPole-v1", {})]
    for env_id in wmr_gym.ENV_IDS:
        configs.append((env_id, env_id, {}))
        configs.append((f"{env_id} (physics_dt=0.025)", env_id, {"physics_dt": 0.025}))
    ids = [c[0] for c in configs]
    samples: dict[str, list[float]] = {i: [] for i in ids}
    for _ in range(args.rounds):
        for label, env_id, kw in configs:
            samples[label].append(time_steps(env_id, args.steps, **kw))
    med = {i: statistics.median(v) for i, v in samples.items()}
    base = med["CartPole-v1"]
    print(
        f"machine: {platform.machine()}, {platform.processor() or 'cpu'}, "
        f"python {platform.python_version()}, {args.rounds} rounds x {args.steps} steps"
    )
    print("| env | median step (us) | steps/s | x CartPole step time |")
    print("|---|---|---|---|")
    rows = []
    for env_id in ids:
        s = med[env_id]
        rows.append(
            {
                "env": env_id,
                "median_step_us": s * 1e6,
                "steps_per_s": 1 / s,
                "ratio_to_cartpole": s / base,
                "rounds_us": [x * 1e6 for x in samples[env_id]],
            }
        )
        print(f"| {env_id} | {s * 1e6:.1f} | {1 / s:,.0f} | {s / base:.1f} |")
    out = {
        "machine": platform.platform(),
        "rounds": args.rounds,
        "steps": args.steps,
        "results": rows,
    }
    if args.json:
        with open(args.json, "w") as f:
            json.dump(out, f, indent=2)
    return out


if __name__ == "__main__":
    main()
