"""The pymunk plant against the analytic model: integration error and its order.

    python -m benchmarks.plant_accuracy [--seeds 0 1 2 3 5 6]

Random motor torques (uniform in +/-amp N m, both wheels, held ``hold`` s) for 10 s from rest on
an open floor; the plant (:class:`wmr_gym.plant.PymunkPlant`) against
:func:`wmr_gym.dynamics.rollout` (RK4, 100 steps per hold). Per case it prints the position and
heading errors after 10 s at the default ``physics_dt`` (0.01 s) and the largest position
error over the run at dt, dt/2 and dt/4, with the ratios of successive ones (second order:
0.25; first order: 0.5). Cases: the gentle +/-4 N m held 0.5 s and the hard +/-10 N m held
0.25 s (about the traction limit, 10.9 N m), each at 0 and 20 kg load. Seed 4 of the hard
case skids (its lateral demand exceeds the tyres' grip, 3 holds), where the no-slip model is
not the reference, so it is not among the default seeds. ``tests/test_plant.py`` checks the
bounds the README states.
"""

from __future__ import annotations

import argparse
import math
import os
import platform

import numpy as np

from wmr_gym.dynamics import rollout
from wmr_gym.params import THESIS_PARAMS
from wmr_gym.plant import PymunkPlant

#: hard-torque seeds without skid (seed 4 skids: the no-slip model is not its reference)
HARD_SEEDS = (0, 1, 2, 3, 5, 6)


def plant_vs_model(
    seed: int,
    dt: float,
    amp: float = 10.0,
    hold: float = 0.25,
    load: float = 0.0,
    substeps: int = 100,
) -> tuple[float, float, float]:
    """Errors of the plant against the analytic model (RK4, ``substeps`` per hold) after 10 s
    of random torques in [-amp, amp] N m held ``hold`` s (generator ``seed``): position (m)
    and heading (deg) after 10 s, and the largest position error (m) at the ends of the holds.
    ``ValueError`` if the plant skids (the no-slip model is then not its reference) or the
    robot does not move 0.1 m."""
    p = THESIS_PARAMS.replace(load_mass_kg=load)
    rng = np.random.default_rng(seed)
    tq = rng.uniform(-amp, amp, size=(round(10.0 / hold), 2))
    ref = rollout(p, tq, hold, substeps=substeps)
    plant = PymunkPlant(p, None, dt=dt)
    worst = 0.0
    x = y = th = 0.0
    for j, (t1, t2) in enumerate(tq):
        plant.step(t1, t2, round(hold / dt))
        if plant.skidding:
            raise ValueError(f"plant_vs_model: seed {seed} skids in hold {j} (amp {amp} N m)")
        x, y, th = plant.pose
        worst = max(worst, math.hypot(x - ref[j + 1, 0], y - ref[j + 1, 1]))
    if math.hypot(ref[-1, 0], ref[-1, 1]) <= 0.1:
        raise ValueError(f"plant_vs_model: seed {seed}: the robot did not move 0.1 m")
    end = math.hypot(x - ref[-1, 0], y - ref[-1, 1])
    return end, abs(math.degrees(th - ref[-1, 2])), worst


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seeds", type=int, nargs="+", default=list(HARD_SEEDS))
    ap.add_argument("--dt", type=float, default=0.01, help="physics step (s); also dt/2, dt/4")
    args = ap.parse_args(argv)
    print(
        f"# {platform.node()} {platform.processor() or platform.machine()}, "
        f"load average {os.getloadavg()[0]:.1f}, numba "
        f"{'on' if __import__('wmr_gym._kernels')._kernels.NUMBA else 'off'}"
    )
    dt = args.dt
    print(
        "case            load  seed  end cm   end deg  | max cm at dt, dt/2, dt/4"
        "           | ratios"
    )
    for name, amp, hold in (("+/-4 N m 0.5 s", 4.0, 0.5), ("+/-10 N m 0.25 s", 10.0, 0.25)):
        for load in (0.0, 20.0):
            for seed in args.seeds:
                runs = [plant_vs_model(seed, dt / k, amp, hold, load) for k in (1, 2, 4)]
                worst = [r[2] for r in runs]
                print(
                    f"{name:16s} {load:4.0f} {seed:5d}  {100 * runs[0][0]:.4f}  "
                    f"{runs[0][1]:.4f}  | {100 * worst[0]:.4f} {100 * worst[1]:.4f} "
                    f"{100 * worst[2]:.5f} | {worst[1] / worst[0]:.3f} {worst[2] / worst[1]:.3f}"
                )


if __name__ == "__main__":
    main()
