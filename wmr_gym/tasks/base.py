"""The task interface: what makes an episode, what the robot observes, how it is rewarded.

A task is written once, on arrays over N robots: the single env runs it with N = 1, the vector
env (:mod:`wmr_gym.envs.vector`) with N sub-envs. It reads the simulation through a
:class:`~wmr_gym.envs.core.Sim` (the plant, the encoders, the sonars, the last actions) and keeps
its own per-robot state in arrays of length N. Adding a task is one module with a
:class:`Task` subclass plus one :func:`wmr_gym.register_task` line (``docs/adding_a_task.md``).
"""

from __future__ import annotations

import math
import numbers
from abc import ABC, abstractmethod
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, ClassVar, NamedTuple

import numpy as np
from gymnasium import spaces

from ..params import RobotParams
from ..scalar import ScalarMath
from ..sensors import SonarSpec
from ..world import World

if TYPE_CHECKING:
    from ..envs.core import Sim

__all__ = [
    "ObsField",
    "ObsLayout",
    "Episode",
    "StepResult",
    "Overlay",
    "Task",
    "GoalTask",
    "ScalarMath",
    "finite_option",
    "integer_option",
    "RATE_BOUND",
    "pose_clear_of_walls",
]


def finite_option(name: str, value: Any, low: float | None = None, high: float | None = None):
    """``value`` as a float, or a ``ValueError`` naming option ``name`` and the allowed range.

    A number is a real number: a Python or NumPy int or float. Not a bool (``True`` is not
    1 N m), a string (``"20"`` is not 20 kg), a complex number or an array."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Real):
        raise ValueError(
            f"option {name} must be a real number (int or float), got {value!r} "
            f"({type(value).__name__})"
        )
    v = float(value)
    if not math.isfinite(v) or (low is not None and v < low) or (high is not None and v > high):
        rng = f" in [{low}, {high}]" if low is not None or high is not None else ""
        raise ValueError(f"option {name} must be finite{rng}, got {value!r}")
    return v


def integer_option(name: str, value: Any, low: int, high: int) -> int:
    """``value`` as an int in [low, high] (a whole-number float is accepted), or a
    ``ValueError`` naming option ``name``."""
    v = finite_option(name, value)
    if v != int(v) or not low <= v <= high:
        raise ValueError(f"option {name} must be an integer in [{low}, {high}], got {value!r}")
    return int(v)


def _seg_box_distance(ax: float, ay: float, bx: float, by: float, hx: float, hy: float) -> float:
    """Distance (m) from the segment a-b to the box [-hx, hx] x [-hy, hy] (0 if they meet)."""
    # clip the segment to the box (Liang-Barsky): any part inside means they meet
    t0, t1, dx, dy = 0.0, 1.0, bx - ax, by - ay
    meets = True
    for p, q in ((-dx, ax + hx), (dx, hx - ax), (-dy, ay + hy), (dy, hy - ay)):
        if p == 0.0:
            if q < 0.0:
                meets = False
                break
        else:
            t = q / p
            if p < 0.0:
                t0 = max(t0, t)
            else:
                t1 = min(t1, t)
            if t0 > t1:
                meets = False
                break
    if meets:
        return 0.0

    def point_box(px: float, py: float) -> float:
        return math.hypot(max(abs(px) - hx, 0.0), max(abs(py) - hy, 0.0))

    def point_seg(px: float, py: float) -> float:
        ll = dx * dx + dy * dy
        t = 0.0 if ll == 0.0 else min(max(((px - ax) * dx + (py - ay) * dy) / ll, 0.0), 1.0)
        return math.hypot(px - ax - t * dx, py - ay - t * dy)

    corners = ((hx, hy), (hx, -hy), (-hx, hy), (-hx, -hy))
    return min(point_box(ax, ay), point_box(bx, by), *(point_seg(cx, cy) for cx, cy in corners))


def _inside_polygon(x: float, y: float, vertices: tuple[tuple[float, float], ...]) -> bool:
    inside = False
    n = len(vertices)
    for k in range(n):
        (x1, y1), (x2, y2) = vertices[k], vertices[(k + 1) % n]
        if (y1 > y) != (y2 > y) and x < x1 + (y - y1) * (x2 - x1) / (y2 - y1):
            inside = not inside
    return inside


#: How far outside its walls' extent a pose may lie (an open world: the thesis's single wall).
NEAR_WALLS_M = 10.0


def pose_clear_of_walls(
    name: str, pose: tuple[float, float, float], world: World, params: RobotParams
) -> None:
    """``ValueError`` naming reset option ``name`` unless the robot's body at ``pose`` lies in
    the world's free space: inside its room (a closed ``follow_path``, or the walls' polygon),
    on the free side of a single wall, and touching no wall."""
    x, y, th = pose
    x0, y0, x1, y1 = world.bounds()
    if not (
        x0 - NEAR_WALLS_M <= x <= x1 + NEAR_WALLS_M and y0 - NEAR_WALLS_M <= y <= y1 + NEAR_WALLS_M
    ):
        raise ValueError(
            f"reset option {name} {pose!r} lies more than {NEAR_WALLS_M:g} m outside the walls' "
            f"extent {world.bounds()!r}"
        )
    closed = world.follow_path if world.follow_closed else ()
    if not closed and len(world.walls) >= 3:
        closed = tuple(seg[0] for seg in world.walls)
    if closed and not _inside_polygon(x, y, closed):
        raise ValueError(f"reset option {name} {pose!r} lies outside the room {world.bounds()!r}")
    if not closed and world.follow_path:  # one open wall, kept on the robot's left
        (ax, ay), (bx, by) = world.follow_path[0], world.follow_path[-1]
        if (by - ay) * (x - ax) - (bx - ax) * (y - ay) <= 0.0:
            raise ValueError(f"reset option {name} {pose!r} lies behind the wall")
    c, s = math.cos(th), math.sin(th)
    r = 0.5 * world.wall_thickness_m
    for (ax, ay), (bx, by) in world.walls:  # each wall in the body frame
        pa = (c * (ax - x) + s * (ay - y), -s * (ax - x) + c * (ay - y))
        pb = (c * (bx - x) + s * (by - y), -s * (bx - x) + c * (by - y))
        gap = _seg_box_distance(*pa, *pb, params.half_length_m, params.half_track_m) - r
        if gap <= 0.0:
            raise ValueError(
                f"reset option {name} {pose!r} puts the robot's body into the wall "
                f"{((ax, ay), (bx, by))!r}"
            )


#: Bound of the encoders' speed (m/s) and yaw-rate (rad/s) observations. The robot's top
#: speeds at full torque are 33.3 m/s straight and 41.4 rad/s spinning (Table 1), but a crash
#: can turn the energy of straight driving into yaw (up to 50.6 rad/s, 54.2 with the 20 kg
#: load, more with domain randomisation); the envs refuse options whose robot could exceed
#: this (:func:`wmr_gym.envs.core.check_rate_bounds`), so no reading is clipped.
RATE_BOUND = 100.0


@dataclass(frozen=True)
class ObsField:
    """One entry of an observation vector."""

    name: str
    description: str
    low: float
    high: float
    unit: str = "-"


class ObsLayout:
    """A named observation layout: index <-> name, with units and bounds.

    ``layout["speed"]`` is the index of the field named ``speed``; ``layout.low`` and
    ``layout.high`` the bounds (float32); :meth:`table` the Markdown table of the docstrings.
    """

    def __init__(self, fields: tuple[ObsField, ...]) -> None:
        self.fields = tuple(fields)
        self.names = tuple(f.name for f in self.fields)
        if len(set(self.names)) != len(self.names):
            raise ValueError(f"ObsLayout: duplicate field names in {self.names}")
        self._index = {n: i for i, n in enumerate(self.names)}
        self.low = np.array([f.low for f in self.fields], dtype=np.float32)
        self.high = np.array([f.high for f in self.fields], dtype=np.float32)

    def __len__(self) -> int:
        return len(self.fields)

    def __getitem__(self, name: str) -> int:
        try:
            return self._index[name]
        except KeyError:
            raise KeyError(f"no observation named {name!r}; known: {list(self.names)}") from None

    def space(self) -> spaces.Box:
        return spaces.Box(self.low, self.high, dtype=np.float32)

    def table(self) -> str:
        def num(x: float) -> str:
            for v, s in ((math.pi, "pi"), (math.pi / 2, "pi/2")):
                if abs(abs(x) - v) < 1e-6:
                    return ("-" if x < 0 else "") + s
            return f"{x:g}"

        rows = ["| Num | Name | Observation | Min | Max | Unit |", "|---|---|---|---|---|---|"]
        for i, f in enumerate(self.fields):
            rows.append(
                f"| {i} | `{f.name}` | {f.description} | {num(f.low)} | {num(f.high)} | {f.unit} |"
            )
        return "\n".join(rows)


@dataclass
class Episode:
    """What one reset draws: the world, the start pose (x m, y m, theta rad), an optional load
    (kg) replacing the env's, task data (e.g. the goal), and what goes into the reset ``info``."""

    world: World
    start: tuple[float, float, float]
    load_kg: float | None = None
    data: dict[str, Any] = field(default_factory=dict)
    info: dict[str, Any] = field(default_factory=dict)


class StepResult(NamedTuple):
    """Rewards (N,), named reward terms (each (N,)), termination and success flags (N,)."""

    reward: np.ndarray
    terms: dict[str, np.ndarray]
    terminated: np.ndarray
    success: np.ndarray


@dataclass(frozen=True)
class Overlay:
    """What the renderer draws for a task: a goal pose, a reference polyline, the view."""

    frame: tuple[float, float, float, float]  # xmin, ymin, xmax, ymax (m)
    goal: tuple[float, float, float] | None = None
    polyline: tuple[tuple[float, float], ...] | None = None


class Task(ABC):
    """A task for N robots at once. Subclasses set the class attributes and implement the
    abstract methods; per-robot state lives in arrays of length ``self.n``."""

    #: the observation layout (names, units, bounds)
    layout: ClassVar[ObsLayout]
    #: the weight of every reward term, by name (data: the docstring and ``info`` read it)
    REWARD_WEIGHTS: ClassVar[Mapping[str, float]]
    #: names accepted in ``reset(options=...)``: a task declares the options it handles (any
    #: other is an error, never silently ignored)
    reset_option_names: ClassVar[frozenset[str]] = frozenset()
    #: the thesis's (or the task's) named starting cases, for ``reset(options={"case": ...})``
    cases: ClassVar[Mapping[str, Mapping[str, Any]]] = {}
    #: the per-step methods also run on plain numbers (``xp = sim.xp``, ``r = sim.r``, see
    #: :class:`ScalarMath`): the single env then runs on floats, several times faster
    scalar_ok: ClassVar[bool] = False
    #: keys of ``info`` that hold the task's true errors, for benchmarks: final position error
    #: (m), final heading error (rad), and an error to report as RMS over the episode (or None)
    metric_keys: ClassVar[tuple[str, str, str | None]] = ("", "", None)

    def __init__(self, n: int) -> None:
        self.n = int(n)
        self.reward_weights: dict[str, float] = dict(self.REWARD_WEIGHTS)

    def set_reward_weights(
        self, weights: Mapping[str, float] | None = None, /, **more: float
    ) -> dict[str, float]:
        """Set the named reward terms' weights (a mapping, keywords, or both; each finite, in
        [0, 1e3]; a term's sign is fixed by the task) and return every term's weight; called
        with nothing, only returns them. A curriculum (e.g. :class:`wmr_gym.sb3.RewardCurriculum`)
        changes them during training; an unknown term is a ``ValueError`` naming it and the
        known ones."""
        if weights is not None and not isinstance(weights, Mapping):
            raise ValueError(f"reward_weights must be a dict term -> weight, got {weights!r}")
        weights = {**(weights or {}), **more}
        unknown = set(weights) - set(self.reward_weights)
        if unknown:
            raise ValueError(
                f"reward_weights: unknown reward term(s) {sorted(unknown)}; "
                f"known: {sorted(self.reward_weights)}"
            )
        checked = {
            k: finite_option(f"reward_weights[{k!r}]", v, 0.0, 1e3) for k, v in weights.items()
        }
        self.reward_weights.update(checked)
        return dict(self.reward_weights)

    # --- episode --------------------------------------------------------------------------------
    def bind_robot(self, params: RobotParams) -> None:
        """Called once by the Sim with the robot's nominal parameters (its body size), before
        any episode is drawn. Nothing by default."""
        return None

    def sonar_specs(self, params: RobotParams) -> tuple[SonarSpec, ...]:
        """The sonars this task's robot carries (none by default)."""
        return ()

    def check_reset_options(self, options: dict[str, Any] | None) -> dict[str, Any]:
        if options is None:
            return {}
        if not isinstance(options, dict):
            raise ValueError(f"reset options must be a dict, got {options!r}")
        unknown = set(options) - self.reset_option_names
        if unknown:
            raise ValueError(
                f"unknown reset option(s) {sorted(unknown)}; known: {sorted(self.reset_option_names)}"
            )
        case = options.get("case")
        if case is not None and (not isinstance(case, str) or case not in self.cases):
            raise ValueError(f"reset option case must be one of {sorted(self.cases)}, got {case!r}")
        return options

    @abstractmethod
    def draw_episode(self, i: int, rng: np.random.Generator, options: dict[str, Any]) -> Episode:
        """Draw robot ``i``'s next episode from ``rng`` (options already checked)."""

    @abstractmethod
    def begin(self, i: int, episode: Episode, sim: Sim) -> None:
        """Set robot ``i``'s task state once the plant holds the episode's start."""

    # --- every control step ---------------------------------------------------------------------
    def observation_space(self) -> spaces.Space:
        """One robot's observation space (default: the layout's ``Box``)."""
        return self.layout.space()

    @abstractmethod
    def observe(self, sim: Sim) -> Any:
        """Observations (N, len(layout)), float32, inside the layout's bounds (or, for a task
        with a ``Dict`` :meth:`observation_space`, a dict of such arrays, one per key)."""

    @abstractmethod
    def evaluate(self, sim: Sim) -> StepResult:
        """Rewards, terms, termination and success after a control step (updates task state)."""

    def info(self, sim: Sim) -> dict[str, np.ndarray]:
        """Task-specific ``info`` entries (true errors), arrays of length N."""
        return {}

    @abstractmethod
    def overlay(self, i: int, sim: Sim) -> Overlay:
        """What the renderer shows for robot ``i``."""

    # --- helpers --------------------------------------------------------------------------------
    def observation(self, columns: list[Any]) -> np.ndarray:
        """The columns (each (N,) or a scalar) in layout order, as float32 (N, D) clipped to
        the layout's bounds."""
        if len(columns) != len(self.layout):
            raise ValueError(
                f"{type(self).__name__}: {len(columns)} columns, layout has {len(self.layout)}"
            )
        out = np.empty((self.n, len(columns)), dtype=np.float32)
        for j, c in enumerate(columns):
            out[:, j] = c
        np.maximum(out, self.layout.low, out=out)
        return np.minimum(out, self.layout.high, out=out)

    @staticmethod
    def pose_option(name: str, value: Any, bound: float | None = None) -> tuple[float, ...]:
        if isinstance(value, (str, bytes, dict)) or not hasattr(value, "__len__"):
            raise ValueError(f"reset option {name} must be (x, y, theta), got {value!r}")
        if np.ndim(value) != 1 or len(value) != 3:
            raise ValueError(f"reset option {name} must be (x, y, theta), got {value!r}")
        lo, hi = (None, None) if bound is None else (-bound, bound)
        return tuple(finite_option(name, v, lo, hi) for v in value[:2]) + (
            finite_option(name, value[2]),
        )


class GoalTask(Task):
    """A goal-conditioned task, in Gymnasium-Robotics' ``GoalEnv`` convention (the one SB3's
    ``HerReplayBuffer`` relabels): ``observe`` returns ``{"observation": (N, len(layout)),
    "achieved_goal": (N, len(goal_layout)), "desired_goal": (N, len(goal_layout))}``, and
    ``compute_reward(achieved_goal, desired_goal, info)`` gives exactly the reward ``evaluate``
    gave, for one transition (goals (G,)) or a batch ((B, G), ``info`` a sequence of B dicts or a
    dict of arrays). The envs :class:`~wmr_gym.envs.base.WMRGoalEnv` and
    :class:`~wmr_gym.envs.vector.WMRGoalVectorEnv` expose the three ``compute_*`` methods."""

    #: the layout of ``achieved_goal`` and ``desired_goal``
    goal_layout: ClassVar[ObsLayout]

    def observation_space(self) -> spaces.Dict:
        return spaces.Dict(
            {
                "observation": self.layout.space(),
                "achieved_goal": self.goal_layout.space(),
                "desired_goal": self.goal_layout.space(),
            }
        )

    @abstractmethod
    def compute_reward(self, achieved_goal: Any, desired_goal: Any, info: Any) -> Any:
        """The reward of transitions ending in ``achieved_goal`` when ``desired_goal`` is sought."""

    @abstractmethod
    def compute_terminated(self, achieved_goal: Any, desired_goal: Any, info: Any) -> Any:
        """Whether those transitions end the episode (as ``step``'s ``terminated``)."""

    def compute_truncated(self, achieved_goal: Any, desired_goal: Any, info: Any) -> Any:
        """Never from the goals: time limits are the env's (``max_episode_steps``)."""
        shape = np.broadcast_shapes(np.shape(achieved_goal)[:-1], np.shape(desired_goal)[:-1])
        return np.zeros(shape, dtype=bool)[()]
