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

from . import _kernels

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


class WallBatch:
    """The walls of N worlds as padded NumPy arrays, for batched ray casts and clearances.

    World ``i``'s walls occupy rows ``[i, :n_i]`` of ``a`` and ``b`` (segment end points, m, in
    that world's own frame); padding rows are masked out. Each wall is a capsule of radius
    ``wall_thickness_m / 2`` around its segment, exactly as the pymunk plant's ``Segment`` shapes
    are, so these queries see the same surfaces the contact solver does (tested against pymunk's
    ``segment_query_first`` and ``point_query_nearest``).
    """

    def __init__(self, n: int, max_walls: int = 4) -> None:
        self.n = n
        self._alloc(max_walls)  # grows to the largest world set (the arrays' last axis)

    def _alloc(self, s: int) -> None:
        self.a = np.zeros((self.n, s, 2))
        self.b = np.ones((self.n, s, 2))
        self.valid = np.zeros((self.n, s), dtype=bool)
        self.radius = np.full((self.n, 1), 0.1)
        self._derive()

    def _derive(self) -> None:
        d = self.b - self.a
        length = np.linalg.norm(d, axis=-1)
        self.length = np.where(self.valid, length, 1.0)
        self.u = d / self.length[..., None]  # unit direction
        self._ax, self._ay = self.a[..., 0].copy(), self.a[..., 1].copy()
        self._bx, self._by = self.b[..., 0].copy(), self.b[..., 1].copy()
        self._ux, self._uy = self.u[..., 0].copy(), self.u[..., 1].copy()
        #: the compiled kernels' wall arguments (wmr_gym._kernels), in their order
        self._arrays = (
            self._ax, self._ay, self._bx, self._by, self._ux, self._uy,
            self.length, self.valid, self.radius,
        )  # fmt: skip
        self._all_rows = np.arange(self.n)

    def _rows(self, rows: np.ndarray | None) -> np.ndarray:
        return self._all_rows if rows is None else np.asarray(rows, dtype=np.int64)

    def set(self, i: int, world: World | None) -> None:
        """Row ``i`` becomes ``world``'s walls (``None``: no walls)."""
        walls = () if world is None else world.walls
        if len(walls) > self.a.shape[1]:
            old = (self.a, self.b, self.valid, self.radius)
            self._alloc(len(walls))
            k = old[0].shape[1]
            self.a[:, :k], self.b[:, :k], self.valid[:, :k], self.radius[:] = old
        self.valid[i] = False
        self.a[i] = 0.0
        self.b[i] = 1.0
        for k, (p, q) in enumerate(walls):
            self.a[i, k], self.b[i, k] = p, q
            self.valid[i, k] = True
        if world is not None:
            self.radius[i] = 0.5 * world.wall_thickness_m
        self._derive()

    def raycast(
        self,
        origin: np.ndarray,
        direction: np.ndarray,
        max_range_m: float | np.ndarray,
        rows: np.ndarray | None = None,
    ) -> tuple[np.ndarray, np.ndarray]:
        """First wall surface hit by each ray.

        ``origin``, ``direction`` (unit): shape (M, R, 2), in each world's frame, for the worlds
        ``rows`` (indices, default all N). Returns the distance (M, R) (``inf`` where nothing is
        hit within ``max_range_m``) and the cosine of the incidence angle at the hit,
        ``-direction . normal`` (M, R), with ``normal`` the surface's outward unit normal there.
        """
        if _kernels.NUMBA:
            reach = np.broadcast_to(np.asarray(max_range_m, dtype=float), origin.shape[1:2])
            return _kernels.raycast(
                origin, direction, np.ascontiguousarray(reach), self._rows(rows), *self._arrays
            )
        sel = slice(None) if rows is None else rows
        ox, oy = origin[..., 0:1], origin[..., 1:2]  # (M, R, 1)
        dx, dy = direction[..., 0:1], direction[..., 1:2]
        ax, ay = self._ax[sel, None], self._ay[sel, None]  # (M, 1, S)
        ux, uy = self._ux[sel, None], self._uy[sel, None]
        bx, by = self._bx[sel, None], self._by[sel, None]
        length, valid = self.length[sel, None], self.valid[sel, None]
        r = self.radius[sel, :, None]
        rx, ry = ox - ax, oy - ay
        h = rx * -uy + ry * ux  # signed height of the origin over the segment line
        dn = dx * -uy + dy * ux
        side = np.where(h >= 0, 1.0, -1.0)
        with np.errstate(divide="ignore", invalid="ignore"):
            t = (side * r - h) / dn  # to the face on the origin's side
            along = rx * ux + ry * uy + t * (dx * ux + dy * uy)
            ok = (side * dn < 0) & (t >= 0) & (along >= 0) & (along <= length)
            best = np.where(ok, t, np.inf)
            cos_inc = -side * dn
            for cx, cy in ((rx, ry), (ox - bx, oy - by)):
                # end cap: |c + t d|^2 = r^2, smallest root >= 0; there -d.n = -(c.d + t) / r
                bq = cx * dx + cy * dy
                disc = bq * bq - (cx * cx + cy * cy - r * r)
                t = -bq - np.sqrt(disc)
                closer = (disc >= 0) & (t >= 0) & (t < best)
                best = np.where(closer, t, best)
                cos_inc = np.where(closer, -(bq + t) / r, cos_inc)
        best = np.where(valid, best, np.inf)
        k = np.argmin(best, axis=-1)[..., None]
        dist = np.take_along_axis(best, k, axis=-1)[..., 0]
        cos_inc = np.take_along_axis(cos_inc, k, axis=-1)[..., 0]
        return np.where(dist <= max_range_m, dist, np.inf), cos_inc

    def clearance(
        self, points: np.ndarray, max_distance_m: float, rows: np.ndarray | None = None
    ) -> np.ndarray:
        """Smallest gap (m) between points (M, P, 2) and any wall surface of their world (the
        worlds ``rows``, default all N), in [0, ``max_distance_m``]; shape (M,)."""
        if _kernels.NUMBA:
            a = self._arrays
            return _kernels.clearance(
                points, float(max_distance_m), self._rows(rows), a[0], a[1], *a[4:]
            )
        sel = slice(None) if rows is None else rows
        rx = points[..., 0:1] - self._ax[sel, None]  # (M, P, S)
        ry = points[..., 1:2] - self._ay[sel, None]
        ux, uy = self._ux[sel, None], self._uy[sel, None]
        t = np.clip(rx * ux + ry * uy, 0.0, self.length[sel, None])
        ex, ey = rx - t * ux, ry - t * uy
        gap = np.sqrt(ex * ex + ey * ey) - self.radius[sel, :, None]
        gap = np.where(self.valid[sel, None], gap, np.inf)
        return np.clip(gap.min(axis=(1, 2)), 0.0, max_distance_m)


class TrackerBatch:
    """:class:`PathTracker` for N robots, each along its own polyline (padded arrays).

    Same arithmetic as :class:`PathTracker`, row by row: arc length of the nearest point
    (continuous through corners, growing lap after lap on closed paths), the current segment's
    direction and the signed offset to the right of the travel direction.
    """

    def __init__(self, n: int) -> None:
        self.n = n
        self._rows = np.arange(n)
        self._alloc(8)
        self._seg = np.concatenate([self.a, self.d, self.length[..., None]], axis=-1)
        self.index = np.zeros(n, dtype=int)
        self.laps = np.zeros(n, dtype=int)
        self.nseg = np.ones(n, dtype=int)
        self.closed = np.zeros(n, dtype=bool)
        self.polylines: list[tuple[Point, ...]] = [() for _ in range(n)]
        self._single: PathTracker | None = None

    def _alloc(self, s: int) -> None:
        self.a = np.zeros((self.n, s, 2))
        self.d = np.ones((self.n, s, 2))
        self.length = np.ones((self.n, s))
        self.cum = np.zeros((self.n, s + 1))
        self.total = np.ones(self.n)

    def set(self, i: int, vertices: tuple[Point, ...], closed: bool, x: float, y: float) -> None:
        """Row ``i`` follows ``vertices``, starting on the segment nearest to (x, y)."""
        single = PathTracker(vertices, closed)
        m = single.n
        if m > self.a.shape[1]:
            old = (self.a, self.d, self.length, self.cum, self.total)
            k = old[0].shape[1]
            self._alloc(m)
            self.a[:, :k], self.d[:, :k], self.length[:, :k] = old[0], old[1], old[2]
            self.cum[:, : k + 1], self.total[:] = old[3], old[4]
        self.a[i], self.d[i], self.length[i], self.cum[i] = 0.0, 1.0, 1.0, 0.0
        self.a[i, :m], self.d[i, :m], self.length[i, :m] = single.a, single.d, single.length
        self.cum[i, : m + 1] = single.cum
        self.total[i] = single.cum[-1]
        self.nseg[i], self.closed[i] = m, closed
        self._seg = np.concatenate([self.a, self.d, self.length[..., None]], axis=-1)
        single.locate(x, y)
        self.index[i], self.laps[i] = single.index, 0
        self.polylines[i] = tuple(vertices)
        self._single = single if self.n == 1 else None

    def _update_single(self, x, y, commit) -> tuple[float, float, float]:
        tr = self._single
        assert tr is not None
        keep = bool(np.all(commit))
        index, laps = tr.index, tr.laps
        s, direction, right = tr.update(float(x), float(y))
        if not keep:
            tr.index, tr.laps = index, laps
        self.index[0], self.laps[0] = tr.index, tr.laps
        return s, direction, right

    def _project(self, i: np.ndarray, x: np.ndarray, y: np.ndarray):
        seg = self._seg[self._rows, i]  # (N, 5): ax, ay, dx, dy, length
        ax, ay, dx, dy, length = seg[:, 0], seg[:, 1], seg[:, 2], seg[:, 3], seg[:, 4]
        t = np.clip(((x - ax) * dx + (y - ay) * dy) / (length**2), 0.0, 1.0)
        ex, ey = x - (ax + t * dx), y - (ay + t * dy)
        return t, ex * ex + ey * ey, seg

    def update(
        self, x: np.ndarray, y: np.ndarray, commit: bool | np.ndarray = True
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(arc length m, segment direction rad, signed offset m), each (N,).

        The move to the next segment is kept for the rows in ``commit`` (all, none, or a mask);
        ``commit=False`` only looks. One robot runs on :class:`PathTracker` (plain floats)."""
        if not isinstance(x, np.ndarray):  # one robot, plain numbers (scalar mode)
            assert self._single is not None, "plain-number updates need a one-robot tracker"
            return self._update_single(x, y, commit)
        if self._single is not None:
            s, d, r = self._update_single(x[0], y[0], commit)
            return np.array([s]), np.array([d]), np.array([r])
        i = self.index
        j = np.where(self.closed, (i + 1) % self.nseg, np.minimum(i + 1, self.nseg - 1))
        ti, di, seg_i = self._project(i, x, y)
        tj, dj, seg_j = self._project(j, x, y)
        move = (j != i) & (dj < di) & (tj > 0.0)
        laps = self.laps + (move & self.closed & (j == 0))
        i = np.where(move, j, i)
        if commit is True:
            self.laps, self.index = laps, i
        elif commit is not False:
            self.laps = np.where(commit, laps, self.laps)
            self.index = np.where(commit, i, self.index)
        t = np.where(move, tj, ti)
        seg = np.where(move[:, None], seg_j, seg_i)
        ax, ay, dx, dy, length = seg[:, 0], seg[:, 1], seg[:, 2], seg[:, 3], seg[:, 4]
        s = laps * self.total + self.cum[self._rows, i] + t * length
        right = (dy * (x - ax) - dx * (y - ay)) / length
        return s, np.arctan2(dy, dx), right
