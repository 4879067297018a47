"""Rendering has no side effects on other envs or on the process (issue 12, item 8)."""

import os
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
    a = gym.make("WMRPointToPose-v1", render_mode="human")
    b = gym.make("WMRWallFollow-v1", render_mode="human")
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
    c = gym.make("WMRPointToPose-v1", render_mode="human")  # and it comes back when needed
    c.reset(seed=1)
    c.render()
    assert pygame.display.get_surface() is not None
    c.close()


def test_rgb_array_render_leaves_the_process_environment_alone():
    code = (
        "import os, gymnasium as gym, numpy as np, wmr_gym\n"
        "env = gym.make('WMRPointToPose-v1', render_mode='rgb_array')\n"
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
    r = gym.make("WMRPointToPose-v1", render_mode="rgb_array")
    r.reset(seed=2)
    before = r.render()
    h = gym.make("WMRPointToPose-v1", render_mode="human")
    h.reset(seed=3)
    h.render()
    h.close()
    np.testing.assert_array_equal(r.render(), before)
    r.close()
