"""Steps per second of each wmr_gym env beside CartPole-v1, measured in the same run.

    python -m benchmarks.step_rate [--steps 3000] [--rounds 5] [--vector-n 1 16 64 256]
        [--numpy] [--json PATH]

Each round times ``--steps`` steps of every single env (gym.make with its default wrappers,
seeded random actions at 0.3 of full torque, resets included) and ``--vector-steps`` steps of
every native vector env (gym.make_vec(..., vectorization_mode="vector_entry_point"), with
sensors, rewards and autoreset) at each N of ``--vector-n``, beside CartPole-v1's own native
vector env at the same N, in turn, so that a noisy shared machine slows all of them alike. The
tables report medians over rounds: single-env step time and its ratio to CartPole's, and vector
env-steps/s (N sub-env steps per vector step) with the ratio of CartPole's to ours.

With numba installed (``pip install wmr-gym[fast]``) the plant's sub-step and the geometry
queries run compiled (:mod:`wmr_gym._kernels`); ``--numpy`` adds a row per env with them
switched off (the NumPy/Python paths that run without numba), timed in the same rounds. The
kernels are compiled before the first round, so no round pays for it.
"""

from __future__ import annotations

import argparse
import json
import platform
import statistics
import time
from contextlib import contextmanager
from typing import Any

import gymnasium as gym

import wmr_gym
from wmr_gym import _kernels


@contextmanager
def kernels(on: bool):
    """The compiled loops on (if numba is installed) or off, for the code inside."""
    before = _kernels.NUMBA
    _kernels.NUMBA = before and on
    try:
        yield
    finally:
        _kernels.NUMBA = before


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


def time_vector_steps(
    env_id: str, n: int, steps: int, seed: int = 0, **kwargs
) -> tuple[float, float]:
    """Env-steps per second of the native vector env of ``n`` sub-envs over ``steps`` steps:
    by the wall clock, and by this process's CPU time (less sensitive to other jobs on a shared
    machine, though not immune: they share caches and cores)."""
    venv = gym.make_vec(env_id, num_envs=n, vectorization_mode="vector_entry_point", **kwargs)
    venv.reset(seed=seed)
    venv.action_space.seed(seed)
    actions = [venv.action_space.sample() for _ in range(steps)]
    if isinstance(venv.single_action_space, gym.spaces.Box):
        actions = [0.3 * a for a in actions]
    t0, c0 = time.perf_counter(), time.process_time()
    for a in actions:
        venv.step(a)
    dt, cpu = time.perf_counter() - t0, time.process_time() - c0
    venv.close()
    return n * steps / dt, n * steps / max(cpu, 1e-9)


def main(argv: list[str] | None = None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--steps", type=int, default=3000)
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--vector-n", type=int, nargs="*", default=[1, 16, 64, 256])
    ap.add_argument("--vector-steps", type=int, default=100, help="vector steps per round")
    ap.add_argument(
        "--numpy", action="store_true", help="also time each env without the compiled loops"
    )
    ap.add_argument("--json", type=str, default=None, help="write the results here")
    args = ap.parse_args(argv)
    if args.steps < 1 or args.rounds < 1 or args.vector_steps < 1:
        ap.error(
            f"--steps, --rounds and --vector-steps must be >= 1, got {args.steps}, "
            f"{args.rounds}, {args.vector_steps}"
        )
    if any(n < 1 for n in args.vector_n):
        ap.error(f"--vector-n must be positive, got {args.vector_n}")
    from wmr_gym.agents.common import check_output_file

    if args.json and (problem := check_output_file(args.json, "--json")):
        ap.error(problem)  # before the rounds, not after them
    # (label, env id, kwargs, compiled loops on): the defaults, and each env with a coarser
    # physics step (4 sub-steps per control step instead of 5: the coarsest the contact check
    # accepts at the 0.05 s control step), the knob that trades accuracy for speed; with
    # --numpy, each default env again without the compiled loops
    variants = [("", True)] + ([(" (NumPy)", False)] if args.numpy and _kernels.NUMBA else [])
    configs: list[tuple[str, str, dict[str, Any], bool]] = [
        ("CartPole-v1", "CartPole-v1", {}, True)
    ]
    for env_id in wmr_gym.ENV_IDS:
        configs += [(env_id + tag, env_id, {}, on) for tag, on in variants]
        configs.append((f"{env_id} (physics_dt=0.0125)", env_id, {"physics_dt": 0.0125}, True))
    ids = [c[0] for c in configs]
    samples: dict[str, list[float]] = {i: [] for i in ids}
    vec_cfg = [("CartPole-v1", "CartPole-v1", True)] + [
        (env_id + tag, env_id, on) for env_id in wmr_gym.ENV_IDS for tag, on in variants
    ]
    vec_ids = [c[0] for c in vec_cfg]
    vec: dict[tuple[str, int], list[float]] = {(e, n): [] for e in vec_ids for n in args.vector_n}
    vec_cpu: dict[tuple[str, int], list[float]] = {k: [] for k in vec}
    if _kernels.NUMBA:  # compile before timing
        _kernels.plant_substep()
        for env_id in wmr_gym.ENV_IDS:
            time_steps(env_id, 20)
            time_vector_steps(env_id, 2, 5)  # (compile and load the kernels)
    for _ in range(args.rounds):
        for label, env_id, kw, on in configs:
            with kernels(on):
                samples[label].append(time_steps(env_id, args.steps, **kw))
        for n in args.vector_n:
            for label, env_id, on in vec_cfg:
                with kernels(on):
                    wall, cpu = time_vector_steps(env_id, n, args.vector_steps)
                    vec[(label, n)].append(wall)
                    vec_cpu[(label, n)].append(cpu)
    med = {i: statistics.median(v) for i, v in samples.items()}
    base = med["CartPole-v1"]
    print(
        f"machine: {platform.machine()}, {platform.processor() or 'cpu'}, "
        f"python {platform.python_version()}, {args.rounds} rounds x {args.steps} steps, "
        f"compiled loops (numba): {'on' if _kernels.NUMBA else 'off (not installed)'}"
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
    vrows = []
    if args.vector_n:
        print()
        print(f"native vector envs, {args.vector_steps} vector steps per round:")
        print("| env | N | median env-steps/s | CartPole's / ours | by CPU time |")
        print("|---|---|---|---|---|")
        for n in args.vector_n:
            cart = statistics.median(vec[("CartPole-v1", n)])
            for env_id in vec_ids:
                rate = statistics.median(vec[(env_id, n)])
                rate_cpu = statistics.median(vec_cpu[(env_id, n)])
                vrows.append(
                    {
                        "env": env_id,
                        "num_envs": n,
                        "median_env_steps_per_s": rate,
                        "cartpole_over_ours": cart / rate,
                        "rounds_env_steps_per_s": vec[(env_id, n)],
                        "median_env_steps_per_cpu_s": rate_cpu,
                    }
                )
                print(f"| {env_id} | {n} | {rate:,.0f} | {cart / rate:.1f} | {rate_cpu:,.0f} |")
    out = {
        "machine": platform.platform(),
        "numba": _kernels.NUMBA,
        "rounds": args.rounds,
        "steps": args.steps,
        "vector_steps": args.vector_steps,
        "results": rows,
        "vector_results": vrows,
    }
    if args.json:
        with open(args.json, "w") as f:
            json.dump(out, f, indent=2)
    return out


if __name__ == "__main__":
    main()
