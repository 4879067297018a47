"""Reproduce the thesis's chapter 6 (SPEC 7) in the pymunk plant.

    python -m benchmarks.thesis [--out results/thesis] [--json PATH]

Point to pose, (0, 0, 0 deg) to (1.5 m, 7 m, 90 deg), no load and 20 kg: the reconstructed
reference (Hermite path, trapezoid with 0.5 s ramps over 17 s), its torque by inverse dynamics,
each scaling method (the thesis's rule, the feasible uniform eta, time-optimal with the tyres'
grip), and the baseline tracking it in the plant with sensor noise off (and, for comparison, at
the default noise). Wall following, cases 1 and 2: convergence of distance and heading.

Writes ``thesis.md`` (tables, with the thesis's own numbers beside ours), PNG figures like the
thesis's (speed profile, torque before and after scaling, paths, error convergence), and with
``--json`` a JSON file with ``point_to_pose`` and ``wall_follow`` record lists.
"""

from __future__ import annotations

import argparse
import json
import math
import platform
import sys
import time
from pathlib import Path
from typing import TYPE_CHECKING, Any, cast

import gymnasium as gym
import numpy as np

import wmr_gym  # noqa: F401
from wmr_gym.controllers import ThesisPointToPose, ThesisWallFollow, TimeOptimalPointToPose
from wmr_gym.envs.core import DEFAULT_CONTROL_DT
from wmr_gym.params import THESIS_PARAMS
from wmr_gym.trajectories import (
    peak_torque,
    reference_torques,
    thesis_eta_squared,
    thesis_reference,
    thesis_scaling,
    time_optimal_scaling,
    uniform_scaling,
)

if TYPE_CHECKING:
    from wmr_gym.envs.base import WMREnv
    from wmr_gym.trajectories import Reference

GOAL = (1.5, 7.0, math.pi / 2)
THESIS_REPORTED: dict[float, dict[str, Any]] = {  # SPEC 7; the "scaler" the thesis prints is eta^2
    0.0: {"peak": 35.84, "scaler": 0.84, "travel": 18.58, "error": (0.015, 0.005, 0.0)},
    20.0: {"peak": 40.92, "scaler": 0.73, "travel": None, "error": (-0.020, 0.011, 0.0)},
}
METHODS = ("thesis", "uniform", "time_optimal")
#: the hypothesis for the thesis's 35.84 N m (issue 13): a much shorter acceleration phase
HYPOTHESIS_ACCEL_S = 0.05


def _peak_unscaled(load: float, accel_s: float) -> float:
    params = THESIS_PARAMS.replace(load_mass_kg=load)
    return peak_torque(params, thesis_reference(duration_s=17.0, accel_time_s=accel_s))[0]


def acceleration_hypothesis() -> list[dict[str, Any]]:
    """Which acceleration phase reproduces the thesis's peak torque? Rows for the stated 0.5 s,
    the hypothesised 0.05 s, and the phase fitted (bisection) so that the no-load peak is the
    thesis's 35.84 N m; each at 0 and 20 kg with the thesis's rule (eta^2 = 30 / peak), the
    start acceleration the trapezoid demands, and the tyres' straight-line grip limit."""
    target = THESIS_REPORTED[0.0]["peak"]
    lo, hi = 0.01, 0.5  # the peak falls as the phase lengthens
    for _ in range(24):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if _peak_unscaled(0.0, mid) > target else (lo, mid)
    fitted = 0.5 * (lo + hi)
    rows = []
    for label, accel in (("stated", 0.5), ("hypothesis", HYPOTHESIS_ACCEL_S), ("fitted", fitted)):
        for load in (0.0, 20.0):
            params = THESIS_PARAMS.replace(load_mass_kg=load)
            ref = thesis_reference(duration_s=17.0, accel_time_s=accel)
            res = thesis_scaling(params, ref)
            half = 0.5 * params.weight_n  # the driven pair's share of the weight
            rows.append(
                {
                    "reading": label,
                    "accel_time_s": accel,
                    "load_kg": load,
                    "peak_torque_unscaled_nm": res.peak_torque_unscaled_nm,
                    "eta": res.eta,
                    "eta_squared": res.eta**2,
                    "travel_time_s": res.travel_time_s,
                    "start_accel_m_per_s2": ref.timing.v_max / accel,
                    "grip_accel_m_per_s2": params.tire_friction_coeff * half / params.total_mass_kg,
                    "thesis_peak_nm": THESIS_REPORTED[load]["peak"],
                    "thesis_scaler": THESIS_REPORTED[load]["scaler"],
                    "thesis_travel_s": THESIS_REPORTED[load]["travel"],
                }
            )
    return rows


def _scale(params, ref, method):
    if method == "thesis":
        return thesis_scaling(params, ref)
    if method == "uniform":
        return uniform_scaling(params, ref)
    return time_optimal_scaling(params, ref, grip=True, support=True)


def run_point_to_pose(load: float, method: str, realistic: bool, settle_s: float = 3.0):
    """Closed loop in the plant; returns (record of final errors, trajectory arrays).

    ``realistic``: default sensor noise plus the env's default domain randomisation (body mass
    and yaw inertia +/-10 %, friction +/-20 %, each wheel radius +/-0.5 %) which the
    controller's model does not know; otherwise noise and randomisation off.
    """
    params = THESIS_PARAMS.replace(load_mass_kg=load)
    case = "thesis" if load == 0 else "thesis_load"
    env = gym.make(
        "WMRPointToPose-v3",
        sensor_noise=1.0 if realistic else 0.0,
        domain_randomization=realistic,
        position_tolerance_m=1e-3,
        heading_tolerance_deg=0.01,
        max_episode_steps=100_000,
    )
    if method == "time_optimal":
        # the improved baseline, on the same (forward Hermite) path family: the plan retimed
        # within its torque/grip margin, interval-averaged feed-forward, hold on pose
        ctrl: Any = TimeOptimalPointToPose(params=params, families=("forward",), tangent_scale=1.0)
    else:
        ctrl = ThesisPointToPose(
            params=params, scaling=method, duration_s=17.0, accel_time_s=0.5, tangent_scale=1.0
        )  # the same path as the scaling table's
    obs, info = env.reset(seed=0, options={"case": case})
    state, true, est, tau, sat = None, [info["pose"]], [info["pose_estimate"]], [], 0
    steps = 0
    while True:
        a, state = ctrl.predict(obs, state)
        obs, _, term, trunc, info = env.step(a)
        steps += 1
        true.append(info["pose"])
        est.append(info["pose_estimate"])
        tau.append(info["motor_torque"])
        sat += bool(np.any(info["saturated"]))
        plan = state["plan"]
        travel = plan.duration if method == "time_optimal" else plan.travel_time_s
        if term or trunc or steps * cast("WMREnv", env.unwrapped).control_dt >= travel + settle_s:
            break
    x, y, th = info["pose"]
    rec = {
        "final_error_x_m": x - GOAL[0],
        "final_error_y_m": y - GOAL[1],
        "final_position_error_m": math.hypot(x - GOAL[0], y - GOAL[1]),
        "final_heading_error_deg": math.degrees(th - GOAL[2]),
        "peak_commanded_torque_nm": float(np.max(np.abs(tau))),
        "saturated_fraction": sat / steps,
        "tracked_plan_s": travel,
        "skidded": False,
    }
    return rec, {
        "true": np.array(true),
        "est": np.array(est),
        "tau": np.array(tau),
        "plan": state["plan"],
    }


WALL_FOLLOW_STEPS = 800  # at the default control rate (DEFAULT_CONTROL_DT), 40 s


def run_wall_follow(case: str, noise: float, n_steps: int = WALL_FOLLOW_STEPS):
    env = gym.make("WMRWallFollow-v2", sensor_noise=noise, max_episode_steps=n_steps)
    ctrl = ThesisWallFollow.from_env(env)
    obs, info = env.reset(seed=0, options={"case": case})
    d: list[float] | np.ndarray
    h: list[float] | np.ndarray
    state, d, h, poses = None, [], [], [info["pose"]]
    # Run on past the goal (success terminates the episode; the env keeps stepping) to show
    # convergence, for exactly n_steps: counted here, not read from `truncated`, because after
    # `terminated` a TimeLimit need not report it (rl-zoo3's patched TimeLimit, installed on
    # import of rl_zoo3, reports truncated=False once the episode is done).
    for _ in range(n_steps):
        a, state = ctrl.predict(obs, state)
        obs, _, _, _, info = env.step(a)
        d.append(info["distance_error_m"])
        h.append(math.degrees(info["heading_error_rad"]))
        poses.append(info["pose"])
        if info["collision"]:
            break
    dt = cast("WMREnv", env.unwrapped).control_dt
    d, h = np.array(d), np.array(h)
    inside = (np.abs(d) < 0.05) & (np.abs(h) < 2.0)
    # first time after which the errors stay inside the band
    settle = next((i for i in range(len(inside)) if inside[i:].all()), None)
    return {
        "case": case,
        "sensor_noise": noise,
        "final_distance_error_m": float(d[-1]),
        "final_heading_error_deg": float(h[-1]),
        "time_to_converge_s": None if settle is None else settle * dt,
        "collision": bool(info["collision"]),
    }, {"d": d, "h": h, "t": dt * np.arange(1, len(d) + 1), "poses": np.array(poses)}


def figures(out: Path, refs: dict, runs: dict, wf: dict) -> list[str]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = []
    colors = {
        "unscaled": "k",
        "thesis": "tab:blue",
        "uniform": "tab:orange",
        "time_optimal": "tab:green",
    }
    # speed profile and torque, no load
    fig, axes = plt.subplots(3, 1, figsize=(8, 9), sharex=False)
    for name, ref in refs.items():
        t = ref.grid(0.005)
        r = ref.sample(t)
        sol = reference_torques(THESIS_PARAMS, r)
        axes[0].plot(t, r["v"], color=colors[name], label=name)
        axes[1].plot(t, sol.tau_right, color=colors[name], label=f"{name} right")
        axes[2].plot(t, sol.tau_left, color=colors[name], label=f"{name} left")
    axes[0].set_ylabel("v (m/s)")
    axes[0].set_title("Speed profile before and after scaling (no load)")
    for ax, side in ((axes[1], "right"), (axes[2], "left")):
        ax.axhline(30, color="r", ls="--", lw=0.8)
        ax.axhline(-30, color="r", ls="--", lw=0.8)
        ax.set_ylabel(f"tau {side} (N m)")
    axes[2].set_xlabel("t (s)")
    axes[0].legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out / "speed_and_torque.png", dpi=110)
    plt.close(fig)
    names.append("speed_and_torque.png")
    # paths
    fig, ax = plt.subplots(figsize=(6, 7))
    any_ref = next(iter(refs.values()))
    s = np.linspace(0, any_ref.path.length, 300)
    g = any_ref.path.evaluate(s)
    ax.plot(g["x"], g["y"], "k--", lw=1, label="reference path")
    for (load, method), run in runs.items():
        if load == 0:
            ax.plot(
                run["true"][:, 0],
                run["true"][:, 1],
                color=colors[method],
                lw=1.5,
                label=f"{method}: true",
            )
            ax.plot(
                run["est"][:, 0],
                run["est"][:, 1],
                color=colors[method],
                lw=0.8,
                ls=":",
                label=f"{method}: dead-reckoned",
            )
    ax.plot(*GOAL[:2], "r*", ms=12, label="goal")
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.legend(fontsize=7)
    ax.set_title("Point to pose, no load, sensor noise off")
    fig.tight_layout()
    fig.savefig(out / "point_to_pose_paths.png", dpi=110)
    plt.close(fig)
    names.append("point_to_pose_paths.png")
    # wall following convergence
    fig, axes = plt.subplots(2, 2, figsize=(10, 6))
    for col, case in enumerate(("thesis_1", "thesis_2")):
        run = wf[case]
        axes[0, col].plot(run["t"], run["d"])
        axes[0, col].axhline(0, color="k", lw=0.5)
        axes[0, col].set_ylabel("distance error (m)")
        axes[0, col].set_title(f"wall following {case[-1]}")
        axes[1, col].plot(run["t"], run["h"])
        axes[1, col].axhline(0, color="k", lw=0.5)
        axes[1, col].set_ylabel("heading error (deg)")
        axes[1, col].set_xlabel("t (s)")
    fig.tight_layout()
    fig.savefig(out / "wall_follow_convergence.png", dpi=110)
    plt.close(fig)
    names.append("wall_follow_convergence.png")
    fig, ax = plt.subplots(figsize=(5, 7))
    ax.axvline(-1.0, color="k", lw=3, label="wall (x = -1)")
    ax.axvline(0.0, color="g", ls="--", lw=1, label="reference line x = 0")
    for case in ("thesis_1", "thesis_2"):
        p = wf[case]["poses"]
        ax.plot(p[:, 0], p[:, 1], label=case)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out / "wall_follow_paths.png", dpi=110)
    plt.close(fig)
    names.append("wall_follow_paths.png")
    return names


def main(argv: list[str] | None = None) -> dict[str, Any]:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--out", default="results/thesis", help="directory for thesis.md and PNGs")
    ap.add_argument("--json", default=None, help="also write the records here")
    ap.add_argument("--no-figures", action="store_true")
    args = ap.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    refs: dict[str, Reference]
    p2p, runs, refs, fast = [], {}, {}, []
    jobs = [(load, m) for load in (0.0, 20.0) for m in METHODS]
    try:
        from tqdm import tqdm
    except ImportError:  # pragma: no cover

        def tqdm(x, **k):
            return x

    for load, method in tqdm(jobs, desc="point to pose", file=sys.stderr):
        params = THESIS_PARAMS.replace(load_mass_kg=load)
        ref = thesis_reference(duration_s=17.0, accel_time_s=0.5)
        res = _scale(params, ref, method)
        rec, run = run_point_to_pose(load, method, realistic=False)
        noisy, _ = run_point_to_pose(load, method, realistic=True)
        runs[(load, method)] = run
        if load == 0:
            refs.setdefault("unscaled", ref)
            refs[method] = res.reference
        p2p.append(
            {
                "load_kg": load,
                "method": method,
                "peak_torque_unscaled_nm": res.peak_torque_unscaled_nm,
                "eta": res.eta,
                "eta_squared": res.eta**2,
                "travel_time_s": res.travel_time_s,
                "peak_torque_scaled_nm": res.peak_torque_scaled_nm,
                "torque_violation_nm": res.violation_nm,
                **rec,
                "noisy_final_position_error_m": noisy["final_position_error_m"],
                "noisy_final_heading_error_deg": noisy["final_heading_error_deg"],
            }
        )
    # a reference fast enough that scaling must slow it down: where the eta^2 rule fails
    for load in (0.0, 20.0):
        params = THESIS_PARAMS.replace(load_mass_kg=load)
        ref = thesis_reference(duration_s=3.0, accel_time_s=0.5)
        for method in ("thesis", "uniform"):
            r = _scale(params, ref, method)
            fast.append(
                {
                    "load_kg": load,
                    "method": method,
                    "duration_s": 3.0,
                    "peak_torque_unscaled_nm": r.peak_torque_unscaled_nm,
                    "eta": r.eta,
                    "travel_time_s": r.travel_time_s,
                    "peak_torque_scaled_nm": r.peak_torque_scaled_nm,
                    "torque_violation_nm": r.violation_nm,
                }
            )
    wf_recs, wf_runs = [], {}
    for case in ("thesis_1", "thesis_2"):
        rec, run = run_wall_follow(case, 0.0)
        noisy, _ = run_wall_follow(case, 1.0)
        wf_runs[case] = run
        wf_recs.append(
            {
                **rec,
                "noisy_final_distance_error_m": noisy["final_distance_error_m"],
                "noisy_final_heading_error_deg": noisy["final_heading_error_deg"],
                "noisy_time_to_converge_s": noisy["time_to_converge_s"],
            }
        )
    arithmetic = {
        str(load): {
            "thesis_peak_nm": v["peak"],
            "eta_squared": thesis_eta_squared([v["peak"]], 30.0, -30.0),
            "travel_time_s": 17.0 / math.sqrt(thesis_eta_squared([v["peak"]], 30.0, -30.0)),
            "thesis_reports_scaler": v["scaler"],
            "thesis_reports_travel_s": v["travel"],
        }
        for load, v in THESIS_REPORTED.items()
    }
    hypothesis = acceleration_hypothesis()
    figs = [] if args.no_figures else figures(out, refs, runs, wf_runs)
    elapsed = time.perf_counter() - t0
    machine = f"{platform.machine()} {platform.system()}, Python {platform.python_version()}"
    md = render_markdown(p2p, fast, wf_recs, arithmetic, figs, machine, elapsed, hypothesis)
    (out / "thesis.md").write_text(md)
    print(md)
    result = {
        "point_to_pose": p2p,
        "fast_reference": fast,
        "wall_follow": wf_recs,
        "thesis_arithmetic": arithmetic,
        "acceleration_hypothesis": hypothesis,
        "machine": machine,
        "elapsed_s": elapsed,
    }
    if args.json:
        Path(args.json).write_text(json.dumps(result, indent=2))
    return result


def render_markdown(p2p, fast, wf, arithmetic, figs, machine, elapsed, hypothesis=()) -> str:
    L = ["# The thesis's chapter 6, reproduced", ""]
    L.append(
        f"`python -m benchmarks.thesis`, one deterministic run (seed 0) on {machine}, "
        f"{elapsed:.0f} s. Our path and speed profile are reconstructions (SPEC 7): the "
        "thesis's path shape and Fig. 6 profile are not in its text, so its peak torque "
        "cannot be reproduced to the digit."
    )
    L += [
        "",
        "## The thesis's arithmetic",
        "",
        "| load | thesis peak (N m) | eta^2 = 30/peak | 17 s / eta | thesis prints |",
        "|---|---|---|---|---|",
    ]
    for load, a in arithmetic.items():
        printed = f"scaler {a['thesis_reports_scaler']}" + (
            f", {a['thesis_reports_travel_s']} s" if a["thesis_reports_travel_s"] else ""
        )
        L.append(
            f"| {float(load):.0f} kg | {a['thesis_peak_nm']} | {a['eta_squared']:.3f} | "
            f"{a['travel_time_s']:.2f} s | {printed} |"
        )
    L += [
        "",
        "The scaler the thesis prints is eta^2: its own travel time 18.58 s follows only that way.",
        "",
        "## Which reference gives the thesis's 35.84 N m?",
        "",
        "The same path and 17 s trapezoid with three acceleration phases: the 0.5 s the thesis "
        "states, the 0.05 s hypothesis, and the phase fitted so that the no-load peak is "
        "35.84 N m; the thesis's rule (eta^2 = 30 / peak) applied to each.",
        "",
        "| reading | accel phase (s) | load | peak (N m) | eta | eta^2 | travel (s) | thesis: peak, "
        "scaler, travel | start accel (m/s^2) | tyre grip limit (m/s^2) |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for h in hypothesis:
        travel = f", {h['thesis_travel_s']} s" if h["thesis_travel_s"] else ""
        L.append(
            f"| {h['reading']} | {h['accel_time_s']:.4f} | {h['load_kg']:.0f} kg | "
            f"{h['peak_torque_unscaled_nm']:.2f} | {h['eta']:.3f} | {h['eta_squared']:.3f} | "
            f"{h['travel_time_s']:.2f} | {h['thesis_peak_nm']}, {h['thesis_scaler']}{travel} | "
            f"{h['start_accel_m_per_s2']:.2f} | {h['grip_accel_m_per_s2']:.2f} |"
        )
    L += [
        "",
        "Only a start phase of about 0.05 s brings the peak near the thesis's: its 35.84 N m "
        "needs a start acceleration more than twice what the tyres can transmit "
        "(mu g / 2 with mu = 0.8), so the thesis's reference is one no real robot of Table 1 "
        "could drive without spinning its wheels.",
        "",
        "## Point to pose: scaling and tracking in the plant",
        "",
        "| load | method | peak before (N m) | eta | eta^2 | travel (s) | peak after (N m) | "
        "over limit (N m) | final error x, y (m) | heading (deg) | saturated | noise + randomised "
        "plant: pos (m), heading (deg) |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in p2p:
        L.append(
            f"| {r['load_kg']:.0f} kg | {r['method']} | {r['peak_torque_unscaled_nm']:.2f} | "
            f"{r['eta']:.3f} | {r['eta_squared']:.3f} | {r['travel_time_s']:.2f} | "
            f"{r['peak_torque_scaled_nm']:.2f} | {r['torque_violation_nm']:.3f} | "
            f"{r['final_error_x_m']:+.3f}, {r['final_error_y_m']:+.3f} | "
            f"{r['final_heading_error_deg']:+.2f} | {100 * r['saturated_fraction']:.0f}% | "
            f"{r['noisy_final_position_error_m']:.3f}, {r['noisy_final_heading_error_deg']:+.2f} |"
        )
    L += [
        "",
        "The thesis: no load, peak 35.84 N m, scaler 0.84, 18.58 s, final error (0.015, "
        "0.005) m, 0 deg; 20 kg, peak 40.92 N m, scaler 0.73, error (-0.020, 0.011) m, 0 deg.",
        "",
        "Why ours differ. With Table 1's numbers a 123.6 kg robot on our 7.8 m reconstructed "
        "path at 17 s needs only a few N m at the motors (gear ratio 4, 0.18 m wheels), so "
        "every scaler here *speeds the run up* (eta > 1), where the thesis had to slow it "
        "down. Speeding up, viscous friction grows only by eta, so the thesis's eta^2 rule "
        "stays under the limit (conservative); slowing down it overshoots (next table). "
        "'time_optimal' is the phase-plane retiming under the torque limit *and* the tyres' "
        "lateral grip (without the grip constraint the plant would skid on the curve); its "
        "row is tracked by the improved baseline (`baseline:time_optimal`: the same forward "
        "path retimed within its torque/grip margin, "
        + ", ".join(
            f"{r['tracked_plan_s']:.2f} s at {r['load_kg']:.0f} kg"
            for r in p2p
            if r["method"] == "time_optimal"
        )
        + "; interval-averaged feed-forward and a final hold on position and heading), the "
        "thesis's rows by its own method. "
        "Final errors are measured 3 s after the reference ends, with noise and randomisation "
        "off (encoders still quantised, 2048 counts/rev); the last column repeats the run "
        "(seed 0) in a plant the controller's model does not match: the env's default domain "
        "randomisation (mass and yaw inertia +/-10 %, friction +/-20 %, wheel radii +/-0.5 %, "
        "which dead reckoning cannot see).",
        "",
        "## A reference the scaler must slow down (3 s instead of 17 s)",
        "",
        "| load | method | peak before (N m) | eta | travel (s) | peak after (N m) | over limit "
        "(N m) |",
        "|---|---|---|---|---|---|---|",
    ]
    for r in fast:
        L.append(
            f"| {r['load_kg']:.0f} kg | {r['method']} | {r['peak_torque_unscaled_nm']:.2f} | "
            f"{r['eta']:.4f} | {r['travel_time_s']:.3f} | {r['peak_torque_scaled_nm']:.3f} | "
            f"{r['torque_violation_nm']:.3f} |"
        )
    L += [
        "",
        "Here the thesis's rule (every torque term scaled by eta^2) leaves the re-checked "
        "torque above 30 N m, because the viscous term (xi_v = 40 kg/s) only scales by eta "
        "and Coulomb/rolling friction not at all; the feasible uniform eta does not.",
        "",
        "## Wall following",
        "",
        "| case | final distance error (m) | final heading error (deg) | converged (|e| < 5 cm, "
        "< 2 deg) after | noisy: distance (m), heading (deg), converged after |",
        "|---|---|---|---|---|",
    ]
    for r in wf:
        conv = "never" if r["time_to_converge_s"] is None else f"{r['time_to_converge_s']:.1f} s"
        nconv = (
            "never"
            if r["noisy_time_to_converge_s"] is None
            else f"{r['noisy_time_to_converge_s']:.1f} s"
        )
        L.append(
            f"| {r['case']} | {r['final_distance_error_m']:+.4f} | "
            f"{r['final_heading_error_deg']:+.3f} | {conv} | "
            f"{r['noisy_final_distance_error_m']:+.3f}, "
            f"{r['noisy_final_heading_error_deg']:+.2f}, {nconv} |"
        )
    L += [
        "",
        "The thesis reports that distance and heading errors go to zero in both cases; "
        "ours do too (case 2 starts facing away from the wall, so the controller first turns "
        f"to find it). Runs last {WALL_FOLLOW_STEPS * DEFAULT_CONTROL_DT:.0f} s "
        f"({WALL_FOLLOW_STEPS} steps).",
        "",
    ]
    for f in figs:
        L.append(f"![{f}]({f})")
    return "\n".join(L) + "\n"


if __name__ == "__main__":
    main()
