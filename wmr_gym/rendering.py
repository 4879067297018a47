"""Top-down drawing of a robot's :class:`Scene` with pygame (imported only when rendering).

Draws walls, the robot body with its driven wheels and castors, sonar beams and echoes, the goal
pose or the reference line (what the task's :class:`~wmr_gym.tasks.base.Overlay` says), and the
true (blue) and dead-reckoned (orange) trails; over them, a scale bar (bottom left, a round length
in metres), the episode's time (top left, seconds) and each driven wheel's motor torque as a bar
against its limit (top right: left wheel ``L`` above right wheel ``R``, zero at the middle, full
length at the limit, positive to the right; red when the wheel is at the limit).

Without pygame (a plain ``pip install wmr-gym``), ``rgb_array`` frames are drawn by
:mod:`wmr_gym._raster`, a NumPy stand-in for the pygame calls used here (same shapes in the same
places; a bitmap font for the labels), and the envs declare ``rgb_array`` as their only render
mode (:data:`RENDER_MODES`): ``human`` needs a window, which needs pygame (``[render]`` extra).

pygame has one display per process. Human-mode renderers share it: each draws into its own
surface and shows it in the one window; the display is shut down when the last human-mode
renderer is closed, never while another still uses it. ``rgb_array`` rendering draws on an
off-screen surface and never touches the display or the process's environment (no
``SDL_VIDEODRIVER`` is set).
"""

from __future__ import annotations

import importlib.util
import math
import weakref
from dataclasses import dataclass
from typing import Any

import numpy as np
from gymnasium.error import DependencyNotInstalled

#: the render modes of the single envs: ``human`` only where pygame is installed
RENDER_MODES = (["human"] if importlib.util.find_spec("pygame") else []) + ["rgb_array"]
#: the drawing backends of :class:`Renderer`
BACKENDS = ("auto", "pygame", "numpy")

SIZE = 640
BG = (245, 245, 240)
WALL = (60, 60, 60)
BODY = (90, 130, 200)
WHEEL = (30, 30, 30)
TRUE_TRAIL = (40, 90, 220)
EST_TRAIL = (240, 140, 30)
BEAM = (200, 60, 60)
GOAL = (30, 160, 60)
HUD_BG = (255, 255, 255)
HUD_INK = (20, 20, 20)
HUD_EDGE = (150, 150, 150)
TORQUE = (70, 90, 200)
TORQUE_AT_LIMIT = (215, 40, 40)
#: the torque bars: each half (the zero mark to the limit) is this many pixels long
TORQUE_HALF_PX = 80
#: scale bar lengths (m) the renderer chooses from: the longest that fits in a quarter frame
SCALE_BAR_M = (0.05, 0.1, 0.2, 0.25, 0.5, 1.0, 2.0, 2.5, 5.0, 10.0, 20.0, 50.0)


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
    time_s: float | None = None  # the episode's time
    torque_nm: tuple[float, float] | None = None  # motor torques, (left, right) as the action
    torque_limit_nm: float | None = None


_HUMAN_RENDERERS: weakref.WeakSet = weakref.WeakSet()  # open human renderers sharing the display


class Renderer:
    """Draws :class:`Scene` frames, ``mode`` ``"human"`` (a window) or ``"rgb_array"``.

    ``backend``: ``"pygame"``, ``"numpy"`` (:mod:`wmr_gym._raster`, ``rgb_array`` only), or
    ``"auto"``: pygame when it is installed, else NumPy for ``rgb_array``."""

    def __init__(self, mode: str, fps: int, backend: str = "auto") -> None:
        if backend not in BACKENDS:
            raise ValueError(f"backend={backend!r}: one of {BACKENDS}")
        if backend == "numpy" and mode == "human":
            raise ValueError("backend='numpy' draws rgb_array frames only, not mode='human'")
        pygame: Any = None
        if backend != "numpy":
            try:
                import pygame
            except ImportError as e:
                if backend == "pygame" or mode == "human":
                    raise DependencyNotInstalled(
                        f"render_mode={mode!r} needs pygame, which is not installed: "
                        'pip install "wmr-gym[render]"'
                    ) from e
        if pygame is None:
            from . import _raster as pygame
        #: the drawing backend in use, "pygame" or "numpy"
        self.backend = "numpy" if pygame.__name__ == "wmr_gym._raster" else "pygame"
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
        pygame.font.init()  # no display needed
        self.font = pygame.font.Font(None, 20)
        #: the scale bar of the last frame, in metres
        self.scale_bar_m: float | None = None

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
        self._hud(scene)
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

    def _label(self, text: str, at: tuple[int, int], anchor: str = "topleft") -> Any:
        img = self.font.render(text, True, HUD_INK)
        rect = img.get_rect(**{anchor: at})
        self.surf.blit(img, rect)
        return rect

    def _panel(self, rect: Any) -> None:
        self.pg.draw.rect(self.surf, HUD_BG, rect.inflate(8, 6))
        self.pg.draw.rect(self.surf, HUD_EDGE, rect.inflate(8, 6), 1)

    def _hud(self, scene: Scene) -> None:
        """Scale bar, time and torque bars (see the module docstring)."""
        pg, s, k = self.pg, self.surf, self._view[2]
        fits = [m for m in SCALE_BAR_M if m * k <= SIZE / 4]
        self.scale_bar_m = bar_m = fits[-1] if fits else SCALE_BAR_M[0]
        n = int(round(bar_m * k))
        x0, y0 = 16, SIZE - 16
        label = f"{bar_m:g} m"
        self._panel(pg.Rect(x0, y0 - 24, max(n, self.font.size(label)[0]), 28))
        pg.draw.line(s, HUD_INK, (x0, y0), (x0 + n - 1, y0), 3)
        for x in (x0, x0 + n - 1):
            pg.draw.line(s, HUD_INK, (x, y0 - 6), (x, y0), 1)
        self._label(label, (x0, y0 - 8), "bottomleft")
        if scene.time_s is not None:
            text = f"t = {scene.time_s:.2f} s"
            self._panel(pg.Rect((12, 10), self.font.size(text)))
            self._label(text, (12, 10))
        if scene.torque_nm is None or scene.torque_limit_nm is None:
            return
        lim = scene.torque_limit_nm
        title = f"torque (limit {lim:g} N m)"
        width = 2 * TORQUE_HALF_PX + 18
        self._panel(pg.Rect(SIZE - 12 - width, 10, width, 58))
        self._label(title, (SIZE - 12 - width // 2, 10), "midtop")
        mid = SIZE - 12 - TORQUE_HALF_PX
        for row, (name, tau) in enumerate(zip(("L", "R"), scene.torque_nm, strict=True)):
            y = 32 + 18 * row
            self._label(name, (SIZE - 12 - width, y + 6), "midleft")
            track = pg.Rect(mid - TORQUE_HALF_PX, y, 2 * TORQUE_HALF_PX, 12)
            pg.draw.rect(s, BG, track)
            pg.draw.rect(s, HUD_EDGE, track, 1)
            frac = max(-1.0, min(1.0, tau / lim))
            fill = int(round(abs(frac) * (TORQUE_HALF_PX - 1)))  # pixels beside the zero mark
            if fill:
                at_limit = abs(tau) >= lim * (1 - 1e-9)
                x = mid + 1 if frac > 0 else mid - fill
                pg.draw.rect(s, TORQUE_AT_LIMIT if at_limit else TORQUE, (x, y + 1, fill, 10))
            pg.draw.line(s, HUD_INK, (mid, y - 2), (mid, y + 13), 1)  # zero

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
