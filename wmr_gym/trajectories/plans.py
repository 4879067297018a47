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

The bound is to the goal pose exactly, at rest, or (``tolerance=``, a :class:`SuccessTolerance`)
to the poses and speeds the point-to-pose success test accepts, by a sampled search of relaxed
targets for the fastest members. What it includes and excludes: see :func:`task_bound`.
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
    "SuccessTolerance",
    "SUCCESS_SPEED_M_PER_S",
    "SUCCESS_YAW_RATE_RAD_PER_S",
    "INSIDE",
    "end_speed_within",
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
    end_speed: float = 0.0,
) -> tuple[ScalingResult | None, int]:
    """Time-optimal retiming of one path from rest to rest: ``(result or None, refinements)``.

    The grid starts at ``n_grid`` (default by path kind, :data:`GRID`) and doubles up to
    ``refinements`` times while the phase-plane profile gets stuck; ``None`` if it still does.
    ``support=True`` keeps every normal load >= 0 (see :func:`time_optimal_scaling`).
    ``end_speed`` (path-parameter units: m/s on Hermite, straight and reversed paths, rad/s on a
    spin; default 0, at rest) lets the path end at up to that speed.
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
                end_speed=end_speed,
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
    end_speed: float = 0.0,
    **kwargs: Any,
) -> tuple[Plan | None, int]:
    """Every path of a plan retimed time-optimally: ``(Plan or None if a path failed,
    refinements used)``. Every path runs rest to rest, except that the last one may end at up
    to ``end_speed`` (its path-parameter units, see :func:`retime_path`; default 0)."""
    refs, used = [], 0
    for i, p in enumerate(paths):
        last = i == len(paths) - 1
        res, r = retime_path(params, p, end_speed=end_speed if last else 0.0, **kwargs)
        used += r
        if res is None:
            return None, used
        refs.append(res.reference)
    return Plan(family, refs), used


#: the success test's speed thresholds, mirrored from ``PointToPoseTask.evaluate``
#: (wmr_gym/tasks/point_to_pose.py: ``abs(v) < 0.1`` and ``abs(w) < 0.2``, hard-coded there, not
#: options): |v| in m/s and |w| in rad/s below which a robot at the goal counts as stopped
SUCCESS_SPEED_M_PER_S = 0.1
SUCCESS_YAW_RATE_RAD_PER_S = 0.2
#: relaxed targets and end speeds are taken this fraction of the way to each tolerance, so they
#: lie strictly inside the accepted set (the success test's inequalities are strict)
INSIDE = 0.999


@dataclass(frozen=True)
class SuccessTolerance:
    """The states the point-to-pose success test accepts: position error < ``position_m`` (m),
    |heading error| < ``heading_rad`` (rad), |v| < ``speed_m_per_s``, |w| <
    ``yaw_rate_rad_per_s``. The defaults are the task's defaults (0.15 m, 10 deg, and the fixed
    speed thresholds :data:`SUCCESS_SPEED_M_PER_S`, :data:`SUCCESS_YAW_RATE_RAD_PER_S`)."""

    position_m: float = 0.15
    heading_rad: float = math.radians(10.0)
    speed_m_per_s: float = SUCCESS_SPEED_M_PER_S
    yaw_rate_rad_per_s: float = SUCCESS_YAW_RATE_RAD_PER_S

    def __post_init__(self) -> None:
        for name in ("position_m", "heading_rad", "speed_m_per_s", "yaw_rate_rad_per_s"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v >= 0):
                raise ValueError(f"SuccessTolerance.{name} must be finite and >= 0, got {v!r}")

    @classmethod
    def from_task(cls, task: Any) -> SuccessTolerance:
        """The tolerance of a ``PointToPoseTask`` (its ``position_tolerance_m`` and
        ``heading_tolerance_rad``; the speed thresholds are fixed in the task)."""
        return cls(float(task.position_tolerance_m), float(task.heading_tolerance_rad))


def end_speed_within(path: Any, tolerance: SuccessTolerance, inside: float = INSIDE) -> float:
    """The largest end speed of ``path`` (its path-parameter units) at which the body rates at
    its end stay ``inside`` x the tolerance's |v| and |w| thresholds: a forward or reversed path
    has |v| = s' and |w| = |kappa| s' there, a spin |w| = s'."""
    av, aw, _, _ = (float(np.asarray(c).ravel()[0]) for c in path.rate_coeffs(path.length))
    cap = math.inf
    for a, lim in ((av, tolerance.speed_m_per_s), (aw, tolerance.yaw_rate_rad_per_s)):
        if abs(a) > 1e-12:
            cap = min(cap, lim / abs(a))
    return inside * cap if math.isfinite(cap) else 0.0


@dataclass
class TaskBound:
    """The fastest plan over the families, and every family's time.

    ``time_s`` the bound (s); ``family`` the member that gave it; ``times`` member -> time (s)
    of every member retimed to the exact goal pose; ``fallback`` True if a member's retiming
    failed even on the refined grid and was left out of the minimum (``failed`` names them);
    ``refinements`` grid refinements used. ``exact_time_s`` / ``exact_family``: the bound at the
    exact goal pose, rest to rest (equal to ``time_s`` / ``family`` without a tolerance);
    ``target`` the pose (x m, y m, theta rad) the bound's plan ends at (the goal, or the relaxed
    target found inside the tolerance) and ``end_speed`` the speed of its last path there
    (path-parameter units: m/s, or rad/s for a final spin; 0 at rest); ``tolerance`` the
    :class:`SuccessTolerance` searched (None: exact pose); ``searched`` member -> best time (s)
    found over the relaxed targets (inf where no candidate could be built or retimed).
    """

    time_s: float
    family: str
    times: dict[str, float]
    fallback: bool
    failed: list[str]
    refinements: int
    plan: Plan | None = field(default=None, repr=False)
    exact_time_s: float = math.nan
    exact_family: str = ""
    target: tuple[float, float, float] | None = None
    end_speed: float = 0.0
    tolerance: SuccessTolerance | None = None
    searched: dict[str, float] = field(default_factory=dict)


def _member_scale(name: str, tangent_scale: float | None) -> float | None:
    """The Hermite tangent scale of a member name (``forward@0.5`` -> 0.5; a bare family name:
    ``tangent_scale``, None meaning the smoothest)."""
    return float(name.split("@", 1)[1]) if "@" in name else tangent_scale


def _relaxed_search(params, start, goal, name, tangent_scale, tol, kw, warm=None):
    """Coordinate search over targets inside ``tol`` around ``goal`` for one member.

    Targets lie on the position circle of radius :data:`INSIDE` x the position tolerance, at
    direction ``phi`` from the goal and heading offset ``h`` (0 or +/- ``INSIDE`` x the heading
    tolerance). Cold (``warm=None``, 14 plans): 8 directions (the first towards the start) at
    the exact heading; then ``h = +/-`` at the best direction; then the direction refined by
    +/- pi/8 and +/- pi/16. Warm (``warm=(phi, h)``, another member's best, 3 plans): that
    target and the direction +/- pi/8 at its heading. The plan's last
    path ends at :func:`end_speed_within`. Returns ``(time, plan, target, end_speed,
    refinements, (phi, h))``; time inf if no candidate could be built or retimed.
    """
    fam, k = base_family(name), _member_scale(name, tangent_scale)
    x1, y1, th1 = goal
    r, dh = INSIDE * tol.position_m, INSIDE * tol.heading_rad
    best: list[Any] = [math.inf, None, None, 0.0]
    used = 0

    def trial(phi: float, h: float) -> float:
        nonlocal used
        target = (x1 + r * math.cos(phi), y1 + r * math.sin(phi), th1 + h)
        try:
            paths = _family_paths(fam, start, target, k)
        except ValueError:
            return math.inf  # a cusp: no such member for this target
        es = end_speed_within(paths[-1], tol)
        plan, n = retime_plan(params, name, paths, end_speed=es, **kw)
        used += n
        t = plan.duration if plan is not None else math.inf
        if t < best[0]:
            best[:] = [t, plan, target, es]
        return t

    if warm is None:
        phi0 = math.atan2(start[1] - y1, start[0] - x1)
        phis = [phi0 + j * math.pi / 4 for j in range(8)]
        times = [trial(p, 0.0) for p in phis]
        phi, h, t_phi = phis[int(np.argmin(times))], 0.0, min(times)
        if dh > 0:
            for hh in (dh, -dh):
                t = trial(phi, hh)
                if t < t_phi:
                    t_phi, h = t, hh
    else:
        phi, h = warm
        t_phi = trial(phi, h)
    for step in (math.pi / 8, math.pi / 16) if warm is None else (math.pi / 8,):
        t, p = min((trial(phi + d, h), phi + d) for d in (step, -step))
        if t < t_phi:
            t_phi, phi = t, p
    return best[0], best[1], best[2], best[3], used, (phi, h)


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
    tolerance: SuccessTolerance | None = None,
    search_members: int = 2,
) -> TaskBound:
    """Time-optimal time (s) to the goal pose: the minimum over the plan families.

    **Includes**: the motor torque limits (times ``margin``), the exact velocity-dependent
    inverse dynamics of the model (viscous, Coulomb and rolling friction, wheel inertia, the
    load's pitch coupling), the tyres' lateral grip on the driven wheels (times
    ``grip_fraction``; ``grip=False`` drops it); every path of a plan from rest to rest.

    Without ``tolerance``: to the goal pose exactly, at rest. With a ``tolerance``
    (:class:`SuccessTolerance`, the success test's accepted set): the exact-pose bound is
    computed first, over every member; then, for the ``search_members`` fastest members, a
    sampled search over relaxed targets strictly inside the tolerance (:data:`INSIDE` x each
    threshold): for the fastest member, 8 directions on the position circle at the goal
    heading, the heading at +/- its tolerance at the best direction, the direction refined (14
    plans); for the others, that member's best target and the direction +/- pi/8 from it (3
    plans each; see :func:`_relaxed_search`). The plan's last path arrives at the largest end speed
    the |v| and |w| thresholds accept (m/s on a translating path, with |kappa| v inside the
    yaw-rate threshold too; rad/s on a final spin) instead of at rest; ``time_s`` is the least
    time over the exact and the relaxed plans
    (never above ``exact_time_s``); ``target`` and ``end_speed`` record what the plan ends at.

    **Excludes**: settling at the goal (no tracking error to remove); Hermite tangent lengths
    other than the smoothest and :data:`TANGENT_SCALES`; motions outside these families
    (blended turns while moving between segments, skidding); with a tolerance, relaxed targets
    other than the sampled ones and members other than the searched ones; without one, the
    success tolerance altogether (a controller may stop up to 0.15 m and 10 deg short of the
    pose, at a non-zero speed). The 20 Hz control period is not modelled (torque is continuous
    in time, not held per step, and the success test is met the instant the plan ends, not at
    the next step): both can only make a real controller slower. It is therefore the best time
    known over these plans (and, with a tolerance, over a sampled search of the accepted set),
    not a proof over every motion. ``support=True`` adds "every normal load >= 0" (the robot
    does not tip); off by default, because the rigid plant does not enforce it (a controller
    may brake harder than a real robot could without tipping), so the bound without it is the
    one no controller can beat in the plant. The time-optimal baseline plans with it on.
    """
    start = tuple(map(float, start))
    goal = tuple(map(float, goal))
    geo = plan_families(start, goal, families, tangent_scale)
    kw = {"grip": grip, "margin": margin, "grip_fraction": grip_fraction, "support": support}
    times: dict[str, float] = {}
    failed: list[str] = []
    refined = 0
    best: Plan | None = None
    for fam, paths in geo.items():
        plan, r = retime_plan(params, fam, paths, **kw)
        refined += r
        if plan is None:
            failed.append(fam)
            continue
        times[fam] = plan.duration
        if best is None or plan.duration < best.duration:
            best = plan
    if best is None:  # pragma: no cover - turn-straight-turn always exists and retimes
        raise RuntimeError(f"task_bound: no plan family could be retimed from {start} to {goal}")
    out = TaskBound(best.duration, best.family, times, bool(failed), failed, refined, best)
    out.exact_time_s, out.exact_family, out.target = best.duration, best.family, goal
    if tolerance is None:
        return out
    out.tolerance = tolerance
    warm = None  # the first member's best (direction, heading offset) seeds the others
    for name in sorted(times, key=times.__getitem__)[: max(int(search_members), 0)]:
        t, plan, target, es, used, found = _relaxed_search(
            params, start, goal, name, tangent_scale, tolerance, kw, warm
        )
        warm = warm or found
        out.refinements += used
        out.searched[name] = t
        if plan is not None and t < out.time_s:
            out.time_s, out.family, out.plan, out.target, out.end_speed = (
                t,
                name,
                plan,
                target,
                es,
            )
    return out
