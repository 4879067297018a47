"""Top-down drawing of a robot's :class:`Scene` with pygame (imported only when rendering).

Draws walls, the robot body with its driven wheels and castors, sonar beams and echoes, the goal
pose or the reference line (what the task's :class:`~wmr_gym.tasks.base.Overlay` says), and the
true (blue) and dead-reckoned (orange) trails.

pygame has one display per process. Human-mode renderers share it: each draws into its own
surface and shows it in the one window; the display is shut down when the last human-mode
renderer is closed, never while another still uses it. ``rgb_array`` rendering draws on an
off-screen surface and never touches the display or the process's environment (no
``SDL_VIDEODRIVER`` is set).
"""

from __future__ import annotations

import math
import weakref
from dataclasses import dataclass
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


@dataclass(frozen=True)
class Scene:
    """Everything drawn of one robot (made by :meth:`wmr_gym.envs.core.Sim.scene`)."""

    world: Any
    params: Any
    pose: tuple[float, float, float]
    trail_true: list[tuple[float, float]]
    trail_est: list[tuple[float, float]]
    sonars: tuple[tuple[Any, float, tuple[float, float] | None], ...]  # spec, range m, echo
    overlay: Any  # wmr_gym.tasks.base.Overlay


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

    def _fit(self, scene: Scene) -> None:
        xmin, ymin, xmax, ymax = scene.overlay.frame
        pad = 1.0
        span = max(xmax - xmin, ymax - ymin) + 2 * pad
        self._view = (xmin - pad, ymin - pad, SIZE / span, scene.overlay.frame)

    def _px(self, x: float, y: float) -> tuple[int, int]:
        x0, y0, k, _ = self._view
        return int((x - x0) * k), int(SIZE - (y - y0) * k)

    def draw(self, scene: Scene):
        pg = self.pg
        if self._view is None or self._view[3] != scene.overlay.frame:
            self._fit(scene)
        k = self._view[2]
        s = self.surf
        s.fill(BG)
        thick = max(2, int(scene.world.wall_thickness_m * k))
        for a, b in scene.world.walls:
            pg.draw.line(s, WALL, self._px(*a), self._px(*b), thick)
        self._task_overlay(scene)
        for trail, col in ((scene.trail_est, EST_TRAIL), (scene.trail_true, TRUE_TRAIL)):
            if len(trail) > 1:
                pg.draw.lines(s, col, False, [self._px(*p) for p in trail[-2000:]], 2)
        self._robot(scene)
        if self.mode == "human":
            if not self._open or not pg.display.get_init() or pg.display.get_surface() is None:
                self._attach_display()  # after close(), or if someone else shut the display
            pg.event.pump()
            self.window.blit(s, (0, 0))
            pg.display.flip()
            self.clock.tick(self.fps)
            return None
        return np.transpose(np.array(pg.surfarray.pixels3d(s)), axes=(1, 0, 2)).copy()

    def _task_overlay(self, scene: Scene) -> None:
        pg = self.pg
        goal = scene.overlay.goal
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
        line = scene.overlay.polyline
        if line:  # the reference line the task measures against
            pg.draw.lines(self.surf, GOAL, False, [self._px(*p) for p in line], 1)

    def _robot(self, scene: Scene) -> None:
        pg = self.pg
        p = scene.params
        x, y, th = scene.pose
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
        for spec, rng_m, echo in scene.sonars:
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
