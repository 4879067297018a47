"""WMRPointToPose-v3: v2 with the heading error in the shaping potential at every distance."""

import math

import gymnasium as gym
import numpy as np
import pytest
from version_checks import assert_vector_matches_singles, superseded_and_current

from wmr_gym.tasks.point_to_pose import HEADING_RADIUS_V2_M


def _hard_torques(n: int, seed: int = 11) -> np.ndarray:
    """Full-torque bang-bang turns, reversals and skids (not only gentle driving)."""
    rng = np.random.default_rng(seed)
    seq = np.repeat(rng.choice([-1.0, 1.0], size=(n // 10 + 1, 2)), 10, axis=0)[:n]
    return seq.astype(np.float32)


def _phi(d: float, eth: float, v: float, heading_everywhere: bool) -> float:
    """The shaping potentials as the env docs state them (m-equivalents)."""
    near = min(max(1.0 - d / 2.0, 0.0), 1.0)
    heading = 0.5 * abs(eth) * (1.0 if heading_everywhere else near)
    return -(d + heading + near * 0.2 * abs(v))


def test_v3_is_v2_with_the_heading_potential_everywhere():
    v2, v3 = superseded_and_current("WMRPointToPose-v2", "WMRPointToPose-v3")
    steps = far = 0
    for seed in (0, 1, 2, 3):
        o2, _ = v2.reset(seed=seed)
        o3, _ = v3.reset(seed=seed)
        np.testing.assert_array_equal(o2, o3)
        plant = v3.unwrapped.sim.plant
        prev: dict[bool, float] | None = None
        for a in _hard_torques(200, seed):
            o2, r2, t2, u2, i2 = v2.step(a)
            o3, r3, t3, u3, i3 = v3.step(a)
            steps += 1
            np.testing.assert_array_equal(o2, o3)  # same observation and dynamics
            assert (t2, u2, i2["is_success"]) == (t3, u3, i3["is_success"])
            for k, val in i2["reward_terms"].items():  # every term but the shaping as on v2
                if k != "approach":
                    assert i3["reward_terms"][k] == val
            d, eth = float(i3["position_error_m"]), float(i3["heading_error_rad"])
            v = float(plant.v_m_per_s[0])
            phi = {h: _phi(d, eth, v, h) for h in (False, True)}
            if prev is not None:
                assert i2["reward_terms"]["approach"] == pytest.approx(
                    phi[False] - prev[False], abs=1e-9
                )
                assert i3["reward_terms"]["approach"] == pytest.approx(
                    phi[True] - prev[True], abs=1e-9
                )
            prev = phi
            far += (
                d > 2.0
                and abs(i3["reward_terms"]["approach"] - i2["reward_terms"]["approach"]) > 1e-4
            )
            assert r3 == pytest.approx(sum(i3["reward_terms"].values()), abs=1e-12)
            if t2 or u2:
                break
    assert steps > 300
    assert far > 0  # the potentials differ beyond 2 m, where v2 ignores the heading


def test_turning_away_from_the_goal_heading_costs_on_v3_only():
    """Far from the goal (3-8 m), a spin on the spot that turns the robot 90 deg away from the
    goal's heading pays 0.5 m per rad on v3 and nothing (beyond the position change) on v2."""
    for env_id, expect in (("WMRPointToPose-v2", 0.0), ("WMRPointToPose-v3", -0.5)):
        env = gym.make(env_id)
        env.reset(seed=0, options={"start_pose": (0.0, 0.0, 0.0), "goal_pose": (6.0, 0.0, 0.0)})
        total, turned = 0.0, 0.0
        th0 = float(env.unwrapped.sim.plant.pose[0, 2])
        for _ in range(40):  # spin left at a moderate torque, then stop turning
            *_, info = env.step(np.array([-0.3, 0.3], dtype=np.float32))
            total += info["reward_terms"]["approach"]
            turned = float(env.unwrapped.sim.plant.pose[0, 2]) - th0
            if turned > math.pi / 2:
                break
        assert turned > 0.5
        moved = 6.0 - float(info["position_error_m"])  # the spin moves the centre a little
        assert total == pytest.approx(expect * turned + moved, abs=0.01)
        if expect:
            assert total < -0.3 * turned
        else:
            assert abs(total) < 0.05


@pytest.mark.parametrize("bad", ["inf", 0.0, -1.0, float("nan"), True, None])
def test_bad_heading_radius_is_named(bad):
    with pytest.raises(ValueError, match="heading_radius_m"):
        gym.make("WMRPointToPose-v3", heading_radius_m=bad)


def test_potential_option_and_vector_env_agree():
    assert gym.make("WMRPointToPose-v3").unwrapped.task.heading_radius_m == math.inf
    assert_vector_matches_singles("WMRPointToPose-v3", (20, 21, 22), _hard_torques(60), "approach")
    # and the option gives v2's potential on the v3 id
    e2 = gym.make("WMRPointToPose-v3", heading_radius_m=HEADING_RADIUS_V2_M)
    e3 = gym.make("WMRPointToPose-v2")
    e2.reset(seed=5)
    e3.reset(seed=5)
    for a in _hard_torques(40):
        assert e2.step(a)[1] == e3.step(a)[1]


def test_shipped_v3_policy_is_from_scratch_and_acts_as_recorded():
    from shipped_records import check_from_scratch_record

    rec, episodes = check_from_scratch_record("WMRPointToPose-v3")
    assert rec["env"] == "WMRPointToPose-v3" and all(e.success for e in episodes)
