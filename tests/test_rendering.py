"""Rendering has no side effects on other envs or on the process (issue 12, item 8)."""

import os
import shutil
import subprocess
import sys
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import wmr_gym  # noqa: F401

pygame = pytest.importorskip("pygame")
ROOT = Path(__file__).resolve().parent.parent


def test_closing_one_human_env_leaves_the_other_drawing():
    # conftest sets SDL_VIDEODRIVER=dummy: a real display surface, no window on screen
    a = gym.make("WMRPointToPose-v2", render_mode="human")
    b = gym.make("WMRWallFollow-v2", render_mode="human")
    a.reset(seed=0)
    b.reset(seed=0)
    a.render()
    b.render()
    a.close()
    assert pygame.display.get_init()  # b still holds the display
    for _ in range(3):
        b.step(b.action_space.sample())
        b.render()  # pygame.error "display Surface quit" if a's close had shut it
    a.close()  # closing twice does not release b's share
    assert pygame.display.get_init()
    b.close()
    assert not pygame.display.get_init()  # the last one out shuts the display
    c = gym.make("WMRPointToPose-v2", render_mode="human")  # and it comes back when needed
    c.reset(seed=1)
    c.render()
    assert pygame.display.get_surface() is not None
    c.close()


def test_rgb_array_render_leaves_the_process_environment_alone():
    code = (
        "import os, gymnasium as gym, numpy as np, wmr_gym\n"
        "env = gym.make('WMRPointToPose-v2', render_mode='rgb_array')\n"
        "env.reset(seed=0)\n"
        "img = env.render()\n"
        "env.close()\n"
        "print(img.shape, len(np.unique(img.reshape(-1, 3), axis=0)), "
        "os.environ.get('SDL_VIDEODRIVER'))\n"
    )
    env = {k: v for k, v in os.environ.items() if k not in ("SDL_VIDEODRIVER", "DISPLAY")}
    env["PYTHONPATH"] = str(ROOT)
    proc = subprocess.run(
        [sys.executable, "-c", code], cwd=ROOT, env=env, capture_output=True, text=True, timeout=60
    )
    assert proc.returncode == 0, proc.stderr[-2000:]
    shape, colours, driver = proc.stdout.strip().splitlines()[-1].rsplit(" ", 2)
    assert shape == "(640, 640, 3)" and int(colours) > 3  # a drawing, not a blank frame
    assert driver == "None"


def test_rgb_array_frames_do_not_depend_on_a_human_env_being_open():
    r = gym.make("WMRPointToPose-v2", render_mode="rgb_array")
    r.reset(seed=2)
    before = r.render()
    h = gym.make("WMRPointToPose-v2", render_mode="human")
    h.reset(seed=3)
    h.render()
    h.close()
    np.testing.assert_array_equal(r.render(), before)
    r.close()


# --- what the frame shows: scale bar, time, torque bars (issue 14, item 4) -------------------
from dataclasses import replace  # noqa: E402
from types import SimpleNamespace  # noqa: E402

from wmr_gym import rendering  # noqa: E402

LIMIT = 30.0


def _scene(env_id="WMRWallFollow-v2", **changes):
    env = gym.make(env_id)
    env.reset(seed=0)
    scene = env.unwrapped.sim.scene(0)
    env.close()
    return replace(scene, **changes)


def _draw(scene, backend="auto"):
    r = rendering.Renderer("rgb_array", 20, backend)
    return r.draw(scene), r


#: the HUD tests run on both drawing backends (pygame, and NumPy for an install without it)
on_both_backends = pytest.mark.parametrize("backend", ["pygame", "numpy"])


def _runs(frame, colour, top=90):
    """Per row of the top ``top`` rows: (first x, last x) of the pixels of ``colour``."""
    mask = np.all(frame[:top] == colour, axis=-1)
    return {
        int(y): (int(xs[0]), int(xs[-1]))
        for y in range(top)
        if (xs := np.flatnonzero(mask[y])).size
    }


def _bars(frame, colour):
    """The torque bars of ``colour`` as (top row, first x, last x), top to bottom."""
    rows = _runs(frame, colour)
    bars, last = [], None
    for y in sorted(rows):
        if last is None or y != last + 1:
            bars.append((y, *rows[y]))
        last = y
    return bars


@on_both_backends
def test_torque_bars_grow_with_the_torque_and_point_its_way(backend):
    frame, _ = _draw(_scene(torque_nm=(0.0, 0.0), torque_limit_nm=LIMIT), backend)
    assert _bars(frame, rendering.TORQUE) == [] and _bars(frame, rendering.TORQUE_AT_LIMIT) == []
    frame, _ = _draw(_scene(torque_nm=(15.0, -7.5), torque_limit_nm=LIMIT), backend)
    (y_l, l0, l1), (y_r, r0, r1) = _bars(frame, rendering.TORQUE)
    assert y_l < y_r  # left wheel above right
    assert (
        l0 == r1 + 2
    )  # both start at the zero mark: left grows to the right (+), right to the left (-)
    assert (l1 - l0 + 1) == pytest.approx(2 * (r1 - r0 + 1), abs=1)  # 15 vs 7.5 N m
    assert _bars(frame, rendering.TORQUE_AT_LIMIT) == []
    half = l1 - l0 + 1
    frame, _ = _draw(_scene(torque_nm=(-LIMIT, 45.0), torque_limit_nm=LIMIT), backend)
    (_, a0, a1), (_, b0, b1) = _bars(frame, rendering.TORQUE_AT_LIMIT)
    assert _bars(frame, rendering.TORQUE) == []  # at (or past) the limit: the red colour
    assert a1 - a0 + 1 == b1 - b0 + 1 == pytest.approx(2 * half, abs=1)  # full; 45 is clipped
    assert a1 + 2 == b0 == l0  # -30 to the left of zero, +45 to the right


def test_env_frames_show_the_motor_torques_the_info_reports():
    env = gym.make("WMRWallFollow-v2", render_mode="rgb_array")
    env.reset(seed=0)
    _, _, _, _, info = env.step(np.array([0.8, -0.4], dtype=np.float32))
    left, right = info["motor_torque"]
    assert left > 0 > right and not info["saturated"].any()
    (_, l0, l1), (_, r0, r1) = _bars(env.render(), rendering.TORQUE)
    assert (l1 - l0 + 1) / (r1 - r0 + 1) == pytest.approx(left / -right, rel=0.05)
    _, _, _, _, info = env.step(np.array([1.0, 1.0], dtype=np.float32))
    assert info["saturated"].all()
    assert len(_bars(env.render(), rendering.TORQUE_AT_LIMIT)) == 2
    env.close()


@on_both_backends
def test_time_label_shows_where_it_says_and_nowhere_else(backend):
    a, _ = _draw(_scene(time_s=1.0), backend)
    b, _ = _draw(_scene(time_s=12.35), backend)
    none, _ = _draw(_scene(time_s=None), backend)
    ys, xs = np.nonzero(np.any(a != b, axis=-1))
    assert ys.size > 20  # the digits differ
    assert ys.max() < 40 and xs.max() < rendering.SIZE // 3  # top left, nothing else moved
    assert np.any(a != none)


@on_both_backends
def test_scale_bar_is_as_long_as_the_metres_it_names(backend):
    # one 2 m wall, far from the robot: its drawn length is the frame's own metre
    world = SimpleNamespace(walls=[((0.0, 0.0), (2.0, 0.0))], wall_thickness_m=0.05)
    scene = _scene(world=world, trail_true=[], trail_est=[], sonars=(), pose=(1.0, 3.0, 0.0))
    scene = replace(scene, overlay=replace(scene.overlay, frame=(0.0, 0.0, 6.0, 4.0)))
    frame, r = _draw(scene, backend)
    wall = np.all(frame[80:-50] == rendering.WALL, axis=-1)  # not the HUD's lettering
    wall_px = np.ptp(np.nonzero(wall)[1]) + 1
    px_per_m = wall_px / 2.0
    ink = np.all(frame[-40:] == rendering.HUD_INK, axis=-1)
    bar_px = max(np.count_nonzero(row) for row in ink)  # the bar is the longest ink row
    assert r.scale_bar_m in rendering.SCALE_BAR_M
    assert bar_px == pytest.approx(r.scale_bar_m * px_per_m, abs=2)
    assert rendering.SIZE / 10 <= bar_px <= rendering.SIZE / 4


def _read_xwd(path):
    """An XWD screen dump (``xwd -root``) as an (H, W, 3) uint8 array."""
    raw = Path(path).read_bytes()
    h = [int(v) for v in np.frombuffer(raw[:100], dtype=">u4")]
    header_size, width, height, byte_order, bpp, bpl = h[0], h[4], h[5], h[7], h[11], h[12]
    masks, ncolors = h[14:17], h[19]
    assert bpp in (24, 32), f"expected a 24- or 32-bit screen dump, got {bpp}"
    start = header_size + 12 * ncolors
    rows = np.frombuffer(raw[start : start + bpl * height], dtype=np.uint8).reshape(height, bpl)
    b = rows[:, : width * (bpp // 8)].reshape(height, width, bpp // 8).astype(np.uint32)
    if byte_order == 0:  # LSBFirst
        b = b[..., ::-1]
    px = np.zeros((height, width), dtype=np.uint32)
    for k in range(b.shape[-1]):
        px = (px << 8) | b[..., k]
    channels = []
    for m in masks:
        shift = (m & -m).bit_length() - 1
        channels.append(((px & m) >> shift).astype(np.uint8))
    return np.stack(channels, axis=-1)


@pytest.mark.skipif(
    not (shutil.which("xvfb-run") and shutil.which("xwd")),
    reason="needs Xvfb and xwd (CI installs them)",
)
def test_human_window_is_a_real_window_on_an_x_display(tmp_path):
    code = (
        "import subprocess, sys, numpy as np, gymnasium as gym, pygame, wmr_gym\n"
        "env = gym.make('WMRPointToPose-v2', render_mode='human')\n"
        "env.reset(seed=0)\n"
        "for _ in range(5):\n"
        "    env.step(np.array([0.5, 0.2], dtype=np.float32))\n"
        "surf = env.unwrapped._renderer.surf\n"
        "np.save(sys.argv[1] + '/frame.npy', np.transpose(pygame.surfarray.array3d(surf), (1, 0, 2)))\n"
        "subprocess.run(['xwd', '-root', '-silent', '-out', sys.argv[1] + '/screen.xwd'], check=True)\n"
        "print(pygame.display.get_driver(), pygame.display.get_surface().get_size())\n"
        "env.close()\n"
    )
    env = {k: v for k, v in os.environ.items() if k not in ("SDL_VIDEODRIVER", "DISPLAY")}
    env["PYTHONPATH"] = str(ROOT)
    proc = subprocess.run(
        ["xvfb-run", "-a", "-s", "-screen 0 800x700x24", sys.executable, "-c", code, str(tmp_path)],
        cwd=ROOT,
        env=env,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert proc.stdout.strip().splitlines()[-1] == "x11 (640, 640)"
    frame = np.load(tmp_path / "frame.npy")
    screen = _read_xwd(tmp_path / "screen.xwd")
    assert screen.shape == (700, 800, 3)
    # the window is the part of the (black) root that is not black; it shows the env's frame
    ys, xs = np.nonzero(np.any(screen != 0, axis=-1))
    window = screen[ys.min() : ys.max() + 1, xs.min() : xs.max() + 1]
    assert window.shape == frame.shape
    np.testing.assert_array_equal(window, frame)
    assert len(np.unique(frame.reshape(-1, 3), axis=0)) > 10


# --- the NumPy backend: rgb_array frames without pygame (issue 14, item 1) ---------------------
@pytest.mark.parametrize("env_id", ["WMRWallFollow-v2", "WMRPointToPose-v2"])
def test_numpy_frames_show_what_pygame_frames_show(env_id):
    """The same scene by both backends: the same picture but for the lettering and line ends."""
    env = gym.make(env_id)
    env.reset(seed=3)
    for _ in range(40):
        env.step(np.array([0.6, 1.0], dtype=np.float32))
    scene = env.unwrapped.sim.scene(0)
    env.close()
    a, _ = _draw(scene, "pygame")
    b, r = _draw(scene, "numpy")
    assert r.backend == "numpy" and b.shape == a.shape and b.dtype == a.dtype == np.uint8
    assert np.mean(np.all(a == b, axis=-1)) > 0.97
    task = rendering.WALL if env_id == "WMRWallFollow-v2" else rendering.GOAL
    for colour in (rendering.BODY, rendering.TRUE_TRAIL, rendering.EST_TRAIL, task):
        ka, kb = (np.all(f == colour, axis=-1) for f in (a, b))
        assert ka.sum() > 50, colour  # the scene shows it
        for one, other in ((ka, kb), (kb, ka)):  # each one's pixels lie by the other's
            assert np.mean(_dilate(other, 2)[one]) > 0.97, colour


def _dilate(mask, k):
    """``mask`` grown by ``k`` pixels each way (a square neighbourhood)."""
    out = np.zeros_like(mask)
    h, w = mask.shape
    for dy in range(-k, k + 1):
        for dx in range(-k, k + 1):
            out[max(0, dy) : h + min(0, dy), max(0, dx) : w + min(0, dx)] |= mask[
                max(0, -dy) : h + min(0, -dy), max(0, -dx) : w + min(0, -dx)
            ]
    return out


def test_backend_choice_is_checked_and_human_mode_names_the_render_extra(monkeypatch):
    with pytest.raises(ValueError, match="backend='svg'"):
        rendering.Renderer("rgb_array", 20, "svg")
    with pytest.raises(ValueError, match="rgb_array frames only"):
        rendering.Renderer("human", 20, "numpy")
    monkeypatch.setitem(sys.modules, "pygame", None)  # as if pygame were not installed
    assert rendering.Renderer("rgb_array", 20).backend == "numpy"
    with pytest.raises(gym.error.DependencyNotInstalled, match=r"wmr-gym\[render\]"):
        rendering.Renderer("human", 20)
    with pytest.raises(gym.error.DependencyNotInstalled, match=r"wmr-gym\[render\]"):
        rendering.Renderer("rgb_array", 20, "pygame")


def test_without_pygame_the_envs_pass_check_env_with_its_render_check():
    """In a fresh interpreter that cannot import pygame: the envs declare rgb_array only, and
    gymnasium's check_env (render check on: every declared mode is made and rendered) passes."""
    code = (
        "import sys, warnings; sys.modules['pygame'] = None\n"
        "warnings.simplefilter('error')\n"
        "import gymnasium as gym, numpy as np, wmr_gym\n"
        "from gymnasium.utils.env_checker import check_env\n"
        "for env_id in ('WMRWallFollow-v2', 'WMRPointToPose-v2'):\n"
        "    env = gym.make(env_id, render_mode='rgb_array')\n"
        "    assert env.metadata['render_modes'] == ['rgb_array'], env.metadata\n"
        "    check_env(gym.make(env_id).unwrapped)\n"
        "    with warnings.catch_warnings():  # its advice to check the unwrapped env\n"
        "        warnings.filterwarnings('ignore', message='.*different from the unwrapped')\n"
        "        check_env(gym.make(env_id))\n"
        "    env.reset(seed=0)\n"
        "    frame = env.render()\n"
        "    assert frame.shape == (640, 640, 3) and frame.dtype == np.uint8\n"
        "    assert env.unwrapped._renderer.backend == 'numpy'\n"
        "print('ok')\n"
    )
    proc = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True)
    assert proc.returncode == 0 and proc.stdout.strip() == "ok", proc.stderr
