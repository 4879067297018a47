import math

import numpy as np
import pytest

from wmr_gym.params import THESIS_PARAMS as P
from wmr_gym.plant import PymunkPlant
from wmr_gym.sensors import (
    EncoderBatch,
    SonarBatch,
    SonarSpec,
    left_pair_specs,
    wall_geometry_from_pair,
)
from wmr_gym.world import WallBatch, room, thesis_wall


class _One:
    """One robot's sonars against one world, read as the envs read them."""

    def __init__(self, specs, world):
        self.sonars = SonarBatch(tuple(specs), 1)
        self.walls = WallBatch(1)
        self.walls.set(0, world)
        self.specs = self.sonars.specs

    def update(self, plant, pose, t, rng):
        return self.sonars.update(np.array([t]), np.array([pose]), self.walls, rng)[0]


def _sonars(**kw):
    specs = tuple(s.noiseless() for s in left_pair_specs(P, 1.2, n_rays=21, **kw))
    return _One(specs, thesis_wall())


@pytest.mark.parametrize("d", [1.0, 1.7, 3.0])
def test_parallel_to_wall_reads_distance_minus_mount_offset(d):
    plant = PymunkPlant(P, thesis_wall())
    plant.reset(x_m=-1.0 + d, y_m=0.0, theta_rad=math.pi / 2)
    s = _sonars()
    r = s.update(plant, plant.pose, 0.0, np.random.default_rng(0))
    np.testing.assert_allclose(r, d - P.half_track_m, atol=1e-9)
    dist, psi = wall_geometry_from_pair(r[0], r[1], 1.2, P.half_track_m)
    assert dist == pytest.approx(d) and psi == pytest.approx(0.0, abs=1e-12)


@pytest.mark.parametrize("deg", [-10.0, -4.0, 6.0, 11.0])
def test_signed_wall_angle_recovered(deg):
    plant = PymunkPlant(P, thesis_wall())
    d = 2.0
    # heading along +y turned by deg: positive = towards the wall on the left
    plant.reset(x_m=-1.0 + d, y_m=0.0, theta_rad=math.pi / 2 + math.radians(deg))
    s = _sonars()
    r = s.update(plant, plant.pose, 0.0, np.random.default_rng(0))
    dist, psi = wall_geometry_from_pair(r[0], r[1], 1.2, P.half_track_m)
    assert math.degrees(psi) == pytest.approx(deg, abs=0.1)  # 21 rays: < 0.6 deg spacing
    assert dist == pytest.approx(d, abs=5e-3)
    assert (r[0] < r[1]) == (deg > 0)  # the sign survives


def test_oblique_incidence_gives_no_echo():
    plant = PymunkPlant(P, thesis_wall())
    plant.reset(x_m=1.0, y_m=0.0, theta_rad=math.pi / 2 + math.radians(60))
    spec = SonarSpec(0.0, P.half_track_m, math.pi / 2, n_rays=1, max_incidence_rad=math.radians(30))
    s = _One((spec.noiseless(),), thesis_wall())
    r = s.update(plant, plant.pose, 0.0, np.random.default_rng(0))
    assert r[0] == spec.max_range_m


def test_noise_dropouts_and_update_period():
    plant = PymunkPlant(P, thesis_wall())
    plant.reset(x_m=1.0, y_m=0.0, theta_rad=math.pi / 2)
    spec = SonarSpec(
        0.0,
        P.half_track_m,
        math.pi / 2,
        noise_std_m=0.05,
        dropout_prob=0.2,
        random_reading_prob=0.0,
        update_period_s=0.1,
    )
    s = _One((spec,), thesis_wall())
    rng = np.random.default_rng(0)
    vals = []
    for k in range(2000):
        vals.append(s.update(plant, plant.pose, k * 0.1, rng)[0])
    vals = np.array(vals)
    drop = vals == spec.max_range_m
    assert 0.15 < drop.mean() < 0.25
    assert np.std(vals[~drop]) == pytest.approx(0.05, rel=0.1)
    held = s.update(plant, plant.pose, 1999 * 0.1 + 0.05, rng)[0]
    assert held == vals[-1]  # not due yet: holds


def test_encoder_quantisation_and_dead_reckoning():
    enc = EncoderBatch(P, 1, counts_per_rev=100)
    enc.reset(0, (0.0, 0.0, 0.0))
    step = 2 * math.pi / 100
    enc.update(np.array([[3.5 * step, 3.5 * step]]), 0.1)
    assert enc.counts.tolist() == [[3, 3]]
    assert enc.pose[0, 0] == pytest.approx(P.wheel_radius_m * 3 * step)
    v, w = enc.body_rates()
    assert v[0] == pytest.approx(P.wheel_radius_m * 3 * step / 0.1) and w[0] == 0.0
    with pytest.raises(ValueError, match="counts_per_rev"):
        EncoderBatch(P, 1, counts_per_rev=0)


def test_batched_raycast_equals_pymunk_segment_query():
    """The sonars' NumPy ray casts see the same capsule walls as pymunk's own query."""
    world = room(12.0, 10.0)
    plant = PymunkPlant(P, world)
    walls = WallBatch(1)
    walls.set(0, world)
    rng = np.random.default_rng(3)
    n = 400
    origin = np.stack([rng.uniform(0.5, 11.5, n), rng.uniform(0.5, 9.5, n)], axis=-1)
    ang = rng.uniform(-math.pi, math.pi, n)
    direction = np.stack([np.cos(ang), np.sin(ang)], axis=-1)
    max_range = 8.0
    dist, cos_inc = walls.raycast(origin[None], direction[None], max_range)
    hits = 0
    for k in range(n):
        o = tuple(origin[k])
        end = tuple(origin[k] + max_range * direction[k])
        ref = plant.raycast(o, end)
        if ref is None:
            assert not np.isfinite(dist[0, k])
            continue
        hits += 1
        assert dist[0, k] == pytest.approx(ref[0], abs=1e-9)
        assert cos_inc[0, k] == pytest.approx(-(direction[k] @ ref[1:]), abs=1e-9)
    assert hits > 100  # most rays of 8 m in a 12 x 10 room hit a wall


def test_batched_clearance_equals_pymunk_point_query():
    world = room(12.0, 10.0)
    plant = PymunkPlant(P, world)
    walls = WallBatch(1)
    walls.set(0, world)
    for pose in ((2.0, 2.0, 0.3), (1.05, 5.0, 0.0), (6.0, 5.0, 1.0), (10.9, 8.8, -0.7)):
        plant.reset(*pose)
        got = walls.clearance(plant.batch.outline_points(), 2.0)[0]
        assert got == pytest.approx(plant.clearance(2.0), abs=1e-9)


def test_bad_sonar_spec_named():
    with pytest.raises(ValueError, match="max_range_m"):
        SonarSpec(0.0, 0.0, 0.0, min_range_m=5.0, max_range_m=1.0)
    with pytest.raises(ValueError, match="spacing_m"):
        left_pair_specs(P, 3.0)


def test_plant_and_numpy_geometry_backends_agree():
    """Sims of a few robots query pymunk, larger ones NumPy: both must read the same."""
    from wmr_gym.plant import BatchPlant
    from wmr_gym.world import l_room

    worlds = [room(12.0, 10.0), l_room(14.0, 12.0, 6.0, 5.0)]
    plant = BatchPlant(2, P)
    walls = WallBatch(2)
    rng = np.random.default_rng(4)
    for i, w in enumerate(worlds):
        plant.place(i, P, w, (4.0, 3.0, 0.2))
        walls.set(i, w)
    origin = np.stack([rng.uniform(0.5, 7.5, (2, 30)), rng.uniform(0.5, 6.5, (2, 30))], -1)
    ang = rng.uniform(-math.pi, math.pi, (2, 30))
    direction = np.stack([np.cos(ang), np.sin(ang)], -1)
    reach = np.full(30, 8.0)
    d1, c1 = plant.raycast(origin, direction, reach)
    d2, c2 = walls.raycast(origin, direction, reach)
    hit = np.isfinite(d2)
    np.testing.assert_array_equal(np.isfinite(d1), hit)
    np.testing.assert_allclose(d1[hit], d2[hit], atol=1e-9)
    np.testing.assert_allclose(c1[hit], c2[hit], atol=1e-9)
    pts = plant.outline_points()
    np.testing.assert_allclose(plant.clearance(pts, 2.0), walls.clearance(pts, 2.0), atol=1e-9)


def test_bounded_clearance_equals_the_full_query():
    from wmr_gym.plant import BatchPlant
    from wmr_gym.world import l_room

    worlds = [room(12.0, 10.0), l_room(14.0, 12.0, 6.0, 5.0), room(20.0, 15.0)]
    plant = BatchPlant(3, P)
    walls = WallBatch(3)
    rng = np.random.default_rng(5)
    for _ in range(30):
        for i, w in enumerate(worlds):
            x0, y0, x1, y1 = w.bounds()
            pose = (
                rng.uniform(x0 + 0.9, x0 + 6),
                rng.uniform(y0 + 0.9, y0 + 6),
                rng.uniform(-3, 3),
            )
            plant.place(i, P, w, pose)
            walls.set(i, w)
        full = walls.clearance(plant.outline_points(), 0.3)
        for geometry in (plant, walls):
            np.testing.assert_allclose(plant.clearance_bounded(geometry, 0.3), full, atol=1e-9)


@pytest.mark.parametrize("noise", [0.0, 1.0])
def test_one_robot_sonar_path_equals_the_batched_one(noise):
    """The single env reads its sonars on plain numbers; the vector env on arrays."""
    from wmr_gym.plant import BatchPlant
    from wmr_gym.world import l_room

    specs = left_pair_specs(P, 1.2) + (SonarSpec(P.half_length_m, 0.0, 0.0, name="front"),)
    if noise == 0.0:
        specs = tuple(s.noiseless() for s in specs)
    world = l_room(14.0, 12.0, 6.0, 5.0)
    plant = BatchPlant(1, P)
    walls = WallBatch(1)
    walls.set(0, world)
    one, many = SonarBatch(specs, 1), SonarBatch(specs, 1)
    rng_pose = np.random.default_rng(7)
    r1, r2 = np.random.default_rng(1), np.random.default_rng(1)
    for k in range(200):
        pose = (rng_pose.uniform(1.0, 13.0), rng_pose.uniform(1.0, 6.0), rng_pose.uniform(-3, 3))
        plant.place(0, P, world, pose)
        t = np.array([0.05 * k])
        a = one.update(t, plant.pose, plant, r1).copy()  # plant: the plain-number path
        b = many.update(t, plant.pose, walls, r2).copy()  # WallBatch: the array path
        np.testing.assert_allclose(a, b, atol=1e-9)
        np.testing.assert_allclose(one.echo, many.echo, atol=1e-9)
