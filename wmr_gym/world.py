"""Worlds: walls as straight segments (indoor spaces are rectilinear, as the thesis says).

A :class:`World` is a tuple of wall segments ``((x1, y1), (x2, y2))`` in metres plus a wall
thickness. Layouts:

* :func:`thesis_wall` - the single wall of the thesis's wall-following cases, along x = -1;
* :func:`room` - a rectangular room; following its left wall means driving clockwise;
* :func:`l_room` - an L-shaped room, with one convex corner the robot must turn left around;
* :func:`open_floor` - a large square arena (point to pose).

Random layouts take a ``numpy.random.Generator`` (the env's ``np_random``), never global state.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = [
    "World",
    "PathTracker",
    "offset_polyline",
    "thesis_wall",
    "room",
    "l_room",
    "open_floor",
    "random_wall_follow_world",
]

Point = tuple[float, float]
Segment = tuple[Point, Point]


@dataclass(frozen=True)
class World:
    """Static walls. ``walls`` are segments in metres, ``wall_thickness_m`` their full thickness."""

    walls: tuple[Segment, ...]
    wall_thickness_m: float = 0.2
    name: str = "custom"
    # For wall following: the wall path the robot keeps on its left, as a closed or open polyline
    # of vertices, traversed in driving direction (empty if not a wall-following world).
    follow_path: tuple[Point, ...] = ()
    follow_closed: bool = False

    def __post_init__(self) -> None:
        if self.wall_thickness_m <= 0 or not np.isfinite(self.wall_thickness_m):
            raise ValueError(f"World.wall_thickness_m must be > 0, got {self.wall_thickness_m!r}")
        for seg in self.walls:
            (x1, y1), (x2, y2) = seg
            if not np.all(np.isfinite([x1, y1, x2, y2])):
                raise ValueError(f"World wall {seg!r} has a non-finite coordinate")
            if (x1, y1) == (x2, y2):
                raise ValueError(f"World wall {seg!r} has zero length")

    def bounds(self) -> tuple[float, float, float, float]:
        """(xmin, ymin, xmax, ymax) over all walls."""
        pts = np.array([p for seg in self.walls for p in seg], dtype=float).reshape(-1, 2)
        return (
            float(pts[:, 0].min()),
            float(pts[:, 1].min()),
            float(pts[:, 0].max()),
            float(pts[:, 1].max()),
        )

    def distance_to_walls(self, x: float, y: float) -> float:
        """Euclidean distance from (x, y) to the nearest wall's centre line (m)."""
        best = math.inf
        for (x1, y1), (x2, y2) in self.walls:
            dx, dy = x2 - x1, y2 - y1
            t = ((x - x1) * dx + (y - y1) * dy) / (dx * dx + dy * dy)
            t = 0.0 if t < 0.0 else (1.0 if t > 1.0 else t)
            best = min(best, math.hypot(x - x1 - t * dx, y - y1 - t * dy))
        return best


def _polygon_walls(vertices: list[Point]) -> tuple[Segment, ...]:
    n = len(vertices)
    return tuple((vertices[i], vertices[(i + 1) % n]) for i in range(n))


def thesis_wall(
    x_m: float = -1.0, y_min_m: float = -10.0, y_max_m: float = 40.0, thickness_m: float = 0.2
) -> World:
    """The thesis's wall (SPEC 7): its surface on the line x = -1 m, to the robot's left along +y.

    The segment's centre line lies half a thickness further out, so that sonars (which see the
    surface) read the thesis's distances.
    """
    xc = x_m - 0.5 * thickness_m
    return World(
        walls=(((xc, y_min_m), (xc, y_max_m)),),
        wall_thickness_m=thickness_m,
        name="thesis_wall",
        follow_path=((xc, y_min_m), (xc, y_max_m)),
        follow_closed=False,
    )


def room(width_m: float = 12.0, height_m: float = 10.0, origin: Point = (0.0, 0.0)) -> World:
    """Rectangle with its lower-left corner at ``origin``. Followed clockwise (wall on the left)."""
    if width_m <= 0 or height_m <= 0:
        raise ValueError(f"room needs positive size, got {width_m!r} x {height_m!r}")
    x0, y0 = origin
    ccw = [(x0, y0), (x0 + width_m, y0), (x0 + width_m, y0 + height_m), (x0, y0 + height_m)]
    return World(
        walls=_polygon_walls(ccw), name="room", follow_path=tuple(reversed(ccw)), follow_closed=True
    )


def l_room(
    width_m: float = 14.0,
    height_m: float = 12.0,
    notch_w_m: float = 6.0,
    notch_h_m: float = 5.0,
    origin: Point = (0.0, 0.0),
) -> World:
    """An L-shaped room: a rectangle with its upper-right ``notch_w x notch_h`` corner cut away."""
    if not (0 < notch_w_m < width_m and 0 < notch_h_m < height_m):
        raise ValueError(
            f"l_room notch {notch_w_m!r} x {notch_h_m!r} must fit inside {width_m!r} x {height_m!r}"
        )
    x0, y0 = origin
    ccw = [
        (x0, y0),
        (x0 + width_m, y0),
        (x0 + width_m, y0 + height_m - notch_h_m),
        (x0 + width_m - notch_w_m, y0 + height_m - notch_h_m),
        (x0 + width_m - notch_w_m, y0 + height_m),
        (x0, y0 + height_m),
    ]
    return World(
        walls=_polygon_walls(ccw),
        name="l_room",
        follow_path=tuple(reversed(ccw)),
        follow_closed=True,
    )


def open_floor(half_size_m: float = 15.0) -> World:
    """A square arena centred on the origin, large enough that walls matter only when driving off."""
    h = half_size_m
    return World(walls=_polygon_walls([(-h, -h), (h, -h), (h, h), (-h, h)]), name="open_floor")


def random_wall_follow_world(rng: np.random.Generator) -> World:
    """A seeded rectilinear room: rectangular or L-shaped, 12-20 m by 10-18 m."""
    w = float(rng.uniform(12.0, 20.0))
    h = float(rng.uniform(10.0, 18.0))
    if rng.random() < 0.5:
        return room(w, h)
    nw = float(rng.uniform(0.3, 0.5)) * w
    nh = float(rng.uniform(0.3, 0.5)) * h
    return l_room(w, h, nw, nh)


class PathTracker:
    """Arc length along a wall polyline, followed in its driving direction.

    Keeps the index of the current segment so progress stays continuous through corners and
    around closed rooms (arc length keeps growing lap after lap).
    """

    def __init__(self, vertices: tuple[Point, ...], closed: bool) -> None:
        pts = np.asarray(vertices, dtype=float)
        if len(pts) < 2:
            raise ValueError("PathTracker needs at least two vertices")
        if closed:
            pts = np.vstack([pts, pts[:1]])
        self.a = pts[:-1]
        self.d = pts[1:] - pts[:-1]
        self.length = np.linalg.norm(self.d, axis=1)
        self.cum = np.concatenate([[0.0], np.cumsum(self.length)])
        self.closed = closed
        self.n = len(self.a)
        self.index = 0
        self.laps = 0

    def _project(self, i: int, x: float, y: float) -> tuple[float, float]:
        ax, ay = self.a[i]
        dx, dy = self.d[i]
        t = ((x - ax) * dx + (y - ay) * dy) / (self.length[i] ** 2)
        t = min(max(t, 0.0), 1.0)
        px, py = ax + t * dx, ay + t * dy
        return t, (x - px) ** 2 + (y - py) ** 2

    def locate(self, x: float, y: float) -> None:
        """Start on the nearest segment (at reset)."""
        d2 = [self._project(i, x, y)[1] for i in range(self.n)]
        self.index = int(np.argmin(d2))
        self.laps = 0

    def update(self, x: float, y: float) -> tuple[float, float, float]:
        """Arc length (m) of the nearest point, the current segment's direction (rad), and the
        signed offset (m) from its line, positive to the right of the travel direction."""
        i = self.index
        j = (i + 1) % self.n if self.closed else min(i + 1, self.n - 1)
        ti, di = self._project(i, x, y)
        tj, dj = self._project(j, x, y)
        if j != i and dj < di and tj > 0.0:
            if self.closed and j == 0:
                self.laps += 1
            self.index, ti = j, tj
        i = self.index
        s = self.laps * self.cum[-1] + self.cum[i] + ti * self.length[i]
        (ax, ay), (dx, dy) = self.a[i], self.d[i]
        right = (dy * (x - ax) - dx * (y - ay)) / self.length[i]
        return float(s), math.atan2(dy, dx), float(right)


def offset_polyline(
    vertices: tuple[Point, ...], closed: bool, offset_m: float
) -> tuple[Point, ...]:
    """The polyline moved ``offset_m`` to the right of its travel direction, corners joined
    where the moved lines meet (for a wall followed on the left: the reference line)."""
    pts = np.asarray(vertices, dtype=float)
    n = len(pts)
    segs = [(pts[i], pts[(i + 1) % n]) for i in range(n if closed else n - 1)]
    lines = []
    for a, b in segs:
        u = (b - a) / np.linalg.norm(b - a)
        normal = np.array([u[1], -u[0]])  # right of travel
        lines.append((a + offset_m * normal, u))
    out = []
    m = len(lines)
    for k in range(n):
        if not closed and k == 0:
            out.append(tuple(lines[0][0]))
            continue
        if not closed and k == n - 1:
            p, u = lines[-1]
            out.append(tuple(p + u * np.linalg.norm(segs[-1][1] - segs[-1][0])))
            continue
        (p1, u1), (p2, u2) = lines[(k - 1) % m], lines[k % m]
        den = u1[0] * u2[1] - u1[1] * u2[0]
        if abs(den) < 1e-12:  # collinear: no corner
            out.append(tuple(p2))
            continue
        t = ((p2[0] - p1[0]) * u2[1] - (p2[1] - p1[1]) * u2[0]) / den
        out.append(tuple(p1 + t * u1))
    return tuple((float(x), float(y)) for x, y in out)
