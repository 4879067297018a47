"""WMRPointToPose-v2: v1 plus a skid reward term, nothing else changed."""

import gymnasium as gym
import numpy as np
import pytest
from version_checks import assert_vector_matches_singles

import wmr_gym
from wmr_gym.tasks.point_to_pose import SKID_WEIGHT


def _hard_torques(n: int) -> np.ndarray:
    """Full-torque bang-bang turns and reversals: skids (and not only gentle driving)."""
    rng = np.random.default_rng(7)
    seq = np.repeat(rng.choice([-1.0, 1.0], size=(n // 10 + 1, 2)), 10, axis=0)[:n]
    return seq.astype(np.float32)


def test_v2_is_v1_plus_the_skid_term():
    assert "WMRPointToPose-v2" in wmr_gym.SUPERSEDED_ENV_IDS
    with pytest.warns(DeprecationWarning, match="WMRPointToPose-v1 is out of date"):
        v1 = gym.make("WMRPointToPose-v1")
    v2 = gym.make("WMRPointToPose-v2")
    assert v1.unwrapped.task.reward_weights["skid"] == 0.0
    assert v2.unwrapped.task.reward_weights["skid"] == SKID_WEIGHT == 5.0
    dt = v2.unwrapped.control_dt
    skids = steps = 0
    for seed in (0, 1, 2):
        o1, _ = v1.reset(seed=seed)
        o2, _ = v2.reset(seed=seed)
        for a in _hard_torques(300):
            o1, r1, t1, u1, i1 = v1.step(a)
            o2, r2, t2, u2, i2 = v2.step(a)
            steps += 1
            np.testing.assert_array_equal(o1, o2)  # same observation and dynamics
            assert (t1, u1, i1["skidding"]) == (t2, u2, i2["skidding"])
            expected = -5.0 * dt if i2["skidding"] else 0.0
            assert i2["reward_terms"]["skid"] == expected
            assert i1["reward_terms"]["skid"] == 0.0
            skids += bool(i2["skidding"])
            # every other term as on v1, and the reward their sum plus the skid term
            for k, v in i1["reward_terms"].items():
                if k != "skid":
                    assert i2["reward_terms"][k] == v
            assert r1 == pytest.approx(sum(v for k, v in i1["reward_terms"].items()), abs=1e-12)
            assert r2 == pytest.approx(r1 + expected, abs=1e-12)
            if t1 or u1:
                break
    assert 0.05 * steps < skids < steps  # the sequence skids, and not on every step


def test_skid_weight_option_and_vector_env_agree():
    env = gym.make("WMRPointToPose-v2", skid_weight=1.5)
    assert env.unwrapped.task.reward_weights["skid"] == 1.5
    infos = assert_vector_matches_singles(
        "WMRPointToPose-v2", (10, 11, 12), _hard_torques(60), "skid", abs_term=0.0, skid_weight=1.5
    )
    seen = sum(bool(i["skidding"]) for step in infos for i in step)
    assert seen > 0


@pytest.mark.parametrize("bad", [-1.0, float("nan"), True, "5", 1e4])
def test_skid_weight_bad_values_are_named(bad):
    with pytest.raises(ValueError, match="skid_weight"):
        gym.make("WMRPointToPose-v2", skid_weight=bad)


def test_shipped_v2_policy_is_from_scratch_and_acts_as_recorded():
    from shipped_records import check_from_scratch_record

    check_from_scratch_record("WMRPointToPose-v2")
