import math

import numpy as np
import pytest

from wmr_gym.params import THESIS_PARAMS as P
from wmr_gym.plant import PymunkPlant
from wmr_gym.sensors import (
    Encoders,
    SonarArray,
    SonarSpec,
    left_pair_specs,
    wall_geometry_from_pair,
)
from wmr_gym.world import thesis_wall


def _sonars(**kw):
    return SonarArray(tuple(s.noiseless() for s in left_pair_specs(P, 1.2, n_rays=21, **kw)))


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
    s = SonarArray((spec.noiseless(),))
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
    s = SonarArray((spec,))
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
    enc = Encoders(P, counts_per_rev=100)
    enc.reset((0.0, 0.0, 0.0), 0.0, 0.0)
    step = 2 * math.pi / 100
    enc.update(3.5 * step, 3.5 * step, 0.1)
    assert enc.counts == (3, 3)
    assert enc.pose[0] == pytest.approx(P.wheel_radius_m * 3 * step)
    with pytest.raises(ValueError, match="counts_per_rev"):
        Encoders(P, counts_per_rev=0)


def test_bad_sonar_spec_named():
    with pytest.raises(ValueError, match="max_range_m"):
        SonarSpec(0.0, 0.0, 0.0, min_range_m=5.0, max_range_m=1.0)
    with pytest.raises(ValueError, match="spacing_m"):
        left_pair_specs(P, 3.0)
