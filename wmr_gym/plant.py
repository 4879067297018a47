"""The pymunk plant: one rigid body driven by :mod:`wmr_gym.dynamics`, in a world of walls.

pymunk is imported here and nowhere else in the package.

Each physics sub-step of ``dt`` seconds:

1. the motor torques are checked (NaN/inf raise ``ValueError``) and saturated to
   ``[tau_min, tau_max]``; the saturation is reported;
2. inside the body's ``velocity_func`` (pymunk's velocity-integration phase) the body-frame speed
   v, lateral slip speed and yaw rate w are read off the body, ``dynamics.forward_dynamics`` gives
   the accelerations and the wheel/castor floor forces, and their net force and moment are
   integrated (semi-implicit Euler);
3. the **lateral no-slip constraint** at the driven axle is an impulse that cancels the lateral
   velocity, capped at ``mu (N1 + N2) dt`` (the tyre friction on the driven wheels' normal loads):
   a violent command skids, and the plant reports it;
4. pymunk then resolves wall contacts (static segments), which change the velocity; the
   velocity is read back next sub-step, so walls push the robot as they should.

Chipmunk integrates positions *before* velocities in a step, with the velocity of the previous
step. To keep the rolling constraint second-order accurate the velocity is set along the heading
at the middle of the coming position update, ``theta + w dt / 2``, the chord of the arc the wheels
roll (the same mid-point rule as dead reckoning, 4-3). The plant agrees with the analytic model
integrated finely to well under a centimetre over 10 s (tests).

Longitudinal slip is not modelled (the thesis's no-slip assumption): at the torque limit a wheel
pushes ``beta tau_max / R = 667 N`` while ``mu N`` is only about 240 N, so a real robot of these
numbers would spin its wheels; the plant transmits the traction regardless, and reports
``traction_exceeds_friction`` so users can see it.

Wheel encoders: each wheel's angle integrates its rolling rate ``(v +/- l_a w) / R_i`` with the
plant's *true* radii (unequal radii are an option), so a radius mismatch bends a straight command
into an arc that the encoders cannot see (SPEC 6).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import pymunk

from .dynamics import DEFAULT_WEIGHTS, DynamicsWeights, forward_dynamics
from .params import RobotParams
from .world import World

__all__ = ["PymunkPlant", "PlantState"]

ROBOT_COLLISION_TYPE = 1
WALL_COLLISION_TYPE = 2
ROBOT_CATEGORY = 0b01
WALL_CATEGORY = 0b10
_WALLS_ONLY = pymunk.ShapeFilter(mask=WALL_CATEGORY)
_OUTLINE_SAMPLES = ((1, 1), (1, 0), (1, -1), (0, -1), (-1, -1), (-1, 0), (-1, 1), (0, 1))


@dataclass(frozen=True)
class PlantState:
    """A snapshot of the plant (true values, for info/tests; a controller must not read these)."""

    x_m: float
    y_m: float
    theta_rad: float
    v_m_per_s: float
    w_rad_per_s: float
    wheel_angle_right_rad: float
    wheel_angle_left_rad: float


def _check_torque(name: str, value: float) -> float:
    value = float(value)
    if not math.isfinite(value):
        raise ValueError(f"PymunkPlant: motor torque {name} must be finite, got {value!r}")
    return value


class PymunkPlant:
    """The robot as a pymunk body in a :class:`~wmr_gym.world.World`.

    Parameters
    ----------
    params: the robot (Table 1 and options such as the load).
    world: walls; ``None`` for an empty floor.
    dt: physics sub-step in seconds (default 0.01 s).
    radius_right_m, radius_left_m: the plant's true driven-wheel radii (default: nominal R).
    weights: minimum-norm weights of the dynamics (3-15).
    """

    def __init__(
        self,
        params: RobotParams,
        world: World | None = None,
        dt: float = 0.01,
        radius_right_m: float | None = None,
        radius_left_m: float | None = None,
        weights: DynamicsWeights = DEFAULT_WEIGHTS,
    ) -> None:
        if not (math.isfinite(dt) and dt > 0):
            raise ValueError(f"PymunkPlant: dt must be a positive number of seconds, got {dt!r}")
        for name, r in (("radius_right_m", radius_right_m), ("radius_left_m", radius_left_m)):
            if r is not None and not (math.isfinite(r) and r > 0):
                raise ValueError(f"PymunkPlant: {name} must be > 0, got {r!r}")
        self.params = params
        self.world = world
        self.dt = float(dt)
        self.radius_right_m = params.wheel_radius_m if radius_right_m is None else radius_right_m
        self.radius_left_m = params.wheel_radius_m if radius_left_m is None else radius_left_m
        self.weights = weights
        self.reset()

    # ------------------------------------------------------------------------------------------
    def reset(
        self, x_m: float = 0.0, y_m: float = 0.0, theta_rad: float = 0.0, v_m_per_s: float = 0.0
    ) -> None:
        """Build the pymunk Space afresh (cached contact impulses would break replay)."""
        p = self.params
        space = pymunk.Space()
        space.gravity = (0.0, 0.0)
        space.iterations = 20
        space.collision_slop = 0.005  # m of allowed overlap
        space.collision_bias = 1e-5  # overlap left after 1 s: resolve penetration quickly
        body = pymunk.Body(p.total_mass_kg, p.yaw_inertia_kg_m2)
        body.position = (x_m, y_m)
        body.angle = theta_rad
        body.velocity = (v_m_per_s * math.cos(theta_rad), v_m_per_s * math.sin(theta_rad))
        body.velocity_func = self._velocity_func
        la, lb = p.half_track_m, p.half_length_m
        shape = pymunk.Poly.create_box(body, (2 * lb, 2 * la))
        shape.friction = 0.5
        shape.elasticity = 0.0
        shape.collision_type = ROBOT_COLLISION_TYPE
        shape.filter = pymunk.ShapeFilter(categories=ROBOT_CATEGORY)
        space.add(body, shape)
        self.wall_shapes: list[pymunk.Segment] = []
        if self.world is not None:
            radius = 0.5 * self.world.wall_thickness_m
            for a, b in self.world.walls:
                seg = pymunk.Segment(space.static_body, a, b, radius)
                seg.friction = 0.5
                seg.elasticity = 0.0
                seg.collision_type = WALL_COLLISION_TYPE
                seg.filter = pymunk.ShapeFilter(categories=WALL_CATEGORY)
                space.add(seg)
                self.wall_shapes.append(seg)
        space.on_collision(ROBOT_COLLISION_TYPE, WALL_COLLISION_TYPE, post_solve=self._on_contact)
        self.space, self.body, self.shape = space, body, shape
        self.time_s = 0.0
        self.wheel_angle_right_rad = 0.0
        self.wheel_angle_left_rad = 0.0
        self.v_m_per_s = float(v_m_per_s)
        self.w_rad_per_s = 0.0
        self.lateral_slip_m_per_s = 0.0
        self.skidding = False
        self.in_contact = False
        self.contact_impulse_ns = 0.0
        self.traction_exceeds_friction = False
        self.applied_torque_nm = (0.0, 0.0)
        self.saturated = (False, False)
        self.normal_loads_n = p.rest_normal_loads_n

    # ------------------------------------------------------------------------------------------
    def _on_contact(self, arbiter, space, data) -> None:
        self.in_contact = True
        self.contact_impulse_ns += abs(arbiter.total_impulse)

    def _velocity_func(self, body, gravity, damping, dt) -> None:
        p = self.params
        w = body.angular_velocity
        th = body.angle
        # body-frame velocity along the heading of the position update just made
        mid = th - 0.5 * w * dt
        c, s = math.cos(mid), math.sin(mid)
        vx, vy = body.velocity
        v = vx * c + vy * s
        tau1, tau2 = self.applied_torque_nm
        vdot, wdot, sol = forward_dynamics(
            p, v, w, tau1, tau2, self.weights, self.radius_right_m, self.radius_left_m
        )
        # encoders: the wheels rolled with this (v, w) during that position update
        la = p.half_track_m
        self.wheel_angle_right_rad += (v + la * w) / self.radius_right_m * dt
        self.wheel_angle_left_rad += (v - la * w) / self.radius_left_m * dt
        v_new = v + vdot * dt
        w_new = w + wdot * dt
        mid_new = th + 0.5 * w_new * dt
        # the old world velocity seen in the new frame: its lateral part is what the no-slip
        # impulse has to cancel (centripetal turning of the velocity, plus any slip or wall push);
        # the castors' lateral rolling resistance adds to it
        cn, sn = math.cos(mid_new), math.sin(mid_new)
        m = p.total_mass_kg
        castor_lateral_n = m * v * w - (sol.fy_right + sol.fy_left)  # C3y + C4y, from eq. 4
        lat_free = -vx * sn + vy * cn + castor_lateral_n / m * dt
        cap = p.tire_friction_coeff * (sol.n_right + sol.n_left) * dt
        need = -m * lat_free
        if abs(need) <= cap:
            lat_new = 0.0
            self.skidding = False
        else:
            lat_new = lat_free + math.copysign(cap, need) / m
            self.skidding = True
        self.lateral_slip_m_per_s = lat_new
        body.velocity = (v_new * cn - lat_new * sn, v_new * sn + lat_new * cn)
        body.angular_velocity = w_new
        self.normal_loads_n = (sol.n_right, sol.n_left, sol.n_front, sol.n_rear)
        limit = p.tire_friction_coeff
        self.traction_exceeds_friction = (
            abs(sol.fx_right) > limit * sol.n_right or abs(sol.fx_left) > limit * sol.n_left
        )

    # ------------------------------------------------------------------------------------------
    def saturate(self, tau_right: float, tau_left: float) -> tuple[float, float, bool, bool]:
        """Clip to the motor limits; returns (tau_right, tau_left, sat_right, sat_left)."""
        lo, hi = self.params.motor_torque_min_nm, self.params.motor_torque_max_nm
        t1 = _check_torque("tau_right", tau_right)
        t2 = _check_torque("tau_left", tau_left)
        c1, c2 = min(max(t1, lo), hi), min(max(t2, lo), hi)
        return c1, c2, c1 != t1, c2 != t2

    def step(self, tau_right_nm: float, tau_left_nm: float, n_substeps: int = 1) -> None:
        """Advance ``n_substeps`` physics steps with the motor torques held (zero-order hold)."""
        t1, t2, s1, s2 = self.saturate(tau_right_nm, tau_left_nm)
        self.applied_torque_nm = (t1, t2)
        self.saturated = (s1, s2)
        self.in_contact = False
        self.contact_impulse_ns = 0.0
        skid = False
        space, dt = self.space, self.dt
        for _ in range(n_substeps):
            space.step(dt)
            skid = skid or self.skidding
        self.skidding = skid
        self.time_s += n_substeps * dt
        body = self.body
        w = body.angular_velocity
        mid = body.angle + 0.5 * w * dt
        vx, vy = body.velocity
        self.v_m_per_s = vx * math.cos(mid) + vy * math.sin(mid)
        self.w_rad_per_s = w

    # ------------------------------------------------------------------------------------------
    @property
    def pose(self) -> tuple[float, float, float]:
        """True pose (x m, y m, theta rad), theta unwrapped (continuous)."""
        x, y = self.body.position
        return (x, y, self.body.angle)

    def state(self) -> PlantState:
        x, y, th = self.pose
        return PlantState(
            x,
            y,
            th,
            self.v_m_per_s,
            self.w_rad_per_s,
            self.wheel_angle_right_rad,
            self.wheel_angle_left_rad,
        )

    def wheel_rates(self) -> tuple[float, float]:
        """True wheel spin rates (right, left) in rad/s."""
        la = self.params.half_track_m
        v, w = self.v_m_per_s, self.w_rad_per_s
        return (v + la * w) / self.radius_right_m, (v - la * w) / self.radius_left_m

    # ------------------------------------------------------------------------------------------
    def raycast(
        self, start: tuple[float, float], end: tuple[float, float]
    ) -> tuple[float, float, float] | None:
        """First wall hit on the segment start -> end (world frame, m).

        Returns ``(distance_m, normal_x, normal_y)`` (the wall's outward normal at the hit) or
        ``None``. The robot's own body is never hit.
        """
        info = self.space.segment_query_first(start, end, 0.0, _WALLS_ONLY)
        if info is None:
            return None
        dx, dy = end[0] - start[0], end[1] - start[1]
        n = info.normal
        return (info.alpha * math.hypot(dx, dy), n.x, n.y)

    def clearance(self, max_distance_m: float = 2.0) -> float:
        """Gap (m) between the body and the nearest wall surface, at most ``max_distance_m``.

        Measured from the body outline's four corners and four edge midpoints (0 when touching;
        a wall corner poking between two sample points is seen late, by at most a few cm).
        """
        x, y, th = self.pose
        c, s = math.cos(th), math.sin(th)
        lb, la = self.params.half_length_m, self.params.half_track_m
        best = max_distance_m
        for bx, by in _OUTLINE_SAMPLES:
            px, py = bx * lb, by * la
            q = self.space.point_query_nearest(
                (x + c * px - s * py, y + s * px + c * py), max_distance_m, _WALLS_ONLY
            )
            if q is not None and q.distance < best:
                best = q.distance
        return max(best, 0.0)
