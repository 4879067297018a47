"""agents.evaluate's trajectory PNG: the episodes' walls, goals and a title that fits."""

from __future__ import annotations

from types import SimpleNamespace

import gymnasium as gym
import numpy as np
import pytest

import wmr_gym  # noqa: F401

plt = pytest.importorskip("matplotlib.pyplot")
from wmr_gym.agents import evaluate  # noqa: E402


def _records(env_id, seeds, moved=False):
    env = gym.make(env_id)
    out = []
    for seed in seeds:
        _, info = env.reset(seed=seed)
        x, y, th = map(float, info["pose"])
        start = (x + 1.0, y, th) if moved else (x, y, th)  # moved: not this seed's episode
        traj = [start, (x + 0.5, y + 0.2, th)]
        out.append(SimpleNamespace(env=env_id, seed=seed, success=seed % 2 == 0, trajectory=traj))
    env.close()
    return out


@pytest.fixture
def figures(monkeypatch):
    """The figures plot_trajectories makes (kept from plt.close)."""
    kept = []
    monkeypatch.setattr(plt, "close", kept.append)
    yield kept
    monkeypatch.undo()
    for fig in kept:
        plt.close(fig)


def _walls_drawn(fig):
    return [
        line
        for ax in fig.axes
        for line in ax.get_lines()
        if line.get_color() == "0.35" and line.get_label() != "wall"
    ]


def test_wall_following_png_draws_each_episodes_walls(tmp_path, figures):
    records = _records("WMRWallFollow-v2", [0, 1, 2])
    evaluate.plot_trajectories(
        records, tmp_path / "t.png", "WMRWallFollow-v2: a_long_model_name.zip"
    )
    (fig,) = figures
    assert (tmp_path / "t.png").stat().st_size > 0
    env = gym.make("WMRWallFollow-v2")
    for rec, ax in zip(records, [a for a in fig.axes if a.get_visible()], strict=True):
        env.reset(seed=rec.seed)
        walls = {tuple(map(tuple, w)) for w in env.unwrapped.world.walls}
        drawn = {
            tuple(zip(*line.get_data(), strict=True))
            for line in ax.get_lines()
            if line.get_color() == "0.35"
        }
        assert {tuple(map(tuple, np.asarray(w, dtype=float))) for w in walls} == {
            tuple(map(tuple, np.asarray(d, dtype=float))) for d in drawn
        }
    env.close()
    # the title (and the legend) lie inside the figure
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    for artist in [fig._suptitle, *fig.legends]:
        box = artist.get_window_extent(renderer)
        assert fig.bbox.x0 <= box.x0 and box.x1 <= fig.bbox.x1 and box.y1 <= fig.bbox.y1
    assert "2 of 3 episodes successful" in fig._suptitle.get_text()


def test_point_to_pose_png_draws_the_goals_and_one_panel(tmp_path, figures):
    records = _records("WMRPointToPose-v2", [0, 1])
    evaluate.plot_trajectories(records, tmp_path / "p.png", "WMRPointToPose-v2: m.zip")
    (fig,) = figures
    visible = [a for a in fig.axes if a.get_visible()]
    assert len(visible) == 1  # one room for every episode
    arrows = [t for t in visible[0].texts if getattr(t, "arrow_patch", None) is not None]
    env = gym.make("WMRPointToPose-v2")
    goals = []
    for rec in records:
        _, info = env.reset(seed=rec.seed)
        goals.append(tuple(np.round(info["goal"][:2], 9)))  # the env's goal, world frame
    env.close()
    assert len(arrows) == 2
    assert sorted(tuple(np.round(a.xyann, 9)) for a in arrows) == sorted(goals)
    assert visible[0].get_xlabel() == "x (m)"


def test_walls_of_another_episode_are_not_drawn(tmp_path, figures):
    """A record whose start is not what its seed gives (other env options) gets no walls."""
    evaluate.plot_trajectories(
        _records("WMRWallFollow-v2", [0, 1], moved=True), tmp_path / "m.png", "x"
    )
    (fig,) = figures
    assert _walls_drawn(fig) == []
