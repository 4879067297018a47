"""Top-down drawing of an env's state with pygame (imported only when rendering).

Draws walls, the robot body with its driven wheels and castors, sonar beams and echoes, the goal
pose or the reference line, and the true (blue) and dead-reckoned (orange) trails.

pygame has one display per process. Human-mode renderers share it: each draws into its own
surface and shows it in the one window; the display is shut down when the last human-mode
renderer is closed, never while another still uses it. ``rgb_array`` rendering draws on an
off-screen surface and never touches the display or the process's environment (no
``SDL_VIDEODRIVER`` is set).
"""

from __future__ import annotations

import math
import weakref
from typing import Any

import numpy as np
from gymnasium.error import DependencyNotInstalled

SIZE = 640
BG = (245, 245, 240)
WALL = (60, 60, 60)
BODY = (90, 130, 200)
WHEEL = (30, 30, 30)
TRUE_TRAIL = (40, 90, 220)
EST_TRAIL = (240, 140, 30)
BEAM = (200, 60, 60)
GOAL = (30, 160, 60)


_HUMAN_RENDERERS: weakref.WeakSet = weakref.WeakSet()  # open human renderers sharing the display


class Renderer:
    def __init__(self, mode: str, fps: int) -> None:
        try:
            import pygame
        except ImportError as e:  # pragma: no cover - depends on the install
            raise DependencyNotInstalled(
                'pygame is not installed, run `pip install "wmr-gym[render]"`'
            ) from e
        self.pg = pygame
        self.mode = mode
        self.fps = fps
        self.window: Any = None
        self._open = False
        if mode == "human":
            self._attach_display()
            self.clock = pygame.time.Clock()
        self.surf = pygame.Surface((SIZE, SIZE))
        self._view: Any = None

    def _fit(self, env) -> None:
        xmin, ymin, xmax, ymax = env.world.bounds()
        if env.world.name == "thesis_wall":  # an infinite wall: frame the action instead
            xmin, xmax, ymin, ymax = -3.0, 8.0, -2.0, 12.0
        goal = getattr(env, "goal", None)
        if env.world.name == "open_floor" and goal is not None:  # frame start and goal
            sx, sy = env.trail_true[0]
            xmin, xmax = min(sx, goal[0]) - 3.0, max(sx, goal[0]) + 3.0
            ymin, ymax = min(sy, goal[1]) - 3.0, max(sy, goal[1]) + 3.0
        pad = 1.0
        span = max(xmax - xmin, ymax - ymin) + 2 * pad
        self._view = (xmin - pad, ymin - pad, SIZE / span, env.world)

    def _px(self, x: float, y: float) -> tuple[int, int]:
        x0, y0, k, _ = self._view
        return int((x - x0) * k), int(SIZE - (y - y0) * k)

    def draw(self, env):
        pg = self.pg
        if self._view is None or self._view[3] is not env.world:
            self._fit(env)
        k = self._view[2]
        s = self.surf
        s.fill(BG)
        thick = max(2, int(env.world.wall_thickness_m * k))
        for a, b in env.world.walls:
            pg.draw.line(s, WALL, self._px(*a), self._px(*b), thick)
        self._task_overlay(env)
        for trail, col in ((env.trail_est, EST_TRAIL), (env.trail_true, TRUE_TRAIL)):
            if len(trail) > 1:
                pg.draw.lines(s, col, False, [self._px(*p) for p in trail[-2000:]], 2)
        self._robot(env)
        if self.mode == "human":
            if not self._open or not pg.display.get_init() or pg.display.get_surface() is None:
                self._attach_display()  # after close(), or if someone else shut the display
            pg.event.pump()
            self.window.blit(s, (0, 0))
            pg.display.flip()
            self.clock.tick(self.fps)
            return None
        return np.transpose(np.array(pg.surfarray.pixels3d(s)), axes=(1, 0, 2)).copy()

    def _task_overlay(self, env) -> None:
        pg = self.pg
        goal = getattr(env, "goal", None)
        if goal is not None:
            gx, gy, gth = goal
            pg.draw.circle(self.surf, GOAL, self._px(gx, gy), 6)
            pg.draw.line(
                self.surf,
                GOAL,
                self._px(gx, gy),
                self._px(gx + math.cos(gth), gy + math.sin(gth)),
                3,
            )
        tracker = getattr(env, "tracker", None)
        if tracker is not None:  # the reference line the task measures against
            pts = [tuple(p) for p in tracker.a] + [tuple(tracker.a[-1] + tracker.d[-1])]
            pg.draw.lines(self.surf, GOAL, False, [self._px(*p) for p in pts], 1)

    def _robot(self, env) -> None:
        pg = self.pg
        p = env.params
        x, y, th = env.plant.pose
        c, sn = math.cos(th), math.sin(th)

        def world(bx: float, by: float) -> tuple[int, int]:
            return self._px(x + c * bx - sn * by, y + sn * bx + c * by)

        lb, la = p.half_length_m, p.half_track_m
        body = [world(lb, la), world(lb, -la), world(-lb, -la), world(-lb, la)]
        pg.draw.polygon(self.surf, BODY, body)
        pg.draw.polygon(self.surf, WHEEL, body, 1)
        r, w = p.wheel_radius_m, p.wheel_width_m
        for side in (1, -1):
            yy = side * la
            wheel = [world(r, yy + w), world(r, yy - w), world(-r, yy - w), world(-r, yy + w)]
            pg.draw.polygon(self.surf, WHEEL, wheel)
        k = self._view[2]
        for cx, cy in (
            (p.castor_x_offset_m, p.castor_y_offset_m),
            (-p.castor_x_offset_m, -p.castor_y_offset_m),
        ):
            pg.draw.circle(
                self.surf, WHEEL, world(cx * 0.9, cy), max(2, int(p.castor_radius_m * k * 2))
            )
        pg.draw.line(self.surf, (255, 255, 255), world(0, 0), world(lb, 0), 2)
        sonars = env.sonars
        if sonars is None:
            return
        for spec, rng_m, echo in zip(sonars.specs, sonars.ranges_m, sonars.echo, strict=True):
            a0 = spec.direction_rad
            origin = world(spec.x_m, spec.y_m)
            for off in (-spec.cone_half_angle_rad, spec.cone_half_angle_rad):
                bx = spec.x_m + rng_m * math.cos(a0 + off)
                by = spec.y_m + rng_m * math.sin(a0 + off)
                pg.draw.line(self.surf, BEAM, origin, world(bx, by), 1)
            if echo is not None:
                pg.draw.circle(self.surf, BEAM, self._px(*echo), 4)

    def _attach_display(self) -> None:
        pg = self.pg
        if not pg.display.get_init():
            pg.display.init()
        self.window = pg.display.get_surface()
        if self.window is None or self.window.get_size() != (SIZE, SIZE):
            self.window = pg.display.set_mode((SIZE, SIZE))
            pg.display.set_caption("wmr_gym")
        self._open = True
        _HUMAN_RENDERERS.add(self)

    def close(self) -> None:
        """Release the display; it is shut down only when no other human renderer is open."""
        if self.mode != "human" or not self._open:
            return
        self._open = False
        self.window = None
        _HUMAN_RENDERERS.discard(self)
        if not _HUMAN_RENDERERS and self.pg.display.get_init():
            self.pg.display.quit()
