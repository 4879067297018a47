"""The compiled loops (wmr_gym._kernels, numba) against the NumPy code they replace.

With numba installed the package runs the kernels; these tests switch them off for one call
(``_kernels.NUMBA = False``) to compare with the NumPy paths, which serve where numba is absent.
The pymunk queries are the third reference (tests/test_sensors.py runs whichever is active).
"""

import math
from dataclasses import replace

import gymnasium as gym
import numpy as np
import pytest

import wmr_gym
from wmr_gym import _kernels
from wmr_gym.params import THESIS_PARAMS as P
from wmr_gym.plant import BatchPlant
from wmr_gym.sensors import SonarBatch, left_pair_specs
from wmr_gym.world import WallBatch, l_room, random_wall_follow_world, room

pytestmark = pytest.mark.skipif(not _kernels.NUMBA, reason="numba is not installed")


@pytest.fixture
def numpy_only(monkeypatch):
    """A context in which the NumPy paths run (call ``numpy_only()``, use as ``with``)."""

    class _Off:
        def __enter__(self):
            monkeypatch.setattr(_kernels, "NUMBA", False)

        def __exit__(self, *exc):
            monkeypatch.setattr(_kernels, "NUMBA", True)

    return _Off


def _worlds(n, seed):
    rng = np.random.default_rng(seed)
    out = []
    for i in range(n):
        if i % 3 == 0:
            out.append(room(12.0, 10.0))
        elif i % 3 == 1:
            out.append(l_room(14.0, 12.0, 6.0, 5.0))
        else:
            out.append(random_wall_follow_world(rng))
    return out


def test_raycast_kernel_equals_numpy(numpy_only):
    worlds = _worlds(9, 0)
    walls = WallBatch(len(worlds))
    for i, w in enumerate(worlds):
        walls.set(i, w)
    rng = np.random.default_rng(1)
    m, r = len(worlds), 200
    origin = np.stack([rng.uniform(-1, 13, (m, r)), rng.uniform(-1, 11, (m, r))], -1)
    ang = rng.uniform(-math.pi, math.pi, (m, r))
    direction = np.stack([np.cos(ang), np.sin(ang)], -1)
    reach = rng.uniform(0.5, 9.0, r)
    rows = np.array([8, 0, 3, 3, 1, 2, 7, 5, 4])  # a subset in another order, with a repeat
    for sel in (None, rows):
        d1, c1 = walls.raycast(origin, direction, reach, sel)
        with numpy_only():
            d2, c2 = walls.raycast(origin, direction, reach, sel)
        hit = np.isfinite(d2)
        assert hit.sum() > 0.3 * hit.size and (~hit).sum() > 0.05 * hit.size
        np.testing.assert_array_equal(np.isfinite(d1), hit)
        np.testing.assert_allclose(d1[hit], d2[hit], rtol=0, atol=1e-12)
        np.testing.assert_allclose(c1[hit], c2[hit], rtol=0, atol=1e-12)


def test_clearance_kernel_equals_numpy(numpy_only):
    worlds = _worlds(6, 2)
    walls = WallBatch(len(worlds))
    for i, w in enumerate(worlds):
        walls.set(i, w)
    rng = np.random.default_rng(3)
    pts = np.stack([rng.uniform(-1, 13, (6, 8)), rng.uniform(-1, 11, (6, 8))], -1)
    for cap in (0.3, 5.0):
        got = walls.clearance(pts, cap)
        with numpy_only():
            ref = walls.clearance(pts, cap)
        assert 0 < np.count_nonzero(ref < cap)
        np.testing.assert_allclose(got, ref, rtol=0, atol=1e-12)


def test_sonar_kernel_equals_numpy(numpy_only):
    worlds = _worlds(12, 4)
    walls = WallBatch(len(worlds))
    for i, w in enumerate(worlds):
        walls.set(i, w)
    sonars = SonarBatch(left_pair_specs(P, 0.4), len(worlds))
    rng = np.random.default_rng(5)
    poses = np.stack(
        [rng.uniform(0.5, 5.0, 12), rng.uniform(0.5, 5.0, 12), rng.uniform(-4, 4, 12)], -1
    )
    r1, e1 = sonars.true_ranges(poses, walls)
    with numpy_only():
        r2, e2 = sonars.true_ranges(poses, walls)
    np.testing.assert_allclose(r1, r2, rtol=0, atol=1e-12)
    np.testing.assert_array_equal(np.isnan(e1), np.isnan(e2))
    np.testing.assert_allclose(e1[~np.isnan(e2)], e2[~np.isnan(e2)], rtol=0, atol=1e-12)
    assert np.isfinite(e2).any() and (r2 < sonars.max_range_m).any()


def _run_plant(n_robots, torques, substeps, seed):
    rng = np.random.default_rng(seed)
    plant = BatchPlant(n_robots, P)
    for i in range(n_robots):
        load = float(rng.uniform(0, 20))
        params = replace(P, load_mass_kg=load)
        world = room(6.0, 5.0) if i % 2 else None
        plant.place(
            i,
            params,
            world,
            (float(rng.uniform(1, 5)), float(rng.uniform(1, 4)), float(rng.uniform(-3, 3))),
            float(rng.uniform(-1, 1)),
            P.wheel_radius_m * (1 + 0.02 * float(rng.standard_normal())),
            P.wheel_radius_m * (1 + 0.02 * float(rng.standard_normal())),
        )
    out = []
    for tau in torques:
        plant.step(tau[:, 0], tau[:, 1], substeps)
        out.append(
            np.concatenate(
                [
                    plant.pose,
                    plant.velocity_world,
                    plant.w_rad_per_s[:, None],
                    plant.wheel_angle_rad,
                    plant.normal_loads_n,
                    plant.lateral_slip_m_per_s[:, None],
                    np.stack(
                        [plant.skidding, plant.castor_lifted, plant.traction_exceeds_friction],
                        -1,
                    ),
                ],
                axis=1,
            )
        )
    return np.array(out)


def test_compiled_plant_step_equals_numpy_under_hard_torques(numpy_only):
    """Full-torque bang-bang sequences (skids, castor lift, wall contacts in the rooms), the
    compiled sub-step against the NumPy one: the same trajectories."""
    rng = np.random.default_rng(6)
    n = 8
    torques = [np.where(rng.random((n, 2)) < 0.5, -30.0, 30.0) for _ in range(60)]
    got = _run_plant(n, torques, 5, 7)
    with numpy_only():
        ref = _run_plant(n, torques, 5, 7)
    flags = ref[..., -3:]
    assert flags[..., 0].any() and flags[..., 1].any()  # the sequence skids and lifts a castor
    np.testing.assert_allclose(got, ref, rtol=1e-9, atol=1e-9)


def test_vector_env_with_and_without_kernels_gives_the_same_rollout(numpy_only):
    def rollout():
        venv = gym.make_vec("WMRWallFollow-v2", num_envs=6, vectorization_mode="vector_entry_point")
        obs, _ = venv.reset(seed=11)
        rng = np.random.default_rng(0)
        seen = [obs]
        for _ in range(80):
            obs, rew, term, trunc, _ = venv.step(rng.uniform(-0.6, 0.6, (6, 2)))
            seen.append(np.column_stack([obs, rew, term, trunc]))
        venv.close()
        return seen[1:]

    got = rollout()
    with numpy_only():
        ref = rollout()
    np.testing.assert_allclose(np.array(got), np.array(ref), rtol=0, atol=1e-7)
    assert wmr_gym.ENV_IDS  # the ids are registered by the import above


@pytest.mark.parametrize("env_id", ["WMRWallFollow-v2", "WMRPointToPose-v2"])
def test_single_env_with_and_without_kernels_gives_the_same_rollout(numpy_only, env_id):
    """One robot: the compiled sub-step and ray casts against the Python sub-step and pymunk's
    own ray queries (what the single env runs without numba), through wall contacts in the
    wall-following run."""

    def rollout():
        env = gym.make(env_id)
        obs, _ = env.reset(seed=3)
        rng = np.random.default_rng(1)
        seen, contacts = [], 0
        for _ in range(150):
            obs, rew, term, trunc, info = env.step(rng.uniform(-1, 1, 2))
            seen.append(np.concatenate([obs, [rew, term, trunc], info["pose"]]))
            contacts += info["collision"]
            if term or trunc:
                obs, _ = env.reset()
        env.close()
        return np.array(seen), contacts

    got, _ = rollout()
    with numpy_only():
        ref, contacts = rollout()
    np.testing.assert_allclose(got, ref, rtol=0, atol=1e-7)
    assert contacts > 0 or env_id != "WMRWallFollow-v2"  # the wall follower's run hits walls
