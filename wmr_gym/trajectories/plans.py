"""Plans to a goal pose from the families a differential drive has, each retimed time-optimally,
and the task bound: the fastest of them.

A **plan** is a sequence of paths driven one after the other, each from rest to rest:

=========================  ===================================================================
``forward``                one Hermite path, driven forwards
``reverse``                one Hermite path, driven backwards
``turn_straight_turn``     turn on the spot to face the goal, straight line, turn to its heading
``turn_straight_turn_rev`` the same, backing up the straight line
``turn_then_path``         turn on the spot to face the goal, then a Hermite path to the pose
``turn_then_path_rev``     turn so the goal is straight behind, then a reversed Hermite path
``path_then_turn``         a Hermite path arriving along the line of sight, then turn on the spot
``path_then_turn_rev``     the same backwards
=========================  ===================================================================

Every path is retimed by :func:`~wmr_gym.trajectories.scaling.time_optimal_scaling` with the
exact velocity-dependent torque constraints (viscous, Coulomb and rolling friction, the load's
pitch coupling: the full inverse dynamics) and, by default, the tyres' lateral grip. Where the
phase-plane grid cannot resolve a path (the profile would stop inside it), the grid is refined
(x2, twice); a family that still fails is left out of the minimum and the bound records it as a
**fallback** (``TaskBound.fallback``), never as a NaN.

What the bound includes and excludes: see :func:`task_bound`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..params import RobotParams
from .reference import HermitePath, Reference, ReversedPath, SpinPath, TrapezoidTiming
from .scaling import ScalingResult, time_optimal_scaling

__all__ = [
    "FAMILIES",
    "Plan",
    "TaskBound",
    "plan_families",
    "base_family",
    "TANGENT_SCALES",
    "retime_path",
    "retime_plan",
    "task_bound",
    "wrap",
]

FAMILIES = (
    "forward",
    "reverse",
    "turn_straight_turn",
    "turn_straight_turn_rev",
    "turn_then_path",
    "turn_then_path_rev",
    "path_then_turn",
    "path_then_turn_rev",
)

#: phase-plane grid points per path kind (refined x2, twice, where the profile gets stuck)
GRID = {"hermite": 300, "reverse": 300, "spin": 120, "straight": 300}


def wrap(a: float) -> float:
    """Wrap an angle to [-pi, pi)."""
    return (a + math.pi) % (2 * math.pi) - math.pi


def _spin(x, y, th, to) -> list:
    d = wrap(to - th)
    return [SpinPath(x, y, th, d)] if abs(d) > 1e-9 else []


#: Hermite tangent lengths (x the chord) tried besides the smoothest one, per family: the
#: smoothest path (least peak curvature) is often not the fastest; a shorter tangent gives a
#: shorter path with its curvature near the ends, where the robot is slow anyway
#: (only for the one-path families, which give the bound on most episodes: each member costs
#: a phase-plane retiming per episode)
TANGENT_SCALES: dict[str, tuple[float, ...]] = {
    "forward": (0.5, 0.75, 1.0),
    "reverse": (0.5, 0.75, 1.0),
}


def base_family(name: str) -> str:
    """``forward@0.75`` -> ``forward`` (a family name with its tangent scale dropped)."""
    return name.split("@", 1)[0]


def _family_paths(fam, start, goal, k):
    """The paths of one family; ``k`` the Hermite tangent scale (None: the smoothest)."""
    x0, y0, th0 = start
    x1, y1, th1 = goal
    bearing = math.atan2(y1 - y0, x1 - x0)
    rev = fam.endswith("_rev") or fam == "reverse"
    face = bearing + math.pi if rev else bearing  # heading that faces (or backs to) the goal

    def mk(a, b):
        if k is None:
            return ReversedPath(a, b) if rev else HermitePath.smoothest(a, b)
        return ReversedPath(a, b, tangent_scale=k) if rev else HermitePath(a, b, tangent_scale=k)

    if fam in ("forward", "reverse"):
        return [mk((x0, y0, th0), (x1, y1, th0 + wrap(th1 - th0)))]
    h = th0 + wrap(face - th0)
    if fam.startswith("turn_straight_turn"):
        line = (
            ReversedPath((x0, y0, h), (x1, y1, h), tangent_scale=1.0)
            if rev
            else HermitePath((x0, y0, h), (x1, y1, h), tangent_scale=1.0)
        )
        return [*_spin(x0, y0, th0, h), line, *_spin(x1, y1, h, th1)]
    if fam.startswith("turn_then_path"):
        return [*_spin(x0, y0, th0, h), mk((x0, y0, h), (x1, y1, h + wrap(th1 - h)))]
    if fam.startswith("path_then_turn"):
        p = mk((x0, y0, th0), (x1, y1, h))
        return [p, *_spin(x1, y1, float(p.evaluate(p.length)["theta"]), th1)]
    raise KeyError(fam)


def plan_families(
    start, goal, families=FAMILIES, tangent_scale: float | None = None
) -> dict[str, list[Any]]:
    """The geometric plans (lists of paths) of each family from ``start`` to ``goal``.

    Hermite paths take the smoothest tangent length (:meth:`HermitePath.smoothest`) and, as
    further members named ``family@k``, the tangent scales ``k`` of :data:`TANGENT_SCALES`; with
    ``tangent_scale`` given, only that one. A member whose Hermite path has a cusp (the cubic
    degenerates) is left out. Headings along the plan are continuous (a turn by +/- pi goes the
    shorter way, or counter-clockwise).
    """
    start = tuple(map(float, start))
    goal = tuple(map(float, goal))
    out: dict[str, list[Any]] = {}
    for fam in families:
        if fam not in FAMILIES:
            raise ValueError(f"unknown plan family {fam!r}; known: {FAMILIES}")
        if tangent_scale is not None:
            members: list[tuple[str, float | None]] = [(fam, float(tangent_scale))]
        else:
            members = [(fam, None)] + [(f"{fam}@{k:g}", k) for k in TANGENT_SCALES.get(fam, ())]
        for name, k in members:
            try:
                out[name] = _family_paths(fam, start, goal, k)
            except ValueError:
                continue  # no such path (a cusp): the member does not exist for this pose pair
    return out


def _kind(path) -> str:
    if isinstance(path, SpinPath):
        return "spin"
    k = "reverse" if isinstance(path, ReversedPath) else "hermite"
    base = path.base if isinstance(path, ReversedPath) else path
    g = base.evaluate(np.linspace(0.0, base.length, 50))
    return "straight" if float(np.max(np.abs(g["kappa"]))) < 1e-9 else k


def retime_path(
    params: RobotParams,
    path,
    *,
    grip: bool = True,
    margin: float = 1.0,
    grip_fraction: float = 1.0,
    n_grid: int | None = None,
    refinements: int = 2,
    support: bool = False,
) -> tuple[ScalingResult | None, int]:
    """Time-optimal retiming of one path from rest to rest: ``(result or None, refinements)``.

    The grid starts at ``n_grid`` (default by path kind, :data:`GRID`) and doubles up to
    ``refinements`` times while the phase-plane profile gets stuck; ``None`` if it still does.
    ``support=True`` keeps every normal load >= 0 (see :func:`time_optimal_scaling`).
    """
    n = n_grid or GRID[_kind(path)]
    dummy = Reference(path, TrapezoidTiming(path.length, 10.0, 0.5))
    for r in range(refinements + 1):
        try:
            res = time_optimal_scaling(
                params,
                dummy,
                n_grid=n,
                grip=grip,
                margin=margin,
                grip_fraction=grip_fraction,
                support=support,
            )
            return res, r
        except ValueError:
            n *= 2
    return None, refinements + 1


@dataclass
class Plan:
    """Paths driven one after the other, each with its timing (rest to rest between them)."""

    family: str
    references: list[Reference]
    starts: list[float] = field(init=False)

    def __post_init__(self) -> None:
        self.starts = list(np.cumsum([0.0] + [r.duration for r in self.references])[:-1])

    @property
    def duration(self) -> float:
        return float(sum(r.duration for r in self.references))

    @property
    def paths(self) -> list[Any]:
        return [r.path for r in self.references]

    def segment_at(self, t: float) -> int:
        k = int(np.searchsorted(self.starts, t, side="right") - 1)
        return min(max(k, 0), len(self.references) - 1)

    def sample(self, t: float) -> tuple[tuple[float, ...], int]:
        """``((x, y, theta, v, w, v', w'), segment index)`` at time t (s); at rest after the
        end (no acceleration is fed forward past it)."""
        k = self.segment_at(t)
        ref = self.references[k]
        tl = t - self.starts[k]
        if tl >= ref.duration:
            r = ref.sample(ref.duration)
            return (float(r["x"]), float(r["y"]), float(r["theta"]), 0.0, 0.0, 0.0, 0.0), k
        r = ref.sample(max(tl, 0.0))
        return tuple(float(r[q]) for q in ("x", "y", "theta", "v", "w", "vdot", "wdot")), k


def retime_plan(
    params: RobotParams,
    family: str,
    paths: list[Any],
    **kwargs: Any,
) -> tuple[Plan | None, int]:
    """Every path of a plan retimed time-optimally: ``(Plan or None if a path failed,
    refinements used)``."""
    refs, used = [], 0
    for p in paths:
        res, r = retime_path(params, p, **kwargs)
        used += r
        if res is None:
            return None, used
        refs.append(res.reference)
    return Plan(family, refs), used


@dataclass
class TaskBound:
    """The fastest plan over the families, and every family's time.

    ``time_s`` the bound (s); ``family`` the fastest family; ``times`` family -> time (s) of
    every family retimed; ``fallback`` True if a family's retiming failed even on the refined
    grid and was left out of the minimum (``failed`` names them); ``refinements`` grid
    refinements used.
    """

    time_s: float
    family: str
    times: dict[str, float]
    fallback: bool
    failed: list[str]
    refinements: int
    plan: Plan | None = field(default=None, repr=False)


def task_bound(
    params: RobotParams,
    start,
    goal,
    *,
    grip: bool = True,
    families=FAMILIES,
    margin: float = 1.0,
    grip_fraction: float = 1.0,
    tangent_scale: float | None = None,
    support: bool = False,
) -> TaskBound:
    """Time-optimal time (s) to the goal pose: the minimum over the plan families.

    **Includes**: the motor torque limits (times ``margin``), the exact velocity-dependent
    inverse dynamics of the model (viscous, Coulomb and rolling friction, wheel inertia, the
    load's pitch coupling), the tyres' lateral grip on the driven wheels (times
    ``grip_fraction``; ``grip=False`` drops it), rest to rest, at the goal pose exactly.
    **Excludes**: settling at the goal (no tracking error to remove, no time to meet the
    success test's speed thresholds); Hermite tangent lengths other than the smoothest and
    :data:`TANGENT_SCALES`; the 20 Hz control period (torque is continuous in time,
    not held per step); the success tolerance (a controller may stop up to 0.15 m and 10 deg
    short of the pose it is measured against); motions outside these families (blended turns
    while moving between segments, skidding). It is therefore the best time known over these
    plans, a bound for controllers that drive such plans, not a proof over every motion.
    ``support=True`` adds "every normal load >= 0" (the robot does not tip); off by default,
    because the rigid plant does not enforce it (a controller may brake harder than a real robot
    could without tipping), so the bound without it is the one no controller can beat in the
    plant. The time-optimal baseline plans with it on.
    """
    geo = plan_families(start, goal, families, tangent_scale)
    times: dict[str, float] = {}
    failed: list[str] = []
    refined = 0
    best: Plan | None = None
    for fam, paths in geo.items():
        plan, r = retime_plan(
            params,
            fam,
            paths,
            grip=grip,
            margin=margin,
            grip_fraction=grip_fraction,
            support=support,
        )
        refined += r
        if plan is None:
            failed.append(fam)
            continue
        times[fam] = plan.duration
        if best is None or plan.duration < best.duration:
            best = plan
    if best is None:  # pragma: no cover - turn-straight-turn always exists and retimes
        raise RuntimeError(f"task_bound: no plan family could be retimed from {start} to {goal}")
    return TaskBound(best.duration, best.family, times, bool(failed), failed, refined, best)
