import math

import numpy as np
import pytest

from wmr_gym.world import (
    PathTracker,
    World,
    l_room,
    offset_polyline,
    random_wall_follow_world,
    room,
    thesis_wall,
)


def test_offset_polyline_of_a_room_followed_clockwise_moves_inwards():
    w = room(10.0, 8.0)
    ref = offset_polyline(w.follow_path, True, 1.0)
    xs, ys = zip(*ref, strict=True)
    assert min(xs) == pytest.approx(1.0) and max(xs) == pytest.approx(9.0)
    assert min(ys) == pytest.approx(1.0) and max(ys) == pytest.approx(7.0)


def test_thesis_reference_line_is_x_equals_zero():
    w = thesis_wall()
    ref = offset_polyline(w.follow_path, False, 1.0 + 0.5 * w.wall_thickness_m)
    np.testing.assert_allclose([p[0] for p in ref], 0.0, atol=1e-12)


def test_tracker_progress_continues_round_corners_and_laps():
    ref = offset_polyline(room(10.0, 8.0).follow_path, True, 1.0)
    tr = PathTracker(ref, True)
    tr.locate(1.0, 2.0)  # on the left edge, travelling up (clockwise)
    s_prev, laps_seen = -1.0, 0
    # walk the reference rectangle twice
    pts = [*ref, ref[0]]
    path = []
    for a, b in zip(pts[:-1], pts[1:], strict=True):
        for t in np.linspace(0, 1, 40, endpoint=False):
            path.append((a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])))
    for x, y in path * 2:
        s, direction, right = tr.update(x, y)
        assert s >= s_prev - 1e-9 and abs(right) < 1e-9
        s_prev = s
        laps_seen = tr.laps
    assert laps_seen >= 1 and s_prev > 2 * (8 + 6) * 0.9


def test_tracker_signed_offset_positive_to_the_right():
    tr = PathTracker(((0.0, 0.0), (0.0, 10.0)), False)  # travelling +y
    tr.locate(0.5, 3.0)
    s, direction, right = tr.update(0.5, 3.0)
    assert s == pytest.approx(3.0) and direction == pytest.approx(math.pi / 2)
    assert right == pytest.approx(0.5)


def test_worlds_validate_and_random_layouts_are_seeded():
    with pytest.raises(ValueError, match="zero length"):
        World(walls=(((0.0, 0.0), (0.0, 0.0)),))
    with pytest.raises(ValueError, match="notch"):
        l_room(10.0, 10.0, 12.0, 2.0)
    a = random_wall_follow_world(np.random.default_rng(3))
    b = random_wall_follow_world(np.random.default_rng(3))
    assert a == b
    assert len({random_wall_follow_world(np.random.default_rng(s)).name for s in range(20)}) == 2


def test_batched_tracker_equals_path_tracker_row_by_row():
    from wmr_gym.world import PathTracker, TrackerBatch, l_room, offset_polyline, room

    worlds = [room(12.0, 10.0), l_room(14.0, 12.0, 6.0, 5.0), room(15.0, 11.0)]
    lines = [offset_polyline(w.follow_path, True, 1.6) for w in worlds]
    batch = TrackerBatch(3)
    singles = []
    rng = np.random.default_rng(0)
    for i, line in enumerate(lines):
        x0, y0 = line[0]
        batch.set(i, line, True, x0 + 0.1, y0 - 0.1)
        tr = PathTracker(line, True)
        tr.locate(x0 + 0.1, y0 - 0.1)
        singles.append(tr)
    # walk each robot around its reference line (two laps), with a little noise
    for k in range(400):
        xs, ys = [], []
        for line in lines:
            pts = np.array(line + line[:1])
            seg = (k // 25) % len(line)
            a, b = pts[seg], pts[seg + 1]
            p = a + (k % 25) / 25 * (b - a) + rng.normal(0, 0.2, 2)
            xs.append(p[0])
            ys.append(p[1])
        s, d, r = batch.update(np.array(xs), np.array(ys))
        for i, tr in enumerate(singles):
            ref = tr.update(xs[i], ys[i])
            assert (s[i], d[i], r[i]) == pytest.approx(ref, abs=1e-9)
    assert batch.laps.max() >= 1  # went round


def test_single_robot_tracker_peek_does_not_move_it():
    from wmr_gym.world import TrackerBatch, offset_polyline, room

    line = offset_polyline(room(12.0, 10.0).follow_path, True, 1.6)
    tr = TrackerBatch(1)
    tr.set(0, line, True, *line[0])
    corner = np.array([line[1][0] + 0.3]), np.array([line[1][1] - 0.3])
    before = tr.index.copy()
    tr.update(*corner, commit=False)
    assert tr.index.tolist() == before.tolist()
    tr.update(*corner)
    assert tr.index.tolist() != before.tolist()
