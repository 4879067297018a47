"""Ray RLlib PPO throughput at 1 and 2 env runners (agents.train_rllib's configuration):

    python -m benchmarks.rllib_rate [--env WMRWallFollow-v2] [--runners 1 2] [--iterations 3]
        [--total-envs 128] [--json out.json]

For each runner count, builds the PPO of ``agents.train_rllib`` (ppo.yml's batch of n_steps x
n_envs env steps per iteration, the native vector env in each runner, ``--total-envs`` robots
split over the runners), runs one warm-up iteration (actor start-up, first resets), then
``--iterations`` timed ones, and prints per runner count the timesteps/s of a whole iteration
(env steps sampled over the iteration's wall time: sampling and the PPO update, what training
gets): the median and the range over the timed iterations. (RLlib's own timers are moving
averages that carry the warm-up, so they are not used.) It prints the machine (CPUs, load average, Python, Ray) beside the table: on a shared machine
the figures move with the load.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import sys
import time
from typing import Any

from wmr_gym.agents.common import (
    check_output_file,
    check_wmr_env,
    fail,
    int_at_least,
    load_hyperparams,
)
from wmr_gym.agents.train_rllib import build_config, init_ray, set_log_std, translate_hyperparams


def measure(
    env_id: str, runners: int, total_envs: int, iterations: int, seed: int
) -> dict[str, Any]:
    """One runner count: warm-up, then ``iterations`` timed iterations."""
    hp = translate_hyperparams(load_hyperparams("ppo", env_id))
    per_runner = max(1, total_envs // runners)
    algo = build_config(
        env_id, hp, num_env_runners=runners, num_envs_per_env_runner=per_runner, seed=seed
    ).build_algo()
    try:
        set_log_std(algo, hp["log_std_init"])
        algo.train()  # warm-up
        rows = []
        for _ in range(iterations):
            t0 = time.perf_counter()
            result = algo.train()
            wall = time.perf_counter() - t0
            steps = int(result["env_runners"]["num_env_steps_sampled"])
            rows.append({"steps": steps, "wall_s": wall})
    finally:
        algo.stop()
    return {
        "runners": runners,
        "envs_per_runner": per_runner,
        "batch": hp["train_batch_size_per_learner"],
        "iterations": rows,
        "timesteps_per_s": statistics.median(rates := [r["steps"] / r["wall_s"] for r in rows]),
        "timesteps_per_s_range": (min(rates), max(rates)),
    }


def main(argv: list[str] | None = None) -> list[dict[str, Any]]:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--env", default="WMRWallFollow-v2")
    ap.add_argument("--runners", type=int_at_least(1), nargs="+", default=[1, 2])
    ap.add_argument("--iterations", type=int_at_least(1), default=3, help="timed, after warm-up")
    ap.add_argument("--total-envs", type=int_at_least(1), default=128)
    ap.add_argument("--seed", type=int_at_least(0), default=0)
    ap.add_argument("--num-threads", type=int_at_least(1), default=1, help="torch, the learner's")
    ap.add_argument("--address", default="local", help="Ray address (default: a new local Ray)")
    ap.add_argument("--json", default=None, help="write the results here")
    args = ap.parse_args(argv)
    if (err := check_wmr_env(args.env)) is not None:
        fail(err)
    if args.json and (err := check_output_file(args.json, "--json")) is not None:
        fail(err)
    import ray
    import torch

    torch.set_num_threads(args.num_threads)
    init_ray(args.address, max(args.runners) if args.address == "local" else None)
    machine = {
        "cpus": os.cpu_count(),
        "load_average_1_5_15": os.getloadavg(),
        "python": platform.python_version(),
        "ray": ray.__version__,
        "torch_threads": args.num_threads,
    }
    results = [
        measure(args.env, n, args.total_envs, args.iterations, args.seed) for n in args.runners
    ]
    machine["load_average_after"] = os.getloadavg()
    print(f"\nRay RLlib PPO on {args.env}, {args.iterations} timed iterations each (median):")
    print(f"machine: {machine}")
    print("runners  envs/runner  batch  timesteps/s (median)  range")
    for r in results:
        lo, hi = r["timesteps_per_s_range"]
        print(
            f"{r['runners']:7d}  {r['envs_per_runner']:11d}  {r['batch']:5d}  "
            f"{r['timesteps_per_s']:20.0f}  {lo:.0f}-{hi:.0f}"
        )
    if args.json:
        with open(args.json, "w") as f:
            json.dump({"env": args.env, "machine": machine, "results": results}, f, indent=2)
    return results


if __name__ == "__main__":
    main(sys.argv[1:])
